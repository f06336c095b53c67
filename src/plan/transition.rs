//! Transitions: the magnets move from one step's condition to the next at a fixed insertion
//! depth. The move is simulated in small increments, each equilibrium warm-started from the
//! last (continuation), so a snap-through shows as a jump of the robot between increments.
//! Jumps over the limit are bisected; if one stays, the sources are moved one at a time
//! (magnets in arm order, then the electromagnet; and the reverse) and the order with the
//! smallest jump is kept. A move that still jumps or leaves the route can be split
//! ([`split_move`]): it goes through a waypoint, a condition known to hold the robot well at
//! this depth, when that is better.

use nalgebra::Point3;

use super::condition::{Condition, PlacedMagnet};
use super::evaluate::{Evaluator, Placed, SampleState};
use super::insertion::SamplePose;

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

/// The sources that move between two conditions, and the condition at any mix.
#[derive(Debug, Clone, PartialEq)]
pub struct Transition {
    from: Condition,
    to: Condition,
    /// (arm, start, end) of each magnet, a missing one parked above the other's place.
    magnets: Vec<(usize, PlacedMagnet, PlacedMagnet)>,
    /// Height magnets rise to before moving across and come down from after, m (0: a
    /// straight line).
    lift: f64,
}

impl Transition {
    /// The move from `from` to `to`.
    pub fn new(from: &Condition, to: &Condition, park_height: f64) -> Self {
        let mut arms: Vec<usize> = from
            .magnets
            .iter()
            .chain(&to.magnets)
            .map(|m| m.arm)
            .collect();
        arms.sort_unstable();
        arms.dedup();
        let park = |m: &PlacedMagnet| PlacedMagnet {
            center: Point3::new(m.center.x, m.center.y, m.center.z + park_height),
            ..*m
        };
        let magnets = arms
            .into_iter()
            .map(|arm| {
                let a = from.magnets.iter().find(|m| m.arm == arm);
                let b = to.magnets.iter().find(|m| m.arm == arm);
                match (a, b) {
                    (Some(a), Some(b)) => (arm, *a, *b),
                    (Some(a), None) => (arm, *a, park(a)),
                    (None, Some(b)) => (arm, park(b), *b),
                    (None, None) => unreachable!("arm came from one of the conditions"),
                }
            })
            .collect();
        Self {
            from: from.clone(),
            to: to.clone(),
            magnets,
            lift: 0.0,
        }
    }

    /// The same move with every magnet that is in both conditions raised by `lift` (m)
    /// first, moved across at that height, then lowered: it passes over the robot instead
    /// of through it.
    pub fn lifted(self, lift: f64) -> Self {
        Self { lift, ..self }
    }

    /// Number of independently moving sources: the magnets, then the electromagnet.
    pub fn movers(&self) -> usize {
        self.magnets.len() + 1
    }

    /// Mover `k` (of [`Transition::movers`]).
    pub fn mover(&self, k: usize) -> Mover {
        self.magnets
            .get(k)
            .map_or(Mover::Electromagnet, |(arm, _, _)| Mover::Arm(*arm))
    }

    /// The condition with mover k at fraction `t[k]` of its move. A magnet that ends
    /// parked is absent at `t = 1`; one that starts parked is absent at `t = 0`.
    pub fn at(&self, t: &[f64]) -> Condition {
        let mut magnets = Vec::new();
        for (k, (arm, a, b)) in self.magnets.iter().enumerate() {
            let s = t[k];
            let parked_end = !self.to.magnets.iter().any(|m| m.arm == *arm);
            let parked_start = !self.from.magnets.iter().any(|m| m.arm == *arm);
            if (parked_end && s >= 1.0) || (parked_start && s <= 0.0) {
                continue;
            }
            let d = angle_between(a.angle, b.angle);
            let (center, f) = if self.lift > 0.0 && !parked_start && !parked_end {
                // Up, across, down, by arc length; the turn happens on the way across.
                let up = nalgebra::Vector3::new(0.0, 0.0, self.lift);
                let across = (b.center - a.center).norm();
                let u = s * (2.0 * self.lift + across);
                if u <= self.lift {
                    (a.center + up * (u / self.lift), 0.0)
                } else if u <= self.lift + across {
                    let f = if across > 0.0 {
                        (u - self.lift) / across
                    } else {
                        1.0
                    };
                    (a.center + up + (b.center - a.center) * f, f)
                } else {
                    let down = (2.0 * self.lift + across - u) / self.lift;
                    (b.center + up * down, 1.0)
                }
            } else {
                (a.center + (b.center - a.center) * s, s)
            };
            magnets.push(PlacedMagnet {
                arm: *arm,
                center,
                angle: a.angle + d * f,
            });
        }
        let se = t[self.magnets.len()];
        Condition {
            magnets,
            em: self.from.em + (self.to.em - self.from.em) * se,
        }
    }

    /// The fractions of each mover's move at every increment, from all 0 to all 1: all
    /// together, or one mover at a time in `order` (indices of [`Transition::mover`]).
    fn schedule(&self, order: Option<&[usize]>, s: &TransitionSettings) -> Vec<Vec<f64>> {
        let m = self.movers();
        match order {
            None => {
                let together = (0..m)
                    .map(|k| self.increments(k, s))
                    .max()
                    .unwrap_or(1)
                    .max(1);
                (0..=together)
                    .map(|i| vec![i as f64 / together as f64; m])
                    .collect()
            }
            Some(order) => {
                let mut t = vec![0.0; m];
                let mut schedule = vec![t.clone()];
                for &k in order {
                    let n = self.increments(k, s).max(1);
                    for i in 1..=n {
                        t[k] = i as f64 / n as f64;
                        schedule.push(t.clone());
                    }
                }
                schedule
            }
        }
    }

    /// The smallest keep-out margin from the lumen ([`super::keep_out::lumen_margin`])
    /// over the magnets' paths from fractions `t0` to `t1`, at every point between, not
    /// only the ends ([`Transition::sweep`]). The value is the smallest at the points
    /// looked at.
    pub fn swept_lumen_margin(&self, ev: &Evaluator, t0: &[f64], t1: &[f64]) -> f64 {
        let (a, b) = (SweepPoint::new(ev, self, t0), SweepPoint::new(ev, self, t1));
        self.sweep_between(ev, &a, &b)
    }

    /// [`Transition::sweep`] from `a` to `b` over all of `a`'s magnets.
    fn sweep_between(&self, ev: &Evaluator, a: &SweepPoint, b: &SweepPoint) -> f64 {
        let open: Vec<usize> = a.cond.magnets.iter().map(|m| m.arm).collect();
        self.sweep(ev, a, b, &open, 0)
    }

    /// The keep-out sweep from `a` to `b` over the magnets (arms) in `open`, halved until
    /// each magnet is shown to keep out between the two: the wall distance is
    /// 1-Lipschitz, so a magnet whose footprint points move at most `travel` keeps a
    /// margin of at least `(m_a + m_b − travel) / 2` between ends where its margins are
    /// `m_a` and `m_b` (the smaller less half the travel where one end is above the
    /// phantom), or until no point of its footprint moves more than [`SWEEP_RESOLUTION`].
    /// Each magnet is judged on its own travel, so one that stands still is never halved
    /// for the other's move. The smallest margin at the points looked at.
    fn sweep(
        &self,
        ev: &Evaluator,
        a: &SweepPoint,
        b: &SweepPoint,
        open: &[usize],
        depth: usize,
    ) -> f64 {
        let low = a.margin().min(b.margin());
        if depth >= 16 {
            return low;
        }
        let still: Vec<usize> = open
            .iter()
            .copied()
            .filter(|&arm| {
                let (Some((m, ma)), Some((n, mb))) = (a.magnet(arm), b.magnet(arm)) else {
                    // Parked above its place at one end: it moves straight up or down.
                    return false;
                };
                let travel = footprint_travel(ev, m, n);
                let proven = if ma.is_finite() && mb.is_finite() {
                    0.5 * (ma + mb - travel) >= 0.0
                } else {
                    ma.min(mb) - 0.5 * travel >= 0.0
                };
                !proven && travel > SWEEP_RESOLUTION
            })
            .collect();
        if still.is_empty() {
            return low;
        }
        let tm: Vec<f64> = a.t.iter().zip(&b.t).map(|(x, y)| 0.5 * (x + y)).collect();
        let mid = SweepPoint::only(ev, self, tm, &still);
        let left = self.sweep(ev, a, &mid, &still, depth + 1);
        let right = self.sweep(ev, &mid, b, &still, depth + 1);
        low.min(left).min(right)
    }

    /// The conditions along the move from `from` to `to`, all sources together or one
    /// at a time in `order`, in increments no larger than `s` allows
    /// ([`TransitionSettings::max_move`], `max_turn`, `max_em_change`); a source that
    /// does not move adds none.
    pub(super) fn nodes(&self, order: Option<&[usize]>, s: &TransitionSettings) -> Vec<Condition> {
        let moving: Vec<usize> = order
            .unwrap_or(&[])
            .iter()
            .copied()
            .filter(|&k| self.increments(k, s) > 0)
            .collect();
        let schedule = self.schedule(order.map(|_| moving.as_slice()), s);
        schedule.iter().map(|t| self.at(t)).collect()
    }

    /// Increments a mover needs.
    fn increments(&self, k: usize, s: &TransitionSettings) -> usize {
        let n = if k < self.magnets.len() {
            let (_, a, b) = &self.magnets[k];
            let turn = angle_between(a.angle, b.angle);
            let path = (b.center - a.center).norm() + 2.0 * self.lift;
            (path / s.max_move).max(turn.abs() / s.max_turn)
        } else {
            (self.to.em - self.from.em).norm() / s.max_em_change
        };
        n.ceil() as usize
    }
}

/// The turn from angle `a` to angle `b` the short way round, rad, in [−π, π).
fn angle_between(a: f64, b: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    (b - a + PI).rem_euclid(TAU) - PI
}

/// The keep-out check along a move stops halving where no footprint point moves further
/// than this, m.
pub const SWEEP_RESOLUTION: f64 = 0.05e-3;

/// The most any point of a magnet's footprint moves in the plane from `a` to `b` (the
/// same arm's placements), m: its centre's travel plus its turn times half its diagonal.
fn footprint_travel(ev: &Evaluator, a: &PlacedMagnet, b: &PlacedMagnet) -> f64 {
    let magnet = &ev.rig.arms[a.arm].magnet;
    let half_diagonal = (0.5 * magnet.length()).hypot(0.5 * magnet.diameter());
    let turn = angle_between(a.angle, b.angle);
    (b.center.xy() - a.center.xy()).norm() + turn.abs() * half_diagonal
}

/// A point of a move that the keep-out sweep looks at: its fractions, its condition and
/// each of its magnets' keep-out margin (m, in the condition's order; +∞ for a magnet not
/// looked at).
struct SweepPoint {
    t: Vec<f64>,
    cond: Condition,
    margins: Vec<f64>,
}

impl SweepPoint {
    /// The move at fractions `t`, every magnet looked at.
    fn new(ev: &Evaluator, tr: &Transition, t: &[f64]) -> Self {
        let cond = tr.at(t);
        let margins = cond.magnets.iter().map(|m| ev.magnet_margin(m)).collect();
        Self {
            t: t.to_vec(),
            cond,
            margins,
        }
    }

    /// The move at fractions `t`, only the magnets on `arms` looked at.
    fn only(ev: &Evaluator, tr: &Transition, t: Vec<f64>, arms: &[usize]) -> Self {
        let cond = tr.at(&t);
        let margins = cond
            .magnets
            .iter()
            .map(|m| {
                if arms.contains(&m.arm) {
                    ev.magnet_margin(m)
                } else {
                    f64::INFINITY
                }
            })
            .collect();
        Self { t, cond, margins }
    }

    /// The smallest margin looked at, m.
    fn margin(&self) -> f64 {
        self.margins.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// The magnet on `arm` and its margin, where it is placed.
    fn magnet(&self, arm: usize) -> Option<(&PlacedMagnet, f64)> {
        self.cond
            .magnets
            .iter()
            .zip(&self.margins)
            .find(|(m, _)| m.arm == arm)
            .map(|(m, &v)| (m, v))
    }
}

fn max_jump(a: &SampleState, b: &SampleState) -> f64 {
    a.eq.centerline
        .iter()
        .zip(&b.eq.centerline)
        .map(|(p, q)| (p - q).norm())
        .fold(0.0, f64::max)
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
pub(super) fn chain(a: TransitionResult, b: TransitionResult) -> TransitionResult {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::test_lumen::solver_with_elements_of;
    use nalgebra::Vector2;

    #[test]
    fn the_mix_runs_from_one_condition_to_the_other() {
        let a = Condition {
            magnets: vec![PlacedMagnet {
                arm: 0,
                center: Point3::new(0.0, 0.02, 0.0),
                angle: 3.0,
            }],
            em: Vector2::new(1e-3, 0.0),
        };
        let b = Condition {
            magnets: vec![PlacedMagnet {
                arm: 1,
                center: Point3::new(0.01, -0.02, 0.0),
                angle: -3.0,
            }],
            em: Vector2::zeros(),
        };
        let tr = Transition::new(&a, &b, 0.06);
        assert_eq!(tr.movers(), 3);
        assert_eq!(tr.at(&[0.0, 0.0, 0.0]), a);
        assert_eq!(tr.at(&[1.0, 1.0, 1.0]), b);
        // Halfway, arm 0 is lifted 30 mm, arm 1 is coming down, both present.
        let mid = tr.at(&[0.5, 0.5, 0.5]);
        assert_eq!(mid.magnets.len(), 2);
        assert!((mid.magnets[0].center.z - 0.03).abs() < 1e-15);
        // Angles turn the short way round (3 → −3 rad crosses π).
        let c = Transition::new(
            &a,
            &Condition {
                magnets: vec![PlacedMagnet {
                    angle: -3.0,
                    ..a.magnets[0]
                }],
                em: a.em,
            },
            0.06,
        );
        let h = c.at(&[0.5, 0.5]);
        assert!((h.magnets[0].angle - std::f64::consts::PI).abs() < 1e-12);
    }

    #[test]
    fn a_lifted_magnet_goes_up_across_and_down() {
        let m = |x: f64, angle: f64| PlacedMagnet {
            arm: 0,
            center: Point3::new(x, 0.0, 0.0),
            angle,
        };
        let one = |p: PlacedMagnet| Condition {
            magnets: vec![p],
            em: Vector2::zeros(),
        };
        // 20 mm across, lifted 10 mm: 40 mm of path.
        let tr = Transition::new(&one(m(0.0, 0.0)), &one(m(0.02, 1.0)), 0.06).lifted(0.01);
        let at = |t: f64| tr.at(&[t, 0.0]).magnets[0];
        assert_eq!(at(0.0), m(0.0, 0.0));
        // A quarter of the way: straight up, not turned yet.
        let q = at(0.25);
        assert!((q.center - Point3::new(0.0, 0.0, 0.01)).norm() < 1e-15 && q.angle == 0.0);
        // Halfway: above the middle, half turned.
        let h = at(0.5);
        assert!((h.center - Point3::new(0.01, 0.0, 0.01)).norm() < 1e-15);
        assert!((h.angle - 0.5).abs() < 1e-12);
        let e = at(1.0);
        assert!((e.center - m(0.02, 1.0).center).norm() < 1e-15 && (e.angle - 1.0).abs() < 1e-12);
        // The increments cover the whole path.
        let s = TransitionSettings::default();
        assert_eq!(tr.increments(0, &s), (0.04 / s.max_move).ceil() as usize);
    }

    #[test]
    fn moves_rank_route_then_gap_then_soundness_then_jumps_then_clearance() {
        let s = TransitionSettings::default();
        // Any equilibrium will do for the end state: the straight robot in a channel.
        let bench = crate::plan::test_lumen::ChannelBench::new(0.0);
        let ev = bench.evaluator(Default::default(), crate::field::FieldModel::Dipole);
        let none = Condition::none();
        let end = ev.sample(&none, &ev.sources(&none), &ev.pose(0.03), None);
        let base = |min_clearance: f64| TransitionResult {
            min_clearance,
            max_jump: 0.0,
            max_wall_force: 0.0,
            increments: 1,
            legs: vec![],
            end: end.clone(),
            sound: true,
            off_route: false,
            gap_margin: 1e-3,
            lumen_margin: 1e-3,
        };
        let good = base(0.5e-3);
        let off = TransitionResult {
            off_route: true,
            ..base(2e-3)
        };
        let close = TransitionResult {
            gap_margin: -1e-3,
            ..base(2e-3)
        };
        let in_lumen = TransitionResult {
            lumen_margin: -1e-3,
            ..base(2e-3)
        };
        assert!(!in_lumen.keeps_rig_limits(&s) && good.is_better_than(&in_lumen, &s));
        let jumpy = TransitionResult {
            max_jump: 5e-3,
            ..base(2e-3)
        };
        assert!(good.is_better_than(&jumpy, &s) && jumpy.is_better_than(&close, &s));
        assert!(close.is_better_than(&off, &s));
        assert!(base(1e-3).is_better_than(&good, &s) && !good.is_better_than(&good, &s));
        assert!(good.is_clean(&s) && !base(0.1e-3).is_clean(&s) && !jumpy.is_clean(&s));
    }

    #[test]
    fn replaying_the_recorded_legs_reproduces_every_kind_of_move() {
        let bench = crate::plan::test_lumen::ChannelBench::new(0.0);
        let rig = &bench.rig;
        let solver = solver_with_elements_of(2e-3);
        let ev = bench.evaluator(solver, crate::field::FieldModel::Dipole);
        let pose = ev.pose(0.05);
        let magnet = |arm: usize, x: f64, y: f64, angle: f64| PlacedMagnet {
            arm,
            center: Point3::new(x, y, 0.0),
            angle,
        };
        let a = Condition {
            magnets: vec![magnet(0, 0.04, 0.012, 1.5)],
            em: Vector2::zeros(),
        };
        let b = Condition {
            magnets: vec![magnet(0, 0.035, -0.014, -1.2), magnet(1, 0.05, 0.015, 0.4)],
            em: Vector2::zeros(),
        };
        let w = Condition {
            magnets: vec![magnet(0, 0.045, 0.02, 0.0)],
            em: Vector2::zeros(),
        };
        let start = ev.sample(&a, &a.sources(rig, ev.model), &pose, None);
        let s = TransitionSettings::default();
        // A jump limit no move meets forces the reordered schedules.
        let strict = TransitionSettings {
            max_jump: 1e-9,
            ..s
        };
        let moves = [
            (simulate(&ev, &a, &b, &pose, &start, &s), s),
            (simulate(&ev, &a, &b, &pose, &start, &strict), strict),
            (
                simulate(&ev, &a, &b, &pose, &start, &s.lifted()),
                s.lifted(),
            ),
            (
                split_move(&ev, &a, &b, std::slice::from_ref(&w), &pose, &start, &s)
                    .expect("a waypoint"),
                s,
            ),
        ];
        assert!(moves[1].0.legs[0].order.is_some());
        assert!(moves[2].0.legs[0].lift > 0.0 && moves[3].0.legs.len() == 2);
        for (made, settings) in &moves {
            let again = replay(&ev, &a, &made.legs, &pose, &start, settings).expect("legs");
            assert_eq!(again.min_clearance, made.min_clearance);
            assert_eq!(again.max_jump, made.max_jump);
            assert_eq!(again.increments, made.increments);
            assert_eq!(again.gap_margin, made.gap_margin);
            assert_eq!(again.end.eq.centerline, made.end.eq.centerline);
            assert_eq!(again.legs, made.legs);
        }
        // A different order is a different move.
        let mut other = moves[1].0.legs.clone();
        other[0].order.as_mut().unwrap().reverse();
        let swapped = replay(&ev, &a, &other, &pose, &start, &strict).unwrap();
        let path = |r: &TransitionResult| (r.min_clearance, r.max_jump);
        assert_ne!(path(&swapped), path(&moves[1].0));
    }

    /// A [`Channel`](crate::plan::test_lumen::Channel) that counts its wall-distance
    /// queries.
    struct Counted(
        crate::plan::test_lumen::Channel,
        std::sync::atomic::AtomicUsize,
    );

    impl crate::rod::Walls for Counted {
        fn wall_distance(&self, p: &nalgebra::Point2<f64>) -> f64 {
            self.1.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            self.0.wall_distance(p)
        }
    }

    impl super::super::insertion::Lumen for Counted {
        fn centerline(&self) -> &crate::phantom::Centerline {
            self.0.centerline()
        }
    }

    #[test]
    fn the_keep_out_sweep_finds_every_crossing_that_dense_sampling_does() {
        let lumen = Counted(
            crate::plan::test_lumen::Channel::new(0.0),
            Default::default(),
        );
        let (robot, rig) = (crate::rod::Robot::default(), crate::rig::Rig::default());
        let ev = Evaluator::new(
            &robot,
            &rig,
            &lumen,
            Default::default(),
            crate::field::FieldModel::Dipole,
        );
        // Two magnets either side of the 6 mm channel (|y| < 3 mm), each moved anywhere
        // from 6.5 to 14 mm off its axis, now and then across it.
        let mut seed = 7u64;
        let mut uniform = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut placed = |arm: usize| PlacedMagnet {
            arm,
            center: Point3::new(
                0.04 * uniform(),
                (6.5e-3 + 7.5e-3 * uniform())
                    * if (arm == 0) == (uniform() < 0.85) {
                        1.0
                    } else {
                        -1.0
                    },
                0.0,
            ),
            angle: 6.0 * uniform(),
        };
        let (mut crossings, mut clear) = (0, 0);
        for _ in 0..60 {
            let cond = |a: PlacedMagnet, b: PlacedMagnet| Condition {
                magnets: vec![a, b],
                em: Vector2::zeros(),
            };
            let from = cond(placed(0), placed(1));
            let to = cond(placed(0), placed(1));
            let tr = Transition::new(&from, &to, 0.06);
            let swept = tr.swept_lumen_margin(&ev, &[0.0; 3], &[1.0; 3]);
            let dense = (0..=4000)
                .map(|i| ev.lumen_margin(&tr.at(&[i as f64 / 4000.0; 3])))
                .fold(f64::INFINITY, f64::min);
            // Never below the truth: it is the least of true margins.
            assert!(swept >= dense - SWEEP_RESOLUTION, "{swept} {dense}");
            if dense < -SWEEP_RESOLUTION {
                crossings += 1;
                assert!(swept < 0.0, "a crossing missed: {swept} vs {dense}");
            } else if swept >= 0.0 {
                clear += 1;
                assert!(dense >= -SWEEP_RESOLUTION, "{swept} {dense}");
            }
        }
        assert!(crossings > 5 && clear > 5, "{crossings} {clear}");

        // One magnet standing 0.01 mm outside the band while the other moves 30 mm far from
        // it: the standing one is not looked at again along the way.
        let standing = PlacedMagnet {
            arm: 0,
            center: Point3::new(0.0, 3e-3 + 1.5e-3 + 1.75e-3 + 0.01e-3, 0.0),
            angle: 0.0,
        };
        let far = |x: f64| PlacedMagnet {
            arm: 1,
            center: Point3::new(x, -0.03, 0.0),
            angle: 0.0,
        };
        let from = Condition {
            magnets: vec![standing, far(0.0)],
            em: Vector2::zeros(),
        };
        let to = Condition {
            magnets: vec![standing, far(0.03)],
            ..from.clone()
        };
        let tr = Transition::new(&from, &to, 0.06);
        let count = || lumen.1.load(std::sync::atomic::Ordering::Relaxed);
        let before = count();
        ev.lumen_margin(&from);
        ev.lumen_margin(&to);
        let ends = count() - before;
        let swept = tr.swept_lumen_margin(&ev, &[0.0; 3], &[1.0; 3]);
        let queries = count() - before - ends;
        assert!((swept - 0.01e-3).abs() < 0.03e-3, "{swept}");
        // The ends alone: the far magnet's travel is less than twice its margin, and the
        // standing one does not move. Judged on the far one's travel, the standing one
        // would be halved down to the sweep's resolution, some 600 times.
        assert_eq!(queries, ends, "wall-distance queries");
    }

    #[test]
    fn with_the_walls_a_move_that_would_cross_one_presses_on_it_instead() {
        let bench = crate::plan::test_lumen::ChannelBench::new(0.0);
        let rig = &bench.rig;
        let (free, walled) = bench.free_and_walled(1e-3);
        let pose = free.pose(0.05);
        let pull = crate::plan::test_lumen::pull_through_wall();
        let none = Condition::none();
        let s = TransitionSettings::default();
        let run = |ev: &Evaluator| {
            let start = ev.sample(&none, &none.sources(rig, ev.model), &pose, None);
            simulate(ev, &none, &pull, &pose, &start, &s)
        };
        let (through, pressed) = (run(&free), run(&walled));
        assert!(
            through.min_clearance < -0.5e-3 && through.max_wall_force == 0.0,
            "without walls the tip must cross one: {through:?}"
        );
        // Touching (the centerline one radius from the wall) to within the penalty's give.
        let r = free.robot_radius();
        assert!(
            pressed.min_clearance > r - 0.02e-3 && pressed.min_clearance < r,
            "with walls: {} m",
            pressed.min_clearance
        );
        assert!(pressed.max_wall_force > 0.0 && pressed.end.wall_force > 0.0);
        assert!(pressed.sound && !pressed.is_clean(&s));
    }
}
