//! The refit: the robot's tip stiffness and magnetisation scales and the room's in-plane
//! background field fitted to every frame of a run by Levenberg-Marquardt
//! ([`crate::database::least_squares`]) on measured against simulated shapes. Each frame's
//! simulated shape is the equilibrium re-solved with the walls pushing back, started from
//! the measured shape (the branch the robot is on), under the condition the rig held.
//!
//! Parameters are scaled by the prior's standard deviation (half the uncertainty set's
//! half-range, SPEC §8: a half-range is two standard errors): the factors as
//! `ln f / σ`, the background as `(b − b₀) / σ`. The fit is maximum a posteriori: the
//! shape residuals in units of the measurement's σ ([`RefitSettings::measurement_sigma`])
//! and one row per parameter for its prior (a unit normal in scaled units), so a
//! direction the frames do not see stays at the prior instead of wandering. A parameter
//! whose posterior standard error (from the Jacobian, inflated where the model misses the
//! frames by more than σ) exceeds [`RefitSettings::determined`] times the prior's is
//! held at its prior value and the rest fitted again; [`Refit::kept_prior`] says which.
//! The background's error is never taken smaller than in the first pass, when every
//! parameter was free within its prior. For a free part that is all
//! magnetised tip (the planner's insertion model) the shapes depend on the stiffness and
//! the magnetisation only through their ratio (the energy is EI/2·∫θ'² − A·M·∫m̂·B), so
//! one of the two always keeps its prior: the magnetisation (it comes from the NdFeB
//! fraction), the stiffness factor then carrying the ratio, as `magnetic calibrate` does.

use nalgebra::{Point2, Vector2, Vector3};
use rayon::prelude::*;

use crate::database::{FitError, FitReport, FitSettings, least_squares, scaled_robot};
use crate::field::FieldModel;
use crate::phantom::Phantom;
use crate::plan::Condition;
use crate::plan::evaluate::Evaluator;
use crate::plan::insertion::SamplePose;
use crate::rig::Rig;
use crate::robust::Uncertainty;
use crate::rod::{
    BasePose, DiscreteRod, Equilibrium, Robot, RodProblem, SolverSettings, Start, solve_discrete,
};

/// The refitted parameters, in [`Refit::values`] order.
pub const PARAMETERS: [&str; 4] = ["stiffness", "magnetization", "background_x", "background_y"];

/// Settings of [`refit`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefitSettings {
    /// The rod solver of every frame (tighter than the planner's, so that the
    /// finite-difference Jacobian is not solver noise).
    pub solver: SolverSettings,
    /// Levenberg-Marquardt settings (on the scaled parameters).
    pub fit: FitSettings,
    /// Spacing of the points compared along the free part, m.
    pub spacing: f64,
    /// Standard deviation of each coordinate of a measured point, m (the measurement's
    /// accuracy: a model that fits the frames better than this is not trusted more).
    pub measurement_sigma: f64,
    /// A parameter keeps its prior when its standard error exceeds this fraction of the
    /// prior's standard deviation.
    pub determined: f64,
}

impl Default for RefitSettings {
    fn default() -> Self {
        Self {
            solver: SolverSettings {
                tolerance_rad: 1e-9,
                max_iterations: 60,
                continuation: false,
                ..SolverSettings::default()
            },
            fit: FitSettings {
                max_iterations: 12,
                relative_tolerance: 1e-8,
                difference_step: 1e-3,
                ..FitSettings::default()
            },
            spacing: 1e-3,
            measurement_sigma: 0.02e-3,
            determined: 0.5,
        }
    }
}

/// One measured frame, as the refit uses it (SI).
#[derive(Debug, Clone, PartialEq)]
pub struct RefitFrame {
    /// Where the free part is clamped.
    pub pose: SamplePose,
    /// The condition the rig held.
    pub condition: Condition,
    /// The measured free part, base to tip.
    pub measured: Vec<Point2<f64>>,
}

/// Why a refit cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum RefitError {
    /// No frames.
    #[error("no frames to refit the robot to")]
    NoFrames,
    /// A frame's measured free part is too short to compare.
    #[error(
        "frame {frame}: the measured free part is {length_mm:.2} mm long; it cannot be compared with the model (at least 2 mm needed)"
    )]
    TooShort {
        /// 0-based frame.
        frame: usize,
        /// Its length.
        length_mm: f64,
    },
    /// The model finds no equilibrium for some frame at the starting parameters.
    #[error("the model finds no converged equilibrium near a measured shape: {0}")]
    Fit(#[from] FitError),
}

/// The refitted robot and room (SI), with standard errors and what kept its prior.
#[derive(Debug, Clone, PartialEq)]
pub struct Refit {
    /// Tip stiffness over its nominal value.
    pub stiffness_factor: f64,
    /// Tip magnetisation over its nominal value.
    pub magnetization_factor: f64,
    /// The room's in-plane background field, T.
    pub background: Vector2<f64>,
    /// One standard error of each parameter ([`PARAMETERS`] order; factors relative to
    /// 1, the background in T); `None` where the prior was kept.
    pub standard_errors: [Option<f64>; 4],
    /// Which parameters the frames did not determine and kept their prior.
    pub kept_prior: [bool; 4],
    /// Whether the magnetisation was held only because the shapes fix just the ratio
    /// (the stiffness factor then carries magnetisation over stiffness).
    pub ratio_only: bool,
    /// Frames used.
    pub frames: usize,
    /// RMS distance between measured and refitted shapes over the compared points, m.
    pub rms: f64,
    /// The same with the starting parameters, m.
    pub rms_start: f64,
    /// Levenberg-Marquardt iterations over all passes.
    pub iterations: usize,
    /// Whether the last pass converged.
    pub converged: bool,
}

impl Refit {
    /// The parameters in [`PARAMETERS`] order (factors, then the background in T).
    pub fn values(&self) -> [f64; 4] {
        [
            self.stiffness_factor,
            self.magnetization_factor,
            self.background.x,
            self.background.y,
        ]
    }

    /// The magnetisation over the stiffness (what the shapes determine), relative to the
    /// nominal ratio.
    pub fn ratio(&self) -> f64 {
        self.magnetization_factor / self.stiffness_factor
    }

    /// The robot as refitted.
    pub fn robot(&self, nominal: &Robot) -> Robot {
        scaled_robot(nominal, self.stiffness_factor, self.magnetization_factor)
    }

    /// The set narrowed by this refit (SPEC §8): two standard errors as each fitted
    /// parameter's half-range, the prior's where the prior was kept; the background at the
    /// refitted field. Where only the ratio is determined its two standard errors are
    /// shared evenly by stiffness and magnetisation.
    pub fn uncertainty(&self, prior: &Uncertainty) -> Uncertainty {
        let mut set = prior.clone();
        let [ks, km, bx, by] = self.standard_errors;
        if let Some(k) = ks {
            set.stiffness_rel = (2.0 * k / self.stiffness_factor).min(prior.stiffness_rel);
            if self.ratio_only {
                set.stiffness_rel *= 0.5;
                set.magnetization_rel = set.stiffness_rel;
            }
        }
        if let Some(m) = km {
            set.magnetization_rel =
                (2.0 * m / self.magnetization_factor).min(prior.magnetization_rel);
        }
        let z = prior.background_field_mt[2];
        set.background_field_mt = [self.background.x * 1e3, self.background.y * 1e3, z];
        if let (Some(x), Some(y)) = (bx, by) {
            set.background_uncertainty_mt =
                (2.0 * x.max(y) * 1e3).min(prior.background_uncertainty_mt);
        }
        set
    }
}

/// The prior: each parameter's value and standard deviation in [`PARAMETERS`] order.
fn prior_of(set: &Uncertainty) -> ([f64; 4], [f64; 4]) {
    let b = set.background_field().xy();
    let sb = 0.5 * set.background_uncertainty();
    (
        [1.0, 1.0, b.x, b.y],
        [0.5 * set.stiffness_rel, 0.5 * set.magnetization_rel, sb, sb],
    )
}

/// Scaled parameter → physical value.
fn to_value(i: usize, x: f64, prior: &[f64; 4], sd: &[f64; 4]) -> f64 {
    if i < 2 {
        (x * sd[i]).exp()
    } else {
        prior[i] + x * sd[i]
    }
}

/// Physical value → scaled parameter.
fn to_scaled(i: usize, v: f64, prior: &[f64; 4], sd: &[f64; 4]) -> f64 {
    if i < 2 {
        v.ln() / sd[i]
    } else {
        (v - prior[i]) / sd[i]
    }
}

/// A measured free part by arc length.
struct Measured<'a> {
    points: &'a [Point2<f64>],
    s: Vec<f64>,
}

impl<'a> Measured<'a> {
    fn new(points: &'a [Point2<f64>]) -> Self {
        let mut s = vec![0.0];
        for w in points.windows(2) {
            s.push(s.last().copied().unwrap_or(0.0) + (w[1] - w[0]).norm());
        }
        Self { points, s }
    }

    fn length(&self) -> f64 {
        self.s.last().copied().unwrap_or(0.0)
    }

    /// The segment holding arc length `s` and the fraction along it.
    fn segment(&self, s: f64) -> (usize, f64) {
        let n = self.points.len();
        let i = self.s.partition_point(|&v| v <= s).clamp(1, n - 1) - 1;
        let len = self.s[i + 1] - self.s[i];
        let t = if len > 0.0 {
            (s - self.s[i]) / len
        } else {
            0.0
        };
        (i, t.clamp(0.0, 1.0))
    }

    fn point_at(&self, s: f64) -> Point2<f64> {
        let (i, t) = self.segment(s);
        self.points[i] + (self.points[i + 1] - self.points[i]) * t
    }

    fn heading_at(&self, s: f64) -> f64 {
        let (i, _) = self.segment(s);
        let d = self.points[i + 1] - self.points[i];
        d.y.atan2(d.x)
    }

    /// Element angles at `midpoints` (arc lengths), unwrapped from `heading`.
    fn angles(&self, midpoints: &[f64], heading: f64) -> Vec<f64> {
        let mut prev = heading;
        midpoints
            .iter()
            .map(|&s| {
                let h = self.heading_at(s.min(self.length()));
                let d = (h - prev + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                    - std::f64::consts::PI;
                prev += d;
                prev
            })
            .collect()
    }
}

/// How far, m, a frame's equilibrium solved again from the straight rod (by continuation)
/// may lie from where a stalled solve from the measured shape stopped and still count as
/// the same equilibrium: a twentieth of the measurement's accuracy.
pub const SAME_BRANCH_M: f64 = 1e-6;

/// The equilibrium of `frame` for `robot` in a room with `background` (T), with the walls
/// pushing back, started from the measured shape.
///
/// Newton from the measured shape can stall within some 50 nm of the equilibrium, where
/// the energy's decrease is lost in round-off and the residual stays above the refit's
/// tight tolerance (seen on the default serpentine's frames in a room 12% off). Such a
/// solve is done again from the straight rod by continuation, and that answer is taken
/// when it lands within [`SAME_BRANCH_M`] of where the stalled one stopped (the same
/// branch); otherwise the stalled solve is returned, not converged, as the failure it is.
pub fn frame_equilibrium(
    robot: &Robot,
    rig: &Rig,
    phantom: &Phantom,
    frame: &RefitFrame,
    background: Vector2<f64>,
    solver: &SolverSettings,
) -> Equilibrium {
    let ev = Evaluator {
        walls: true,
        background: Vector3::new(background.x, background.y, 0.0),
        ..Evaluator::new(robot, rig, phantom, *solver, FieldModel::Exact)
    };
    let (free, rod): (Robot, DiscreteRod) = ev.rod(&frame.pose);
    let sources = ev.sources(&frame.condition);
    let problem = RodProblem {
        robot: &free,
        base: BasePose::new(frame.pose.base, frame.pose.heading),
        field: &sources,
        contact: ev.contact(),
    };
    let measured = Measured::new(&frame.measured);
    let start = measured.angles(&rod.element_midpoints_s(), frame.pose.heading);
    let eq = solve_discrete(&rod, &problem, solver, Start::Angles(&start));
    if eq.converged {
        return eq;
    }
    let stepped = SolverSettings {
        continuation: true,
        ..*solver
    };
    let again = solve_discrete(&rod, &problem, &stepped, Start::Straight);
    if again.converged && again.stable && again.largest_node_distance(&eq) <= SAME_BRANCH_M {
        again
    } else {
        eq
    }
}

/// Measured minus simulated points along the free part, every `spacing` from the base to
/// the shorter of the measured part and the model's `free_length` (x and y of each
/// point), m. Their number depends on the measurement alone, as the fit needs.
fn shape_residuals(
    measured: &[Point2<f64>],
    simulated: &[Point2<f64>],
    free_length: f64,
    spacing: f64,
) -> Vec<f64> {
    let (m, s) = (Measured::new(measured), Measured::new(simulated));
    let len = m.length().min(free_length);
    let n = (len / spacing).floor().max(1.0) as usize;
    (1..=n)
        .flat_map(|i| {
            let at = len * i as f64 / n as f64;
            let d = s.point_at(at) - m.point_at(at);
            [d.x, d.y]
        })
        .collect()
}

/// Where a refit starts: the last refit's values, or the prior's.
pub type RefitStart = [f64; 4];

/// Refits the robot and room to `frames` (see the module docs), starting from `start`
/// (the last refit; `None`: the prior of `prior`).
pub fn refit(
    nominal: &Robot,
    rig: &Rig,
    phantom: &Phantom,
    frames: &[RefitFrame],
    prior: &Uncertainty,
    start: Option<RefitStart>,
    settings: &RefitSettings,
) -> Result<Refit, RefitError> {
    check_frames(frames)?;
    let (prior_values, sd) = prior_of(prior);
    let mut values = start.unwrap_or(prior_values);
    let mut active: Vec<usize> = (0..4).filter(|&i| sd[i] > 0.0).collect();
    for (i, v) in values.iter_mut().enumerate() {
        if sd[i] <= 0.0 || !v.is_finite() || (i < 2 && *v <= 0.0) {
            *v = prior_values[i];
        }
    }
    let residuals = |full: [f64; 4]| -> Option<Vec<f64>> {
        let robot = scaled_robot(nominal, full[0], full[1]);
        let b = Vector2::new(full[2], full[3]);
        let per_frame: Option<Vec<Vec<f64>>> = frames
            .par_iter()
            .map(|f| {
                let eq = frame_equilibrium(&robot, rig, phantom, f, b, &settings.solver);
                (eq.converged && eq.stable).then(|| {
                    let free = f.pose.free_length;
                    shape_residuals(&f.measured, &eq.centerline, free, settings.spacing)
                })
            })
            .collect();
        Some(per_frame?.concat())
    };
    let mut iterations = 0;
    let mut ratio_only = false;
    let mut rms_start = None;
    let mut marginal: Option<[f64; 4]> = None;
    loop {
        let fixed = values;
        let full_of = |x: &[f64]| {
            let mut full = fixed;
            for (k, &i) in active.iter().enumerate() {
                full[i] = to_value(i, x[k], &prior_values, &sd);
            }
            full
        };
        let x0: Vec<f64> = active
            .iter()
            .map(|&i| to_scaled(i, values[i], &prior_values, &sd))
            .collect();
        if active.is_empty() {
            let r = residuals(values).ok_or(FitError::BadStart)?;
            let rms = rms_of(&r);
            let start = rms_start.unwrap_or(rms);
            return Ok(finish(
                values,
                [None; 4],
                false,
                frames.len(),
                (rms, start),
                iterations,
                true,
            ));
        }
        // The data in units of the measurement's σ, then the prior's rows (scaled units:
        // each parameter's prior is a unit normal): a maximum a posteriori fit.
        let sigma_m = settings.measurement_sigma;
        let posterior = |x: &[f64]| {
            let mut r: Vec<f64> = residuals(full_of(x))?.iter().map(|v| v / sigma_m).collect();
            r.extend_from_slice(x);
            Some(r)
        };
        let report = least_squares(posterior, &x0, &settings.fit)?;
        iterations += report.iterations;
        if rms_start.is_none() {
            rms_start = residuals(fixed).map(|r| rms_of(&r));
        }
        values = full_of(&report.params);
        let se = posterior_errors(&report, active.len());
        let se = background_as_first_pass(se, &active, &mut marginal);
        let worst = undetermined(&active, &se, settings.determined);
        match worst {
            Some(k) => {
                let i = active[k];
                ratio_only |= i == 1 && active.contains(&0);
                values[i] = prior_values[i];
                active.remove(k);
            }
            None => {
                let mut errors = [None; 4];
                for (k, &i) in active.iter().enumerate() {
                    let s = se[k] * sd[i];
                    errors[i] = Some(if i < 2 { s * values[i] } else { s });
                }
                let data = residuals(values).ok_or(FitError::BadStart)?;
                return Ok(finish(
                    values,
                    errors,
                    ratio_only && active.contains(&0),
                    frames.len(),
                    (rms_of(&data), rms_start.unwrap_or(0.0)),
                    iterations,
                    report.converged,
                ));
            }
        }
    }
}

/// Every frame usable: at least one, each at least 2 mm of measured robot.
fn check_frames(frames: &[RefitFrame]) -> Result<(), RefitError> {
    if frames.is_empty() {
        return Err(RefitError::NoFrames);
    }
    for (k, f) in frames.iter().enumerate() {
        let length = Measured::new(&f.measured).length();
        if f.measured.len() < 2 || length < 2e-3 {
            return Err(RefitError::TooShort {
                frame: k,
                length_mm: length * 1e3,
            });
        }
    }
    Ok(())
}

/// Standard errors of the posterior (scaled units), one per fitted parameter: σ²(JᵀJ)⁻¹
/// with σ the measurement's (the residuals are in its units), inflated where the model
/// misses the frames by more; +∞ where the fit could not give one.
fn posterior_errors(report: &FitReport, fitted: usize) -> Vec<f64> {
    let dof = (report.residuals.len() as f64 - fitted as f64).max(1.0);
    let ssr: f64 = report.residuals.iter().map(|r| r * r).sum();
    let sigma = (ssr / dof).sqrt();
    let inflate = if sigma > 0.0 {
        (1.0 / sigma).max(1.0)
    } else {
        f64::INFINITY
    };
    report
        .standard_errors
        .iter()
        .map(|e| {
            if e.is_finite() && *e > 0.0 {
                e * inflate
            } else {
                f64::INFINITY
            }
        })
        .collect()
}

/// The background's errors as the first pass (every parameter free within its prior) has
/// them: holding a factor at its prior must not make the background look better known
/// than the frames say. The first pass's errors are kept in `marginal`.
fn background_as_first_pass(
    se: Vec<f64>,
    active: &[usize],
    marginal: &mut Option<[f64; 4]>,
) -> Vec<f64> {
    match marginal {
        None => {
            let mut m = [f64::INFINITY; 4];
            for (k, &i) in active.iter().enumerate() {
                m[i] = se[k];
            }
            *marginal = Some(m);
            se
        }
        Some(m) => active
            .iter()
            .zip(&se)
            .map(|(&i, &e)| if i >= 2 { e.max(m[i]) } else { e })
            .collect(),
    }
}

fn rms_of(r: &[f64]) -> f64 {
    (r.iter().map(|v| v * v).sum::<f64>() / (r.len().max(1) as f64 / 2.0)).sqrt()
}

/// The active parameter (index into `active`) to hold at its prior: of those whose scaled
/// standard error exceeds `limit`, the magnetisation when both factors are among them
/// (only their ratio is seen), else the worst.
fn undetermined(active: &[usize], se: &[f64], limit: f64) -> Option<usize> {
    let bad: Vec<usize> = (0..active.len())
        .filter(|&k| se[k].is_nan() || se[k] > limit)
        .collect();
    let factor = |i: usize| bad.iter().copied().find(|&k| active[k] == i);
    if let (Some(_), Some(m)) = (factor(0), factor(1)) {
        return Some(m);
    }
    bad.into_iter().max_by(|&a, &b| se[a].total_cmp(&se[b]))
}

/// The refit from its parts; `rms` is (at the end, at the start).
fn finish(
    values: [f64; 4],
    standard_errors: [Option<f64>; 4],
    ratio_only: bool,
    frames: usize,
    (rms, rms_start): (f64, f64),
    iterations: usize,
    converged: bool,
) -> Refit {
    Refit {
        stiffness_factor: values[0],
        magnetization_factor: values[1],
        background: Vector2::new(values[2], values[3]),
        kept_prior: standard_errors.map(|e| e.is_none()),
        standard_errors,
        ratio_only,
        frames,
        rms,
        rms_start,
        iterations,
        converged,
    }
}
