//! A small Levenberg-Marquardt least-squares solver over a residual closure, with the
//! identifiability of each parameter from the Jacobian at the solution.
//!
//! Written here rather than taken from a crate: the residuals are rod solves that may fail
//! (a closure returning `None`), the Jacobian is by central differences (each column is
//! parallel work for the caller), and the crates that exist pin other nalgebra versions.

use nalgebra::{DMatrix, DVector};

/// Settings of [`least_squares`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitSettings {
    /// Most iterations (default 40).
    pub max_iterations: usize,
    /// Stop when a step changes the cost by less than this fraction (default 1e-10).
    pub relative_tolerance: f64,
    /// Central-difference step on each parameter (default 1e-5; parameters are best
    /// scaled to order one, e.g. log-factors).
    pub difference_step: f64,
    /// Starting damping (default 1e-3).
    pub initial_damping: f64,
    /// A parameter whose singular direction is weaker than this fraction of the strongest
    /// is reported as not identifiable (default 1e-6).
    pub identifiability_ratio: f64,
}

impl Default for FitSettings {
    fn default() -> Self {
        Self {
            max_iterations: 40,
            relative_tolerance: 1e-10,
            difference_step: 1e-5,
            initial_damping: 1e-3,
            identifiability_ratio: 1e-6,
        }
    }
}

/// The outcome of [`least_squares`].
#[derive(Debug, Clone, PartialEq)]
pub struct FitReport {
    /// Parameters at the end.
    pub params: Vec<f64>,
    /// Residuals at the end.
    pub residuals: Vec<f64>,
    /// Root mean square residual at the start.
    pub rmse_start: f64,
    /// Root mean square residual at the end.
    pub rmse: f64,
    /// Iterations taken.
    pub iterations: usize,
    /// Whether the relative cost change fell below the tolerance.
    pub converged: bool,
    /// Singular values of the Jacobian at the end, largest first.
    pub singular_values: Vec<f64>,
    /// One standard error per parameter from σ²(JᵀJ)⁻¹ (∞ when not identifiable).
    pub standard_errors: Vec<f64>,
}

impl FitReport {
    /// Whether every parameter is identifiable (no singular value below the ratio).
    pub fn identifiable(&self, ratio: f64) -> bool {
        match (self.singular_values.first(), self.singular_values.last()) {
            (Some(&hi), Some(&lo)) => hi > 0.0 && lo >= ratio * hi,
            _ => true,
        }
    }
}

/// Why a fit could not start.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FitError {
    /// The residuals cannot be evaluated at the starting parameters.
    #[error("the model cannot be evaluated at the starting parameters")]
    BadStart,
    /// Fewer residuals than parameters.
    #[error("{residuals} measurement(s) cannot determine {params} parameter(s); give more")]
    TooFewResiduals {
        /// Residual count.
        residuals: usize,
        /// Parameter count.
        params: usize,
    },
}

fn rms(r: &[f64]) -> f64 {
    if r.is_empty() {
        0.0
    } else {
        (r.iter().map(|x| x * x).sum::<f64>() / r.len() as f64).sqrt()
    }
}

/// Minimises Σ rᵢ(p)² from `start` by Levenberg-Marquardt with a central-difference
/// Jacobian. `residuals(p)` returns `None` where the model fails (such trial steps are
/// rejected).
///
/// ```
/// use magplan::database::{FitSettings, least_squares};
/// // Fit y = a·exp(b·x) to exact data.
/// let xs: Vec<f64> = (0..10).map(|i| i as f64 * 0.1).collect();
/// let r = |p: &[f64]| Some(xs.iter().map(|x| p[0] * (p[1] * x).exp() - 2.0 * (0.5 * x).exp()).collect());
/// let fit = least_squares(r, &[1.0, 0.0], &FitSettings::default()).unwrap();
/// assert!((fit.params[0] - 2.0).abs() < 1e-8 && (fit.params[1] - 0.5).abs() < 1e-8);
/// ```
pub fn least_squares<F>(
    residuals: F,
    start: &[f64],
    settings: &FitSettings,
) -> Result<FitReport, FitError>
where
    F: Fn(&[f64]) -> Option<Vec<f64>>,
{
    let n = start.len();
    let mut p = start.to_vec();
    let mut r = residuals(&p).ok_or(FitError::BadStart)?;
    if r.len() < n {
        return Err(FitError::TooFewResiduals {
            residuals: r.len(),
            params: n,
        });
    }
    let rmse_start = rms(&r);
    let mut cost: f64 = r.iter().map(|x| x * x).sum();
    let mut lambda = settings.initial_damping;
    let mut converged = false;
    let mut iterations = 0;
    let mut jac = jacobian(&residuals, &p, &r, settings.difference_step);
    while iterations < settings.max_iterations && !converged {
        iterations += 1;
        let j = &jac;
        let jt = j.transpose();
        let jtj = &jt * j;
        let g = &jt * DVector::from_column_slice(&r);
        let mut improved = false;
        for _ in 0..12 {
            let mut a = jtj.clone();
            for i in 0..n {
                a[(i, i)] += lambda * jtj[(i, i)].max(1e-12);
            }
            let Some(step) = a.cholesky().map(|c| c.solve(&(-&g))) else {
                lambda *= 10.0;
                continue;
            };
            let trial: Vec<f64> = p.iter().zip(step.iter()).map(|(a, b)| a + b).collect();
            if let Some(rt) = residuals(&trial) {
                let ct: f64 = rt.iter().map(|x| x * x).sum();
                if ct <= cost {
                    let change = (cost - ct) / cost.max(f64::MIN_POSITIVE);
                    p = trial;
                    r = rt;
                    cost = ct;
                    lambda = (lambda / 3.0).max(1e-12);
                    improved = true;
                    converged = change < settings.relative_tolerance;
                    break;
                }
            }
            lambda *= 10.0;
        }
        if !improved {
            // No step reduces the cost: a minimum to the resolution of the residuals.
            converged = true;
            break;
        }
        jac = jacobian(&residuals, &p, &r, settings.difference_step);
    }
    let svd = jac.clone().svd(false, false);
    let mut singular_values: Vec<f64> = svd.singular_values.iter().copied().collect();
    singular_values.sort_by(|a, b| b.total_cmp(a));
    let dof = (r.len() as f64 - n as f64).max(1.0);
    let sigma2 = cost / dof;
    let jtj = jac.transpose() * &jac;
    let standard_errors = match jtj.try_inverse() {
        Some(inv) if singular_values.last().copied().unwrap_or(0.0) > 0.0 => (0..n)
            .map(|i| (sigma2 * inv[(i, i)]).max(0.0).sqrt())
            .collect(),
        _ => vec![f64::INFINITY; n],
    };
    Ok(FitReport {
        params: p,
        rmse: rms(&r),
        residuals: r,
        rmse_start,
        iterations,
        converged,
        singular_values,
        standard_errors,
    })
}

/// Central-difference Jacobian (a failed side falls back to a one-sided difference).
fn jacobian<F>(residuals: &F, p: &[f64], r0: &[f64], h: f64) -> DMatrix<f64>
where
    F: Fn(&[f64]) -> Option<Vec<f64>>,
{
    let mut j = DMatrix::zeros(r0.len(), p.len());
    for k in 0..p.len() {
        let shifted = |d: f64| {
            let mut q = p.to_vec();
            q[k] += d;
            residuals(&q)
        };
        let col: Vec<f64> = match (shifted(h), shifted(-h)) {
            (Some(a), Some(b)) => a.iter().zip(&b).map(|(x, y)| (x - y) / (2.0 * h)).collect(),
            (Some(a), None) => a.iter().zip(r0).map(|(x, y)| (x - y) / h).collect(),
            (None, Some(b)) => r0.iter().zip(&b).map(|(x, y)| (x - y) / h).collect(),
            (None, None) => vec![0.0; r0.len()],
        };
        for (i, v) in col.into_iter().enumerate() {
            j[(i, k)] = v;
        }
    }
    j
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_nonlinear_model_and_its_uncertainty() {
        // y = a / (1 + b x²) with deterministic ±0.01 noise; truth a = 3, b = 0.7.
        let xs: Vec<f64> = (0..40).map(|i| i as f64 * 0.1).collect();
        let noise = |i: usize| if i % 2 == 0 { 0.01 } else { -0.01 };
        let ys: Vec<f64> = xs
            .iter()
            .enumerate()
            .map(|(i, x)| 3.0 / (1.0 + 0.7 * x * x) + noise(i))
            .collect();
        let r = |p: &[f64]| {
            Some(
                xs.iter()
                    .zip(&ys)
                    .map(|(x, y)| p[0] / (1.0 + p[1] * x * x) - y)
                    .collect(),
            )
        };
        let fit = least_squares(r, &[1.0, 2.0], &FitSettings::default()).unwrap();
        assert!(fit.converged);
        assert!((fit.params[0] - 3.0).abs() < 0.02 && (fit.params[1] - 0.7).abs() < 0.02);
        assert!(fit.rmse < 0.0101 && fit.rmse_start > 0.5);
        assert!(
            fit.standard_errors
                .iter()
                .all(|e| e.is_finite() && *e < 0.02)
        );
        assert!(fit.identifiable(1e-6));
    }

    #[test]
    fn a_parameter_the_data_cannot_see_is_reported() {
        // Only the product a·b enters the model.
        let xs: Vec<f64> = (0..10).map(|i| i as f64).collect();
        let r = |p: &[f64]| Some(xs.iter().map(|x| p[0] * p[1] * x - 2.0 * x).collect());
        let fit = least_squares(r, &[1.0, 1.0], &FitSettings::default()).unwrap();
        assert!((fit.params[0] * fit.params[1] - 2.0).abs() < 1e-8);
        assert!(!fit.identifiable(1e-6), "{:?}", fit.singular_values);
    }

    #[test]
    fn failing_models_and_too_little_data_are_errors() {
        let settings = FitSettings::default();
        assert_eq!(
            least_squares(|_: &[f64]| None, &[1.0], &settings).unwrap_err(),
            FitError::BadStart
        );
        let err = least_squares(|_: &[f64]| Some(vec![1.0]), &[1.0, 2.0], &settings).unwrap_err();
        assert!(
            err.to_string()
                .contains("1 measurement(s) cannot determine 2")
        );
    }
}
