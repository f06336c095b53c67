//! The seed's 10th-order polynomial shape fit, made well conditioned: x and y are fitted
//! as Chebyshev series in the normalised arc length u = 2s/L − 1 ∈ [−1, 1] (not y(x) in
//! pixels, whose monomial Vandermonde matrix is hopelessly ill conditioned at degree 10
//! and which cannot follow a body that curls back on itself).

use nalgebra::{DMatrix, DVector, Point2, Vector2};

use super::MeasureError;

/// x(s) and y(s) as Chebyshev series in u = 2s/L − 1, fitted by least squares (SVD).
///
/// ```
/// use magplan::measure::ArcPolynomial;
/// use nalgebra::Point2;
/// let arc: Vec<_> = (0..=50)
///     .map(|i| { let t = i as f64 / 50.0; Point2::new(0.01 * t.sin(), 0.01 * (1.0 - t.cos())) })
///     .collect();
/// let fit = ArcPolynomial::fit(&arc, 10).unwrap();
/// assert!(fit.rms_residual < 1e-9);
/// assert!((fit.point(fit.length) - arc[50]).norm() < 1e-9);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct ArcPolynomial {
    /// Degree of both series.
    pub degree: usize,
    /// Arc length (chord sum) of the fitted points, m.
    pub length: f64,
    /// Chebyshev coefficients of x, m (T_0 first).
    pub x: Vec<f64>,
    /// Chebyshev coefficients of y, m.
    pub y: Vec<f64>,
    /// Root-mean-square distance of the fitted points from the curve at their s, m.
    pub rms_residual: f64,
}

/// T_0(u) … T_d(u).
fn chebyshev(u: f64, d: usize) -> Vec<f64> {
    let mut t = vec![1.0; d + 1];
    if d >= 1 {
        t[1] = u;
    }
    for k in 2..=d {
        t[k] = 2.0 * u * t[k - 1] - t[k - 2];
    }
    t
}

/// T_0'(u) … T_d'(u) by the recurrence of the derivative.
fn chebyshev_derivative(u: f64, d: usize) -> Vec<f64> {
    let t = chebyshev(u, d);
    let mut dt = vec![0.0; d + 1];
    if d >= 1 {
        dt[1] = 1.0;
    }
    for k in 2..=d {
        dt[k] = 2.0 * t[k - 1] + 2.0 * u * dt[k - 1] - dt[k - 2];
    }
    dt
}

impl ArcPolynomial {
    /// Fits `points` (base first) with series of degree `degree`, lowered to
    /// `points.len() − 1` when there are too few points.
    pub fn fit(points: &[Point2<f64>], degree: usize) -> Result<ArcPolynomial, MeasureError> {
        let mut s = vec![0.0];
        for w in points.windows(2) {
            s.push(s.last().unwrap() + (w[1] - w[0]).norm());
        }
        let length = *s.last().unwrap_or(&0.0);
        if points.len() < 2 || length.is_nan() || length <= 0.0 {
            return Err(MeasureError::RobotTooShort { length_mm: 0.0 });
        }
        let d = degree.min(points.len() - 1);
        let n = points.len();
        let a = DMatrix::from_fn(n, d + 1, |i, j| chebyshev(2.0 * s[i] / length - 1.0, d)[j]);
        let bx = DVector::from_iterator(n, points.iter().map(|p| p.x));
        let by = DVector::from_iterator(n, points.iter().map(|p| p.y));
        let svd = a.clone().svd(true, true);
        let solve = |b: &DVector<f64>| svd.solve(b, 1e-12).expect("U and V were computed");
        let (cx, cy) = (solve(&bx), solve(&by));
        let (rx, ry) = (&a * &cx - bx, &a * &cy - by);
        let rms_residual = ((rx.norm_squared() + ry.norm_squared()) / n as f64).sqrt();
        Ok(ArcPolynomial {
            degree: d,
            length,
            x: cx.iter().copied().collect(),
            y: cy.iter().copied().collect(),
            rms_residual,
        })
    }

    fn u(&self, s: f64) -> f64 {
        2.0 * s / self.length - 1.0
    }

    /// The curve at arc-length parameter `s` ∈ [0, length], m.
    pub fn point(&self, s: f64) -> Point2<f64> {
        let t = chebyshev(self.u(s), self.degree);
        let dot = |c: &[f64]| c.iter().zip(&t).map(|(a, b)| a * b).sum::<f64>();
        Point2::new(dot(&self.x), dot(&self.y))
    }

    /// The unit tangent at `s`.
    pub fn tangent(&self, s: f64) -> Vector2<f64> {
        let t = chebyshev_derivative(self.u(s), self.degree);
        let dot = |c: &[f64]| c.iter().zip(&t).map(|(a, b)| a * b).sum::<f64>();
        Vector2::new(dot(&self.x), dot(&self.y)).normalize()
    }

    /// The curve sampled at equal steps of s no longer than `spacing` (m), ends included.
    pub fn sample(&self, spacing: f64) -> Vec<Point2<f64>> {
        let n = (self.length / spacing).ceil().max(1.0) as usize;
        (0..=n)
            .map(|i| self.point(self.length * i as f64 / n as f64))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_circular_arc_is_fitted_to_round_off_at_any_scale() {
        // cos and sin over 2 rad: the degree-10 Chebyshev truncation error is ~1e-11 of the
        // radius, so anything bigger would be ill conditioning, at whatever unit.
        for scale in [1e-3, 1.0, 1e3] {
            let pts: Vec<_> = (0..=80)
                .map(|i| {
                    let t = 2.0 * i as f64 / 80.0;
                    Point2::new(scale * t.cos() + 5.0 * scale, scale * t.sin())
                })
                .collect();
            let fit = ArcPolynomial::fit(&pts, 10).unwrap();
            assert!(
                fit.rms_residual < 1e-9 * scale,
                "{}",
                fit.rms_residual / scale
            );
            assert!((fit.length - 2.0 * scale).abs() < 1e-3 * scale);
        }
    }

    #[test]
    fn tangent_matches_finite_differences() {
        let pts: Vec<_> = (0..=40)
            .map(|i| {
                let t = i as f64 / 40.0 * 2.0;
                Point2::new(t.cos(), t.sin())
            })
            .collect();
        let fit = ArcPolynomial::fit(&pts, 10).unwrap();
        for s in [0.0, 0.7, fit.length] {
            let e = 1e-6;
            let (a, b) = (
                fit.point((s - e).max(0.0)),
                fit.point((s + e).min(fit.length)),
            );
            let fd = (b - a).normalize();
            assert!((fit.tangent(s) - fd).norm() < 1e-6);
        }
    }

    #[test]
    fn too_few_points_lower_the_degree() {
        let pts = [
            Point2::new(0.0, 0.0),
            Point2::new(1.0, 0.0),
            Point2::new(2.0, 1.0),
        ];
        let fit = ArcPolynomial::fit(&pts, 10).unwrap();
        assert_eq!(fit.degree, 2);
        assert!(fit.rms_residual < 1e-12);
    }
}
