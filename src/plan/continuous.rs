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
//! In plan.json each sample is a step (`insertion_mm` is `[d, d]`, one sample at its
//! depth) and a step's `transition` is the link to the next sample, made while the robot
//! advances (one leg to the next step's condition).

use rayon::prelude::*;

use super::bound::{depth_bounds, witnesses};
use super::condition::Condition;
use super::evaluate::{Evaluator, SampleState};
use super::insertion::{Lumen, SamplePose};
use super::planner::{Groundwork, Plan, PlanError, PlanSettings, PlannedStep, Progress};
use super::refine::{RefineSettings, refine};
use super::search::{Seeder, feasible};
use super::transition::{Leg, Transition, TransitionResult, TransitionSettings, Watch};
use crate::field::FieldModel;
use crate::rig::{Orientations, Rig};
use crate::rod::Robot;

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

/// One candidate at one depth: its condition and its clearance there alone (`None`:
/// unsound or outside the rig's limits).
#[derive(Debug, Clone)]
struct Node {
    condition: Condition,
    clearance: Option<f64>,
}

/// `from` moved towards `to` as far as the link limit allows over `advance` m of insertion
/// (all of the way when it is within it; `None` for magnets on other arms).
/// An arm whose magnet only takes listed orientations keeps its angle until the whole
/// move fits in one link: a condition between two never holds it at an unlisted one.
fn towards(
    rig: &Rig,
    from: &Condition,
    to: &Condition,
    advance: f64,
    settings: &ContinuousSettings,
    park_height: f64,
) -> Option<Condition> {
    let load = settings.link_load(from, to, advance)?;
    if load <= 1.0 {
        return Some(to.clone());
    }
    let mut c = between(from, to, 1.0 / load, park_height);
    for (m, start) in c.magnets.iter_mut().zip(&from.magnets) {
        if !matches!(rig.arms[m.arm].orientations_deg, Orientations::Continuous) {
            m.angle = start.angle;
        }
    }
    Some(c)
}

/// One anchor's optimum followed `reach` samples forward and back: at each depth refined
/// from the previous depth's condition and moved towards the result within the link
/// limit, so that consecutive conditions of a track always make a link within it.
fn track_from(
    ev: &Evaluator,
    work: &Groundwork,
    anchor: usize,
    settings: &ContinuousSettings,
    park_height: f64,
) -> Vec<(usize, Condition)> {
    let n = work.poses.len();
    let Some(start) = work.tracked[anchor].clone() else {
        return Vec::new();
    };
    let mut out = vec![(anchor, start.clone())];
    let forward: Vec<usize> = (anchor + 1..(anchor + settings.track_reach + 1).min(n)).collect();
    let back: Vec<usize> = (anchor.saturating_sub(settings.track_reach)..anchor)
        .rev()
        .collect();
    for run in [forward, back] {
        let (mut cond, mut at) = (start.clone(), anchor);
        for k in run {
            let r = refine(
                ev,
                &cond,
                &work.poses[k..=k],
                work.em_ok[k],
                &settings.track_refine,
            );
            let advance = (work.depths[k] - work.depths[at]).abs();
            if r.min_clearance > f64::NEG_INFINITY
                && let Some(c) =
                    towards(ev.rig, &cond, &r.condition, advance, settings, park_height)
            {
                cond = c;
            }
            out.push((k, cond.clone()));
            at = k;
        }
    }
    out
}

/// One anchor's optimum moved, depth by depth, towards each depth's own tracked optimum
/// within the link limit, `reach` samples forward and back: tracks that bridge from one
/// optimum to the next (no solve; [`pools`] scores them).
fn pursuit_from(
    rig: &Rig,
    work: &Groundwork,
    anchor: usize,
    reach: usize,
    settings: &ContinuousSettings,
    park_height: f64,
) -> Vec<(usize, Condition)> {
    let n = work.poses.len();
    let Some(start) = work.tracked[anchor].clone() else {
        return Vec::new();
    };
    let forward: Vec<usize> = (anchor + 1..(anchor + reach + 1).min(n)).collect();
    let back: Vec<usize> = (anchor.saturating_sub(reach)..anchor).rev().collect();
    let mut out = Vec::new();
    for run in [forward, back] {
        let (mut cond, mut at) = (start.clone(), anchor);
        for k in run {
            let advance = (work.depths[k] - work.depths[at]).abs();
            if let Some(c) = work.tracked[k]
                .as_ref()
                .and_then(|t| towards(rig, &cond, t, advance, settings, park_height))
            {
                cond = c;
            }
            out.push((k, cond.clone()));
            at = k;
        }
    }
    out
}

/// Each depth's pool, scored at that depth by `ev` from the centred shape: no sources at
/// all, the tracked optima of the depths around it and every anchor's track through it.
fn pools(
    ev: &Evaluator,
    work: &Groundwork,
    settings: &ContinuousSettings,
    park_height: f64,
) -> Vec<Vec<Node>> {
    let n = work.poses.len();
    let h = settings.pool_half_width;
    let tracks: Vec<Vec<(usize, Condition)>> = work
        .anchors
        .par_iter()
        .map(|&a| track_from(ev, work, a, settings, park_height))
        .collect();
    let mut conds: Vec<Vec<Condition>> = (0..n)
        .map(|k| {
            let mut v = vec![Condition::none()];
            v.extend(
                work.tracked[k.saturating_sub(h)..=(k + h).min(n - 1)]
                    .iter()
                    .flatten()
                    .cloned(),
            );
            v
        })
        .collect();
    let pursuits: Vec<Vec<(usize, Condition)>> = work
        .anchors
        .par_iter()
        .map(|&a| {
            pursuit_from(
                ev.rig,
                work,
                a,
                settings.pursuit_reach,
                settings,
                park_height,
            )
        })
        .collect();
    for (k, c) in tracks.into_iter().chain(pursuits).flatten() {
        conds[k].push(c);
    }
    conds
        .into_par_iter()
        .enumerate()
        .map(|(k, mut cs)| {
            let mut unique: Vec<Condition> = Vec::with_capacity(cs.len());
            for c in cs.drain(..) {
                if !unique.contains(&c) {
                    unique.push(c);
                }
            }
            unique
                .into_iter()
                .map(|condition| {
                    let clearance = score(ev, &condition, &work.poses[k], work.em_ok[k]);
                    Node {
                        condition,
                        clearance,
                    }
                })
                .collect()
        })
        .collect()
}

/// The clearance of `c` at `pose` alone, from the centred shape, where it is feasible.
fn score(ev: &Evaluator, c: &Condition, pose: &SamplePose, em_ok: bool) -> Option<f64> {
    let s = ev.sample(c, &ev.sources(c), pose, None);
    feasible(&s, c, em_ok).then_some(s.clearance)
}

/// A path's standing: infeasible samples, then the summed utility less
/// [`ContinuousSettings::broken_link_cost`] for each link over the limit or between
/// different arms. Larger is better.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Standing {
    broken: usize,
    utility: f64,
}

impl Standing {
    fn better_than(&self, other: &Standing) -> bool {
        self.broken < other.broken || (self.broken == other.broken && self.utility > other.utility)
    }
}

/// The Viterbi path over the pools: one node index per depth.
fn best_path(pools: &[Vec<Node>], depths: &[f64], settings: &ContinuousSettings) -> Vec<usize> {
    let node_standing = |node: &Node| match node.clearance {
        Some(c) => Standing {
            broken: 0,
            utility: settings.utility(c),
        },
        None => Standing {
            broken: 1,
            utility: 0.0,
        },
    };
    let mut value: Vec<Standing> = pools[0].iter().map(node_standing).collect();
    let mut back: Vec<Vec<usize>> = vec![vec![0; pools[0].len()]];
    for k in 1..pools.len() {
        let advance = depths[k] - depths[k - 1];
        let (row, from): (Vec<Standing>, Vec<usize>) = pools[k]
            .par_iter()
            .map(|node| {
                let own = node_standing(node);
                let mut best: Option<(Standing, usize)> = None;
                for (j, prev) in pools[k - 1].iter().enumerate() {
                    let load = settings.link_load(&prev.condition, &node.condition, advance);
                    let link_broken = load.is_none_or(|l| l > 1.0 + LOAD_TOLERANCE);
                    let cost = if link_broken {
                        settings.broken_link_cost
                    } else {
                        0.0
                    };
                    let s = Standing {
                        broken: value[j].broken + own.broken,
                        utility: value[j].utility + own.utility - cost,
                    };
                    if best.as_ref().is_none_or(|(b, _)| s.better_than(b)) {
                        best = Some((s, j));
                    }
                }
                best.expect("every pool holds no sources at all")
            })
            .unzip();
        value = row;
        back.push(from);
    }
    let mut i = (0..value.len())
        .reduce(|a, b| {
            if value[b].better_than(&value[a]) {
                b
            } else {
                a
            }
        })
        .expect("a pool");
    let mut path = vec![0; pools.len()];
    for k in (0..pools.len()).rev() {
        path[k] = i;
        i = back[k][i];
    }
    path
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

/// Coordinate passes: each depth's condition refined at that depth alone, the change taken
/// in full, half or a quarter, whichever first keeps both its links within the limit (or
/// no further over it than before) and holds the robot further out. Even depths first,
/// then odd ones, so that each half's changes are independent.
fn refine_path(
    ev: &Evaluator,
    work: &Groundwork,
    path: &mut [(Condition, Option<f64>)],
    settings: &ContinuousSettings,
    park_height: f64,
) {
    let n = path.len();
    let depths = &work.depths;
    for _ in 0..settings.passes {
        for parity in [0, 1] {
            let updates: Vec<(usize, Condition, f64)> = (parity..n)
                .step_by(2)
                .collect::<Vec<_>>()
                .into_par_iter()
                .filter_map(|k| {
                    let (cond, clear) = &path[k];
                    let r = refine(
                        ev,
                        cond,
                        &work.poses[k..=k],
                        work.em_ok[k],
                        &settings.refine,
                    );
                    let current = clear.unwrap_or(f64::NEG_INFINITY);
                    let keeps_links = |c: &Condition| {
                        let ok = |j: usize, a: &Condition, b: &Condition| {
                            let advance = (depths[j + 1] - depths[j]).abs();
                            let before = settings.link_load(&path[j].0, &path[j + 1].0, advance);
                            let after = settings.link_load(a, b, advance);
                            match (before, after) {
                                (_, None) => false,
                                (b, Some(a)) => a <= b.unwrap_or(1.0).max(1.0),
                            }
                        };
                        (k == 0 || ok(k - 1, &path[k - 1].0, c))
                            && (k + 1 == n || ok(k, c, &path[k + 1].0))
                    };
                    [1.0, 0.5, 0.25].into_iter().find_map(|t| {
                        let c = between(cond, &r.condition, t, park_height);
                        if !keeps_links(&c) {
                            return None;
                        }
                        let s = score(ev, &c, &work.poses[k], work.em_ok[k])?;
                        (s > current).then_some((k, c, s))
                    })
                })
                .collect();
            for (k, c, s) in updates {
                path[k] = (c, Some(s));
            }
        }
    }
}

/// The largest movement of a point of the robot from `a` to `b` beyond the insertion's
/// `advance` (m): nodes compared from the tip back (the tip is the same material point at
/// every depth), so what inserting alone moves is not a jump.
fn advance_jump(a: &SampleState, b: &SampleState, advance: f64) -> f64 {
    let most =
        a.eq.centerline
            .iter()
            .rev()
            .zip(b.eq.centerline.iter().rev())
            .map(|(p, q)| (p - q).norm())
            .fold(0.0, f64::max);
    (most - advance.abs()).max(0.0)
}

/// The link from `start` (the equilibrium under `from` at `a`) to `to` at `b`: the robot
/// advances from `a` to `b` while every axis moves linearly from `from` to `to`, in
/// increments of at most [`ContinuousSettings::link_increment`] of insertion and one move
/// increment of `ts`, each equilibrium continued from the one before.
#[allow(clippy::too_many_arguments)]
pub fn simulate_link(
    ev: &Evaluator,
    from: &Condition,
    to: &Condition,
    a: &SamplePose,
    b: &SamplePose,
    start: &SampleState,
    ts: &TransitionSettings,
    settings: &ContinuousSettings,
) -> TransitionResult {
    let advance = b.insertion - a.insertion;
    // A link over the limit is a fast move: lifted over the robot, as the step plans'
    // moves that would pass through it are.
    let over = settings
        .link_load(from, to, advance)
        .is_none_or(|l| l > 1.0 + LOAD_TOLERANCE);
    let ts = &TransitionSettings {
        lift: if over { ts.lift_height } else { 0.0 },
        ..*ts
    };
    let tr = Transition::new(from, to, ts.park_height).lifted(ts.lift);
    let m = tr.movers();
    let by_insertion = (advance.abs() / settings.link_increment).ceil();
    // Half the moves' increments: the magnets and the insertion move together.
    let subs = (by_insertion.max(2.0 * link_move_increments(from, to, ts)) as usize).max(1);
    let mut prev = start.clone();
    let mut watch = Watch::new(start);
    let (mut jump, mut lumen) = (0.0f64, start.lumen_margin);
    let mut t_prev = 0.0;
    for i in 1..=subs {
        let t = i as f64 / subs as f64;
        let (pose, cond) = if i == subs {
            (*b, to.clone())
        } else {
            (ev.pose(a.insertion + advance * t), tr.at(&vec![t; m]))
        };
        lumen = lumen.min(tr.swept_lumen_margin(ev, &vec![t_prev; m], &vec![t; m]));
        let s = ev.sample(&cond, &ev.sources(&cond), &pose, Some(&prev.eq));
        jump = jump.max(advance_jump(&prev, &s, advance / subs as f64));
        watch.see(&s);
        prev = s;
        t_prev = t;
    }
    TransitionResult {
        min_clearance: watch.min_clearance,
        max_jump: jump,
        max_wall_force: watch.max_wall_force,
        increments: subs,
        legs: vec![Leg {
            to: to.clone(),
            order: None,
            lift: ts.lift,
        }],
        end: prev,
        sound: watch.sound,
        off_route: watch.off_route,
        gap_margin: watch.gap_margin,
        lumen_margin: lumen,
    }
}

/// Increments of `ts` the move from `from` to `to` needs: for magnets on other arms, each
/// parked or fetched from its park at the moves' pace.
fn link_move_increments(from: &Condition, to: &Condition, ts: &TransitionSettings) -> f64 {
    let arms = |c: &Condition| c.magnets.iter().map(|m| m.arm).collect::<Vec<_>>();
    let n = if arms(from) == arms(to) {
        change_in_increments(from, to, ts)
    } else {
        let em = (to.em - from.em).norm() / ts.max_em_change;
        (2.0 * ts.park_height / ts.max_move).max(em)
    };
    n.ceil()
}

/// The path `conds` (one per pose) made as the rig makes it: the first sample from the
/// centred shape, then every link in order ([`simulate_link`]). The samples and the links
/// (one fewer).
pub fn follow_path(
    ev: &Evaluator,
    conds: &[Condition],
    poses: &[SamplePose],
    ts: &TransitionSettings,
    settings: &ContinuousSettings,
    tick: &dyn Fn(),
) -> (Vec<SampleState>, Vec<TransitionResult>) {
    let first = ev.run_in_lumen(&conds[0], &poses[..1], None).remove(0);
    let mut samples = vec![first];
    let mut links = Vec::with_capacity(conds.len().saturating_sub(1));
    for k in 1..conds.len() {
        let start = samples.last().expect("a sample");
        let link = simulate_link(
            ev,
            &conds[k - 1],
            &conds[k],
            &poses[k - 1],
            &poses[k],
            start,
            ts,
            settings,
        );
        samples.push(link.end.clone());
        links.push(link);
        tick();
    }
    (samples, links)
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
    let mut stage_times_s = work.stage_times_s.clone();
    let mut lap = std::time::Instant::now();
    let mut mark = |name: &'static str| {
        stage_times_s.push((name, lap.elapsed().as_secs_f64()));
        lap = std::time::Instant::now();
    };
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
    let park = settings.transition.park_height;
    let pools = pools(&fine_ev, &work, continuous, park);
    if let Some(k) = (0..n).find(|&k| pools[k].iter().all(|p| p.clearance.is_none())) {
        return Err(PlanError::NoUsableCondition {
            strategy: settings.strategy.to_string(),
            insertion_mm: work.depths[k] * 1e3,
        });
    }
    let chosen = best_path(&pools, &work.depths, continuous);
    let mut path: Vec<(Condition, Option<f64>)> = chosen
        .iter()
        .zip(&pools)
        .map(|(&i, pool)| (pool[i].condition.clone(), pool[i].clearance))
        .collect();
    mark("path");
    progress.stage("path refinement", continuous.passes as u64);
    refine_path(&fine_ev, &work, &mut path, continuous, park);
    mark("path refinement");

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
    let conds: Vec<Condition> = path.iter().map(|(c, _)| c.clone()).collect();
    progress.stage("continuous run", n as u64);
    let (samples, links) = follow_path(
        &fin,
        &conds,
        &work.poses,
        &settings.transition,
        continuous,
        &|| progress.tick(),
    );
    mark("continuous run");
    progress.stage("depth bound", n as u64);
    let found = witnesses(&fin, &work.tracked, &work.poses, &work.em_ok, &|| {
        progress.tick()
    });
    let reached: Vec<Option<f64>> = samples.iter().map(|s| Some(s.clearance)).collect();
    let bound = depth_bounds(found, &reached);
    mark("depth bound");
    let mut links = links.into_iter();
    let steps = samples
        .into_iter()
        .zip(path)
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
        .collect();
    Ok(Plan {
        strategy: settings.strategy,
        steps,
        depths: work.depths,
        planning_time_s: t0.elapsed().as_secs_f64(),
        stage_times_s,
    })
}
