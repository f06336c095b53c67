//! The convex subproblem of the clearance optimiser (one step of sequential convex
//! programming), solved with clarabel.
//!
//! Around the current condition `c`, with clearances `g_k(c)` and their sensitivities
//! `J_k = ∂g_k/∂c`, find the step `Δc` that maximises the linearised minimum clearance:
//!
//! ```text
//! maximise   t − (ρ/2)·|Δc|²
//! subject to t ≤ g_k + J_k·Δc                 for every clearance k   (epigraph)
//!            |Δc_i| ≤ r_i                      trust region (a box)
//!            lower_i ≤ Δc_i ≤ upper_i          parameter bounds, relative to c
//!            a_l·Δc ≤ b_l                       linearised reach / gap constraints
//!            ‖centre + Δc[idx]‖₂ ≤ radius       norm limits (the electromagnet's magnitude)
//! ```
//!
//! The small proximal weight ρ makes the solution unique when the linear model is flat.
//! The caller works in scaled parameters (mm, mT, rad) so the problem is well conditioned.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

/// A linear inequality `a·Δc ≤ b`.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearConstraint {
    /// Coefficients, one per parameter.
    pub a: Vec<f64>,
    /// Right-hand side.
    pub b: f64,
}

/// A second-order cone limit `‖centre + Δc[indices]‖₂ ≤ radius` (for example the
/// electromagnet field: current field as `centre`, the field's parameters as `indices`).
#[derive(Debug, Clone, PartialEq)]
pub struct NormLimit {
    /// Parameters that form the vector.
    pub indices: Vec<usize>,
    /// The vector's current value.
    pub centre: Vec<f64>,
    /// Its largest allowed norm.
    pub radius: f64,
}

/// Data of one subproblem. `jacobian[k][i] = ∂g_k/∂c_i`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Subproblem {
    /// Current clearances g_k.
    pub clearance: Vec<f64>,
    /// Their sensitivities, one row per clearance.
    pub jacobian: Vec<Vec<f64>>,
    /// Trust-region half-widths, one per parameter (> 0).
    pub trust_radius: Vec<f64>,
    /// Lower bounds on Δc (−∞ for none).
    pub lower: Vec<f64>,
    /// Upper bounds on Δc (+∞ for none).
    pub upper: Vec<f64>,
    /// Linear inequalities.
    pub linear: Vec<LinearConstraint>,
    /// Norm limits.
    pub norms: Vec<NormLimit>,
    /// Proximal weight ρ ≥ 0.
    pub proximal_weight: f64,
}

/// The subproblem's answer.
#[derive(Debug, Clone, PartialEq)]
pub struct SubproblemSolution {
    /// The step Δc.
    pub step: Vec<f64>,
    /// The linearised minimum clearance t at the step.
    pub predicted_min: f64,
    /// clarabel's status (`Solved` or `AlmostSolved` are usable).
    pub status: SolverStatus,
    /// Interior-point iterations.
    pub iterations: u32,
}

impl SubproblemSolution {
    /// Whether the step can be used.
    pub fn is_usable(&self) -> bool {
        matches!(
            self.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        )
    }
}

/// Malformed subproblem data (a bug in the caller, reported rather than panicking).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SubproblemError {
    /// A vector's length does not match the number of parameters.
    #[error("subproblem data has inconsistent sizes: {0}")]
    Shape(&'static str),
    /// clarabel refused the data.
    #[error("clarabel refused the subproblem: {0}")]
    Solver(String),
}

/// Builds and solves the subproblem.
///
/// ```
/// use magplan::plan::convex::{solve, Subproblem};
/// // Two clearances 1 − x and 1 + x: the best step is x = 0 with t = 1.
/// let p = Subproblem {
///     clearance: vec![1.0, 1.0],
///     jacobian: vec![vec![-1.0], vec![1.0]],
///     trust_radius: vec![5.0],
///     lower: vec![f64::NEG_INFINITY],
///     upper: vec![f64::INFINITY],
///     ..Default::default()
/// };
/// let s = solve(&p).unwrap();
/// assert!(s.step[0].abs() < 1e-6 && (s.predicted_min - 1.0).abs() < 1e-6);
/// ```
pub fn solve(p: &Subproblem) -> Result<SubproblemSolution, SubproblemError> {
    let n = p.trust_radius.len();
    if p.lower.len() != n || p.upper.len() != n {
        return Err(SubproblemError::Shape("bounds"));
    }
    if p.jacobian.len() != p.clearance.len() || p.jacobian.iter().any(|r| r.len() != n) {
        return Err(SubproblemError::Shape("jacobian"));
    }
    if p.linear.iter().any(|l| l.a.len() != n) {
        return Err(SubproblemError::Shape("linear constraint"));
    }
    if p.norms
        .iter()
        .any(|c| c.indices.len() != c.centre.len() || c.indices.iter().any(|&i| i >= n))
    {
        return Err(SubproblemError::Shape("norm limit"));
    }
    // Variables z = [Δc (n), t]; constraints A z + s = b with s in the cones.
    let t = n;
    let mut rows = Vec::new();
    let mut cols = Vec::new();
    let mut vals = Vec::new();
    let mut b = Vec::new();
    let mut push_row = |entries: &[(usize, f64)], rhs: f64, b: &mut Vec<f64>| {
        let r = b.len();
        for &(c, v) in entries {
            if v != 0.0 {
                rows.push(r);
                cols.push(c);
                vals.push(v);
            }
        }
        b.push(rhs);
    };
    // Nonnegative cone: each row means rhs − a·z ≥ 0.
    for (g, jac) in p.clearance.iter().zip(&p.jacobian) {
        let mut e: Vec<(usize, f64)> = jac.iter().enumerate().map(|(i, &v)| (i, -v)).collect();
        e.push((t, 1.0));
        push_row(&e, *g, &mut b);
    }
    for i in 0..n {
        let hi = p.trust_radius[i].min(p.upper[i]);
        let lo = (-p.trust_radius[i]).max(p.lower[i]);
        push_row(&[(i, 1.0)], hi, &mut b);
        push_row(&[(i, -1.0)], -lo, &mut b);
    }
    for l in &p.linear {
        let e: Vec<(usize, f64)> = l.a.iter().copied().enumerate().collect();
        push_row(&e, l.b, &mut b);
    }
    let n_nonneg = b.len();
    let mut cones = vec![SupportedConeT::NonnegativeConeT(n_nonneg)];
    for c in &p.norms {
        // s = [radius; centre + Δc[idx]] in the second-order cone.
        push_row(&[], c.radius, &mut b);
        for (&i, &x) in c.indices.iter().zip(&c.centre) {
            push_row(&[(i, -1.0)], x, &mut b);
        }
        cones.push(SupportedConeT::SecondOrderConeT(c.indices.len() + 1));
    }
    let m = b.len();
    let a = CscMatrix::new_from_triplets(m, n + 1, rows, cols, vals);
    let rho = p.proximal_weight.max(0.0);
    let pm = CscMatrix::new_from_triplets(
        n + 1,
        n + 1,
        (0..n).collect(),
        (0..n).collect(),
        vec![rho; n],
    );
    let mut q = vec![0.0; n + 1];
    q[t] = -1.0;
    let settings = DefaultSettings {
        verbose: false,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&pm, &q, &a, &b, &cones, settings)
        .map_err(|e| SubproblemError::Solver(e.to_string()))?;
    solver.solve();
    let x = &solver.solution.x;
    Ok(SubproblemSolution {
        step: x[..n].to_vec(),
        predicted_min: x[t],
        status: solver.solution.status,
        iterations: solver.solution.iterations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn free(n: usize, r: f64) -> Subproblem {
        Subproblem {
            trust_radius: vec![r; n],
            lower: vec![f64::NEG_INFINITY; n],
            upper: vec![f64::INFINITY; n],
            ..Default::default()
        }
    }

    #[test]
    fn trust_region_limits_an_increasing_clearance() {
        // One clearance 1 + 2x, trust radius 0.5: x = 0.5, t = 2.
        let mut p = free(1, 0.5);
        p.clearance = vec![1.0];
        p.jacobian = vec![vec![2.0]];
        let s = solve(&p).unwrap();
        assert!(s.is_usable());
        assert!((s.step[0] - 0.5).abs() < 1e-6, "{s:?}");
        assert!((s.predicted_min - 2.0).abs() < 1e-6);
    }

    #[test]
    fn norm_limit_is_a_disc() {
        // Maximise min(x, y) (both grow along (1, 1)) with ‖(x, y)‖ ≤ 1 around 0:
        // the optimum is (1/√2, 1/√2).
        let mut p = free(2, 10.0);
        p.clearance = vec![0.0, 0.0];
        p.jacobian = vec![vec![1.0, 0.0], vec![0.0, 1.0]];
        p.norms = vec![NormLimit {
            indices: vec![0, 1],
            centre: vec![0.0, 0.0],
            radius: 1.0,
        }];
        let s = solve(&p).unwrap();
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!(
            (s.step[0] - h).abs() < 1e-6 && (s.step[1] - h).abs() < 1e-6,
            "{s:?}"
        );
        assert!((s.predicted_min - h).abs() < 1e-6);
    }

    #[test]
    fn norm_limit_around_a_non_zero_centre() {
        // Field at (3, 0), limit 5: maximise its y (clearance y) → Δ = (−3, 4)? No: only y
        // matters, x free: best is Δx = −3, Δy = 5 → ‖(0, 5)‖ = 5.
        let mut p = free(2, 10.0);
        p.clearance = vec![0.0];
        p.jacobian = vec![vec![0.0, 1.0]];
        p.proximal_weight = 0.0;
        p.norms = vec![NormLimit {
            indices: vec![0, 1],
            centre: vec![3.0, 0.0],
            radius: 5.0,
        }];
        let s = solve(&p).unwrap();
        assert!((s.step[1] - 5.0).abs() < 1e-5, "{s:?}");
        assert!((s.step[0] + 3.0).abs() < 1e-3, "{s:?}");
    }

    #[test]
    fn linear_constraint_binds() {
        // Clearance 1 + x + y, with x + 2y ≤ 1, x ≤ 0.2 (bound), box 10: x = 0.2, y = 0.4.
        let mut p = free(2, 10.0);
        p.clearance = vec![1.0];
        p.jacobian = vec![vec![1.0, 1.0]];
        p.upper[0] = 0.2;
        p.linear = vec![LinearConstraint {
            a: vec![1.0, 2.0],
            b: 1.0,
        }];
        let s = solve(&p).unwrap();
        assert!(
            (s.step[0] - 0.2).abs() < 1e-6 && (s.step[1] - 0.4).abs() < 1e-6,
            "{s:?}"
        );
        assert!((s.predicted_min - 1.6).abs() < 1e-6);
    }

    #[test]
    fn inconsistent_sizes_are_an_error() {
        let mut p = free(2, 1.0);
        p.clearance = vec![1.0];
        p.jacobian = vec![vec![1.0]];
        assert!(matches!(solve(&p), Err(SubproblemError::Shape(_))));
    }

    proptest! {
        /// Against a brute-force grid over the box: the solver's value is at least the
        /// grid's best, and its step is feasible and achieves the value it reports.
        #[test]
        fn beats_a_grid_search(
            g in proptest::collection::vec(-1.0f64..1.0, 1..5),
            j in proptest::collection::vec(-2.0f64..2.0, 10),
            r in 0.1f64..1.0,
        ) {
            let mut p = free(2, r);
            p.clearance = g.clone();
            p.jacobian = (0..g.len()).map(|k| vec![j[2 * k], j[2 * k + 1]]).collect();
            let s = solve(&p).unwrap();
            prop_assert!(s.is_usable());
            let value = |x: f64, y: f64| (0..g.len())
                .map(|k| g[k] + p.jacobian[k][0] * x + p.jacobian[k][1] * y)
                .fold(f64::INFINITY, f64::min);
            let n = 40;
            let mut grid_best = f64::NEG_INFINITY;
            for a in 0..=n {
                for b in 0..=n {
                    let x = -r + 2.0 * r * a as f64 / n as f64;
                    let y = -r + 2.0 * r * b as f64 / n as f64;
                    grid_best = grid_best.max(value(x, y));
                }
            }
            prop_assert!(s.step.iter().all(|x| x.abs() <= r + 1e-6));
            prop_assert!((value(s.step[0], s.step[1]) - s.predicted_min).abs() < 1e-5);
            prop_assert!(s.predicted_min >= grid_best - 1e-5, "{} < {}", s.predicted_min, grid_best);
        }
    }
}
