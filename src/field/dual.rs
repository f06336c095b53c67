//! Forward-mode dual numbers with two partial derivatives, for the exact gradients of the
//! cylinder's elliptic-integral field.
//!
//! Written by hand rather than taken from a crate (`num-dual`, `autodiff`): the cylinder
//! needs only `+ − × ÷ √ |·|` on a fixed pair of seeds (ρ, z), and a two-slot `Copy`
//! struct that the compiler keeps in registers is what makes field + gradient fit in a few
//! hundred nanoseconds. [`Real`] lets one generic formula run on `f64` (field only) and on
//! [`Dual2`] (field and gradient).

use std::ops::{Add, Div, Mul, Neg, Sub};

/// The arithmetic the elliptic-integral formulas need, implemented by `f64` and [`Dual2`].
pub(crate) trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Mul<f64, Output = Self>
{
    /// A constant (zero derivatives).
    fn cst(x: f64) -> Self;
    /// The value, without derivatives.
    fn val(self) -> f64;
    fn sqrt(self) -> Self;
    fn recip(self) -> Self;
    fn abs(self) -> Self;
}

impl Real for f64 {
    #[inline(always)]
    fn cst(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn val(self) -> f64 {
        self
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn recip(self) -> Self {
        1.0 / self
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
}

/// A value with its partial derivatives with respect to two seed variables.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Dual2 {
    /// The value.
    pub v: f64,
    /// ∂/∂(seed 0), ∂/∂(seed 1).
    pub d: [f64; 2],
}

impl Dual2 {
    /// The seed variable number `i` (derivative 1 in slot `i`) at value `v`.
    #[inline(always)]
    pub fn var(v: f64, i: usize) -> Self {
        let mut d = [0.0; 2];
        d[i] = 1.0;
        Self { v, d }
    }

    #[inline(always)]
    fn chain(self, v: f64, dv: f64) -> Self {
        Self {
            v,
            d: [self.d[0] * dv, self.d[1] * dv],
        }
    }
}

impl Add for Dual2 {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self {
            v: self.v + o.v,
            d: [self.d[0] + o.d[0], self.d[1] + o.d[1]],
        }
    }
}

impl Sub for Dual2 {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self {
            v: self.v - o.v,
            d: [self.d[0] - o.d[0], self.d[1] - o.d[1]],
        }
    }
}

impl Mul for Dual2 {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        Self {
            v: self.v * o.v,
            d: [
                self.d[0] * o.v + self.v * o.d[0],
                self.d[1] * o.v + self.v * o.d[1],
            ],
        }
    }
}

impl Div for Dual2 {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        let inv = 1.0 / o.v;
        let v = self.v * inv;
        Self {
            v,
            d: [
                (self.d[0] - v * o.d[0]) * inv,
                (self.d[1] - v * o.d[1]) * inv,
            ],
        }
    }
}

impl Neg for Dual2 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Self {
            v: -self.v,
            d: [-self.d[0], -self.d[1]],
        }
    }
}

impl Add<f64> for Dual2 {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: f64) -> Self {
        Self {
            v: self.v + o,
            d: self.d,
        }
    }
}

impl Mul<f64> for Dual2 {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: f64) -> Self {
        Self {
            v: self.v * o,
            d: [self.d[0] * o, self.d[1] * o],
        }
    }
}

impl Real for Dual2 {
    #[inline(always)]
    fn cst(x: f64) -> Self {
        Self { v: x, d: [0.0; 2] }
    }
    #[inline(always)]
    fn val(self) -> f64 {
        self.v
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        self.chain(s, 0.5 / s)
    }
    #[inline(always)]
    fn recip(self) -> Self {
        let r = 1.0 / self.v;
        self.chain(r, -r * r)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        if self.v < 0.0 { -self } else { self }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// f(x, y) = √(x² + y)/(x·y) − |x − 3|, with derivatives worked out by hand.
    #[test]
    fn derivatives_match_hand_differentiation() {
        let (x0, y0) = (1.3, 0.7);
        let (x, y) = (Dual2::var(x0, 0), Dual2::var(y0, 1));
        let f = (x * x + y).sqrt() / (x * y) - (x + (-3.0)).abs();
        let s = (x0 * x0 + y0).sqrt();
        let fx = (x0 / s) / (x0 * y0) - s / (x0 * x0 * y0) + 1.0;
        let fy = (0.5 / s) / (x0 * y0) - s / (x0 * y0 * y0);
        assert!((f.v - (s / (x0 * y0) - (3.0 - x0))).abs() < 1e-15);
        assert!((f.d[0] - fx).abs() < 1e-14, "{} vs {fx}", f.d[0]);
        assert!((f.d[1] - fy).abs() < 1e-14, "{} vs {fy}", f.d[1]);
        assert!((x.recip().d[0] + 1.0 / (x0 * x0)).abs() < 1e-15);
    }
}
