//! The equilibrium solver: a damped Newton minimisation of the rod's energy, with warm
//! starts, escape from saddles and load-stepping continuation.
//!
//! Each iteration factors H + µD (Cholesky; D the elastic diagonal, µ = 0 unless H is not
//! positive definite, then raised tenfold until it is), takes the step d = −(H + µD)⁻¹∇Π,
//! caps it at [`SolverSettings::max_step_rad`] and backtracks until the Armijo condition
//! holds, so the energy never increases along accepted steps. It stops when the unbalanced
//! moments would turn no element by more than [`SolverSettings::tolerance_rad`] against
//! the elastic stiffness (the residual is an angle, a bound on the tip angle's error). At a
//! stationary point whose Hessian is not positive definite (the straight rod in an antiparallel field above
//! buckling) it steps along the most negative curvature direction and goes on, so the
//! result is a local minimum; with `escape_saddles = false` it reports the saddle as
//! unstable instead. When a direct solve fails it restarts from the straight rod and raises
//! the load in adaptive steps, each warm-started from the last.

use nalgebra::{Cholesky, DMatrix, DVector, Dyn, Matrix2, Point2};

use super::Robot;
use super::contact::{Contact, Screen};
use super::discrete::{BasePose, DiscreteRod, Discretisation, Loading, Sample};
use crate::field::FieldSource;

/// Solver settings (angles in rad, lengths in m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverSettings {
    /// How finely to cut the free part.
    pub discretisation: Discretisation,
    /// Converged when the unbalanced moments would turn no element by more than this
    /// against the elastic stiffness alone ([`DiscreteRod::residual_rad`]), rad
    /// (default 1e-6 rad = 6e-5°, far below any model error; tighten it for reference
    /// comparisons).
    pub tolerance_rad: f64,
    /// Newton iterations allowed in one solve (default 100).
    pub max_iterations: usize,
    /// Largest change of any element angle in one step, rad (default 0.5).
    pub max_step_rad: f64,
    /// Step of the forward differences for ∇∇(m·B) in the Hessian, m (default 0.1 µm).
    pub hessian_fd_step_m: f64,
    /// Reuse the field curvatures of the Hessian while no element moved more than this, m
    /// (default 50 µm; 0 takes them afresh at every iteration).
    pub curvature_refresh_m: f64,
    /// Take the field curvatures at every this-many magnetised elements and interpolate
    /// between (default 1, every element; 2 halves their cost and suits magnets ≥ 15 mm
    /// away, see the notes in [`crate::rod`]'s discretisation).
    pub curvature_stride: usize,
    /// Leave a saddle along negative curvature instead of stopping there (default true).
    pub escape_saddles: bool,
    /// Load-step from zero load when a direct solve fails (default true).
    pub continuation: bool,
    /// Most load steps in one continuation (default 200).
    pub max_load_steps: usize,
}

impl Default for SolverSettings {
    fn default() -> Self {
        Self {
            discretisation: Discretisation::default(),
            tolerance_rad: 1e-6,
            max_iterations: 100,
            max_step_rad: 0.5,
            hessian_fd_step_m: 1e-7,
            curvature_refresh_m: 50e-6,
            curvature_stride: 1,
            escape_saddles: true,
            continuation: true,
            max_load_steps: 200,
        }
    }
}

/// Where a solve starts.
#[derive(Debug, Clone, Copy)]
pub enum Start<'a> {
    /// Straight along the base heading.
    Straight,
    /// From a previous equilibrium (resampled by distance from the tip and rotated with
    /// the base heading, so it also serves when the free length or base changed).
    Warm(&'a Equilibrium),
    /// From given element angles (absolute, rad); must have one per element.
    Angles(&'a [f64]),
}

/// A rod equilibrium and how the solver reached it.
#[derive(Debug, Clone, PartialEq)]
pub struct Equilibrium {
    /// The clamp the rod was solved for.
    pub base: BasePose,
    /// Nodes from the base (the clamp) to the tip, m.
    pub centerline: Vec<Point2<f64>>,
    /// Absolute tangent angle of each element, rad, base first.
    pub theta: Vec<f64>,
    /// Arc length of each element's middle from the base, m.
    pub s_m: Vec<f64>,
    /// Π at the solution, J.
    pub energy_j: f64,
    /// Whether the residual fell below the tolerance.
    pub converged: bool,
    /// Whether the Hessian is positive definite at the solution (a strict local minimum).
    pub stable: bool,
    /// Newton iterations, over all load steps.
    pub iterations: usize,
    /// The rotation the unbalanced moments would cause ([`DiscreteRod::residual_rad`]), rad.
    pub residual_rad: f64,
    /// Load steps taken (0 for a direct solve).
    pub load_steps: usize,
    /// Saddles left along negative curvature.
    pub saddle_escapes: usize,
    /// Π after each accepted step, J (non-increasing within a solve, up to the energy's
    /// round-off of ~1e-12 relative in the last steps).
    pub energy_history_j: Vec<f64>,
}

impl Equilibrium {
    /// Tip tangent angle relative to the base heading, rad.
    pub fn tip_angle_rad(&self) -> f64 {
        self.theta.last().copied().unwrap_or(self.base.heading_rad) - self.base.heading_rad
    }

    /// The tip position, m.
    pub fn tip(&self) -> Point2<f64> {
        *self.centerline.last().expect("a centerline has the base")
    }

    /// The largest distance between matching nodes of two equilibria of the same rod, m:
    /// how far a point of the robot moves from one to the other.
    ///
    /// ```
    /// use magplan::field::UniformField;
    /// use magplan::rod::{BasePose, Robot, RodProblem, SolverSettings, Start, solve};
    /// use nalgebra::{Point2, Vector3};
    ///
    /// let tip = Robot::default().free_part(0.025).unwrap();
    /// let base = BasePose::new(Point2::origin(), 0.0);
    /// let none = UniformField::everywhere(Vector3::zeros());
    /// let up = UniformField::everywhere(Vector3::new(0.0, 0.01, 0.0)); // 10 mT along +y
    /// let solve_in = |field: &UniformField| {
    ///     let problem = RodProblem { robot: &tip, base, field, contact: None };
    ///     solve(&problem, &SolverSettings::default(), Start::Straight)
    /// };
    /// let (straight, bent) = (solve_in(&none), solve_in(&up));
    /// // The tip moves furthest; no node moves further than it.
    /// let tip_moved = (bent.tip() - straight.tip()).norm();
    /// assert_eq!(straight.largest_node_distance(&bent), tip_moved);
    /// assert_eq!(straight.largest_node_distance(&straight), 0.0);
    /// ```
    pub fn largest_node_distance(&self, other: &Equilibrium) -> f64 {
        self.centerline
            .iter()
            .zip(&other.centerline)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max)
    }
}

/// The rod problem: the free part of a robot, clamped at a base pose, in a field.
#[derive(Debug, Clone, Copy)]
pub struct RodProblem<'a> {
    /// The free part, base first (see [`Robot::free_part`]).
    pub robot: &'a Robot,
    /// The clamp.
    pub base: BasePose,
    /// The field sources.
    pub field: &'a dyn FieldSource,
    /// The walls the rod touches, if any ([`Contact`]); `None` lets it pass through them.
    pub contact: Option<Contact<'a>>,
}

/// Outcome of one Newton run at a fixed load.
struct Run {
    theta: Vec<f64>,
    energy: f64,
    converged: bool,
    stable: bool,
    iterations: usize,
    residual: f64,
    escapes: usize,
}

/// Finds a stable equilibrium of `problem`, starting from `start`.
///
/// ```
/// use magplan::field::UniformField;
/// use magplan::rod::{BasePose, Robot, RodProblem, SolverSettings, Start, solve};
/// use nalgebra::{Point2, Vector3};
///
/// let tip = Robot::default().free_part(0.025).unwrap();
/// let field = UniformField::everywhere(Vector3::new(0.0, 0.01, 0.0)); // 10 mT along +y
/// let base = BasePose::new(Point2::origin(), 0.0);
/// let problem = RodProblem { robot: &tip, base, field: &field, contact: None };
/// let eq = solve(&problem, &SolverSettings::default(), Start::Straight);
/// assert!(eq.converged && eq.stable);
/// assert!(eq.tip_angle_rad() > 0.5 && eq.tip_angle_rad() < std::f64::consts::FRAC_PI_2);
/// ```
pub fn solve(problem: &RodProblem, settings: &SolverSettings, start: Start) -> Equilibrium {
    let rod = DiscreteRod::new(problem.robot, &settings.discretisation);
    solve_discrete(&rod, problem, settings, start)
}

/// [`solve`] on an already discretised rod (saves re-cutting it in sweeps).
pub fn solve_discrete(
    rod: &DiscreteRod,
    problem: &RodProblem,
    settings: &SolverSettings,
    start: Start,
) -> Equilibrium {
    let base = problem.base;
    let theta0 = initial_angles(rod, &base, start);
    let load = Loading {
        field: problem.field,
        base,
        load_scale: 1.0,
        contact: problem.contact.as_ref(),
    };
    let mut history = Vec::new();
    let mut run = newton(rod, &load, theta0, settings, &mut history);
    let mut load_steps = 0;
    let mut iterations = run.iterations;
    let mut escapes = run.escapes;
    if !run.converged && settings.continuation {
        let (cont, steps, its, esc, hist) = continuation(rod, &load, settings);
        iterations += its;
        escapes += esc;
        load_steps = steps;
        if cont.converged || cont.energy < run.energy {
            run = cont;
            history = hist;
        }
    }
    Equilibrium {
        base,
        centerline: rod.centerline(&base, &run.theta),
        s_m: rod.element_midpoints_s(),
        theta: run.theta,
        energy_j: run.energy,
        converged: run.converged,
        stable: run.stable,
        iterations,
        residual_rad: run.residual,
        load_steps,
        saddle_escapes: escapes,
        energy_history_j: history,
    }
}

/// Raises the load from 0 to 1 in adaptive steps from the straight rod.
fn continuation(
    rod: &DiscreteRod,
    load: &Loading,
    settings: &SolverSettings,
) -> (Run, usize, usize, usize, Vec<f64>) {
    let mut theta = vec![load.base.heading_rad; rod.elements()];
    let mut lam: f64 = 0.0;
    let mut step: f64 = 0.125;
    let mut steps = 0;
    let mut iterations = 0;
    let mut escapes = 0;
    let mut last: Option<Run> = None;
    let mut history = Vec::new();
    while steps < settings.max_load_steps && step > 1e-6 {
        let target = (lam + step).min(1.0);
        let l = Loading {
            load_scale: target,
            ..*load
        };
        history.clear();
        let r = newton(rod, &l, theta.clone(), settings, &mut history);
        steps += 1;
        iterations += r.iterations;
        escapes += r.escapes;
        if r.converged {
            lam = target;
            theta.clone_from(&r.theta);
            step *= 2.0;
            let done = lam >= 1.0;
            last = Some(r);
            if done {
                break;
            }
        } else {
            step *= 0.25;
            if target >= 1.0 {
                last = Some(r);
            }
        }
    }
    let run = match last {
        Some(r) if lam >= 1.0 || !r.converged => r,
        // Stopped below full load: report the full-load attempt from the last good shape.
        _ => {
            history.clear();
            newton(rod, load, theta, settings, &mut history)
        }
    };
    (run, steps, iterations, escapes, history)
}

/// Damped Newton with Armijo backtracking at a fixed load.
///
/// The Hessian is formed only where a step is taken. The field curvatures ∇∇(m·B) in it
/// (the one finite-difference term) are reused while no element has moved more than
/// [`SolverSettings::curvature_refresh_m`] since they were taken: that term then errs by
/// O(move/ℓ) ≲ 1%, which slows Newton's convergence slightly and never shifts the
/// solution (the gradient is exact). At the converged point stability is read from the
/// unshifted factorisation one step back when that step was below
/// [`STABILITY_REUSE_STEP_RAD`] (the Hessian moves by O(step), far below any eigenvalue
/// that decides stability robustly); otherwise the Hessian is formed again, fresh.
fn newton(
    rod: &DiscreteRod,
    load: &Loading,
    mut theta: Vec<f64>,
    settings: &SolverSettings,
    history: &mut Vec<f64>,
) -> Run {
    let diag = DVector::from_vec(rod.elastic_diagonal());
    let delta = settings.hessian_fd_step_m;
    let residual_of = |g: &DVector<f64>| rod.residual_rad(g.as_slice());
    let mut iterations = 0;
    let mut escapes = 0;
    let mut mu: f64 = 0.0;
    // The walls are queried only for nodes that may have come within reach of one since
    // the solve began.
    let screen = load
        .contact
        .map(|c| c.screen(&rod.centerline(&load.base, &theta)[1..]));
    let screen = screen.as_ref();
    let mut cur = rod.sample(load, &theta, screen);
    // Field curvatures and the midpoints where they were taken.
    let mut curvature: Option<CurvatureCache> = None;
    let mut hessian_at = |cur: &Sample, fresh: bool| -> DMatrix<f64> {
        let stale = match &curvature {
            None => true,
            Some((_, at)) => {
                fresh
                    || at
                        .iter()
                        .zip(cur.midpoints())
                        .any(|(a, b)| (a - b).norm() > settings.curvature_refresh_m)
            }
        };
        if stale {
            curvature = Some((
                rod.curvature(load, cur, delta, settings.curvature_stride),
                cur.midpoints().to_vec(),
            ));
        }
        let (kk, _) = curvature.as_ref().expect("just set");
        rod.hessian(load, cur, kk)
    };
    // Whether the Hessian one step back was positive definite unshifted, and that step.
    let mut previous: Option<(bool, f64)> = None;
    let stop = |theta: Vec<f64>, energy, converged, stable, iterations, residual, escapes| Run {
        theta,
        energy,
        converged,
        stable,
        iterations,
        residual,
        escapes,
    };
    loop {
        let residual = residual_of(&cur.gradient);
        if residual.is_nan() || !cur.energy.is_finite() {
            return stop(
                theta, cur.energy, false, false, iterations, residual, escapes,
            );
        }
        if residual < settings.tolerance_rad {
            let stable = match previous {
                Some((pd, step)) if step < STABILITY_REUSE_STEP_RAD => pd,
                _ => hessian_at(&cur, true).cholesky().is_some(),
            };
            if stable || !settings.escape_saddles || escapes >= 4 {
                return stop(
                    theta, cur.energy, true, stable, iterations, residual, escapes,
                );
            }
            let h = hessian_at(&cur, true);
            theta = escape_direction(rod, load, &theta, &h, &diag, settings);
            escapes += 1;
            cur = rod.sample(load, &theta, screen);
            history.push(cur.energy);
            previous = None;
            continue;
        }
        if iterations >= settings.max_iterations {
            return stop(
                theta, cur.energy, false, false, iterations, residual, escapes,
            );
        }
        iterations += 1;
        let h = hessian_at(&cur, false);

        let (chol, unshifted_pd) = shifted_cholesky(h, &diag, &mut mu);
        let Some(chol) = chol else {
            return stop(
                theta, cur.energy, false, false, iterations, residual, escapes,
            );
        };
        let mut d = -chol.solve(&cur.gradient);
        let big = d.amax();
        if big > settings.max_step_rad {
            d *= settings.max_step_rad / big;
        }
        let accepted = line_search(rod, load, screen, &theta, &d, &cur, residual);
        let Some((new_theta, new_sample, t)) = accepted else {
            // No decrease along a descent direction: round-off level, report what was reached.
            return stop(
                theta, cur.energy, false, false, iterations, residual, escapes,
            );
        };
        mu = if t < 1.0 {
            mu.max(1e-4) * 10.0
        } else if mu < 1e-6 {
            0.0
        } else {
            mu * 0.01
        };
        previous = unshifted_pd.map(|pd| (pd, t * d.amax()));
        theta = new_theta;
        cur = new_sample;
        history.push(cur.energy);
    }
}

/// Factors H + µD (D the elastic diagonal), raising µ from its current value tenfold
/// (from 10⁻⁶ when 0) until it is positive definite or µ passes 10¹²; also whether H
/// itself was positive definite, when µ was 0 on entry.
fn shifted_cholesky(
    h: DMatrix<f64>,
    diag: &DVector<f64>,
    mu: &mut f64,
) -> (Option<Cholesky<f64, Dyn>>, Option<bool>) {
    let mut unshifted_pd = None;
    let chol = loop {
        let mut hm = h.clone();
        for j in 0..hm.nrows() {
            hm[(j, j)] += *mu * diag[j];
        }
        let c = hm.cholesky();
        if *mu == 0.0 {
            unshifted_pd = Some(c.is_some());
        }
        if c.is_some() || *mu > 1e12 {
            break c;
        }
        *mu = if *mu == 0.0 { 1e-6 } else { *mu * 10.0 };
    };
    (chol, unshifted_pd)
}

/// Backtracking (Armijo) along the Newton direction `d` from `theta` (at `cur`, whose
/// residual is `residual`): the accepted point, its sample and the step fraction, or
/// `None` when no fraction down to 2⁻⁴⁰ decreases the energy.
///
/// The full step is usually accepted, so its gradient is sampled along with its energy.
/// When the predicted decrease is below the energy's round-off (the last steps of a
/// converging solve), a full step that lowers the residual is accepted instead.
fn line_search(
    rod: &DiscreteRod,
    load: &Loading,
    screen: Option<&Screen>,
    theta: &[f64],
    d: &DVector<f64>,
    cur: &Sample,
    residual: f64,
) -> Option<(Vec<f64>, Sample, f64)> {
    let slope = cur.gradient.dot(d);
    let armijo = |t: f64, e: f64| e <= cur.energy + 1e-4 * t * slope;
    let step_to =
        |t: f64| -> Vec<f64> { theta.iter().zip(d.iter()).map(|(a, b)| a + t * b).collect() };
    let full = step_to(1.0);
    let trial = rod.sample(load, &full, screen);
    let noise = ENERGY_ROUND_OFF * cur.energy.abs();
    let lost_in_round_off = -slope < noise
        && trial.energy <= cur.energy + noise
        && rod.residual_rad(trial.gradient.as_slice()) < residual;
    if armijo(1.0, trial.energy) || lost_in_round_off {
        return Some((full, trial, 1.0));
    }
    let mut t = 0.5;
    for _ in 0..40 {
        let th = step_to(t);
        let e = rod.energy_screened(load, &th, screen);
        if armijo(t, e) {
            let sample = rod.sample(load, &th, screen);
            return Some((th, sample, t));
        }
        t *= 0.5;
    }
    None
}

/// Field curvatures of the Hessian and the element midpoints where they were taken.
type CurvatureCache = (Vec<Matrix2<f64>>, Vec<Point2<f64>>);

/// Relative round-off of the energy sum, below which decreases are not resolved.
const ENERGY_ROUND_OFF: f64 = 1e-12;

/// Largest last step (rad) after which stability is read from the previous factorisation.
const STABILITY_REUSE_STEP_RAD: f64 = 1e-4;

/// A point a little way from a saddle along its most negative curvature (in the metric of
/// the elastic diagonal D), on the side of lower energy.
fn escape_direction(
    rod: &DiscreteRod,
    load: &Loading,
    theta: &[f64],
    hessian: &DMatrix<f64>,
    diag: &DVector<f64>,
    settings: &SolverSettings,
) -> Vec<f64> {
    let dinv: DVector<f64> = diag.map(|d| 1.0 / d.sqrt());
    let scaled = hessian.component_mul(&(&dinv * dinv.transpose()));
    let eig = scaled.symmetric_eigen();
    let imin = eig.eigenvalues.imin();
    let dir = eig.eigenvectors.column(imin).component_mul(&dinv);
    let scale = settings.max_step_rad * 0.2 / dir.amax();
    let shifted = |sign: f64| -> Vec<f64> {
        theta
            .iter()
            .zip(dir.iter())
            .map(|(t, d)| t + sign * scale * d)
            .collect()
    };
    let (plus, minus) = (shifted(1.0), shifted(-1.0));
    if rod.energy(load, &plus) <= rod.energy(load, &minus) {
        plus
    } else {
        minus
    }
}

/// Initial element angles for a start.
fn initial_angles(rod: &DiscreteRod, base: &BasePose, start: Start) -> Vec<f64> {
    let n = rod.elements();
    match start {
        Start::Straight => vec![base.heading_rad; n],
        Start::Angles(a) if a.len() == n => a.to_vec(),
        Start::Angles(_) => vec![base.heading_rad; n],
        Start::Warm(eq) => {
            // Resample relative angles by distance from the tip (the tip material stays the
            // tip as the robot is pushed), then rotate with the base heading.
            let old_total = old_total_length(eq);
            let from_tip: Vec<f64> = eq.s_m.iter().map(|s| old_total - s).collect();
            let rel: Vec<f64> = eq.theta.iter().map(|t| t - eq.base.heading_rad).collect();
            let total: f64 = rod.element_lengths().iter().sum();
            rod.element_midpoints_s()
                .iter()
                .map(|s| base.heading_rad + interpolate_desc(&from_tip, &rel, total - s))
                .collect()
        }
    }
}

fn old_total_length(eq: &Equilibrium) -> f64 {
    eq.centerline.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
}

/// Linear interpolation in `x` (decreasing) of `y`, held constant beyond either end.
fn interpolate_desc(x: &[f64], y: &[f64], at: f64) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    if at >= x[0] {
        return y[0];
    }
    let last = x.len() - 1;
    if at <= x[last] {
        return y[last];
    }
    let i = x.partition_point(|v| *v > at);
    let (x0, x1) = (x[i - 1], x[i]);
    let w = (x0 - at) / (x0 - x1);
    y[i - 1] * (1.0 - w) + y[i] * w
}
