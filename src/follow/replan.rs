//! The re-plan after step K: the steps after it made again for the refitted robot in the
//! refitted room, from the robot's state at K's end. For the loop's time budget the step
//! layout and the later conditions are kept; the next [`ReplanSettings::refine_steps`]
//! steps (the ones the rig executes before the next frame) have their condition refined
//! by the planner's own SCP ([`crate::plan::refine::refine_from`]) under the robust
//! objective over the narrowed set, continued from the robot's state; a refinement is
//! taken only where it raises the step's minimum. Every step is then re-solved as the rig
//! runs it: the move into it from the condition before (with the walls; along the followed
//! plan's legs, or straight where that ranks higher; the next
//! [`ReplanSettings::plan_moves`] moves planned again in full where those are not clean),
//! then its samples by continuation with the walls pushing back, in the exact field.

use std::time::Instant;

use nalgebra::Point2;

use crate::check::RunStep;
use crate::field::FieldModel;
use crate::phantom::Phantom;
use crate::plan::evaluate::{Evaluator, SampleState};
use crate::plan::full_move::MoveSite;
use crate::plan::insertion::centred_free_part;
use crate::plan::objective::RobustScoring;
use crate::plan::refine::{RefineSettings, refine_from};
use crate::plan::transition::{Leg, TransitionResult, replay_to, simulate};
use crate::plan::{Condition, Plan, PlanSettings, PlannedStep};
use crate::rig::Rig;
use crate::robust::Uncertainty;
use crate::rod::Robot;

/// Settings of [`replan`].
#[derive(Debug, Clone, PartialEq)]
pub struct ReplanSettings {
    /// How many of the next steps get their condition refined (the rest are re-solved as
    /// they are; the loop refines each step when it comes next).
    pub refine_steps: usize,
    /// That refinement.
    pub refine: RefineSettings,
    /// Refine for the robust clearance over the narrowed set (else the nominal one).
    pub robust: bool,
    /// How many of the next moves are planned again in full in the refitted model where
    /// the followed plan's legs are not clean there (as `magplan plan` makes its moves:
    /// straight or lifted, as a path, relayed); the rest are made along those legs.
    pub plan_moves: usize,
    /// The planner's solvers, field models and move increments.
    pub plan: PlanSettings,
}

impl Default for ReplanSettings {
    fn default() -> Self {
        Self {
            refine_steps: 1,
            refine: RefineSettings {
                max_iterations: 4,
                ..RefineSettings::default()
            },
            robust: true,
            plan_moves: 1,
            plan: PlanSettings::default(),
        }
    }
}

/// The re-planned steps.
#[derive(Debug, Clone, PartialEq)]
pub struct Replanned {
    /// The steps as a plan (its `planning_time_s` the re-plan's time).
    pub plan: Plan,
    /// Each step's index in the plan followed.
    pub indices: Vec<usize>,
    /// Whether each step's condition was changed by the refinement.
    pub changed: Vec<bool>,
    /// Each step's minimum wall distance with its old condition in the refitted model, m
    /// (for the steps refined; `None` for the others).
    pub before: Vec<Option<f64>>,
    /// The move from the held condition into the first step (the later moves are each
    /// step's `transition`).
    pub entry_move: Option<TransitionResult>,
}

/// The model a re-plan is made in: the refitted robot on the rig in the phantom, and the
/// narrowed set (its known background the refitted one).
#[derive(Clone, Copy)]
pub struct ReplanModel<'a> {
    /// The refitted robot.
    pub robot: &'a Robot,
    /// The rig.
    pub rig: &'a Rig,
    /// The phantom.
    pub phantom: &'a Phantom,
    /// The narrowed set.
    pub set: &'a Uncertainty,
}

impl std::fmt::Debug for ReplanModel<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ReplanModel")
            .field("set", self.set)
            .finish_non_exhaustive()
    }
}

impl<'a> ReplanModel<'a> {
    /// The robot's state: the equilibrium `eq` at `pose` under `condition`, measured by
    /// the re-plan's final evaluator.
    pub fn state(
        &self,
        condition: &Condition,
        pose: &crate::plan::insertion::SamplePose,
        eq: crate::rod::Equilibrium,
        settings: &PlanSettings,
    ) -> SampleState {
        self.final_evaluator(settings).measure(condition, pose, eq)
    }

    /// What the reported samples are solved with: walls, exact field, the final solver.
    fn final_evaluator(&self, settings: &PlanSettings) -> Evaluator<'a> {
        Evaluator {
            walls: true,
            background: self.set.background_field(),
            ..Evaluator::new(
                self.robot,
                self.rig,
                self.phantom,
                settings.final_solver,
                FieldModel::Exact,
            )
        }
    }
}

/// Re-plans `steps` (the steps after K, in order) in `model` from `state`, the robot at
/// K's end under `held`, step K (its condition, and the legs of its move into the first
/// of `steps`).
pub fn replan(
    model: &ReplanModel,
    steps: &[RunStep],
    held: &RunStep,
    state: &SampleState,
    settings: &ReplanSettings,
) -> Replanned {
    let started = Instant::now();
    let ps = &settings.plan;
    let scoring = settings.robust.then(|| RobustScoring {
        uncertainty: model.set.clone(),
        estimate: Default::default(),
        resolve: Default::default(),
    });
    let evs = ReplanEvaluators::new(model, ps, scoring.as_ref());
    let mut out = Replanned::empty(ps.strategy, steps.len());
    let mut cond_before = held.condition.clone();
    let mut legs_before: &[Leg] = &held.legs;
    let mut now = state.clone();
    for (k, step) in steps.iter().enumerate() {
        let em_allowed = em_allowed(model, step);
        let refinement = (k < settings.refine_steps)
            .then(|| refine_step(&evs.refiner, step, &now, em_allowed, &settings.refine));
        let condition = match refinement.as_ref().and_then(|r| r.taken.as_ref()) {
            Some((c, _)) => c.clone(),
            None => step.condition.clone(),
        };
        let site = MoveSite {
            ev: &evs.mover,
            pose: &now.pose,
            start: &now,
            em_allowed,
            settings: ps,
        };
        let moved = make_move(
            &site,
            (&cond_before, legs_before),
            &condition,
            k < settings.plan_moves,
        );
        let samples = evs
            .fin
            .run_in_lumen(&condition, &step.poses, Some(&moved.end.eq));
        now = samples.last().unwrap_or(&moved.end).clone();
        cond_before = condition.clone();
        legs_before = &step.legs;
        out.push(
            model.phantom,
            step,
            MadeStep {
                condition,
                samples,
                moved,
                refinement,
                em_allowed,
            },
        );
    }
    out.plan.planning_time_s = started.elapsed().as_secs_f64();
    out
}

/// The re-plan's evaluators, in the refitted model.
struct ReplanEvaluators<'a> {
    /// What the reported samples are solved with ([`ReplanModel::final_evaluator`]).
    fin: Evaluator<'a>,
    /// The moves': as `fin`, with the coarse solver.
    mover: Evaluator<'a>,
    /// The next steps' refinement: the refinement's rod and field, with the walls, under
    /// the robust objective where it is given.
    refiner: Evaluator<'a>,
}

impl<'a> ReplanEvaluators<'a> {
    fn new(model: &ReplanModel<'a>, ps: &PlanSettings, scoring: Option<&'a RobustScoring>) -> Self {
        let fin = model.final_evaluator(ps);
        let mover = Evaluator {
            solver: ps.coarse_solver,
            ..fin
        };
        let refiner = Evaluator {
            walls: true,
            background: model.set.background_field(),
            robust: scoring,
            ..Evaluator::new(
                model.robot,
                model.rig,
                model.phantom,
                ps.refine_solver,
                ps.refine_model,
            )
        };
        Self {
            fin,
            mover,
            refiner,
        }
    }
}

/// Whether the electromagnet may be on in `step`: it is already, or the robot's free part
/// lies inside its uniform sphere at every sample.
fn em_allowed(model: &ReplanModel, step: &RunStep) -> bool {
    let centerline = model.phantom.centerline();
    step.condition.em != nalgebra::Vector2::zeros()
        || step.poses.iter().all(|p| {
            model
                .rig
                .electromagnet
                .contains_all(&centred_free_part(centerline, p, 1e-3))
        })
}

/// A step's refinement from the robot's state.
struct StepRefinement {
    /// The step's minimum wall distance under its old condition, m.
    before: f64,
    /// The refined condition and its minimum wall distance (m), where it raises it.
    taken: Option<(Condition, f64)>,
}

/// `step`'s condition refined by the planner's SCP from `now` (the robot's state before
/// the move into it), taken only where it raises the step's minimum.
fn refine_step(
    refiner: &Evaluator,
    step: &RunStep,
    now: &SampleState,
    em_allowed: bool,
    settings: &RefineSettings,
) -> StepRefinement {
    let r = refine_from(
        refiner,
        &step.condition,
        &step.poses,
        Some(&now.eq),
        em_allowed,
        settings,
    );
    StepRefinement {
        before: r.seed_min_clearance,
        taken: (r.min_clearance > r.seed_min_clearance + 1e-6)
            .then_some((r.condition, r.min_clearance)),
    }
}

/// One step as the re-plan made it.
struct MadeStep {
    condition: Condition,
    /// Its samples, continued from the move's end.
    samples: Vec<SampleState>,
    /// The move into it.
    moved: TransitionResult,
    /// Its refinement, where it was refined.
    refinement: Option<StepRefinement>,
    em_allowed: bool,
}

impl Replanned {
    /// No steps yet, room for `n`.
    fn empty(strategy: crate::plan::Strategy, n: usize) -> Self {
        Self {
            plan: Plan {
                strategy,
                steps: Vec::with_capacity(n),
                depths: Vec::new(),
                planning_time_s: 0.0,
                stage_times_s: Vec::new(),
            },
            indices: Vec::with_capacity(n),
            changed: Vec::with_capacity(n),
            before: Vec::with_capacity(n),
            entry_move: None,
        }
    }

    /// `made`, the followed plan's `step` re-planned, as the next step: its move the
    /// step before's transition (or the entry move), its depths appended to the plan's.
    fn push(&mut self, phantom: &Phantom, step: &RunStep, made: MadeStep) {
        let MadeStep {
            condition,
            samples,
            moved,
            refinement,
            em_allowed,
        } = made;
        match self.plan.steps.last_mut() {
            Some(prev) => prev.transition = Some(moved),
            None => self.entry_move = Some(moved),
        }
        let depths = &mut self.plan.depths;
        let first = match depths.last() {
            Some(&d) if (d - step.poses[0].insertion).abs() < 1e-9 => depths.len() - 1,
            _ => {
                depths.push(step.poses[0].insertion);
                depths.len() - 1
            }
        };
        depths.extend(step.poses.iter().skip(1).map(|p| p.insertion));
        let min_clearance = samples
            .iter()
            .map(|s| s.clearance)
            .fold(f64::INFINITY, f64::min);
        let ideal = step
            .poses
            .iter()
            .map(|p| centred_clearance(phantom, &centred_free_part(phantom.centerline(), p, 1e-3)))
            .fold(f64::INFINITY, f64::min);
        self.changed.push(condition != step.condition);
        self.before.push(refinement.as_ref().map(|r| r.before));
        self.indices.push(step.index);
        self.plan.steps.push(PlannedStep {
            range: (first, first + step.poses.len() - 1),
            condition,
            samples,
            min_clearance,
            ideal_min_clearance: ideal,
            coarse_score: min_clearance,
            refined_score: refinement.and_then(|r| r.taken).map(|(_, c)| c),
            em_allowed,
            transition: None,
            bound: Vec::new(),
        });
    }
}

/// The move at `site` from `from` to `to`: along the plan's recorded `legs` (the last
/// re-aimed at `to`, which the refinement may have changed) or straight, whichever ranks
/// higher ([`TransitionResult::is_better_than`]): the followed plan's moves were planned
/// as paths or relays where a straight move touches. Where `plan_again` and that move is
/// not clean in this model, the move is also planned again in full
/// ([`MoveSite::full_move`]) and the better kept.
fn make_move(
    site: &MoveSite,
    (from, legs): (&Condition, &[Leg]),
    to: &Condition,
    plan_again: bool,
) -> TransitionResult {
    let (mover, start, ts) = (site.ev, site.start, &site.settings.transition);
    let straight = simulate(mover, from, to, &start.pose, start, ts);
    let made = match replay_to(mover, from, legs, to, start, ts) {
        Some(planned) if planned.is_better_than(&straight, ts) => planned,
        _ => straight,
    };
    if !plan_again || made.is_clean(ts) {
        return made;
    }
    let planned = site.full_move(from, to, false, &Vec::new);
    if planned.is_better_than(&made, ts) {
        planned
    } else {
        made
    }
}

fn centred_clearance(phantom: &Phantom, points: &[Point2<f64>]) -> f64 {
    points
        .iter()
        .map(|p| phantom.wall_distance(p))
        .fold(f64::INFINITY, f64::min)
}
