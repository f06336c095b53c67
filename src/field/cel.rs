//! Bulirsch's generalised complete elliptic integral, in the two forms the cylinder magnet
//! needs (Derby & Olbert 2010):
//!
//! `cel(kc, p, c, s) = ∫₀^{π/2} (c cos²φ + s sin²φ) / ((cos²φ + p sin²φ) √(cos²φ + kc² sin²φ)) dφ`.
//!
//! Written here rather than calling `ellip::cel` (which the tests use as the reference),
//! for three reasons: (1) the radial field needs `cel(kc, 1, 1, −1)`, which is `O(1 − kc)`
//! and loses all its digits to cancellation near the axis and far away when computed
//! directly; Bulirsch's first step produces the factor `kc − 1` exactly, so we return
//! `cel(kc, 1, 1, −1)/(kc − 1)` and the caller supplies `kc − 1 = −(1 − kc²)/(1 + kc)`
//! from an expression without cancellation; (2) both integrals share `kc`, so one loop
//! shares the arithmetic-geometric-mean sequence (its square roots) between them; (3) the
//! loop is generic over [`Real`] so the same code yields exact derivatives through dual
//! numbers. `ellip::cel` returns a `Result` and is generic over `num_traits::Float`, which
//! dual numbers would have to implement in full.

use super::dual::Real;

/// Relative gap of the AGM sequence at which the loop stops. The iteration converges
/// quadratically, so a gap of 1e-8 leaves an error near 1e-16 (Bulirsch's rule
/// `ca = 10^(−D/2)` for D digits); the derivatives carried by dual numbers converge with
/// the values (checked against finite differences in the tests).
const TOLERANCE: f64 = 1e-8;

/// Safety bound on iterations (the AGM needs about 5 for kc ∈ [0.01, 1] and about 12 for
/// kc = 1e-200); also stops a NaN input from looping forever.
const MAX_ITERATIONS: usize = 40;

/// One of the integrals carried through the shared loop.
#[derive(Clone, Copy)]
struct Chain<T> {
    p: T,
    c: T,
    s: T,
}

impl<T: Real> Chain<T> {
    #[inline(always)]
    fn step(&mut self, kk: T) {
        self.step_with(kk, self.p.recip());
    }

    /// One Bulirsch step given `inv = 1/p`.
    #[inline(always)]
    fn step_with(&mut self, kk: T, inv: T) {
        let g = kk * inv;
        let c = self.c + self.s * inv;
        self.s = (self.s + self.c * g) * 2.0;
        self.c = c;
        self.p = self.p + g;
    }

    #[inline(always)]
    fn finish(self, em: T) -> T {
        (self.s + self.c * em) / (em * (em + self.p)) * std::f64::consts::FRAC_PI_2
    }
}

/// How `cel(kc, γ², 1, γ)` is assembled from the loop's chains.
#[derive(Clone, Copy)]
enum Axial<T> {
    /// Bulirsch's recurrence on (γ², 1, γ) itself.
    Direct(Chain<T>),
    /// `K − γ/(1+γ) L + jump`, with `L = cel(kc, p′², 1, 1)`.
    Split { l: Chain<T>, jump: T },
}

/// Returns `(cel(kc, 1, 1, −1)/(kc − 1), cel(kc, γ², 1, γ))` for `0 < kc` and real `γ`.
///
/// For small |γ| (near the cylinder ρ = a) Bulirsch's recurrence for the second integral
/// starts from `1 ± 1/|γ|` and loses about `1/|γ|` of its precision, and far more in the
/// derivatives. There (|γ| ≤ kc/10; beyond, the direct recurrence is the more accurate) we use the relation between complete integrals of the
/// third kind with parameters n and k²/n (DLMF 19.7.8, as in Bulirsch's `p < 0` branch):
/// `cel(kc, γ², 1, γ) = K − γ/(1+γ) cel(kc, p′², 1, 1) + sign(γ) π/2 √((1−γ)/((1+γ)(kc²−γ²)))`,
/// `p′² = (kc² − γ²)/(1 − γ²)`, `K = cel(kc, 1, 1, 1)`: every term is smooth on each side
/// and the jump at γ = 0 (the side surface) is explicit. At `γ = 0` the jump term is left
/// out, which gives the mean of both sides in the value (`K`) and in the derivatives: on
/// the cylinder ρ = a beyond the ends, where the field is smooth, that is its derivative.
#[inline(always)]
pub(crate) fn cylinder_cels<T: Real>(kc: T, gamma: T) -> (T, T) {
    let one = T::cst(1.0);
    // First step of (p, c, s) = (1, 1, −1) gives c = 0 and s = 2(kc − 1): we carry s = 2
    // and leave the factor kc − 1 to the caller. (1, 1, 1) gives c = 2, s = 2(1 + kc).
    // Both then have p = 1 + kc and share every reciprocal.
    let mut radial = Chain {
        p: one + kc,
        c: T::cst(0.0),
        s: T::cst(2.0),
    };
    let mut complete = Chain {
        p: one + kc,
        c: T::cst(2.0),
        s: (one + kc) * 2.0,
    };
    let (g, k) = (gamma.val(), kc.val());
    let mut axial = if 100.0 * g * g <= k * k {
        let (kc2, g2) = (kc * kc, gamma * gamma);
        let p = ((kc2 - g2) / (one - g2)).sqrt();
        // sign(γ), 0 on the side surface itself.
        let sign = if g == 0.0 { 0.0 } else { g.signum() };
        let jump = ((one - gamma) / ((one + gamma) * (kc2 - g2))).sqrt()
            * (std::f64::consts::FRAC_PI_2 * sign);
        Axial::Split {
            l: Chain {
                p,
                c: one,
                s: p.recip(),
            },
            jump,
        }
    } else {
        Axial::Direct(Chain {
            p: gamma.abs(),
            c: one,
            s: T::cst(g.signum()),
        })
    };
    let (Axial::Direct(chain) | Axial::Split { l: chain, .. }) = &mut axial;
    chain.step(kc);
    let mut em = one + kc;
    if (1.0 - k).abs() > TOLERANCE {
        let mut qc = kc.sqrt() * 2.0;
        let mut kk = em * qc;
        for _ in 0..MAX_ITERATIONS {
            let inv = radial.p.recip();
            radial.step_with(kk, inv);
            complete.step_with(kk, inv);
            let (Axial::Direct(chain) | Axial::Split { l: chain, .. }) = &mut axial;
            chain.step(kk);
            let g = em;
            em = em + qc;
            if (g.val() - qc.val()).abs() <= g.val() * TOLERANCE {
                break;
            }
            qc = kk.sqrt() * 2.0;
            kk = em * qc;
        }
    }
    let axial = match axial {
        Axial::Direct(chain) => chain.finish(em),
        Axial::Split { l, jump } => {
            complete.finish(em) - gamma / (one + gamma) * l.finish(em) + jump
        }
    };
    (radial.finish(em), axial)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::dual::Dual2;

    fn reference(kc: f64, p: f64, c: f64, s: f64) -> f64 {
        ellip::cel(kc, p, c, s).unwrap()
    }

    #[test]
    fn agrees_with_the_ellip_crate() {
        for &kc in &[1e-6, 0.01, 0.3, 0.7, 0.999, 1.5, 40.0] {
            for &gamma in &[-0.9, -0.2, 1e-9, 0.5, 1.0] {
                let (r, a) = cylinder_cels(kc, gamma);
                let r_ref = reference(kc, 1.0, 1.0, -1.0) / (kc - 1.0);
                let a_ref = reference(kc, gamma * gamma, 1.0, gamma);
                assert!(
                    (r - r_ref).abs() <= 1e-13 * r_ref.abs(),
                    "kc {kc}: {r} vs {r_ref}"
                );
                assert!(
                    (a - a_ref).abs() <= 1e-13 * a_ref.abs(),
                    "kc {kc} γ {gamma}: {a} vs {a_ref}"
                );
            }
        }
    }

    /// Near kc = 1 the direct value is all rounding error; the factored one keeps its
    /// digits. Series: cel(kc,1,1,−1) = −π m/16 (1 + 3m/4 + …), m = 1 − kc².
    #[test]
    fn factored_radial_integral_is_accurate_near_kc_one() {
        let m: f64 = 1e-9;
        let kc = (1.0 - m).sqrt();
        let (r, _) = cylinder_cels(kc, 1.0);
        let direct = r * (-m / (1.0 + kc));
        let series = -std::f64::consts::PI * m / 16.0 * (1.0 + 3.0 * m / 4.0);
        assert!((direct - series).abs() < 1e-14 * series.abs());
        // The unfactored integral (ellip's) keeps only about 16 − 9 digits here: the
        // reason this module exists.
        let unfactored = reference(kc, 1.0, 1.0, -1.0);
        assert!((unfactored - series).abs() > 1e-9 * series.abs());
    }

    #[test]
    fn the_side_surface_value_is_the_mean_of_both_sides() {
        let kc = 0.4;
        let (_, at) = cylinder_cels(kc, 0.0);
        let (_, plus) = cylinder_cels(kc, 1e-12);
        let (_, minus) = cylinder_cels(kc, -1e-12);
        assert!((at - 0.5 * (plus + minus)).abs() < 1e-9 * at.abs());
        assert!((plus - minus).abs() > 1.0);
    }

    #[test]
    fn derivatives_agree_with_finite_differences() {
        let (kc0, g0) = (0.37, 0.61);
        let (r, a) = cylinder_cels(Dual2::var(kc0, 0), Dual2::var(g0, 1));
        let h = 1e-5;
        let fd = |f: &dyn Fn(f64, f64) -> f64, i: usize| {
            let (dk, dg) = if i == 0 { (h, 0.0) } else { (0.0, h) };
            (8.0 * (f(kc0 + dk, g0 + dg) - f(kc0 - dk, g0 - dg))
                - (f(kc0 + 2.0 * dk, g0 + 2.0 * dg) - f(kc0 - 2.0 * dk, g0 - 2.0 * dg)))
                / (12.0 * h)
        };
        let fr = |k: f64, g: f64| cylinder_cels(k, g).0;
        let fa = |k: f64, g: f64| cylinder_cels(k, g).1;
        for i in 0..2 {
            assert!((r.d[i] - fd(&fr, i)).abs() < 1e-9, "radial ∂{i}");
            assert!((a.d[i] - fd(&fa, i)).abs() < 1e-9, "axial ∂{i}");
        }
    }
}
