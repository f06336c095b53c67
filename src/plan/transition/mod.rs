//! Transitions: the magnets move from one step's condition to the next at a fixed insertion
//! depth. The move is simulated in small increments, each equilibrium warm-started from the
//! last (continuation), so a snap-through shows as a jump of the robot between increments.
//! Jumps over the limit are bisected; if one stays, the sources are moved one at a time
//! (magnets in arm order, then the electromagnet; and the reverse) and the order with the
//! smallest jump is kept. A move that still jumps or leaves the route can be split
//! ([`split_move`]): it goes through a waypoint, a condition known to hold the robot well at
//! this depth, when that is better.

mod route;
mod sweep;
#[cfg(test)]
mod tests;

use super::condition::Condition;
use super::evaluate::{Evaluator, Placed, SampleState};
use super::insertion::SamplePose;

pub use route::Transition;
pub use sweep::SWEEP_RESOLUTION;
pub(crate) use sweep::SweepPoint;

/// Settings of [`simulate`] (m, rad, T).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransitionSettings {
    /// Largest magnet displacement per increment, m.
    pub max_move: f64,
    /// Largest magnet rotation per increment, rad.
    pub max_turn: f64,
    /// Largest electromagnet change per increment, T.
    pub max_em_change: f64,
    /// A larger movement of any robot point between increments is a jump, m.
    pub max_jump: f64,
    /// Bisections of an increment with a jump.
    pub bisections: usize,
    /// Height above its place a magnet is lifted to when its arm has none in one of the
    /// two conditions, m.
    pub park_height: f64,
    /// A safe move whose robot stays this far from the walls is clean
    /// ([`TransitionResult::is_clean`]), m: the robot's radius, so its skin does not touch.
    pub contact_clearance: f64,
    /// Whether a jumping move is tried again one source at a time.
    pub reorder: bool,
    /// Height magnets rise to before they move across and come down from after, m (0:
    /// straight lines; see [`TransitionSettings::lifted`]).
    pub lift: f64,
    /// The lift tried for a move that would otherwise bring a magnet inside the minimum
    /// gap, m.
    pub lift_height: f64,
    /// Gap shortfall tolerated during a move, m: the move is simulated with a coarser rod
    /// than the steps, whose conditions may sit exactly at the minimum gap.
    pub gap_tolerance: f64,
}

impl TransitionSettings {
    /// The same with the magnets lifted by [`TransitionSettings::lift_height`] for the move
    /// across: they pass over the robot instead of through it.
    pub fn lifted(&self) -> Self {
        Self {
            lift: self.lift_height,
            ..*self
        }
    }

    /// Increments twice as large, without bisection or reordering: a quick preview for
    /// ranking candidate moves (the move kept is simulated in full).
    pub fn preview(&self) -> Self {
        Self {
            max_move: 2.0 * self.max_move,
            max_turn: 2.0 * self.max_turn,
            max_em_change: 2.0 * self.max_em_change,
            bisections: 0,
            reorder: false,
            ..*self
        }
    }
}

impl Default for TransitionSettings {
    fn default() -> Self {
        Self {
            max_move: 2e-3,
            max_turn: 10f64.to_radians(),
            max_em_change: 1e-3,
            max_jump: 1e-3,
            bisections: 2,
            park_height: 0.06,
            contact_clearance: 0.3e-3,
            reorder: true,
            lift: 0.0,
            lift_height: 0.025,
            gap_tolerance: 0.05e-3,
        }
    }
}

/// What happened during a move.
#[derive(Debug, Clone, PartialEq)]
pub struct TransitionResult {
    /// Minimum wall distance over all increments, m.
    pub min_clearance: f64,
    /// Largest movement of any robot node between increments, m.
    pub max_jump: f64,
    /// Largest total reaction of the walls on the robot at any increment, N (0 where the
    /// walls are not modelled, [`Evaluator::walls`]).
    pub max_wall_force: f64,
    /// Increments simulated.
    pub increments: usize,
    /// The legs of the move, in order: one, or two through a waypoint.
    pub legs: Vec<Leg>,
    /// The equilibrium at the end (under the new condition).
    pub end: SampleState,
    /// Whether every increment's equilibrium converged and was stable.
    pub sound: bool,
    /// Whether the robot left the route (entered another branch) at some increment.
    pub off_route: bool,
    /// Smallest magnet-to-robot gap over the increments minus the rig's minimum, m
    /// (negative: a magnet came close enough for the robot to snap to it; +∞ without
    /// magnets).
    pub gap_margin: f64,
    /// Smallest keep-out margin of the magnets from the lumen along the whole move, m
    /// ([`super::keep_out::lumen_margin`], at every point of the magnets' paths:
    /// [`Transition::swept_lumen_margin`]); negative: a magnet came into the lumen or its
    /// wall; +∞ with no magnet below the phantom's top.
    pub lumen_margin: f64,
    /// A continuous plan's link made with the insertion held: the insertion depth its
    /// legs are made at, m, from the link's first to its last (the insertion advances
    /// there under the old condition and on from there under the new). `None` for a link
    /// made while the robot advances, and for every move between steps (always made at
    /// one depth).
    pub insertion_held_at: Option<f64>,
}

/// A source that moves during a transition.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mover {
    /// The magnet of the arm with this index in the rig.
    Arm(usize),
    /// The electromagnet.
    Electromagnet,
}

/// One leg of a move: the condition it ends at and the order its sources move in.
#[derive(Debug, Clone, PartialEq)]
pub struct Leg {
    /// The condition at the end of the leg.
    pub to: Condition,
    /// One source at a time in this order; `None`: all together.
    pub order: Option<Vec<Mover>>,
    /// Height the magnets rise to for the move across, m (0: straight lines).
    pub lift: f64,
}

impl TransitionResult {
    /// What the move gets right, most important first: it keeps to the route, keeps the
    /// magnets beyond the minimum gap and out of the lumen and its wall, converges to
    /// stable equilibria and does not jump.
    fn merits(&self, s: &TransitionSettings) -> [bool; 4] {
        [
            !self.off_route,
            self.gap_margin >= -s.gap_tolerance && self.lumen_margin >= -s.gap_tolerance,
            self.sound,
            self.max_jump <= s.max_jump,
        ]
    }

    /// Whether this move ranks above `other`: its merits compared in order, then the
    /// larger minimum wall distance.
    pub fn is_better_than(&self, other: &TransitionResult, s: &TransitionSettings) -> bool {
        let (a, b) = (self.merits(s), other.merits(s));
        a > b || (a == b && self.min_clearance > other.min_clearance)
    }

    /// Whether the move keeps the rig's limits: on the route, every magnet beyond the
    /// minimum gap and out of the lumen (the first two merits).
    pub fn keeps_rig_limits(&self, s: &TransitionSettings) -> bool {
        let m = self.merits(s);
        m[0] && m[1]
    }

    /// Whether the move snaps through: some robot point jumps further than the limit
    /// between two increments (the last merit).
    pub fn snaps_through(&self, s: &TransitionSettings) -> bool {
        !self.merits(s)[3]
    }

    /// Whether the move has every merit: on the route, clear of the magnets, sound, no jump.
    pub fn is_safe(&self, s: &TransitionSettings) -> bool {
        self.merits(s).iter().all(|&m| m)
    }

    /// Whether the move is safe and touches no wall either.
    pub fn is_clean(&self, s: &TransitionSettings) -> bool {
        self.is_safe(s) && self.min_clearance >= s.contact_clearance
    }
}

fn max_jump(a: &SampleState, b: &SampleState) -> f64 {
    a.eq.largest_node_distance(&b.eq)
}

/// Simulates the move along the schedule `ts` (fractions per mover, from all-0 to all-1),
/// bisecting increments that jump.
fn follow(
    ev: &Evaluator,
    tr: &Transition,
    pose: &SamplePose,
    start: &SampleState,
    ts: &[Vec<f64>],
    s: &TransitionSettings,
) -> TransitionResult {
    let mut prev = start.clone();
    let mut seen = Watch::new(start);
    let mut jump: f64 = 0.0;
    let mut lumen = f64::INFINITY;
    let mut count = 0;
    let solve = |t: &[f64], from: &SampleState| {
        let c = tr.at(t);
        ev.sample(&c, &ev.sources(&c), pose, Some(&from.eq))
    };
    // Each increment's end is placed once: its magnets' keep-out margins serve the sweep
    // to it, its sample and the sweep from it.
    let mut from = ts.first().map(|t| SweepPoint::new(ev, tr, t));
    for w in ts.windows(2) {
        let a = from.take().expect("the increment's start is placed");
        let b = SweepPoint::new(ev, tr, &w[1]);
        lumen = lumen.min(tr.sweep_between(ev, &a, &b));
        let placed = Placed {
            sources: ev.sources(&b.cond),
            lumen_margin: b.margin(),
        };
        let mut next = ev.sample_placed(&b.cond, &placed, pose, Some(&prev.eq));
        from = Some(b);
        count += 1;
        let mut j = max_jump(&prev, &next);
        if j > s.max_jump {
            // Bisect: walk the increment in 2^b sub-steps.
            for b in 1..=s.bisections {
                let n = 1usize << b;
                let mut p = prev.clone();
                let mut worst: f64 = 0.0;
                for i in 1..=n {
                    let f = i as f64 / n as f64;
                    let t: Vec<f64> = w[0]
                        .iter()
                        .zip(&w[1])
                        .map(|(a, b)| a + (b - a) * f)
                        .collect();
                    let q = solve(&t, &p);
                    count += 1;
                    worst = worst.max(max_jump(&p, &q));
                    seen.see(&q);
                    p = q;
                }
                next = p;
                j = worst;
                if j <= s.max_jump {
                    break;
                }
            }
        }
        seen.see(&next);
        jump = jump.max(j);
        prev = next;
    }
    TransitionResult {
        min_clearance: seen.min_clearance,
        max_jump: jump,
        max_wall_force: seen.max_wall_force,
        increments: count,
        legs: vec![Leg {
            to: tr.to.clone(),
            order: None,
            lift: tr.lift,
        }],
        end: prev,
        sound: seen.sound,
        off_route: seen.off_route,
        gap_margin: seen.gap_margin,
        lumen_margin: lumen.min(start.lumen_margin),
        insertion_held_at: None,
    }
}

/// What a move's equilibria have shown so far.
pub(super) struct Watch {
    pub(super) min_clearance: f64,
    pub(super) max_wall_force: f64,
    pub(super) sound: bool,
    pub(super) off_route: bool,
    pub(super) gap_margin: f64,
}

impl Watch {
    pub(super) fn new(start: &SampleState) -> Self {
        Self {
            min_clearance: start.clearance,
            max_wall_force: start.wall_force,
            sound: true,
            off_route: start.off_route,
            gap_margin: start.gap_margin,
        }
    }

    pub(super) fn see(&mut self, s: &SampleState) {
        self.min_clearance = self.min_clearance.min(s.clearance);
        self.max_wall_force = self.max_wall_force.max(s.wall_force);
        self.sound &= s.is_sound();
        self.off_route |= s.off_route;
        self.gap_margin = self.gap_margin.min(s.gap_margin);
    }
}

/// Simulates moving from `from` to `to` with the robot at `pose`, starting in `start`
/// (the equilibrium under `from`).
pub fn simulate(
    ev: &Evaluator,
    from: &Condition,
    to: &Condition,
    pose: &SamplePose,
    start: &SampleState,
    s: &TransitionSettings,
) -> TransitionResult {
    let tr = Transition::new(from, to, s.park_height).lifted(s.lift);
    simulate_transition(ev, &tr, pose, start, s)
}

fn simulate_transition(
    ev: &Evaluator,
    tr: &Transition,
    pose: &SamplePose,
    start: &SampleState,
    s: &TransitionSettings,
) -> TransitionResult {
    let start = &restart(ev, &tr.from, pose, start);
    let m = tr.movers();
    let mut best = follow(ev, tr, pose, start, &tr.schedule(None, s), s);
    if best.max_jump <= s.max_jump || !s.reorder {
        return best;
    }
    // Reorder: one source at a time, in the given order and reversed.
    let forward: Vec<usize> = (0..m).collect();
    let backward: Vec<usize> = (0..m).rev().collect();
    for order in [forward, backward] {
        let schedule = tr.schedule(Some(&order), s);
        let mut r = follow(ev, tr, pose, start, &schedule, s);
        r.legs[0].order = Some(order.iter().map(|&k| tr.mover(k)).collect());
        if r.max_jump < best.max_jump {
            best = r;
            if best.max_jump <= s.max_jump {
                break;
            }
        }
    }
    best
}

/// `start` re-solved under `cond` at this evaluator's discretisation, so that jumps compare
/// like nodes.
fn restart(
    ev: &Evaluator,
    cond: &Condition,
    pose: &SamplePose,
    start: &SampleState,
) -> SampleState {
    ev.sample(cond, &ev.sources(cond), pose, Some(&start.eq))
}

/// Two moves one after the other, as one.
pub(crate) fn chain(a: TransitionResult, b: TransitionResult) -> TransitionResult {
    TransitionResult {
        min_clearance: a.min_clearance.min(b.min_clearance),
        max_jump: a.max_jump.max(b.max_jump),
        max_wall_force: a.max_wall_force.max(b.max_wall_force),
        increments: a.increments + b.increments,
        legs: a.legs.into_iter().chain(b.legs).collect(),
        end: b.end,
        sound: a.sound && b.sound,
        off_route: a.off_route || b.off_route,
        gap_margin: a.gap_margin.min(b.gap_margin),
        lumen_margin: a.lumen_margin.min(b.lumen_margin),
        insertion_held_at: a.insertion_held_at.or(b.insertion_held_at),
    }
}

/// Makes the move `legs` describe from `from`, exactly as given (each leg's mover order
/// and lift, no reordering): what the rig executes from plan.json, simulated again. With
/// the evaluator and settings the planner used, it reproduces the planner's move.
///
/// A leg's `order` names movers that must exist in it; a mover it leaves out does not move.
pub fn replay(
    ev: &Evaluator,
    from: &Condition,
    legs: &[Leg],
    pose: &SamplePose,
    start: &SampleState,
    s: &TransitionSettings,
) -> Option<TransitionResult> {
    let mut cond = from.clone();
    let mut state = start.clone();
    let mut done: Option<TransitionResult> = None;
    for leg in legs {
        let tr = Transition::new(&cond, &leg.to, s.park_height).lifted(leg.lift);
        let order: Option<Vec<usize>> = leg.order.as_ref().map(|o| {
            o.iter()
                .filter_map(|mv| (0..tr.movers()).find(|&k| tr.mover(k) == *mv))
                .collect()
        });
        let begin = restart(ev, &cond, pose, &state);
        let mut r = follow(ev, &tr, pose, &begin, &tr.schedule(order.as_deref(), s), s);
        r.legs[0].order = leg.order.clone();
        state = r.end.clone();
        cond = leg.to.clone();
        done = Some(match done {
            None => r,
            Some(d) => chain(d, r),
        });
    }
    done
}

/// The move `legs` describe from `from`, its last leg re-aimed at `to` (the recorded end
/// moved: by a placement error, a refinement), made with the robot in `start` at its
/// depth exactly as [`replay`] makes it; `None` where there are no legs.
pub fn replay_to(
    ev: &Evaluator,
    from: &Condition,
    legs: &[Leg],
    to: &Condition,
    start: &SampleState,
    s: &TransitionSettings,
) -> Option<TransitionResult> {
    let mut legs = legs.to_vec();
    legs.last_mut()?.to = to.clone();
    replay(ev, from, &legs, &start.pose, start, s)
}

/// The best two-leg move from `from` to `to` at `pose` through one of `via` (conditions
/// that hold the robot well at this depth), for a direct move ([`simulate`]) that jumps or
/// leaves the route; `None` when `via` offers no waypoint. Waypoints are ranked on a
/// preview of their legs; only the best is simulated in full. Keep it only if it
/// [`TransitionResult::is_better_than`] the direct move.
pub fn split_move(
    ev: &Evaluator,
    from: &Condition,
    to: &Condition,
    via: &[Condition],
    pose: &SamplePose,
    start: &SampleState,
    s: &TransitionSettings,
) -> Option<TransitionResult> {
    use rayon::prelude::*;
    let two_legs = |w: &Condition, s: &TransitionSettings| {
        let a = simulate(ev, from, w, pose, start, s);
        let b = simulate(ev, w, to, pose, &a.end, s);
        chain(a, b)
    };
    let preview = s.preview();
    let rank = |a: &TransitionResult, b: &TransitionResult| {
        if a.is_better_than(b, s) {
            std::cmp::Ordering::Greater
        } else if b.is_better_than(a, s) {
            std::cmp::Ordering::Less
        } else {
            std::cmp::Ordering::Equal
        }
    };
    let w = via
        .par_iter()
        .filter(|w| *w != from && *w != to)
        .map(|w| (w, two_legs(w, &preview)))
        .max_by(|a, b| rank(&a.1, &b.1))
        .map(|(w, _)| w)?;
    Some(two_legs(w, s))
}
