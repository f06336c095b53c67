//! Sensitivities of a rod equilibrium to the uncertain parameters, by the implicit
//! function theorem.
//!
//! At a converged stable equilibrium θ* of Π(θ; p) the gradient g = ∇_θΠ vanishes, and
//! along the branch through it g(θ(p); p) = 0, so
//!
//! dθ/dp = −H⁻¹ ∂g/∂p,
//!
//! with H = ∇∇Π at θ* (the solver's own Hessian, walls included, factorised once here by
//! Cholesky: it is positive definite exactly when the equilibrium is stable). ∂g/∂p is
//! analytic where the energy's structure gives it: the stiffness scale multiplies the tip's
//! springs ([`DiscreteRod::stiffness_scale_gradient`]); the magnetic part of g is linear in
//! the field, so the magnetisation scale's ∂g is the magnetic part itself, a magnet's
//! remanence scale's is that magnet's alone, and a uniform field component's is the torque
//! (and zero force) of a unit uniform field ([`DiscreteRod::magnetic_gradient`]). A
//! magnet's pose enters through the field's position dependence, whose second derivatives
//! the sources do not provide: there ∂g/∂p is taken by central differences of g with the
//! magnet moved by ±[`POSITION_STEP_M`] or turned by ±[`ANGLE_STEP_RAD`] (truncation
//! (δ/ℓ)² ≲ 1e-7 for field length scales ℓ ≥ 3 mm, round-off ≲ 1e-10 relative).
//!
//! The nodes follow: x_i = x_0 + Σ_{j<i} h_j t(θ_j), so ∂x_i/∂p = Σ_{j<i} h_j n_j dθ_j/dp
//! with n_j the element's normal. Computed on request for one equilibrium, off the solver's
//! path.
//!
//! H nears singular at a fold, where these sensitivities blow up; the smallest eigenvalue
//! of the element-scaled Hessian D^{-1/2} H D^{-1/2} (D the elastic diagonal, so the bare
//! spring chain has eigenvalues of order one) measures how near
//! ([`Sensitivity::min_scaled_eigenvalue`], used by [`super::estimate`]).

use nalgebra::{DMatrix, DVector, Point2, Vector2, Vector3};

use super::model::{Parameter, RESIDUAL_LIMIT_RAD, SampleModel, SensitivityError, moved_magnet};
use crate::field::{FieldSource, UniformField};
use crate::rod::{DiscreteRod, Equilibrium, Loading};

/// Step of the central differences in a magnet's centre, m.
pub const POSITION_STEP_M: f64 = 1e-6;

/// Step of the central differences in a magnet's direction, rad.
pub const ANGLE_STEP_RAD: f64 = 1e-5;

/// The first-order response of one equilibrium to a list of parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensitivity {
    /// The parameters, one column each below.
    pub parameters: Vec<Parameter>,
    /// The equilibrium's element angles, rad.
    pub theta: Vec<f64>,
    /// Its nodes from the clamp to the tip, m.
    pub nodes: Vec<Point2<f64>>,
    /// dθ_j/dp_i: row j (element), column i (parameter), rad per unit of the delta.
    pub dtheta: DMatrix<f64>,
    /// ∂x/∂p_i of every node: rows 2i (x) and 2i + 1 (y) for node i (0 is the clamp,
    /// which does not move), m per unit of the delta.
    pub dnodes: DMatrix<f64>,
    /// Smallest eigenvalue of the element-scaled Hessian D^{-1/2} H D^{-1/2} at the
    /// equilibrium (> 0: it is stable; → 0 at a fold).
    pub min_scaled_eigenvalue: f64,
}

impl Sensitivity {
    /// The sensitivities of `eq`, a converged stable equilibrium of `model`, to
    /// `parameters` (e.g. [`SampleModel::parameters`]).
    ///
    /// Errors when `eq` is not stable and converged, was solved with another
    /// discretisation, does not balance the model's loads within [`RESIDUAL_LIMIT_RAD`],
    /// names a magnet the model lacks, or its Hessian cannot be factorised.
    pub fn compute(
        model: &SampleModel,
        eq: &Equilibrium,
        parameters: &[Parameter],
    ) -> Result<Sensitivity, SensitivityError> {
        if !(eq.converged && eq.stable) {
            return Err(SensitivityError::NotStable);
        }
        let rod = DiscreteRod::new(model.robot, &model.solver.discretisation);
        let n = rod.elements();
        if eq.theta.len() != n {
            return Err(SensitivityError::Elements {
                expected: n,
                found: eq.theta.len(),
            });
        }
        let field = model.field();
        let load = Loading {
            field: &field,
            base: model.base,
            load_scale: 1.0,
            contact: model.contact.as_ref(),
        };
        let ev = rod.evaluate(&load, &eq.theta, Some(model.solver.hessian_fd_step_m));
        let residual_rad = rod.residual_rad(ev.gradient.as_slice());
        if residual_rad.is_nan() || residual_rad > RESIDUAL_LIMIT_RAD {
            return Err(SensitivityError::NotAnEquilibrium {
                residual_rad,
                limit_rad: RESIDUAL_LIMIT_RAD,
            });
        }
        let diag = DVector::from_vec(rod.elastic_diagonal());
        let min_scaled_eigenvalue = smallest_scaled_eigenvalue(&ev.hessian, &diag);
        let chol = ev.hessian.cholesky().ok_or(SensitivityError::Singular)?;
        let mut rhs = DMatrix::zeros(n, parameters.len());
        for (i, p) in parameters.iter().enumerate() {
            let dg = load_derivative(model, &rod, &field, &eq.theta, *p)?;
            rhs.set_column(i, &dg);
        }
        let dtheta = -chol.solve(&rhs);
        let dnodes = node_sensitivities(&rod, &eq.theta, &dtheta);
        Ok(Sensitivity {
            parameters: parameters.to_vec(),
            theta: eq.theta.clone(),
            nodes: rod.centerline(&model.base, &eq.theta),
            dtheta,
            dnodes,
            min_scaled_eigenvalue,
        })
    }

    /// ∂x_i/∂p of node `i` for the parameter in column `column`, m per unit delta.
    pub fn node_sensitivity(&self, i: usize, column: usize) -> Vector2<f64> {
        Vector2::new(
            self.dnodes[(2 * i, column)],
            self.dnodes[(2 * i + 1, column)],
        )
    }

    /// The first-order element angles θ* + dθ/dp·δ for `delta` (one per parameter), rad.
    pub fn predicted_angles(&self, delta: &[f64]) -> Vec<f64> {
        let d = &self.dtheta * DVector::from_column_slice(delta);
        self.theta
            .iter()
            .zip(d.iter())
            .map(|(t, d)| t + d)
            .collect()
    }
}

/// ∂g/∂p at `theta` for one parameter (see the module documentation), N·m per unit delta.
fn load_derivative(
    model: &SampleModel,
    rod: &DiscreteRod,
    field: &dyn FieldSource,
    theta: &[f64],
    p: Parameter,
) -> Result<DVector<f64>, SensitivityError> {
    let base = &model.base;
    let magnetic = |f: &dyn FieldSource| rod.magnetic_gradient(f, base, theta);
    let unit = |b: Vector3<f64>| magnetic(&UniformField::everywhere(b));
    let moved = |k: usize, offset: Vector2<f64>, turn: f64, step: f64| {
        let m = model.magnet(k, p)?;
        let plus = model.magnet_alone(moved_magnet(m, offset, turn, 1.0)?);
        let minus = model.magnet_alone(moved_magnet(m, -offset, -turn, 1.0)?);
        Ok::<_, SensitivityError>((magnetic(&plus) - magnetic(&minus)) / (2.0 * step))
    };
    Ok(match p {
        Parameter::Stiffness => rod.stiffness_scale_gradient(base.heading_rad, theta),
        Parameter::Magnetization => magnetic(field),
        Parameter::Remanence(k) => magnetic(&model.magnet_alone(model.magnet(k, p)?.clone())),
        Parameter::MagnetX(k) => {
            moved(k, Vector2::new(POSITION_STEP_M, 0.0), 0.0, POSITION_STEP_M)?
        }
        Parameter::MagnetY(k) => {
            moved(k, Vector2::new(0.0, POSITION_STEP_M), 0.0, POSITION_STEP_M)?
        }
        Parameter::MagnetAngle(k) => moved(k, Vector2::zeros(), ANGLE_STEP_RAD, ANGLE_STEP_RAD)?,
        Parameter::ElectromagnetX | Parameter::BackgroundX => unit(Vector3::x()),
        Parameter::ElectromagnetY | Parameter::BackgroundY => unit(Vector3::y()),
    })
}

/// ∂x_i/∂p for every node from dθ/dp: rows 2i, 2i + 1 (node 0, the clamp, is zero).
fn node_sensitivities(rod: &DiscreteRod, theta: &[f64], dtheta: &DMatrix<f64>) -> DMatrix<f64> {
    let n = theta.len();
    let cols = dtheta.ncols();
    let mut out = DMatrix::zeros(2 * (n + 1), cols);
    for (j, (h, t)) in rod.element_lengths().iter().zip(theta).enumerate() {
        let normal = *h * Vector2::new(-t.sin(), t.cos());
        for c in 0..cols {
            let d = dtheta[(j, c)];
            out[(2 * j + 2, c)] = out[(2 * j, c)] + normal.x * d;
            out[(2 * j + 3, c)] = out[(2 * j + 1, c)] + normal.y * d;
        }
    }
    out
}

/// Smallest eigenvalue of D^{-1/2} H D^{-1/2}: inverse iteration on the Cholesky factor
/// when H is positive definite (the soft mode of a near-fold is well separated, so it
/// converges in a few solves), all eigenvalues otherwise (the value is then ≤ 0).
pub(crate) fn smallest_scaled_eigenvalue(h: &DMatrix<f64>, diag: &DVector<f64>) -> f64 {
    let root: DVector<f64> = diag.map(f64::sqrt);
    let inv_root: DVector<f64> = root.map(|r| 1.0 / r);
    let scaled = h.component_mul(&(&inv_root * inv_root.transpose()));
    let Some(chol) = scaled.clone().cholesky() else {
        return scaled.symmetric_eigenvalues().min();
    };
    let n = h.nrows();
    let mut y = DVector::from_element(n, 1.0 / (n as f64).sqrt());
    let mut lambda = f64::INFINITY;
    for _ in 0..INVERSE_ITERATIONS {
        let mut z = chol.solve(&y);
        let norm = z.norm();
        if !(norm > 0.0 && norm.is_finite()) {
            break;
        }
        z /= norm;
        let next = z.dot(&(&scaled * &z));
        y = z;
        let done = (next - lambda).abs() <= 1e-6 * next.abs();
        lambda = next;
        if done {
            break;
        }
    }
    lambda
}

/// Most inverse iterations for the smallest eigenvalue.
const INVERSE_ITERATIONS: usize = 60;
