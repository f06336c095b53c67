//! From a [`Plan`] to the file model of `plan.json` (mm, mT, degrees).

use nalgebra::Point2;

use super::bound::on_avoidable_wall;
use super::condition::Condition;
use super::evaluate::SampleState;
use super::keep_out::magnet_clearance;
use super::planner::{Plan, PlanSettings, PlannedStep};
use super::robustness::StepRobustness;
use super::transition::{Mover, TransitionResult};
use crate::report::{
    PLAN_FORMAT, PlanFile, PlanFileSettings, PlanFromRobot, PlanLeg, PlanMagnet, PlanPhantom,
    PlanSample, PlanStep, PlanSummary, PlanTransition, PlanWitness,
};
use crate::rig::Rig;
use crate::robust::Uncertainty;
use crate::rod::{Robot, Walls};
use crate::shape::describe;
use crate::units::{m_to_mm, n_to_mn, t_to_mt};

/// A simulated move as plan.json gives it: its figures and its legs, for the rig to make
/// and a test to replay.
fn plan_transition(t: &TransitionResult, rig: &Rig) -> PlanTransition {
    PlanTransition {
        min_wall_distance_mm: m_to_mm(t.min_clearance),
        max_jump_mm: m_to_mm(t.max_jump),
        min_gap_margin_mm: t.gap_margin.is_finite().then(|| m_to_mm(t.gap_margin)),
        max_wall_force_mn: Some(n_to_mn(t.max_wall_force)),
        // The margin is the clearance less the wall.
        min_magnet_lumen_clearance_mm: t
            .lumen_margin
            .is_finite()
            .then(|| m_to_mm(t.lumen_margin + rig.wall_thickness())),
        legs: t
            .legs
            .iter()
            .map(|l| PlanLeg {
                magnets: plan_magnets(&l.to, rig),
                em_field_mt: em_mt(&l.to),
                order: l.order.as_ref().map(|o| {
                    o.iter()
                        .map(|m| match m {
                            Mover::Arm(a) => rig.arms[*a].name.clone(),
                            Mover::Electromagnet => "electromagnet".into(),
                        })
                        .collect()
                }),
                lift_mm: (l.lift > 0.0).then(|| m_to_mm(l.lift)),
            })
            .collect(),
        insertion_held_at_mm: t.insertion_held_at.map(m_to_mm),
    }
}

/// What the file says about the phantom besides the plan.
#[derive(Debug, Clone, PartialEq)]
pub struct PhantomInfo {
    /// The image path as given.
    pub image: String,
    /// Scale.
    pub mm_per_px: f64,
    /// Entry, m.
    pub entry: Point2<f64>,
    /// Target, m.
    pub target: Point2<f64>,
    /// Path length, m.
    pub path_length: f64,
}

impl PhantomInfo {
    /// The facts of a loaded phantom; `image` is the path as the user gave it.
    pub fn of(phantom: &crate::phantom::Phantom, image: &str) -> Self {
        Self {
            image: image.to_string(),
            mm_per_px: phantom.mm_per_px(),
            entry: phantom.entry(),
            target: phantom.target(),
            path_length: phantom.centerline().length(),
        }
    }
}

fn mm2(p: &Point2<f64>) -> [f64; 2] {
    [m_to_mm(p.x), m_to_mm(p.y)]
}

/// A condition's magnets as the file writes them.
fn plan_magnets(c: &Condition, rig: &Rig) -> Vec<PlanMagnet> {
    c.magnets
        .iter()
        .map(|m| {
            let arm = &rig.arms[m.arm];
            let d = m.direction();
            PlanMagnet {
                arm: arm.name.clone(),
                center_mm: [
                    m_to_mm(m.center.x),
                    m_to_mm(m.center.y),
                    m_to_mm(m.center.z),
                ],
                direction: [d.x, d.y, d.z],
                diameter_mm: arm.magnet.diameter_mm,
                length_mm: arm.magnet.length_mm,
                remanence_t: arm.magnet.remanence_t,
                magnet_lumen_clearance_mm: None,
            }
        })
        .collect()
}

/// A condition's electromagnet field, mT.
fn em_mt(c: &Condition) -> [f64; 3] {
    [t_to_mt(c.em.x), t_to_mt(c.em.y), 0.0]
}

/// Records each step magnet's distance from the lumen in `file` (made from `plan` by
/// [`to_plan_file`]), `magnet_lumen_clearance_mm`: the exact signed distance of its
/// footprint ([`magnet_clearance`]), for every magnet the rig's keep-out
/// rule holds (its lowest point below the phantom's top); the others stay absent.
pub fn record_lumen_clearances(file: &mut PlanFile, plan: &Plan, rig: &Rig, lumen: &dyn Walls) {
    for (written, step) in file.steps.iter_mut().zip(&plan.steps) {
        for (m, placed) in written.magnets.iter_mut().zip(&step.condition.magnets) {
            let body = placed.body(&rig.arms[placed.arm]);
            m.magnet_lumen_clearance_mm = rig
                .keeps_out_of_lumen(&body)
                .then(|| m_to_mm(magnet_clearance(lumen, &body)));
        }
    }
}

/// Records the re-solved robust figures ([`super::robustness::plan_robustness`], one per
/// step of the plan `file` was made from, over `set`) in `file`: each sample's robust
/// distance, its worst case in file units and that case's shape, each step's minimum, the
/// summary's mean and worst over the steps that have one, and the set.
pub fn record_robustness(file: &mut PlanFile, robust: &[StepRobustness], set: &Uncertainty) {
    for (written, r) in file.steps.iter_mut().zip(robust) {
        for (x, s) in written.samples.iter_mut().zip(&r.samples) {
            let Some(s) = s else { continue };
            x.robust_min_wall_distance_mm = Some(m_to_mm(s.clearance));
            x.robust_worst_case = Some(
                s.worst_case
                    .iter()
                    .map(|(p, d)| (p.to_string(), p.to_file_units(*d)))
                    .collect(),
            );
            x.robust_jumped = s.jumped;
            x.robust_centerline_mm = Some(s.eq.centerline.iter().map(mm2).collect());
        }
        written.robust_min_wall_distance_mm = r.min_clearance().map(m_to_mm);
    }
    let per_step: Vec<f64> = file
        .steps
        .iter()
        .filter_map(|s| s.robust_min_wall_distance_mm)
        .collect();
    let summary = &mut file.summary;
    if !per_step.is_empty() {
        summary.robust_mean_min_wall_distance_mm =
            Some(per_step.iter().sum::<f64>() / per_step.len() as f64);
        summary.robust_worst_min_wall_distance_mm = per_step.iter().copied().reduce(f64::min);
    }
    summary.uncertainty = Some(set.clone());
}

/// The settings as `summary.settings` records them.
pub fn file_settings(s: &PlanSettings) -> PlanFileSettings {
    PlanFileSettings {
        strategy: s.strategy.name().into(),
        objective: s.objective.name().into(),
        step_mean: s.step_mean.to_string(),
        beam: s.final_beam,
        thorough: s.evolve.is_some(),
        max_steps: s.max_steps,
        continuous: s.continuous.is_some(),
    }
}

/// The plan, made with `settings`, as `plan.json`'s model.
pub fn to_plan_file(
    plan: &Plan,
    phantom: &PhantomInfo,
    robot: &Robot,
    rig: &Rig,
    settings: &PlanSettings,
) -> PlanFile {
    let steps = plan
        .steps
        .iter()
        .enumerate()
        .map(|(k, step)| plan_step(plan, k, step, rig))
        .collect();
    let mut file = PlanFile {
        format: PLAN_FORMAT.into(),
        phantom: PlanPhantom {
            image: phantom.image.clone(),
            mm_per_px: phantom.mm_per_px,
            entry_mm: mm2(&phantom.entry),
            target_mm: mm2(&phantom.target),
            path_length_mm: m_to_mm(phantom.path_length),
        },
        robot: serde_json::to_value(robot).expect("a robot serialises"),
        rig: serde_json::to_value(rig).expect("a rig serialises"),
        strategy: plan.strategy.to_string(),
        steps,
        summary: plan_summary(plan, settings),
    };
    // The whole run's figures, by the file's own definitions.
    file.summary.run_min_wall_distance_mm = Some(file.run_min_wall_distance_mm());
    file.summary.moves_touching = Some(file.moves_touching());
    file
}

/// Step `k` of the plan as plan.json has it (its robust figures are added later).
fn plan_step(plan: &Plan, k: usize, step: &PlannedStep, rig: &Rig) -> PlanStep {
    let samples = step
        .samples
        .iter()
        .enumerate()
        .map(|(j, s)| plan_sample(plan, step, j, s, rig))
        .collect();
    PlanStep {
        index: k + 1,
        insertion_mm: [
            m_to_mm(plan.depths[step.range.0]),
            m_to_mm(plan.depths[step.range.1]),
        ],
        magnets: plan_magnets(&step.condition, rig),
        em_field_mt: em_mt(&step.condition),
        samples,
        min_wall_distance_mm: m_to_mm(step.min_clearance),
        transition: step.transition.as_ref().map(|t| plan_transition(t, rig)),
        robust_min_wall_distance_mm: None,
    }
}

/// Sample `j` of `step` as plan.json has it: the equilibrium, its shape and clearance,
/// and the per-depth bound with its witnesses (its robust figures are added later).
fn plan_sample(
    plan: &Plan,
    step: &PlannedStep,
    j: usize,
    s: &SampleState,
    rig: &Rig,
) -> PlanSample {
    let bound = step.bound.get(j).and_then(Option::as_ref);
    let (tip, tda, class) = match describe(&s.eq.centerline, s.pose.heading) {
        Ok(d) => (
            d.tip_angle_rad.to_degrees(),
            d.tda_rad.to_degrees(),
            d.class.number(),
        ),
        Err(_) => (f64::NAN, f64::NAN, 10),
    };
    PlanSample {
        insertion_mm: m_to_mm(s.pose.insertion),
        base_mm: mm2(&s.pose.base),
        base_heading_deg: s.pose.heading.to_degrees(),
        free_length_mm: m_to_mm(s.pose.free_length),
        centerline_mm: s.eq.centerline.iter().map(mm2).collect(),
        tip_angle_deg: tip,
        tda_deg: tda,
        shape_class: class,
        min_wall_distance_mm: m_to_mm(s.clearance),
        converged: s.eq.converged,
        stable: s.eq.stable,
        off_route: s.off_route,
        wall_force_mn: (s.wall_force > 0.0).then(|| n_to_mn(s.wall_force)),
        best_possible_min_wall_distance_mm: bound.map(|b| m_to_mm(b.clearance)),
        best_possible_witness: bound
            .and_then(|b| b.witness.as_ref())
            .map(|(c, w)| PlanWitness {
                magnets: plan_magnets(c, rig),
                em_field_mt: em_mt(c),
                centerline_mm: w.eq.centerline.iter().map(mm2).collect(),
            }),
        best_possible_from_robot: bound
            .filter(|b| on_avoidable_wall(s, b.clearance))
            .and_then(|b| b.from_robot.as_ref())
            .map(|f| PlanFromRobot {
                from_insertion_mm: (step.range.0 + j)
                    .checked_sub(1)
                    .map(|i| m_to_mm(plan.depths[i])),
                magnets: plan_magnets(&f.condition, rig),
                em_field_mt: em_mt(&f.condition),
                centerline_mm: f.state.eq.centerline.iter().map(mm2).collect(),
                min_wall_distance_mm: m_to_mm(f.state.clearance),
                feasible: f.feasible,
                transition: f.transition.as_ref().map(|t| plan_transition(t, rig)),
            }),
        robust_min_wall_distance_mm: None,
        robust_worst_case: None,
        robust_jumped: false,
        robust_centerline_mm: None,
    }
}

/// The plan's summary as plan.json has it, before the whole run's figures and the robust
/// ones are added.
fn plan_summary(plan: &Plan, settings: &PlanSettings) -> PlanSummary {
    PlanSummary {
        steps: plan.steps.len(),
        mean_min_wall_distance_mm: m_to_mm(plan.mean_min_clearance()),
        worst_min_wall_distance_mm: m_to_mm(plan.worst_min_clearance()),
        ideal_mean_min_wall_distance_mm: m_to_mm(plan.ideal_mean_min_clearance()),
        bound_mean_min_wall_distance_mm: plan.bound_mean_min_clearance().map(m_to_mm),
        bound_worst_min_wall_distance_mm: plan.bound_worst_min_clearance().map(m_to_mm),
        planning_time_s: plan.planning_time_s,
        run_min_wall_distance_mm: None,
        moves_touching: None,
        settings: Some(file_settings(settings)),
        robust_mean_min_wall_distance_mm: None,
        robust_worst_min_wall_distance_mm: None,
        uncertainty: None,
        follow: None,
    }
}
