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

use std::time::Instant;

use rayon::prelude::*;

use super::bound::{BoundSettings, DepthBound, depth_bounds, track, witnesses};
use super::condition::{Condition, Strategy};
use super::continuous::{ContinuousSettings, plan_continuous};
use super::evaluate::{Evaluator, SampleState};
use super::evolve::EvolveSettings;
use super::final_pass::{FinalPass, StepCandidates};
use super::insertion::{InsertionModel, Lumen, SamplePose, centred_free_part};
use super::objective::{Objective, RobustScoring};
use super::path_move::PathSettings;
use super::refine::{RefineSettings, refine};
use super::search::{
    SampledSeedSettings, SampledSeeder, Seeder, WindowSearchSettings, feasible, window_search,
};
use super::segment::{Interval, SegmentError, SegmentSettings, StepMean, StepScores, segment};
use super::transition::{TransitionResult, TransitionSettings};
use crate::field::FieldModel;
use crate::rig::Rig;
use crate::robust::Uncertainty;
use crate::rod::{Discretisation, Robot, SolverSettings};

/// Settings of [`plan`] (lengths in m).
#[derive(Debug, Clone, PartialEq)]
pub struct PlanSettings {
    /// Which sources to use.
    pub strategy: Strategy,
    /// What the search, the segmentation, the refinement and the final pass's ranking
    /// maximise: the nominal clearance (default) or the robust clearance over
    /// [`PlanSettings::uncertainty`]. The samples plan.json reports are nominal either way.
    pub objective: Objective,
    /// The uncertainty set (SPEC §8): its known background field enters every evaluator's
    /// field under both objectives; the set scores samples under [`Objective::Robust`].
    pub uncertainty: Uncertainty,
    /// At most this many steps.
    pub max_steps: usize,
    /// How the segmentation's second objective averages the steps (after the worst step):
    /// by the share of the insertion each covers (default), or each step once.
    pub step_mean: StepMean,
    /// First insertion depth planned, m.
    pub start_depth: f64,
    /// Largest spacing of samples, m (SPEC: at most 1 mm).
    pub sample_spacing: f64,
    /// Steps start and end every this many samples.
    pub breakpoint_every: usize,
    /// A global search is seeded every this many samples.
    pub anchor_every: usize,
    /// Each seed is tried this many samples either side of its anchor.
    pub window: usize,
    /// The global search at each anchor.
    pub seeds: SampledSeedSettings,
    /// Rod solver for the global search and the segmentation.
    pub coarse_solver: SolverSettings,
    /// Field model for the global search's sampling.
    pub search_model: FieldModel,
    /// Rod solver for refinement.
    pub refine_solver: SolverSettings,
    /// Field model of the segmentation, the refinement, the tracking and the moves: the
    /// exact field's table, which is within 1e-6 of it and a few times faster. The samples
    /// and the per-depth bound that plan.json reports are solved with the exact field.
    pub refine_model: FieldModel,
    /// Rod solver of the final pass (what plan.json reports).
    pub final_solver: SolverSettings,
    /// Pool conditions refined per step (at the segmentation's fidelity) before the
    /// best is refined finely.
    pub step_seeds: usize,
    /// That multi-start refinement.
    pub step_search: RefineSettings,
    /// How many of its best results are refined finely.
    pub fine_candidates: usize,
    /// How many of a step's candidates (best first) the final pass tries, besides holding
    /// the previous step's condition and that condition refined from the robot's state
    /// (with [`PlanSettings::refine`]).
    pub final_candidates: usize,
    /// Refinement.
    pub refine: RefineSettings,
    /// The short refinement of each anchor's best seeds.
    pub anchor_refine: RefineSettings,
    /// How many of each anchor's best seeds get that refinement.
    pub anchor_refine_count: usize,
    /// Samples either side of an anchor in that refinement.
    pub anchor_refine_half_window: usize,
    /// The global search over a step's own samples, whose best join the step's
    /// multi-start refinement, for steps that the pool holds below `window_search_below`.
    pub step_window_search: WindowSearchSettings,
    /// Steps whose best pool condition holds less than this get that search, m.
    pub window_search_below: f64,
    /// The evolutionary search over a step's conditions ([`super::evolve`]), whose kept
    /// members join the step's candidates, and with it every candidate's move ranked both
    /// straight in and lifted: off by default (about 2 minutes on the serpentine, not
    /// seconds).
    pub evolve: Option<EvolveSettings>,
    /// Transitions.
    pub transition: TransitionSettings,
    /// Waypoints a transition may pass through when the direct move is not clean.
    pub transition_waypoints: usize,
    /// Moves planned as paths of optimised nodes ([`super::path_move`]) where the
    /// straight, lifted and waypoint moves are not clean (`None`: never).
    pub path_move: Option<PathSettings>,
    /// Where the kept candidate's move is safe but touches a wall, at most this many more
    /// candidates (within `safe_move_tolerance` of it) are made, for a clean move.
    pub clean_move_attempts: usize,
    /// A step's candidate this close to the best step clearance may be taken for a
    /// cleaner move into it, m.
    pub transition_tolerance: f64,
    /// Of the refinement's best candidates for a step, this many are also refined from the
    /// robot's state at the step's start in the final pass (as the previous step's
    /// condition always is): the refinement starts from the centred shape, the robot does
    /// not.
    pub continued_candidates: usize,
    /// Partial plans the final pass carries from step to step (1: greedy, each step
    /// takes its best candidate; more: runners-up are made too and the best plans kept,
    /// by broken moves, then samples on walls something holds clear, then the sum of
    /// step minima, at about this many times the pass's cost).
    pub final_beam: usize,
    /// Most samples the final pass moves a step's boundary by to keep the robot off a
    /// wall that something holds it clear of (the final pass, `plan::final_pass`): a handoff (the next
    /// step made from up to this many samples earlier, where a step ends on such a wall)
    /// or a hold (the step held up to this many samples longer, where the move into the
    /// next puts the robot on one). 0: neither.
    pub max_boundary_shift: usize,
    /// A kept candidate whose step, made for real after its move, falls further than this
    /// below its ranking gives way to the next candidate, m.
    pub final_tolerance: f64,
    /// A kept candidate whose move has an increment that did not converge gives way to one
    /// with a safe move that ranks at most this much lower, m. (One whose move snaps
    /// through gives way to any candidate that passes.)
    pub safe_move_tolerance: f64,
    /// The per-depth bound ([`super::bound`]).
    pub bound: BoundSettings,
    /// Gap kept beyond the rig's minimum while sampling with the search's field model, m
    /// (where the dipole is a poor model of the cylinder, close to the magnet).
    pub search_extra_gap: f64,
    /// Margin inside the electromagnet sphere required of the centred free part before
    /// the electromagnet is considered for a step, m.
    pub em_margin: f64,
    /// Plan a condition per sample instead of held steps ([`super::continuous`]; `None`,
    /// the default: steps). The segmentation's, the steps' and the final pass's settings
    /// then do not apply.
    pub continuous: Option<ContinuousSettings>,
}

impl Default for PlanSettings {
    fn default() -> Self {
        let solver = |h: f64, tol: f64| SolverSettings {
            discretisation: Discretisation {
                max_element_length_m: h,
                min_elements: 4,
            },
            tolerance_rad: tol,
            ..SolverSettings::default()
        };
        Self {
            strategy: Strategy::Hybrid,
            objective: Objective::Nominal,
            uncertainty: Uncertainty::default(),
            max_steps: 20,
            step_mean: StepMean::ByLength,
            start_depth: 2e-3,
            sample_spacing: 1e-3,
            breakpoint_every: 2,
            anchor_every: 4,
            window: 12,
            seeds: SampledSeedSettings::default(),
            coarse_solver: SolverSettings {
                continuation: false,
                max_iterations: 40,
                ..solver(2e-3, 1e-7)
            },
            search_model: FieldModel::Dipole,
            refine_solver: SolverSettings {
                max_iterations: 60,
                ..solver(1e-3, 1e-8)
            },
            refine_model: FieldModel::Tabulated,
            // No load-stepping restart from the straight rod: that would leave the robot's
            // branch; a warm start that fails to converge is reported as such.
            final_solver: SolverSettings {
                continuation: false,
                max_iterations: 40,
                ..SolverSettings::default()
            },
            step_seeds: 4,
            fine_candidates: 2,
            final_candidates: 4,
            step_search: RefineSettings {
                max_iterations: 4,
                ..RefineSettings::default()
            },
            refine: RefineSettings::default(),
            anchor_refine: RefineSettings {
                max_iterations: 4,
                ..RefineSettings::default()
            },
            anchor_refine_count: 4,
            anchor_refine_half_window: 1,
            step_window_search: WindowSearchSettings::default(),
            window_search_below: 1.5e-3,
            evolve: None,
            transition: TransitionSettings::default(),
            transition_waypoints: 3,
            path_move: Some(PathSettings::default()),
            clean_move_attempts: 3,
            transition_tolerance: 0.15e-3,
            continued_candidates: 1,
            final_beam: 1,
            max_boundary_shift: 3,
            final_tolerance: 0.3e-3,
            safe_move_tolerance: 0.3e-3,
            bound: BoundSettings::default(),
            em_margin: 1e-3,
            search_extra_gap: 1e-3,
            continuous: None,
        }
    }
}

impl PlanSettings {
    /// The evaluator the global search samples with: its rod, its field model and its
    /// extra gap.
    pub fn sampler<'a>(
        &self,
        robot: &'a Robot,
        rig: &'a Rig,
        lumen: &'a dyn Lumen,
    ) -> Evaluator<'a> {
        Evaluator {
            extra_gap: self.search_extra_gap,
            background: self.uncertainty.background_field(),
            ..Evaluator::new(robot, rig, lumen, self.coarse_solver, self.search_model)
        }
    }

    /// The planner's evaluator of `robot` in `lumen` on `rig` with `solver` and `model`:
    /// the known background field in every field, samples scored by `scoring` (`None`:
    /// nominal).
    pub fn evaluator<'a>(
        &self,
        robot: &'a Robot,
        rig: &'a Rig,
        lumen: &'a dyn Lumen,
        scoring: Option<&'a RobustScoring>,
        solver: SolverSettings,
        model: FieldModel,
    ) -> Evaluator<'a> {
        Evaluator {
            background: self.uncertainty.background_field(),
            robust: scoring,
            ..Evaluator::new(robot, rig, lumen, solver, model)
        }
    }

    /// The planner's evaluator of the moves between steps: the search's rod and the
    /// refinement's field model, the walls pushing back, scored nominally whatever the
    /// objective (moves are simulated and reported nominally).
    pub fn mover<'a>(&self, robot: &'a Robot, rig: &'a Rig, lumen: &'a dyn Lumen) -> Evaluator<'a> {
        Evaluator {
            walls: true,
            ..self.evaluator(
                robot,
                rig,
                lumen,
                None,
                self.coarse_solver,
                self.refine_model,
            )
        }
    }

    /// How the planner's evaluators score samples: `Some` under [`Objective::Robust`].
    pub fn robust_scoring(&self) -> Option<RobustScoring> {
        (self.objective == Objective::Robust).then(|| RobustScoring {
            uncertainty: self.uncertainty.clone(),
            estimate: Default::default(),
            resolve: Default::default(),
        })
    }
}

/// A planned step with its predicted equilibria.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedStep {
    /// First and last sample index (inclusive; the last is the next step's first).
    pub range: (usize, usize),
    /// The magnetic condition.
    pub condition: Condition,
    /// Equilibria of the final pass, one per sample.
    pub samples: Vec<SampleState>,
    /// Their minimum wall distance, m.
    pub min_clearance: f64,
    /// The same if the robot lay on the centerline, m.
    pub ideal_min_clearance: f64,
    /// The segmentation's (coarse) score of the step as segmented, before a handoff or a
    /// hold moved its ends, m.
    pub coarse_score: f64,
    /// The refinement's minimum clearance for the step's condition, m: before the final
    /// pass, or in it for a condition refined there from the robot's state (continued,
    /// lifted off the wall). `None` when the step's condition was not refined for it: the
    /// previous step's condition held, or a member of the evolution kept as found (its
    /// search score is in another model: dipole field, coarse rod, no walls).
    pub refined_score: Option<f64>,
    /// Whether the electromagnet was allowed.
    pub em_allowed: bool,
    /// The move to the next step (none after the last).
    pub transition: Option<TransitionResult>,
    /// Per sample: the best clearance any condition found reaches at that depth alone
    /// ([`super::bound`]).
    pub bound: Vec<Option<DepthBound>>,
}

impl PlannedStep {
    /// The smallest per-depth bound over the step's samples, m: what the step could at best
    /// have had, had every depth its own condition.
    pub fn bound_min_clearance(&self) -> Option<f64> {
        self.bound
            .iter()
            .flatten()
            .map(|b| b.clearance)
            .reduce(f64::min)
    }
}

/// A plan.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The strategy used.
    pub strategy: Strategy,
    /// Steps in insertion order.
    pub steps: Vec<PlannedStep>,
    /// Insertion depths of the samples, m.
    pub depths: Vec<f64>,
    /// Wall-clock time, s.
    pub planning_time_s: f64,
    /// Wall-clock time of each stage, s.
    pub stage_times_s: Vec<(&'static str, f64)>,
}

impl Plan {
    /// Mean over steps of the per-step minimum wall distance, m.
    pub fn mean_min_clearance(&self) -> f64 {
        self.steps.iter().map(|s| s.min_clearance).sum::<f64>() / self.steps.len().max(1) as f64
    }

    /// Worst per-step minimum wall distance, m.
    pub fn worst_min_clearance(&self) -> f64 {
        self.steps
            .iter()
            .map(|s| s.min_clearance)
            .fold(f64::INFINITY, f64::min)
    }

    /// Mean over steps of [`PlannedStep::bound_min_clearance`], m.
    pub fn bound_mean_min_clearance(&self) -> Option<f64> {
        let v: Option<Vec<f64>> = self.steps.iter().map(|s| s.bound_min_clearance()).collect();
        v.filter(|v| !v.is_empty())
            .map(|v| v.iter().sum::<f64>() / v.len() as f64)
    }

    /// Worst [`PlannedStep::bound_min_clearance`], m.
    pub fn bound_worst_min_clearance(&self) -> Option<f64> {
        self.steps
            .iter()
            .filter_map(|s| s.bound_min_clearance())
            .reduce(f64::min)
    }

    /// The mean if the robot lay on the centerline, m.
    pub fn ideal_mean_min_clearance(&self) -> f64 {
        self.steps
            .iter()
            .map(|s| s.ideal_min_clearance)
            .sum::<f64>()
            / self.steps.len().max(1) as f64
    }
}

/// Input the planner cannot work with.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// The lumen is narrower than the robot somewhere.
    #[error(
        "the lumen is {width_mm:.2} mm wide at {at_mm:.1} mm along the path, narrower than the robot ({robot_mm:.2} mm): no plan can pass; use a phantom with a wider lumen or check --mm-per-px"
    )]
    LumenTooNarrow {
        /// Narrowest lumen width, mm.
        width_mm: f64,
        /// Where, mm of arc length.
        at_mm: f64,
        /// Robot diameter, mm.
        robot_mm: f64,
    },
    /// The path is too short to plan.
    #[error(
        "the path from entry to target is only {length_mm:.1} mm long; choose an entry and target at least {min_mm:.1} mm apart along the lumen"
    )]
    PathTooShort {
        /// Path length, mm.
        length_mm: f64,
        /// Needed, mm.
        min_mm: f64,
    },
    /// The strategy needs more arms than the rig has.
    #[error(
        "strategy {strategy} needs {needed} arm(s) but the rig has {have}; add arms to the rig or choose another --strategy"
    )]
    TooFewArms {
        /// Strategy.
        strategy: String,
        /// Needed.
        needed: usize,
        /// Present.
        have: usize,
    },
    /// No arm reaches any useful place near the path.
    #[error(
        "no arm of the rig reaches within {radius_mm:.0} mm of the path: check the arms' base_mm and reach_mm in the rig file"
    )]
    RigCannotReach {
        /// Search radius used, mm.
        radius_mm: f64,
    },
    /// The electromagnet strategy with no usable electromagnet.
    #[error("strategy em needs an electromagnet with max_field_mT > 0")]
    NoElectromagnet,
    /// At some depth no condition the search tried is usable.
    #[error(
        "at {insertion_mm:.1} mm insertion no condition that strategy {strategy} tried holds the robot stably, within the rig's limits and on the route to the target (at that depth the free part enters another branch or has no stable shape); try --strategy hybrid or pm2, a rig whose magnets reach closer, or another target"
    )]
    NoUsableCondition {
        /// Strategy.
        strategy: String,
        /// Insertion depth, mm.
        insertion_mm: f64,
    },
    /// Segmentation failed.
    #[error("no sequence of steps covers the insertion: {0}")]
    Segment(#[from] SegmentError),
}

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

/// Checks the input before any work (bad input is an error, not a poor plan).
pub fn check_input(
    lumen: &dyn Lumen,
    robot: &Robot,
    rig: &Rig,
    settings: &PlanSettings,
) -> Result<(), PlanError> {
    let c = lumen.centerline();
    let robot_d = robot
        .sections
        .iter()
        .map(|s| s.diameter_mm)
        .fold(0.0, f64::max);
    let (mut w, mut at) = (f64::INFINITY, 0.0);
    for (s, hw) in c.s().iter().zip(c.half_width()) {
        if 2.0 * hw < w {
            w = 2.0 * hw;
            at = *s;
        }
    }
    if w * 1e3 < robot_d {
        return Err(PlanError::LumenTooNarrow {
            width_mm: w * 1e3,
            at_mm: at * 1e3,
            robot_mm: robot_d,
        });
    }
    let min = settings.start_depth + 2.0 * settings.sample_spacing;
    if c.length() < min {
        return Err(PlanError::PathTooShort {
            length_mm: c.length() * 1e3,
            min_mm: min * 1e3,
        });
    }
    let needed = settings.strategy.magnets();
    if rig.arms.len() < needed {
        return Err(PlanError::TooFewArms {
            strategy: settings.strategy.to_string(),
            needed,
            have: rig.arms.len(),
        });
    }
    if settings.strategy == Strategy::Em && rig.electromagnet.max_field_mt <= 0.0 {
        return Err(PlanError::NoElectromagnet);
    }
    if needed > 0 {
        let r = settings.seeds.outer_radius;
        let reach = |arm: &crate::rig::Arm| {
            c.points().iter().step_by(8).any(|p| {
                let d = (nalgebra::Point2::new(arm.base().x, arm.base().y) - p).norm();
                let (lo, hi) = arm.reach();
                d + r >= lo && d - r <= hi
            })
        };
        if rig.arms.iter().filter(|a| reach(a)).count() < needed.min(1) {
            return Err(PlanError::RigCannotReach { radius_mm: r * 1e3 });
        }
    }
    Ok(())
}

/// For every pair of breakpoints (row-major, `b × b`), the best minimum over the samples
/// between them of any pool condition's row, with that condition's index.
fn best_table(rows: &[Vec<f64>], breakpoints: &[usize]) -> Vec<Option<(f64, usize)>> {
    let b = breakpoints.len();
    let mut best = vec![None; b * b];
    for (ci, row) in rows.iter().enumerate() {
        for i in 0..b {
            let mut m = f64::INFINITY;
            let mut k = breakpoints[i];
            for j in i + 1..b {
                while k <= breakpoints[j] {
                    m = m.min(row[k]);
                    k += 1;
                }
                if m == f64::NEG_INFINITY {
                    break;
                }
                let cell: &mut Option<(f64, usize)> = &mut best[i * b + j];
                if cell.is_none_or(|(v, _)| m > v) {
                    *cell = Some((m, ci));
                }
            }
        }
    }
    best
}

/// Coarse scores of every candidate step, with the condition that achieves each.
struct PoolScores {
    breakpoints: Vec<usize>,
    best: Vec<Option<(f64, usize)>>,
    pool: Vec<Condition>,
}

impl PoolScores {
    fn idx(&self, sample: usize) -> usize {
        self.breakpoints
            .binary_search(&sample)
            .expect("a breakpoint")
    }
    fn get(&self, iv: Interval) -> Option<(f64, usize)> {
        let b = self.breakpoints.len();
        self.best[self.idx(iv.start) * b + self.idx(iv.end)]
    }
}

impl StepScores for PoolScores {
    fn score(&self, iv: Interval) -> Option<f64> {
        self.get(iv).map(|(s, _)| s * 1e3)
    }
    fn travel(&self, a: Interval, b: Interval) -> f64 {
        match (self.get(a), self.get(b)) {
            (Some((_, ca)), Some((_, cb))) => self.pool[ca].travel_to(&self.pool[cb]) * 1e3,
            _ => 0.0,
        }
    }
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
    let Groundwork {
        depths,
        poses,
        em_ok,
        ideal,
        anchors,
        seeds,
        tracked,
        mut stage_times_s,
    } = groundwork(lumen, robot, rig, settings, seeder, progress)?;
    let n = poses.len();
    let scoring = settings.robust_scoring();
    let evaluator = |solver: SolverSettings, model: FieldModel, extra_gap: f64| Evaluator {
        extra_gap,
        ..settings.evaluator(robot, rig, lumen, scoring.as_ref(), solver, model)
    };
    let sampler = Evaluator {
        robust: scoring.as_ref(),
        ..settings.sampler(robot, rig, lumen)
    };
    let coarse = evaluator(settings.coarse_solver, settings.refine_model, 0.0);
    let fine_ev = evaluator(settings.refine_solver, settings.refine_model, 0.0);
    let mut lap = Instant::now();
    let mut mark = |name: &'static str| {
        stage_times_s.push((name, lap.elapsed().as_secs_f64()));
        lap = Instant::now();
    };

    // 3. Each seed over a window of samples (continuation along the insertion).
    let mut jobs: Vec<(usize, Condition)> = anchors
        .iter()
        .zip(seeds)
        .flat_map(|(&a, cs)| cs.into_iter().map(move |c| (a, c)))
        .collect();
    // No sources at all, over the whole insertion: every stretch has a fallback.
    jobs.push((usize::MAX, Condition::none()));
    progress.stage("segmentation", jobs.len() as u64);
    let w = settings.window;
    // A condition's clearance at every sample from `lo` to `hi`, followed along the
    // insertion from the centred shape (−∞ where infeasible or outside).
    let row_of = |cond: &Condition, lo: usize, hi: usize| {
        let states = coarse.run(cond, &poses[lo..=hi], None);
        let mut row = vec![f64::NEG_INFINITY; n];
        for (k, s) in states.iter().enumerate() {
            if feasible(s, cond, em_ok[lo + k]) {
                row[lo + k] = s.clearance;
            }
        }
        row
    };
    let rows: Vec<Vec<f64>> = jobs
        .par_iter()
        .map(|(a, cond)| {
            let (lo, hi) = if *a == usize::MAX {
                (0, n - 1)
            } else {
                (a.saturating_sub(w), (a + w).min(n - 1))
            };
            let row = row_of(cond, lo, hi);
            progress.tick();
            row
        })
        .collect();
    let pool: Vec<Condition> = jobs.into_iter().map(|(_, c)| c).collect();

    if let Some(k) = (0..n).find(|&k| rows.iter().all(|r| r[k] == f64::NEG_INFINITY)) {
        return Err(PlanError::NoUsableCondition {
            strategy: settings.strategy.to_string(),
            insertion_mm: depths[k] * 1e3,
        });
    }

    // 4. Segmentation over breakpoints.
    let mut breakpoints: Vec<usize> = (0..n).step_by(settings.breakpoint_every.max(1)).collect();
    if *breakpoints.last().unwrap() != n - 1 {
        breakpoints.push(n - 1);
    }
    let seg_settings = SegmentSettings {
        max_steps: settings.max_steps,
        mean: settings.step_mean,
        ..SegmentSettings::default()
    };
    let scores = PoolScores {
        best: best_table(&rows, &breakpoints),
        breakpoints: breakpoints.clone(),
        pool,
    };
    let seg = segment(&scores, &breakpoints, &seg_settings)?;
    mark("segmentation");
    // 5. Refine each step: a few candidates, the best of them refined finely.
    let window_seeder = SampledSeeder {
        settings: settings.seeds.clone(),
    };
    let refine_step = |iv: &Interval| {
        let (coarse_score, _) = scores.get(*iv).expect("chosen steps have scores");
        let allowed = em_ok[iv.start..=iv.end].iter().all(|&x| x);
        let range = &poses[iv.start..=iv.end];
        // Multi-start: the pool's best conditions over this step, each refined at the
        // segmentation's fidelity; the best few refined again at the fine one.
        let mut order: Vec<(f64, usize)> = rows
            .iter()
            .enumerate()
            .map(|(ci, row)| {
                let m = row[iv.start..=iv.end]
                    .iter()
                    .copied()
                    .fold(f64::INFINITY, f64::min);
                (m, ci)
            })
            .filter(|(m, _)| *m > f64::NEG_INFINITY)
            .collect();
        order.sort_by(|a, b| b.0.total_cmp(&a.0));
        // And the depths' own optima at the step's start, middle and end.
        let mut seeds: Vec<&Condition> = order
            .iter()
            .take(settings.step_seeds.max(1))
            .map(|&(_, ci)| &scores.pool[ci])
            .collect();
        for k in [iv.start, (iv.start + iv.end) / 2, iv.end] {
            if let Some(c) = &tracked[k]
                && !seeds.contains(&c)
            {
                seeds.push(c);
            }
        }
        let found = if coarse_score < settings.window_search_below {
            window_search(
                &sampler,
                &window_seeder,
                settings.strategy,
                range,
                allowed,
                &settings.step_window_search,
            )
        } else {
            Vec::new()
        };
        seeds.extend(found.iter().map(|c| &c.condition));
        let mut starts: Vec<(Condition, f64)> = seeds
            .into_iter()
            .map(|seed| {
                let r = refine(&coarse, seed, range, allowed, &settings.step_search);
                (r.condition, r.min_clearance)
            })
            .collect();
        starts.sort_by(|a, b| b.1.total_cmp(&a.1));
        let mut list: Vec<(Condition, f64)> = starts
            .iter()
            .take(settings.fine_candidates.max(1))
            .map(|(c, _)| {
                let r = refine(&fine_ev, c, range, allowed, &settings.refine);
                (r.condition, r.min_clearance)
            })
            .collect();
        list.sort_by(|a, b| b.1.total_cmp(&a.1));
        list.extend(starts.into_iter().skip(settings.fine_candidates.max(1)));
        progress.tick();
        StepCandidates {
            list,
            coarse_score,
            allowed,
        }
    };
    progress.stage("refinement", seg.steps.len() as u64);
    let refined: Vec<StepCandidates> = seg.steps.par_iter().map(refine_step).collect();

    mark("refinement");
    // 6. The final pass (`super::final_pass`). What the plan reports is solved with the
    // walls pushing back, as on the rig: the moves, which would otherwise carry the free
    // part across the bends' walls, and the samples that follow them.
    fn walled(ev: Evaluator) -> Evaluator {
        Evaluator { walls: true, ..ev }
    }
    // The reported samples are nominal, whatever the objective.
    let fin = walled(Evaluator {
        robust: None,
        ..evaluator(settings.final_solver, FieldModel::Exact, 0.0)
    });
    // The moves are simulated and reported nominally, whatever the objective.
    let mover = settings.mover(robot, rig, lumen);
    // Candidates are ranked at the refinement's rod, followed on like the final pass.
    let rank_ev = walled(evaluator(
        SolverSettings {
            continuation: false,
            ..settings.refine_solver
        },
        settings.refine_model,
        0.0,
    ));
    // The per-depth witnesses: each depth's tracked optimum re-solved as the plan's samples
    // are (the final pass tells the contact it should avoid by them).
    progress.stage("depth bound", n as u64);
    let witness = witnesses(&fin, &tracked, &poses, &em_ok, &|| progress.tick());
    mark("depth bound");
    progress.stage("final pass", seg.steps.len() as u64);
    let pass = FinalPass {
        settings,
        poses: &poses,
        ideal: &ideal,
        rows: &rows,
        pool: &scores.pool,
        sampler: &sampler,
        fine_ev: &fine_ev,
        fin: &fin,
        mover: &mover,
        rank_ev: &rank_ev,
        witness: &witness,
        em_ok: &em_ok,
    };
    let mut steps = pass.run(&seg.steps, &refined, progress);
    mark("final pass");
    // 7. The per-depth bound: each depth's witness, or the plan's own sample where that is
    // better.
    let reached = super::final_pass::reached(&steps, n);
    // Where the robot rests on a wall the bound holds clear of: could it have left it from
    // where it was?
    let from_robot = pass.reach_from_robot(&steps, &reached);
    let mut bound = depth_bounds(witness, &reached);
    for (b, f) in bound.iter_mut().zip(from_robot) {
        if let Some(b) = b {
            b.from_robot = f;
        }
    }
    for step in &mut steps {
        step.bound = (step.range.0..=step.range.1)
            .map(|k| bound[k].clone())
            .collect();
    }
    Ok(Plan {
        strategy: settings.strategy,
        steps,
        depths,
        planning_time_s: t0.elapsed().as_secs_f64(),
        stage_times_s,
    })
}

/// What every plan starts from (stages 1 and 2 of [`plan_with_seeder`]): the samples along
/// the insertion and what the global search and the tracking found at them.
pub(super) struct Groundwork {
    /// Insertion depths of the samples, m.
    pub depths: Vec<f64>,
    /// The clamps at those depths.
    pub poses: Vec<SamplePose>,
    /// Whether the electromagnet may be on at each sample.
    pub em_ok: Vec<bool>,
    /// Each sample's clearance if the robot lay on the centerline, m.
    pub ideal: Vec<f64>,
    /// The samples the global search was seeded at.
    pub anchors: Vec<usize>,
    /// The global search's conditions at each anchor (with their refined versions).
    pub seeds: Vec<Vec<Condition>>,
    /// Each depth's own optimum ([`track`]).
    pub tracked: Vec<Option<Condition>>,
    /// Wall-clock time of each stage so far, s.
    pub stage_times_s: Vec<(&'static str, f64)>,
}

/// Checks the input, samples the insertion, seeds at anchors and tracks each depth's own
/// optimum: the [`Groundwork`].
pub(super) fn groundwork(
    lumen: &dyn Lumen,
    robot: &Robot,
    rig: &Rig,
    settings: &PlanSettings,
    seeder: &dyn Seeder,
    progress: &dyn Progress,
) -> Result<Groundwork, PlanError> {
    check_input(lumen, robot, rig, settings)?;
    let c = lumen.centerline();
    let insertion = InsertionModel::new(robot, c);
    let scoring = settings.robust_scoring();
    let evaluator = |solver: SolverSettings, model: FieldModel, extra_gap: f64| Evaluator {
        extra_gap,
        ..settings.evaluator(robot, rig, lumen, scoring.as_ref(), solver, model)
    };
    let sampler = Evaluator {
        robust: scoring.as_ref(),
        ..settings.sampler(robot, rig, lumen)
    };
    let depths = insertion.depths(settings.start_depth, settings.sample_spacing);
    let poses: Vec<SamplePose> = depths.iter().map(|&d| insertion.pose(c, d)).collect();
    let n = poses.len();
    let em = &rig.electromagnet;
    let em_ok: Vec<bool> = poses
        .iter()
        .map(|p| {
            settings.strategy.uses_em()
                && em.max_field_mt > 0.0
                && centred_free_part(c, p, 1e-3).iter().all(|q| {
                    (nalgebra::Point3::new(q.x, q.y, 0.0) - em.center()).norm()
                        <= em.radius() - settings.em_margin
                })
        })
        .collect();
    let ideal: Vec<f64> = poses
        .iter()
        .map(|p| {
            centred_free_part(c, p, 0.5e-3)
                .iter()
                .map(|q| lumen.wall_distance(q))
                .fold(f64::INFINITY, f64::min)
        })
        .collect();

    // 1. Seeds at anchors.
    let mut anchors: Vec<usize> = (0..n).step_by(settings.anchor_every.max(1)).collect();
    if *anchors.last().unwrap() != n - 1 {
        anchors.push(n - 1);
    }
    let mut stage_times_s = Vec::new();
    let mut lap = Instant::now();
    let mut mark = |name: &'static str| {
        stage_times_s.push((name, lap.elapsed().as_secs_f64()));
        lap = Instant::now();
    };
    progress.stage("global search", anchors.len() as u64);
    let fine_ev = evaluator(settings.refine_solver, settings.refine_model, 0.0);
    // A short refinement of an anchor's best seeds around it in the exact field (the
    // sampling's cheap model ranks conditions, it does not place them): the seeds and the
    // refined ones that improved, and the best refined with its clearance.
    let refine_at = |a: usize, found: Vec<Condition>| {
        let lo = a.saturating_sub(settings.anchor_refine_half_window);
        let hi = (a + settings.anchor_refine_half_window).min(n - 1);
        let allowed = em_ok[lo..=hi].iter().all(|&x| x);
        let refined: Vec<_> = found
            .iter()
            .take(settings.anchor_refine_count)
            .map(|seed| {
                refine(
                    &fine_ev,
                    seed,
                    &poses[lo..=hi],
                    allowed,
                    &settings.anchor_refine,
                )
            })
            .collect();
        let best = refined
            .iter()
            .filter(|r| r.min_clearance > f64::NEG_INFINITY)
            .max_by(|a, b| a.min_clearance.total_cmp(&b.min_clearance))
            .map(|r| (r.condition.clone(), r.min_clearance));
        let mut out = found;
        out.extend(
            refined
                .into_iter()
                .filter(|r| r.min_clearance > r.seed_min_clearance)
                .map(|r| r.condition),
        );
        (out, best)
    };
    let seeds: Vec<_> = anchors
        .par_iter()
        .map(|&a| {
            let found = seeder.seeds(&sampler, settings.strategy, &poses[a], em_ok[a]);
            let found = found.into_iter().map(|c| c.condition).collect();
            let (out, best) = refine_at(a, found);
            progress.tick();
            (out, best.map(|(c, _)| (a, c)))
        })
        .collect();
    let (seeds, starts): (Vec<Vec<Condition>>, Vec<_>) = seeds.into_iter().unzip();
    mark("global search");

    // 2. Each depth's own optimum, followed from the anchors' best (the per-depth bound's
    // witnesses and extra starts for the steps' refinement).
    let starts: Vec<(usize, Condition)> = starts.into_iter().flatten().collect();
    let from = starts.first().map_or(n, |s| s.0);
    progress.stage("tracking", (n - from) as u64);
    let tracked = track(&fine_ev, &starts, &poses, &em_ok, &settings.bound, &|| {
        progress.tick()
    });
    mark("tracking");
    Ok(Groundwork {
        depths,
        poses,
        em_ok,
        ideal,
        anchors,
        seeds,
        tracked,
        stage_times_s,
    })
}
