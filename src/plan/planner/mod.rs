//! The whole planner: samples along the insertion, seeds at anchors, step segmentation,
//! per-step refinement, then one sequential pass that follows the robot's real branch
//! through every step and transition and gives the numbers reported.
//!
//! Fidelity is staged: the global search and the segmentation use a coarse rod (2 mm
//! elements) in the dipole field of the magnets (ten times cheaper than the exact
//! cylinder), refinement a 1 mm rod in the exact field (with the dipole the refined
//! conditions lost up to several mm of clearance when re-solved exactly), and the final
//! pass the rod and exact field the plan is checked against (the defaults). Only the final
//! pass (its moves, samples and bound) has the walls push back ([`crate::rod::Contact`]);
//! the search and refinement let the rod pass through them, so that their clearance keeps
//! its slope beyond contact.

mod groundwork;
mod input;
mod pool;
mod result;
mod settings;
mod stage_clock;
mod steps;

use std::time::Instant;

use super::bound::{depth_bounds, witnesses};
use super::condition::Condition;
use super::continuous::plan_continuous;
use super::evaluate::Evaluator;
use super::final_pass::{FinalPass, StepCandidates};
use super::insertion::Lumen;
use super::objective::RobustScoring;
use super::search::{SampledSeeder, Seeder};
use super::segment::Interval;
use crate::field::FieldModel;
use crate::rig::Rig;
use crate::rod::{Robot, SolverSettings};

pub(super) use groundwork::{Groundwork, groundwork};
pub use input::{PlanError, check_input};
pub use result::{Plan, PlannedStep};
pub use settings::PlanSettings;
pub(in crate::plan) use stage_clock::StageClock;

/// Progress callbacks: a stage name and a count done of a total.
pub trait Progress: Sync {
    /// A new stage with `total` units of work.
    fn stage(&self, name: &str, total: u64);
    /// One unit done.
    fn tick(&self);
}

/// Progress that goes nowhere.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoProgress;

impl Progress for NoProgress {
    fn stage(&self, _: &str, _: u64) {}
    fn tick(&self) {}
}

/// The planner's evaluators, all made from its settings in one place: once by the
/// groundwork, once for the stages after it (the [`Groundwork`] holds no borrows).
struct Evaluators<'a> {
    /// The global search's sampling (its rod, field model and extra gap), scored as the
    /// objective asks.
    sampler: Evaluator<'a>,
    /// The segmentation's: the search's rod in the refinement's field model.
    coarse: Evaluator<'a>,
    /// The refinement's: its rod and field model.
    fine: Evaluator<'a>,
    /// The final pass's samples, what the plan reports: its rod in the exact field, the
    /// walls pushing back, nominal whatever the objective.
    fin: Evaluator<'a>,
    /// The moves between steps ([`PlanSettings::mover`]).
    mover: Evaluator<'a>,
    /// The final pass's ranking of candidates: the refinement's rod, followed on like the
    /// final pass (no continuation, the walls pushing back).
    rank: Evaluator<'a>,
}

impl<'a> Evaluators<'a> {
    /// The evaluators of `robot` in `lumen` on `rig`, samples scored by `scoring` (`None`:
    /// nominal) except where nominal whatever the objective.
    fn new(
        settings: &PlanSettings,
        robot: &'a Robot,
        rig: &'a Rig,
        lumen: &'a dyn Lumen,
        scoring: Option<&'a RobustScoring>,
    ) -> Self {
        let evaluator = |scoring, solver: SolverSettings, model: FieldModel| {
            settings.evaluator(robot, rig, lumen, scoring, solver, model)
        };
        let walled = |ev: Evaluator<'a>| Evaluator { walls: true, ..ev };
        let ranking_solver = SolverSettings {
            continuation: false,
            ..settings.refine_solver
        };
        Self {
            sampler: Evaluator {
                robust: scoring,
                ..settings.sampler(robot, rig, lumen)
            },
            coarse: evaluator(scoring, settings.coarse_solver, settings.refine_model),
            fine: evaluator(scoring, settings.refine_solver, settings.refine_model),
            fin: walled(evaluator(None, settings.final_solver, FieldModel::Exact)),
            mover: settings.mover(robot, rig, lumen),
            rank: walled(evaluator(scoring, ranking_solver, settings.refine_model)),
        }
    }
}

/// What the stages after the [`Groundwork`] share.
struct Planning<'a> {
    settings: &'a PlanSettings,
    progress: &'a dyn Progress,
    work: &'a Groundwork,
    ev: &'a Evaluators<'a>,
}

/// Plans the insertion through `lumen`, seeding with the sampled global search.
pub fn plan(
    lumen: &dyn Lumen,
    robot: &Robot,
    rig: &Rig,
    settings: &PlanSettings,
    progress: &dyn Progress,
) -> Result<Plan, PlanError> {
    let seeder = SampledSeeder {
        settings: settings.seeds.clone(),
    };
    plan_with_seeder(lumen, robot, rig, settings, &seeder, progress)
}

/// [`plan`] with another source of seed conditions (for example
/// [`super::database_seed::DatabaseSeeder`]).
pub fn plan_with_seeder(
    lumen: &dyn Lumen,
    robot: &Robot,
    rig: &Rig,
    settings: &PlanSettings,
    seeder: &dyn Seeder,
    progress: &dyn Progress,
) -> Result<Plan, PlanError> {
    if let Some(c) = &settings.continuous {
        return plan_continuous(lumen, robot, rig, settings, c, seeder, progress);
    }
    let t0 = Instant::now();
    let mut work = groundwork(lumen, robot, rig, settings, seeder, progress)?;
    let seeds = std::mem::take(&mut work.seeds);
    let times = std::mem::take(&mut work.stage_times_s);
    let scoring = settings.robust_scoring();
    let ev = Evaluators::new(settings, robot, rig, lumen, scoring.as_ref());
    let planning = Planning {
        settings,
        progress,
        work: &work,
        ev: &ev,
    };
    let mut clock = StageClock::continuing(times);
    let pool = planning.pool(seeds)?;
    let (scores, seg) = planning.segmentation(&pool.rows, pool.conditions)?;
    clock.mark("segmentation");
    let refined = planning.refine_steps(&pool.rows, &scores, &seg.steps);
    clock.mark("refinement");
    let steps = planning.final_pass(&pool.rows, &scores.pool, (&seg.steps, &refined), &mut clock);
    Ok(Plan {
        strategy: settings.strategy,
        steps,
        depths: work.depths,
        planning_time_s: t0.elapsed().as_secs_f64(),
        stage_times_s: clock.into_times(),
    })
}

impl Planning<'_> {
    /// Stages 6 and 7: the final pass ([`super::final_pass`]) over the `steps` and their
    /// `candidates` (`rows` of the `pool`), then the per-depth bound of its steps. What the
    /// plan reports is solved with the walls pushing back, as on the rig
    /// ([`Evaluators::fin`], [`Evaluators::mover`]): the moves, which would otherwise carry
    /// the free part across the bends' walls, and the samples that follow them. `clock`
    /// times the stages.
    fn final_pass(
        &self,
        rows: &[Vec<f64>],
        pool: &[Condition],
        (steps, candidates): (&[Interval], &[StepCandidates]),
        clock: &mut StageClock,
    ) -> Vec<PlannedStep> {
        let (settings, work, progress) = (self.settings, self.work, self.progress);
        let n = work.poses.len();
        let Evaluators { fin, mover, .. } = self.ev;
        // The per-depth witnesses: each depth's tracked optimum re-solved as the plan's
        // samples are (the final pass tells the contact it should avoid by them).
        progress.stage("depth bound", n as u64);
        let witness = witnesses(fin, &work.tracked, &work.poses, &work.em_ok, &|| {
            progress.tick()
        });
        clock.mark("depth bound");
        progress.stage("final pass", steps.len() as u64);
        let pass = FinalPass {
            settings,
            poses: &work.poses,
            ideal: &work.ideal,
            rows,
            pool,
            sampler: &self.ev.sampler,
            fine_ev: &self.ev.fine,
            fin,
            mover,
            rank_ev: &self.ev.rank,
            witness: &witness,
            em_ok: &work.em_ok,
        };
        let mut planned = pass.run(steps, candidates, progress);
        clock.mark("final pass");
        // 7. The per-depth bound: each depth's witness, or the plan's own sample where that
        // is better.
        let reached = super::final_pass::reached(&planned, n);
        // Where the robot rests on a wall the bound holds clear of: could it have left it
        // from where it was?
        let from_robot = pass.reach_from_robot(&planned, &reached);
        let mut bound = depth_bounds(witness, &reached);
        for (b, f) in bound.iter_mut().zip(from_robot) {
            if let Some(b) = b {
                b.from_robot = f;
            }
        }
        for step in &mut planned {
            step.bound = (step.range.0..=step.range.1)
                .map(|k| bound[k].clone())
                .collect();
        }
        planned
    }
}
