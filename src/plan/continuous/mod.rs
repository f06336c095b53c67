//! Continuous plans (`magplan plan --continuous`, SPEC §7): a magnetic condition per
//! sample instead of held steps, for rigs that move the magnets while the robot advances.
//!
//! The planner's groundwork (the global search at anchors and each depth's own optimum
//! followed along the insertion, [`super::bound::track`]) gives every depth a pool of
//! candidates: no sources at all, the tracked optima of the depths around it, and tracks
//! through it that keep every link within the limit: each anchor's optimum followed
//! forward and back, refined at each depth and moved towards the result only as far as
//! the limit allows, and moved towards each depth's own optimum the same way (bridges
//! between optima). Each candidate is scored at its depth alone (the refinement's rod and
//! field, from the centred shape). A dynamic programme (Viterbi) then picks one candidate
//! per depth: fewest infeasible samples first, then the largest summed clearance
//! (clearance under [`ContinuousSettings::floor`] counts
//! [`ContinuousSettings::floor_weight`] times more) less
//! [`ContinuousSettings::broken_link_cost`] for each link over the rig's move increments
//! per millimetre of insertion ([`ContinuousSettings::link_limit`]) or between different
//! arms. Coordinate passes then refine each depth's condition alone, keeping its links
//! within the limit. A link that stays over it is made as a fast move lifted over the
//! robot (as the step plans' moves that would pass through it are), and says so in its
//! leg's lift.
//!
//! What the plan reports is then simulated as the rig does it ([`follow_path`]): from the
//! first sample (solved from the centred shape), each link from one sample to the next
//! moves every axis linearly with the insertion, in increments of at most
//! [`ContinuousSettings::link_increment`] of insertion (and of the moves' increments of
//! magnet travel, turn and field), each equilibrium warm-started from the one before
//! (continuation) in the exact field with the walls pushing back. A sample is the
//! equilibrium the link reaches at its depth, never a fresh solve; a link's jump is the
//! largest movement of a point of the robot between increments beyond the insertion's
//! own advance.
//!
//! A pool's score is taken from the centred shape, but the rig reaches each sample from
//! the one before, sometimes on another branch, nearer a wall; and a link may snap
//! through. So the path is chosen, refined and followed up to
//! [`ContinuousSettings::follow_rounds`] more times, each link the runs so far made
//! costing the Viterbi pass what its sample fell short of its score, and
//! [`ContinuousSettings::snap_cost`] if it snapped through; the run of best standing
//! (summed utility of the samples reached, less the snaps' cost) is the plan.
//!
//! In plan.json each sample is a step (`insertion_mm` is `[d, d]`, one sample at its
//! depth) and a step's `transition` is the link to the next sample, made while the robot
//! advances (one leg to the next step's condition).

mod held;
mod link;
mod path;
mod pools;

pub use link::{advancing_link, follow_path, simulate_link};

use super::bound::{DepthBound, depth_bounds, witnesses};
use super::condition::Condition;
use super::evaluate::{Evaluator, SampleState};
use super::insertion::Lumen;
use super::planner::{
    Groundwork, Plan, PlanError, PlanSettings, PlannedStep, Progress, StageClock,
};
use super::refine::RefineSettings;
use super::search::Seeder;
use super::transition::{Transition, TransitionResult, TransitionSettings};
use crate::field::FieldModel;
use crate::rig::Rig;
use crate::rod::Robot;
use held::Holding;
use link::{Followed, follow_path_again};
use path::{LinkPenalties, best_path, refine_path};
use pools::{Node, pools as depth_pools};

/// A link's load ([`ContinuousSettings::link_load`]) over 1 by less than this is within
/// the limit (rounding in the conditions moved to it exactly).
const LOAD_TOLERANCE: f64 = 1e-9;

/// Settings of a continuous plan (SI: m, rad, T).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContinuousSettings {
    /// Each depth's pool holds the tracked optima of this many depths either side.
    pub pool_half_width: usize,
    /// Most magnet travel, turn and field change between consecutive samples, per metre of
    /// insertion between them: default one move increment of
    /// [`TransitionSettings::default`] per millimetre (2 mm, 10°, 1 mT per mm), the
    /// pace at which the step plans' moves are followed without a jump.
    pub link_limit: TransitionSettings,
    /// Clearance under which a sample counts more in the path's score, m.
    pub floor: f64,
    /// How many times more clearance under the floor counts.
    pub floor_weight: f64,
    /// Each anchor's optimum is followed this many samples forward and back along the
    /// insertion, each depth refined from the one before and the change held within the
    /// link limit: tracks the path can run along.
    pub track_reach: usize,
    /// The refinement at each depth of those tracks.
    pub track_refine: RefineSettings,
    /// Each anchor's optimum is also moved this many samples forward and back towards
    /// each depth's own optimum within the link limit (no refinement): bridges between
    /// optima.
    pub pursuit_reach: usize,
    /// What a link over the limit (or between different arms) costs the path, m of
    /// summed utility.
    pub broken_link_cost: f64,
    /// Coordinate passes of refinement over the whole path.
    pub passes: usize,
    /// The one-depth refinement of each pass.
    pub refine: RefineSettings,
    /// Largest insertion advance between the simulated increments of a link, m.
    pub link_increment: f64,
    /// Rounds of learning from the rig's run: after the path is followed as the rig
    /// makes it, each link whose sample the run reaches further in than the pool scored
    /// it (the robot was on another branch), or that snaps through, costs the Viterbi
    /// pass that shortfall of utility (and [`ContinuousSettings::snap_cost`]) from then
    /// on, and the path is chosen, refined and followed again; the best run is kept.
    pub follow_rounds: usize,
    /// What a link that snaps through costs a run's standing and, learnt, the Viterbi
    /// pass, m of summed utility.
    pub snap_cost: f64,
}

impl Default for ContinuousSettings {
    fn default() -> Self {
        let t = TransitionSettings::default();
        // Per metre of insertion: one increment per millimetre.
        let per_mm = 1e3;
        Self {
            pool_half_width: 4,
            link_limit: TransitionSettings {
                max_move: t.max_move * per_mm,
                max_turn: t.max_turn * per_mm,
                max_em_change: t.max_em_change * per_mm,
                ..t
            },
            track_reach: 12,
            track_refine: RefineSettings {
                max_iterations: 1,
                ..RefineSettings::default()
            },
            pursuit_reach: 12,
            broken_link_cost: 8e-3,
            floor: 1e-3,
            floor_weight: 10.0,
            passes: 1,
            refine: RefineSettings {
                max_iterations: 2,
                ..RefineSettings::default()
            },
            link_increment: 0.125e-3,
            follow_rounds: 3,
            snap_cost: 8e-3,
        }
    }
}

impl ContinuousSettings {
    /// How much of the allowed change the link from `a` to `b` over `advance` m of
    /// insertion uses (≤ 1: within the limit); `None` when the two hold magnets on
    /// different arms (a magnet would have to be parked or fetched).
    pub fn link_load(&self, a: &Condition, b: &Condition, advance: f64) -> Option<f64> {
        let arms = |c: &Condition| c.magnets.iter().map(|m| m.arm).collect::<Vec<_>>();
        if arms(a) != arms(b) {
            return None;
        }
        let l = &self.link_limit;
        let increments = change_in_increments(a, b, l);
        Some(increments / advance.max(f64::MIN_POSITIVE))
    }

    /// A path's score of one sample's clearance `c` (m).
    fn utility(&self, c: f64) -> f64 {
        c - self.floor_weight * (self.floor - c).max(0.0)
    }
}

/// The change from `a` to `b` (magnets on the same arms) in increments of `s`: the
/// largest of each magnet's path (travel, and up and down by `s.lift`) over `max_move`,
/// its turn over `max_turn` and the field's change over `max_em_change`.
fn change_in_increments(a: &Condition, b: &Condition, s: &TransitionSettings) -> f64 {
    let mut n = (b.em - a.em).norm() / s.max_em_change;
    for (p, q) in a.magnets.iter().zip(&b.magnets) {
        let turn = (q.angle - p.angle + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        let path = (q.center - p.center).norm() + 2.0 * s.lift;
        n = n.max(path / s.max_move).max(turn.abs() / s.max_turn);
    }
    n
}

/// The condition a fraction `t` of the way from `a` to `b`, every axis linear (as the rig
/// moves between program rows).
fn between(a: &Condition, b: &Condition, t: f64, park_height: f64) -> Condition {
    if t >= 1.0 {
        return b.clone();
    }
    let tr = Transition::new(a, b, park_height);
    tr.at(&vec![t; tr.movers()])
}

/// A followed sample reached less than this (m of utility) below its pool score is as
/// scored: no penalty is learnt from it.
const SHORTFALL_TOLERANCE: f64 = 0.05e-3;

/// One path chosen, refined and followed as the rig makes it.
struct Run {
    /// Each depth's condition and its score at that depth alone.
    path: Vec<(Condition, Option<f64>)>,
    /// The samples the run reaches.
    samples: Vec<SampleState>,
    /// The links between them.
    links: Vec<TransitionResult>,
    /// The run's summed utility of its samples less [`ContinuousSettings::snap_cost`]
    /// for each link that snaps through. Larger is better.
    standing: f64,
}

/// The evaluators of [`choose_and_follow`]: the refinement's and the reported run's.
struct RunEvaluators<'a> {
    fine: &'a Evaluator<'a>,
    fin: &'a Evaluator<'a>,
}

/// The path through `pools` chosen and refined, then followed as the rig makes it; then
/// [`ContinuousSettings::follow_rounds`] more rounds, each with the links of the runs
/// before costing their shortfall and snap-throughs; the run of best standing.
fn choose_and_follow(
    evs: &RunEvaluators,
    work: &Groundwork,
    pools: &[Vec<Node>],
    settings: &PlanSettings,
    continuous: &ContinuousSettings,
    progress: &dyn Progress,
) -> Run {
    let n = work.poses.len();
    let ts = &settings.transition;
    let mut penalties = LinkPenalties::new();
    let mut runs: Vec<Run> = Vec::new();
    for round in 0..=continuous.follow_rounds {
        let chosen = best_path(pools, &work.depths, continuous, &penalties);
        let mut path: Vec<(Condition, Option<f64>)> = chosen
            .iter()
            .zip(pools)
            .map(|(&i, pool)| (pool[i].condition.clone(), pool[i].clearance))
            .collect();
        progress.stage("path refinement", continuous.passes as u64);
        refine_path(evs.fine, work, &mut path, continuous, ts.park_height);
        let conds: Vec<Condition> = path.iter().map(|(c, _)| c.clone()).collect();
        progress.stage(&format!("continuous run {}", round + 1), n as u64);
        let earlier: Vec<Followed> = runs.iter().map(Run::followed).collect();
        let (samples, links) = follow_path_again(
            evs.fin,
            &conds,
            &work.poses,
            ts,
            continuous,
            &earlier,
            &|| progress.tick(),
        );
        let snaps = |k: usize| links[k - 1].max_jump > ts.max_jump;
        let mut learnt = false;
        for k in 1..n {
            let shortfall = path[k].1.map_or(0.0, |s| {
                continuous.utility(s) - continuous.utility(samples[k].clearance)
            });
            let cost = if shortfall > SHORTFALL_TOLERANCE {
                shortfall
            } else {
                0.0
            } + if snaps(k) { continuous.snap_cost } else { 0.0 };
            let e = penalties
                .entry((k, chosen[k - 1], chosen[k]))
                .or_insert(0.0);
            if cost > *e {
                *e = cost;
                learnt = true;
            }
        }
        let standing = samples
            .iter()
            .map(|s| continuous.utility(s.clearance))
            .sum::<f64>()
            - continuous.snap_cost * (1..n).filter(|&k| snaps(k)).count() as f64;
        let run = Run {
            path,
            samples,
            links,
            standing,
        };
        runs.push(run);
        if !learnt {
            break;
        }
    }
    // The first of the runs of best standing.
    let mut best = runs.remove(0);
    for run in runs {
        if run.standing > best.standing {
            best = run;
        }
    }
    best
}

impl Run {
    /// The run as [`follow_path_again`] takes it.
    fn followed(&self) -> Followed<'_> {
        Followed {
            conds: self.path.iter().map(|(c, _)| c).collect(),
            samples: &self.samples,
            links: &self.links,
        }
    }

    /// The run with the links it cannot make cleanly while advancing made with the
    /// insertion held where that ranks better ([`Holding::hold_links`]).
    fn held(self, holding: &Holding, progress: &dyn Progress) -> Run {
        let mut conds: Vec<Condition> = self.path.iter().map(|(c, _)| c.clone()).collect();
        let (samples, links) = holding.hold_links(&mut conds, self.samples, self.links, progress);
        // A sample whose condition a moved switch replaced has no pool score.
        let path = self
            .path
            .into_iter()
            .zip(conds)
            .map(|((c, score), d)| if c == d { (c, score) } else { (d, None) })
            .collect();
        Run {
            path,
            samples,
            links,
            ..self
        }
    }

    /// The run as the plan's steps: a step per sample, its `bound`, and the link to the
    /// next sample as its transition.
    fn into_steps(self, bound: Vec<Option<DepthBound>>, work: &Groundwork) -> Vec<PlannedStep> {
        let mut links = self.links.into_iter();
        self.samples
            .into_iter()
            .zip(self.path)
            .zip(bound)
            .enumerate()
            .map(|(k, ((sample, (condition, scored)), bound))| PlannedStep {
                range: (k, k),
                min_clearance: sample.clearance,
                samples: vec![sample],
                ideal_min_clearance: work.ideal[k],
                coarse_score: scored.unwrap_or(f64::NEG_INFINITY),
                refined_score: scored,
                em_allowed: work.em_ok[k],
                transition: links.next(),
                bound: vec![bound],
                condition,
            })
            .collect()
    }
}

/// Each depth's pool ([`depth_pools`]), or the first depth where no candidate is usable.
fn usable_pools(
    ev: &Evaluator,
    work: &Groundwork,
    settings: &PlanSettings,
    continuous: &ContinuousSettings,
) -> Result<Vec<Vec<Node>>, PlanError> {
    let pools = depth_pools(ev, work, continuous, settings.transition.park_height);
    match pools
        .iter()
        .position(|pool| pool.iter().all(|p| p.clearance.is_none()))
    {
        Some(k) => Err(PlanError::NoUsableCondition {
            strategy: settings.strategy.to_string(),
            insertion_mm: work.depths[k] * 1e3,
        }),
        None => Ok(pools),
    }
}

/// Plans the insertion with a condition per sample (see the module's documentation), on
/// the planner's groundwork seeded by `seeder`.
pub fn plan_continuous(
    lumen: &dyn Lumen,
    robot: &Robot,
    rig: &Rig,
    settings: &PlanSettings,
    continuous: &ContinuousSettings,
    seeder: &dyn Seeder,
    progress: &dyn Progress,
) -> Result<Plan, PlanError> {
    let t0 = std::time::Instant::now();
    let work = super::planner::groundwork(lumen, robot, rig, settings, seeder, progress)?;
    let mut clock = StageClock::continuing(work.stage_times_s.clone());
    let scoring = settings.robust_scoring();
    let fine_ev = settings.evaluator(
        robot,
        rig,
        lumen,
        scoring.as_ref(),
        settings.refine_solver,
        settings.refine_model,
    );
    let n = work.poses.len();
    progress.stage("depth pools", n as u64);
    let pools = usable_pools(&fine_ev, &work, settings, continuous)?;
    clock.mark("depth pools");
    // What the plan reports: the rig's run, nominal, exact field, walls pushing back.
    let fin = Evaluator {
        walls: true,
        ..settings.evaluator(
            robot,
            rig,
            lumen,
            None,
            settings.final_solver,
            FieldModel::Exact,
        )
    };
    let evs = RunEvaluators {
        fine: &fine_ev,
        fin: &fin,
    };
    let run = choose_and_follow(&evs, &work, &pools, settings, continuous, progress);
    clock.mark("path rounds");
    // The links the rig cannot make cleanly while advancing, made with the insertion held.
    let mover = settings.mover(robot, rig, lumen);
    let holding = Holding {
        fin: &fin,
        mover: &mover,
        settings,
        continuous,
        poses: &work.poses,
        em_ok: &work.em_ok,
        pools: &pools,
    };
    progress.stage("held links", n.saturating_sub(1) as u64);
    let run = run.held(&holding, progress);
    clock.mark("held links");
    progress.stage("depth bound", n as u64);
    let found = witnesses(&fin, &work.tracked, &work.poses, &work.em_ok, &|| {
        progress.tick()
    });
    let reached: Vec<Option<f64>> = run.samples.iter().map(|s| Some(s.clearance)).collect();
    let bound = depth_bounds(found, &reached);
    clock.mark("depth bound");
    let steps = run.into_steps(bound, &work);
    Ok(Plan {
        strategy: settings.strategy,
        steps,
        depths: work.depths,
        planning_time_s: t0.elapsed().as_secs_f64(),
        stage_times_s: clock.into_times(),
    })
}
