//! What a plan's samples do under the uncertainty set (SPEC §8), re-solved, as the robot
//! would meet it on the rig.
//!
//! The robot's parameters and the background hold for a whole run, and a step's magnets
//! are placed once for the whole step, so a perturbation of the step's model is a *case*
//! that holds along the step. The cases of a step are the two opposing corners of the
//! robot's stiffness and magnetisation (the corners that change the bend most: the bend
//! goes with magnetisation over stiffness) and the first-order worst case
//! ([`crate::robust::estimate`]) of each of its sound samples. Each case is followed along
//! the step: at its first sample from the nominal equilibrium by continuation in the
//! parameters ([`crate::robust::resolve`]; a fold on the way counts with where the robot
//! jumps to), then from sample to sample as the insertion advances, each perturbed solve
//! warm-started from the perturbed equilibrium one depth earlier, with the walls pushing
//! back. A sample's robust clearance is the smallest over the step's cases there. Never
//! the linearisation.
//!
//! Neighbouring samples mostly share their worst case's vertex (and their background
//! directions differ by little): a case within [`SAME_CASE`] of the set's half-range of
//! one already taken, in every parameter, is not followed again.
//!
//! Where the followed state is lost (a solve one depth on that is not converged and
//! stable), the case is taken up again at that sample from its nominal equilibrium by
//! continuation in the parameters, and followed on from there.

use rayon::prelude::*;

use super::evaluate::{Evaluator, SampleState};
use super::insertion::Lumen;
use super::planner::{Plan, PlanSettings, PlannedStep};
use crate::field::{FieldModel, Sources};
use crate::rig::Rig;
use crate::robust::{
    EstimateSettings, Parameter, ResolveSettings, SampleModel, SensitivityError, estimate, resolve,
};
use crate::rod::{BasePose, DiscreteRod, Equilibrium, Robot, RodProblem, Start, solve_discrete};

/// One sample's re-solved robust clearance.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleRobustness {
    /// The smallest clearance over the cases, m.
    pub clearance: f64,
    /// The case that gives it (parameter deltas in SI, see [`Parameter`]).
    pub worst_case: Vec<(Parameter, f64)>,
    /// Whether the robot jumped (a fold) on the way to that case.
    pub jumped: bool,
    /// The equilibrium of that case at this sample.
    pub eq: Equilibrium,
}

/// A step's samples under the set.
#[derive(Debug, Clone, PartialEq)]
pub struct StepRobustness {
    /// One per sample of the step (`None`: its nominal equilibrium is not sound, or the
    /// estimate could not be made).
    pub samples: Vec<Option<SampleRobustness>>,
    /// Rod solves made for the step.
    pub solves: usize,
}

impl StepRobustness {
    /// The smallest re-solved robust clearance of the step's samples, m (`None` when no
    /// sample has one).
    pub fn min_clearance(&self) -> Option<f64> {
        self.samples
            .iter()
            .flatten()
            .map(|s| s.clearance)
            .reduce(f64::min)
    }
}

/// The re-solved robust clearance of every sample of `plan` over `settings.uncertainty`,
/// in the field and with the rod of the final pass (exact field, walls), steps in parallel.
pub fn plan_robustness(
    plan: &Plan,
    lumen: &dyn Lumen,
    robot: &Robot,
    rig: &Rig,
    settings: &PlanSettings,
) -> Vec<StepRobustness> {
    let ev = Evaluator {
        walls: true,
        background: settings.uncertainty.background_field(),
        ..Evaluator::new(robot, rig, lumen, settings.final_solver, FieldModel::Exact)
    };
    plan.steps
        .par_iter()
        .map(|step| step_robustness(&ev, step, settings))
        .collect()
}

/// One sample's nominal model, for the estimate and the perturbed solves.
struct SampleSetup {
    free: Robot,
    base: BasePose,
}

/// A step's cases, each followed along the step (see the module documentation).
fn step_robustness(ev: &Evaluator, step: &PlannedStep, settings: &PlanSettings) -> StepRobustness {
    let set = &settings.uncertainty;
    let sources = ev.sources(&step.condition);
    let setups: Vec<SampleSetup> = step
        .samples
        .iter()
        .map(|s| SampleSetup {
            free: ev.rod(&s.pose).0,
            base: BasePose::new(s.pose.base, s.pose.heading),
        })
        .collect();
    let model = |k: usize| SampleModel {
        robot: &setups[k].free,
        base: setups[k].base,
        sources: &sources,
        background: nalgebra::Vector3::zeros(),
        contact: ev.contact(),
        solver: ev.solver,
    };
    let (k, m) = (set.stiffness_rel, set.magnetization_rel);
    let mut cases: Vec<Vec<(Parameter, f64)>> = vec![
        vec![(Parameter::Stiffness, k), (Parameter::Magnetization, -m)],
        vec![(Parameter::Stiffness, -k), (Parameter::Magnetization, m)],
    ];
    for (j, s) in step.samples.iter().enumerate() {
        if !s.is_sound() {
            continue;
        }
        let Ok(est) = estimate(
            &model(j),
            &s.eq,
            ev.lumen,
            set,
            &EstimateSettings::default(),
        ) else {
            continue;
        };
        if !cases.iter().any(|c| same_case(c, &est.worst_case, set)) {
            cases.push(est.worst_case);
        }
    }
    let mut out = StepRobustness {
        samples: vec![None; step.samples.len()],
        solves: 0,
    };
    for case in &cases {
        let Ok(followed) = follow_case(ev, &step.samples, &model, case, &mut out.solves) else {
            continue;
        };
        for ((best, s), f) in out.samples.iter_mut().zip(&step.samples).zip(followed) {
            let Some((eq, clearance, jumped)) = f else {
                continue;
            };
            if s.is_sound() && best.as_ref().is_none_or(|b| clearance < b.clearance) {
                *best = Some(SampleRobustness {
                    clearance,
                    worst_case: case.clone(),
                    jumped,
                    eq,
                });
            }
        }
    }
    out
}

/// Two cases count as one when every parameter's deltas differ by at most this fraction
/// of its half-range: for the box's parameters, the same vertex; for the background, the
/// same point of its disc to a quarter of its radius (0.0125 mT for the default set).
pub const SAME_CASE: f64 = 0.25;

/// Whether `a` and `b` are one case (see [`SAME_CASE`]); a parameter absent from one is
/// at nominal there.
fn same_case(
    a: &[(Parameter, f64)],
    b: &[(Parameter, f64)],
    set: &crate::robust::Uncertainty,
) -> bool {
    let delta = |c: &[(Parameter, f64)], p: Parameter| {
        c.iter()
            .filter(|(q, _)| *q == p)
            .map(|(_, d)| d)
            .sum::<f64>()
    };
    a.iter()
        .chain(b)
        .all(|&(p, _)| (delta(a, p) - delta(b, p)).abs() <= SAME_CASE * p.half_range(set))
}

/// A case's equilibrium, clearance (m) and whether the robot jumped on the way to it, at
/// each sample of a step (`None` where it could not be followed).
type Followed = Vec<Option<(Equilibrium, f64, bool)>>;

/// Follows `case` along the step's `samples`: by continuation in the parameters from the
/// nominal equilibrium where there is no followed state, else warm-started one depth on.
fn follow_case<'m>(
    ev: &Evaluator,
    samples: &[SampleState],
    model: &dyn Fn(usize) -> SampleModel<'m>,
    case: &[(Parameter, f64)],
    solves: &mut usize,
) -> Result<Followed, SensitivityError> {
    let mut out: Followed = Vec::with_capacity(samples.len());
    let mut prev: Option<(Equilibrium, bool)> = None;
    for (j, s) in samples.iter().enumerate() {
        let here = model(j);
        let warm = match &prev {
            Some((p, jumped)) => {
                let (robot, field) = here.perturbed(case)?;
                *solves += 1;
                let eq = solve_perturbed(ev, &here, &robot, &field, p);
                (eq.converged && eq.stable).then_some((eq, *jumped))
            }
            None => None,
        };
        let reached = match warm {
            Some(w) => Some(w),
            None if s.is_sound() => {
                let r = resolve(&here, &s.eq, case, ev.lumen, &ResolveSettings::default())?;
                *solves += r.solves;
                r.is_sound().then_some((r.eq, r.jumped))
            }
            None => None,
        };
        out.push(reached.as_ref().map(|(eq, jumped)| {
            let c = clearance(ev, eq);
            (eq.clone(), c, *jumped)
        }));
        prev = reached;
    }
    Ok(out)
}

/// The perturbed free part of `model` in `field`, with its walls, warm-started from `from`
/// (the same case one depth earlier).
fn solve_perturbed(
    ev: &Evaluator,
    model: &SampleModel,
    robot: &Robot,
    field: &Sources,
    from: &Equilibrium,
) -> Equilibrium {
    // No load-stepping from the straight rod, which could land on another branch.
    let solver = crate::rod::SolverSettings {
        continuation: false,
        ..ev.solver
    };
    let rod = DiscreteRod::new(robot, &solver.discretisation);
    let problem = RodProblem {
        robot,
        base: model.base,
        field,
        contact: model.contact,
    };
    solve_discrete(&rod, &problem, &solver, Start::Warm(from))
}

/// The minimum node wall distance, m.
fn clearance(ev: &Evaluator, eq: &Equilibrium) -> f64 {
    eq.centerline
        .iter()
        .map(|p| ev.lumen.wall_distance(p))
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robust::Uncertainty;

    #[test]
    fn cases_at_one_vertex_and_near_background_are_one() {
        let set = Uncertainty::default();
        let bg = set.background_uncertainty();
        let a = vec![
            (Parameter::Stiffness, 0.15),
            (Parameter::MagnetX(0), 0.2e-3),
            (Parameter::BackgroundX, bg),
        ];
        let mut b = a.clone();
        b[2].1 = 0.9 * bg;
        b.push((Parameter::BackgroundY, 0.2 * bg));
        assert!(same_case(&a, &b, &set));
        // Another vertex of the box, or the background a quarter-radius off, is another.
        let mut c = a.clone();
        c[1].1 = -0.2e-3;
        assert!(!same_case(&a, &c, &set));
        b[3].1 = 0.3 * bg;
        assert!(!same_case(&a, &b, &set));
        // A corner of the robot's parameters alone is not a full vertex.
        let corner = vec![(Parameter::Stiffness, 0.15)];
        assert!(!same_case(&corner, &a, &set));
    }
}
