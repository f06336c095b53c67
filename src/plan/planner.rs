//! The whole planner: samples along the insertion, seeds at anchors, step segmentation,
//! per-step refinement, then one sequential pass that follows the robot's real branch
//! through every step and transition and gives the numbers reported.
//!
//! Fidelity is staged: the global search and the segmentation use a coarse rod (2 mm
//! elements) in the dipole field of the magnets (ten times cheaper than the exact
//! cylinder), refinement a 1 mm rod in the exact field (with the dipole the refined
//! conditions lost up to several mm of clearance when re-solved exactly), and the final
//! pass the rod and exact field the plan is checked against (the defaults).

use std::time::Instant;

use rayon::prelude::*;

use super::bound::{BoundSettings, depth_bounds, with_witness};
use super::condition::{Condition, Strategy};
use super::evaluate::{Evaluator, SampleState};
use super::insertion::{InsertionModel, Lumen, SamplePose, centred_free_part};
use super::refine::{RefineSettings, refine};
use super::search::{GridSeedSettings, GridSeeder, Seeder, feasible};
use super::segment::{Interval, SegmentError, SegmentSettings, StepScores, segment};
use super::transition::{TransitionResult, TransitionSettings, simulate};
use crate::field::FieldModel;
use crate::rig::Rig;
use crate::rod::{Discretisation, Robot, SolverSettings};

/// Settings of [`plan`] (lengths in m).
#[derive(Debug, Clone, PartialEq)]
pub struct PlanSettings {
    /// Which sources to use.
    pub strategy: Strategy,
    /// At most this many steps.
    pub max_steps: usize,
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
    /// The global search grid.
    pub seeds: GridSeedSettings,
    /// Rod solver for the search and segmentation.
    pub coarse_solver: SolverSettings,
    /// Field model for the search and segmentation.
    pub coarse_model: FieldModel,
    /// Rod solver for refinement.
    pub refine_solver: SolverSettings,
    /// Field model for refinement.
    pub refine_model: FieldModel,
    /// Rod solver of the final pass (what plan.json reports).
    pub final_solver: SolverSettings,
    /// Refinement.
    pub refine: RefineSettings,
    /// The short refinement of each anchor's best seed.
    pub anchor_refine: RefineSettings,
    /// Samples either side of an anchor in that refinement.
    pub anchor_refine_half_window: usize,
    /// Transitions.
    pub transition: TransitionSettings,
    /// The per-depth bound ([`super::bound`]).
    pub bound: BoundSettings,
    /// Gap kept beyond the rig's minimum during search and refinement, m.
    pub search_extra_gap: f64,
    /// Margin inside the electromagnet sphere required of the centred free part before
    /// the electromagnet is considered for a step, m.
    pub em_margin: f64,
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
            max_steps: 20,
            start_depth: 2e-3,
            sample_spacing: 1e-3,
            breakpoint_every: 2,
            anchor_every: 4,
            window: 12,
            seeds: GridSeedSettings::default(),
            coarse_solver: SolverSettings {
                continuation: false,
                max_iterations: 40,
                ..solver(2e-3, 1e-7)
            },
            coarse_model: FieldModel::Dipole,
            refine_solver: SolverSettings {
                max_iterations: 60,
                ..solver(1e-3, 1e-8)
            },
            refine_model: FieldModel::Exact,
            // No load-stepping restart from the straight rod: that would leave the robot's
            // branch; a warm start that fails to converge is reported as such.
            final_solver: SolverSettings {
                continuation: false,
                max_iterations: 40,
                ..SolverSettings::default()
            },
            refine: RefineSettings::default(),
            anchor_refine: RefineSettings {
                max_iterations: 3,
                ..RefineSettings::default()
            },
            anchor_refine_half_window: 3,
            transition: TransitionSettings::default(),
            bound: BoundSettings::default(),
            em_margin: 1e-3,
            search_extra_gap: 6e-3,
        }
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
    /// The segmentation's (coarse) score and the refined one, m.
    pub coarse_score: f64,
    /// Refined score (before the final pass), m.
    pub refined_score: f64,
    /// Whether the electromagnet was allowed.
    pub em_allowed: bool,
    /// The move to the next step (none after the last).
    pub transition: Option<TransitionResult>,
    /// Per sample: the best clearance any condition found reaches at that depth alone
    /// ([`super::bound`]), m.
    pub bound: Vec<Option<f64>>,
}

impl PlannedStep {
    /// The smallest per-depth bound over the step's samples, m: what the step could at best
    /// have had, had every depth its own condition.
    pub fn bound_min_clearance(&self) -> Option<f64> {
        self.bound.iter().flatten().copied().reduce(f64::min)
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
        let r = settings.seeds.radii.iter().copied().fold(0.0, f64::max);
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

/// Plans the insertion through `lumen`, seeding with the coarse grid search.
pub fn plan(
    lumen: &dyn Lumen,
    robot: &Robot,
    rig: &Rig,
    settings: &PlanSettings,
    progress: &dyn Progress,
) -> Result<Plan, PlanError> {
    let seeder = GridSeeder {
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
    let t0 = Instant::now();
    check_input(lumen, robot, rig, settings)?;
    let c = lumen.centerline();
    let insertion = InsertionModel::new(robot, c);
    let evaluator = |solver: SolverSettings, model: FieldModel, extra_gap: f64| Evaluator {
        robot,
        rig,
        lumen,
        insertion,
        solver,
        model,
        extra_gap,
    };
    let coarse = evaluator(
        settings.coarse_solver,
        settings.coarse_model,
        settings.search_extra_gap,
    );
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
    let search_refine_ev = evaluator(
        settings.refine_solver,
        settings.refine_model,
        settings.search_extra_gap,
    );
    let seeds: Vec<Vec<Condition>> = anchors
        .par_iter()
        .map(|&a| {
            let s = seeder.seeds(&coarse, settings.strategy, &poses[a], em_ok[a]);
            let mut out: Vec<Condition> = s.into_iter().map(|c| c.condition).collect();
            // A short refinement of the best seed around its anchor, so the segmentation
            // sees what a step there can reach, not only the grid's best.
            if let Some(best) = out.first() {
                let lo = a.saturating_sub(settings.anchor_refine_half_window);
                let hi = (a + settings.anchor_refine_half_window).min(n - 1);
                let allowed = em_ok[lo..=hi].iter().all(|&x| x);
                let r = refine(
                    &search_refine_ev,
                    best,
                    &poses[lo..=hi],
                    allowed,
                    &settings.anchor_refine,
                );
                if r.min_clearance > r.seed_min_clearance {
                    out.push(r.condition);
                }
            }
            progress.tick();
            out
        })
        .collect();

    // 2. Each seed over a window of samples (continuation along the insertion).
    let mut jobs: Vec<(usize, Condition)> = anchors
        .iter()
        .zip(seeds)
        .flat_map(|(&a, cs)| cs.into_iter().map(move |c| (a, c)))
        .collect();
    // No sources at all, over the whole insertion: every stretch has a fallback.
    jobs.push((usize::MAX, Condition::none()));
    mark("global search");
    progress.stage("segmentation", jobs.len() as u64);
    let w = settings.window;
    let rows: Vec<Vec<f64>> = jobs
        .par_iter()
        .map(|(a, cond)| {
            let (lo, hi) = if *a == usize::MAX {
                (0, n - 1)
            } else {
                (a.saturating_sub(w), (a + w).min(n - 1))
            };
            let states = coarse.run(cond, &poses[lo..=hi], None);
            let mut row = vec![f64::NEG_INFINITY; n];
            for (k, s) in states.iter().enumerate() {
                if feasible(s, cond, em_ok[lo + k]) {
                    row[lo + k] = s.clearance;
                }
            }
            progress.tick();
            row
        })
        .collect();
    let pool: Vec<Condition> = jobs.into_iter().map(|(_, c)| c).collect();

    // 3. Segmentation over breakpoints.
    let mut breakpoints: Vec<usize> = (0..n).step_by(settings.breakpoint_every.max(1)).collect();
    if *breakpoints.last().unwrap() != n - 1 {
        breakpoints.push(n - 1);
    }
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
    let scores = PoolScores {
        breakpoints: breakpoints.clone(),
        best,
        pool,
    };
    let seg = segment(
        &scores,
        &breakpoints,
        &SegmentSettings {
            max_steps: settings.max_steps,
            ..SegmentSettings::default()
        },
    )?;

    mark("segmentation");
    // 4. Refine each step.
    progress.stage("refinement", seg.steps.len() as u64);
    let fine_ev = evaluator(
        settings.refine_solver,
        settings.refine_model,
        settings.search_extra_gap,
    );
    let refined: Vec<(Condition, f64, f64, bool)> = seg
        .steps
        .par_iter()
        .map(|iv| {
            let (score, ci) = scores.get(*iv).expect("chosen steps have scores");
            let seed = &scores.pool[ci];
            let allowed = em_ok[iv.start..=iv.end].iter().all(|&x| x);
            let r = refine(
                &fine_ev,
                seed,
                &poses[iv.start..=iv.end],
                allowed,
                &settings.refine,
            );
            progress.tick();
            (r.condition, score, r.min_clearance, allowed)
        })
        .collect();

    mark("refinement");
    // 5. The final pass: the robot's real branch through every step and transition.
    progress.stage("final pass", seg.steps.len() as u64);
    let fin = evaluator(settings.final_solver, FieldModel::Exact, 0.0);
    let mut steps: Vec<PlannedStep> = Vec::with_capacity(seg.steps.len());
    for (iv, (cond, coarse_score, refined_score, allowed)) in seg.steps.iter().zip(refined) {
        let range = &poses[iv.start..=iv.end];
        let samples = match steps.last_mut() {
            None => fin.run_in_lumen(&cond, range, None),
            Some(prev) => {
                // The magnets move at the previous step's last depth (simulated at the
                // search's fidelity, for speed); this step goes on from wherever the robot ends up.
                let start = prev.samples.last().expect("a step has samples");
                let tr = simulate(
                    &coarse,
                    &prev.condition,
                    &cond,
                    &range[0],
                    start,
                    &settings.transition,
                );
                let v = fin.run_in_lumen(&cond, range, Some(&tr.end.eq));
                prev.transition = Some(tr);
                v
            }
        };
        let min_clearance = samples
            .iter()
            .map(|s| s.clearance)
            .fold(f64::INFINITY, f64::min);
        steps.push(PlannedStep {
            range: (iv.start, iv.end),
            condition: cond,
            samples,
            min_clearance,
            ideal_min_clearance: ideal[iv.start..=iv.end]
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min),
            coarse_score,
            refined_score,
            em_allowed: allowed,
            transition: None,
            bound: Vec::new(),
        });
        progress.tick();
    }
    mark("final pass");
    // 6. The per-depth bound, with the plan's own sample as a witness.
    progress.stage("depth bound", n as u64);
    // The rig's own gap, not the search's extra: the bound is what the rig allows.
    let bound_ev = evaluator(settings.refine_solver, settings.refine_model, 0.0);
    let bound = depth_bounds(
        &bound_ev,
        &scores.pool,
        &rows,
        &poses,
        &em_ok,
        &settings.bound,
        &|| progress.tick(),
    );
    for step in &mut steps {
        step.bound = step
            .samples
            .iter()
            .enumerate()
            .map(|(j, s)| {
                let reached = s.is_sound().then_some(s.clearance);
                with_witness(bound[step.range.0 + j], reached)
            })
            .collect();
    }
    mark("depth bound");
    Ok(Plan {
        strategy: settings.strategy,
        steps,
        depths,
        planning_time_s: t0.elapsed().as_secs_f64(),
        stage_times_s,
    })
}
