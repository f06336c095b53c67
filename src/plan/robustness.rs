//! What a plan's samples do under the uncertainty set (SPEC §8), re-solved: for each
//! reported sample, its first-order worst case ([`crate::robust::estimate`]) and the two
//! opposing corners of the robot's stiffness and magnetisation (the corners that change
//! the bend most: the bend goes with magnetisation over stiffness), each solved with the
//! walls pushing back and followed from the nominal equilibrium by continuation in the
//! parameters ([`crate::robust::resolve`]; a fold on the way counts with where the robot
//! jumps to). Never the linearisation.
//!
//! Not yet followed along the step's insertion: each sample's cases start from its own
//! nominal equilibrium.

use rayon::prelude::*;

use super::evaluate::{Evaluator, SampleState};
use super::insertion::Lumen;
use super::planner::{Plan, PlanSettings, PlannedStep};
use crate::field::FieldModel;
use crate::rig::Rig;
use crate::robust::{
    EstimateSettings, Parameter, ResolveSettings, SampleModel, SensitivityError, estimate, resolve,
};
use crate::rod::{BasePose, Robot};

/// One sample's re-solved robust clearance.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleRobustness {
    /// The smallest clearance over the cases, m.
    pub clearance: f64,
    /// The case that gives it (parameter deltas in SI, see [`Parameter`]).
    pub worst_case: Vec<(Parameter, f64)>,
    /// Whether the robot jumped (a fold) on the way to that case.
    pub jumped: bool,
}

/// A step's samples under the set.
#[derive(Debug, Clone, PartialEq)]
pub struct StepRobustness {
    /// One per sample of the step (`None`: its nominal equilibrium is not sound, or the
    /// estimate could not be made).
    pub samples: Vec<Option<SampleRobustness>>,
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
        .map(|step| StepRobustness {
            samples: step
                .samples
                .iter()
                .map(|s| sample_robustness(&ev, step, s, settings).ok().flatten())
                .collect(),
        })
        .collect()
}

/// One sample's re-solved robust clearance (`Ok(None)` when the sample is not sound).
fn sample_robustness(
    ev: &Evaluator,
    step: &PlannedStep,
    s: &SampleState,
    settings: &PlanSettings,
) -> Result<Option<SampleRobustness>, SensitivityError> {
    if !s.is_sound() {
        return Ok(None);
    }
    let set = &settings.uncertainty;
    let (free, _) = ev.rod(&s.pose);
    let sources = ev.sources(&step.condition);
    let model = SampleModel {
        robot: &free,
        base: BasePose::new(s.pose.base, s.pose.heading),
        sources: &sources,
        background: nalgebra::Vector3::zeros(),
        contact: ev.contact(),
        solver: ev.solver,
    };
    let est = estimate(&model, &s.eq, ev.lumen, set, &EstimateSettings::default())?;
    let (k, m) = (set.stiffness_rel, set.magnetization_rel);
    let corners = [
        vec![(Parameter::Stiffness, k), (Parameter::Magnetization, -m)],
        vec![(Parameter::Stiffness, -k), (Parameter::Magnetization, m)],
    ];
    let mut best: Option<SampleRobustness> = None;
    for case in std::iter::once(est.worst_case).chain(corners) {
        let r = resolve(&model, &s.eq, &case, ev.lumen, &ResolveSettings::default())?;
        if best.as_ref().is_none_or(|b| r.clearance_m < b.clearance) {
            best = Some(SampleRobustness {
                clearance: r.clearance_m,
                worst_case: case,
                jumped: r.jumped,
            });
        }
    }
    Ok(best)
}
