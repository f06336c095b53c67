//! Moves planned as paths. Where the straight, lifted and waypoint moves between two
//! steps press the robot on a wall, the move becomes a sequence of legs through
//! intermediate conditions (nodes) near a reference route, each node optimised for the
//! clearance of the robot's equilibrium followed from the node before (the branch the
//! robot is really on), within bounds that keep consecutive nodes close (the increments of
//! the move). The march runs from the old condition to the new: each node starts where the
//! reference route puts it, shifted by the node before's offset from its own reference
//! (fading to none at the end), is kept as it is where the leg into it stays clear, and is
//! refined ([`super::refine::refine_within`]) where it does not; where that leg still
//! touches, the node halfway there is tried the same way, and where the robot lies on a
//! wall (the linearisation flat) each parameter is pushed to either end of the node's
//! bounds. Each leg is simulated in full ([`super::transition::simulate`]: increments,
//! bisection, reordering) and the best-ranked kept.
//!
//! Written by hand rather than with a sampling-based planner (RRT, PRM): those need a
//! collision check that depends on the configuration alone, and here the robot's clearance
//! under a condition depends on the equilibrium branch it arrives on, known only by
//! following the path there.

use super::condition::{Condition, Parameter, Parametrisation};
use super::evaluate::{Evaluator, SampleState};
use super::insertion::SamplePose;
use super::refine::{ParameterBounds, RefineSettings, StepSamples, clamp_to_rig, refine_within};
use super::transition::{Transition, TransitionResult, TransitionSettings, chain, simulate};
use crate::rig::Rig;
use rayon::prelude::*;

/// Settings of [`path_move`] (m, rad, T).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathSettings {
    /// Largest magnet travel along the reference route between two nodes, m.
    pub node_travel: f64,
    /// Largest magnet turn between two nodes, rad.
    pub node_turn: f64,
    /// Largest electromagnet change between two nodes, T.
    pub node_em: f64,
    /// Most legs in a path.
    pub max_legs: usize,
    /// How far a node may go from its start in each magnet coordinate, m.
    pub node_offset: f64,
    /// How far a node's magnet direction may turn from its start, rad.
    pub node_offset_turn: f64,
    /// How far each electromagnet component may go from its start, T.
    pub node_offset_em: f64,
    /// A leg whose robot stays this far from the walls keeps its node as it starts, m.
    pub clear_enough: f64,
    /// The refinement of a node.
    pub refine: RefineSettings,
}

impl Default for PathSettings {
    fn default() -> Self {
        Self {
            node_travel: 4e-3,
            node_turn: 20f64.to_radians(),
            node_em: 1e-3,
            max_legs: 24,
            node_offset: 4e-3,
            node_offset_turn: 0.15,
            node_offset_em: 1e-3,
            clear_enough: 1.0e-3,
            refine: RefineSettings {
                max_iterations: 2,
                ..RefineSettings::default()
            },
        }
    }
}

/// The lowest lift that takes every magnet of `rig` over the phantom ([`Rig::phantom_top`])
/// with a margin of [`LOW_LIFT_MARGIN`], m: low enough that a lifted magnet still holds
/// the robot, where the full lift ([`TransitionSettings::lift_height`]) lets it relax onto
/// a wall.
pub fn low_lift(rig: &Rig) -> f64 {
    let radius = rig
        .arms
        .iter()
        .map(|a| 0.5 * a.magnet.diameter())
        .fold(0.0, f64::max);
    (rig.phantom_top() - rig.magnet_height() + radius + LOW_LIFT_MARGIN).max(0.0)
}

/// How far a magnet on the low lift ([`low_lift`]) passes over the phantom's top, m.
pub const LOW_LIFT_MARGIN: f64 = 0.5e-3;

/// The order the reference route moves the sources in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sequence {
    /// All together.
    Together,
    /// One at a time: the magnets in arm order, then the electromagnet.
    Forward,
    /// One at a time: the electromagnet, then the magnets in reverse arm order.
    Backward,
}

impl Sequence {
    /// Every sequence.
    pub const ALL: [Sequence; 3] = [Sequence::Together, Sequence::Forward, Sequence::Backward];
}

/// What [`path_move`] needs besides the two conditions.
#[derive(Debug, Clone, Copy)]
pub struct PathMove<'a> {
    /// The evaluator the move is simulated with.
    pub ev: &'a Evaluator<'a>,
    /// The insertion depth the move happens at.
    pub pose: &'a SamplePose,
    /// The robot's equilibrium under the old condition.
    pub start: &'a SampleState,
    /// Whether the electromagnet may be on at this depth.
    pub em_allowed: bool,
    /// Height of the reference route's lift over the robot, m (0: straight).
    pub lift: f64,
    /// The order the reference route moves the sources in.
    pub sequence: Sequence,
    /// The legs' simulation.
    pub transition: &'a TransitionSettings,
    /// The path's nodes.
    pub path: &'a PathSettings,
    /// The path is given up as soon as the robot comes closer to a wall than this, m (a
    /// route no better than the move it would replace; −∞: never).
    pub give_up_below: f64,
}

/// The move from `from` to `to` as a path of legs through optimised nodes (module doc);
/// its legs are straight, all sources together (reordered where one jumps). `None` where
/// it was given up ([`PathMove::give_up_below`]).
pub fn path_move(m: &PathMove, from: &Condition, to: &Condition) -> Option<TransitionResult> {
    let ts = TransitionSettings {
        lift: 0.0,
        ..*m.transition
    };
    let em_free = m.em_allowed && m.ev.rig.electromagnet.max_field_mt > 0.0;
    let reference = Transition::new(from, to, ts.park_height).lifted(m.lift);
    let refs = reference_nodes(&reference, m.sequence, m.path, &ts);
    let n = refs.len() - 1;
    let mut cond = from.clone();
    let mut state = m.start.clone();
    let mut offset: Option<Vec<f64>> = None;
    let mut done: Option<TransitionResult> = None;
    let mut i = 1;
    let mut legs = 0;
    // Whether the last leg went only part of the way to its node: the next goes all of it.
    let mut halved = false;
    while i < n && legs < 2 * m.path.max_legs {
        let r = &refs[i];
        let params = Parametrisation::for_condition(r, m.ev.rig, em_free);
        let at_reference = params.to_vector(r);
        // The node before's offset from its reference, fading to none at the end and
        // never more than a node's bounds: every node stays within twice those of its
        // reference.
        let fade = (n - i) as f64 / (n - i + 1) as f64;
        let bounds = node_bounds(&params, m.path);
        let begin: Vec<f64> = match &offset {
            Some(o) if o.len() == at_reference.len() => at_reference
                .iter()
                .zip(o)
                .zip(&bounds)
                .map(|((x, d), h)| x + (d * fade).clamp(-h, *h))
                .collect(),
            _ => at_reference.clone(),
        };
        let target = params.apply(r, &begin);
        let (node, leg, reached) = advance(m, &ts, (&cond, &state), &target, !halved);
        halved = !reached;
        if reached {
            offset = Some(
                params
                    .to_vector(&node)
                    .iter()
                    .zip(&at_reference)
                    .map(|(x, y)| x - y)
                    .collect(),
            );
            i += 1;
        }
        if leg.min_clearance < m.give_up_below {
            return None;
        }
        legs += 1;
        state = leg.end.clone();
        cond = node;
        done = Some(match done {
            None => leg,
            Some(d) => chain(d, leg),
        });
    }
    let last = simulate(m.ev, &cond, to, m.pose, &state, &ts);
    if last.min_clearance < m.give_up_below {
        return None;
    }
    Some(match done {
        None => last,
        Some(d) => chain(d, last),
    })
}

/// Every reference route [`best_path_move`] tries, in order: the sources together, then
/// one at a time forward, then backward, each lifted just over the phantom ([`low_lift`]),
/// lifted in full ([`TransitionSettings::lift_height`], where higher) and straight; as
/// (lift, sequence).
pub fn routes(rig: &Rig, ts: &TransitionSettings) -> Vec<(f64, Sequence)> {
    let low = low_lift(rig);
    let full = (ts.lift_height > low).then_some(ts.lift_height);
    Sequence::ALL
        .into_iter()
        .flat_map(|q| [Some(low), full, Some(0.0)].map(|l| l.map(|l| (l, q))))
        .flatten()
        .collect()
}

/// The move from `from` to `to` planned as a path ([`path_move`]) along each of the
/// reference [`routes`] in turn (`m`'s own lift and sequence are not used), two at a time
/// in parallel until one is clean, each given up as soon as it touches a wall: the best
/// of them and `best`, the move it would replace.
pub fn best_path_move(
    m: &PathMove,
    from: &Condition,
    to: &Condition,
    best: TransitionResult,
) -> TransitionResult {
    let ts = m.transition;
    let along = |&(lift, sequence): &(f64, Sequence)| {
        let m = PathMove {
            lift,
            sequence,
            give_up_below: ts.contact_clearance,
            ..*m
        };
        path_move(&m, from, to)
    };
    let mut best = best;
    for pair in routes(m.ev.rig, ts).chunks(2) {
        let made: Vec<TransitionResult> = pair.par_iter().filter_map(along).collect();
        for r in made {
            if r.is_better_than(&best, ts) {
                best = r;
            }
        }
        if best.is_clean(ts) {
            break;
        }
    }
    best
}

/// The reference route's nodes, from `from` to `to`: no magnet travelling or turning, nor
/// the electromagnet changing, more than the settings allow between two, and at most
/// [`PathSettings::max_legs`] legs (the spacing widened to fit).
fn reference_nodes(
    reference: &Transition,
    sequence: Sequence,
    s: &PathSettings,
    ts: &TransitionSettings,
) -> Vec<Condition> {
    let movers = reference.movers();
    let order: Option<Vec<usize>> = match sequence {
        Sequence::Together => None,
        Sequence::Forward => Some((0..movers).collect()),
        Sequence::Backward => Some((0..movers).rev().collect()),
    };
    let mut spacing = TransitionSettings {
        max_move: s.node_travel,
        max_turn: s.node_turn,
        max_em_change: s.node_em,
        ..*ts
    };
    loop {
        let nodes = reference.nodes(order.as_deref(), &spacing);
        if nodes.len() <= s.max_legs.max(1) + 1 {
            return nodes;
        }
        let widen = (nodes.len() - 1) as f64 / s.max_legs.max(1) as f64 * 1.01;
        spacing.max_move *= widen;
        spacing.max_turn *= widen;
        spacing.max_em_change *= widen;
    }
}

/// The next node from `(cond, state)` towards `begin` and the leg there, and whether it
/// is `begin`'s (refined or not): `begin` where its leg stays clear; else `begin` refined
/// within the node's bounds where that leg does; else the same halfway there (a shorter
/// leg from a clear robot, whose refinement still sees which way is clear, where a
/// pressed one sees only the wall), unless `may_halve` is
/// false (the leg before went part of the way already); failing all, the best ranked of
/// them.
fn advance(
    m: &PathMove,
    ts: &TransitionSettings,
    from: (&Condition, &SampleState),
    begin: &Condition,
    may_halve: bool,
) -> (Condition, TransitionResult, bool) {
    let em_free = m.em_allowed && m.ev.rig.electromagnet.max_field_mt > 0.0;
    let params = Parametrisation::for_condition(begin, m.ev.rig, em_free);
    let x_begin = params.to_vector(begin);
    // Only between conditions with the same sources can a node lie part of the way.
    let same = from.0.magnets.len() == begin.magnets.len()
        && from
            .0
            .magnets
            .iter()
            .zip(&begin.magnets)
            .all(|(a, b)| a.arm == b.arm);
    let (x_from, fractions): (Vec<f64>, &[f64]) = if same && may_halve {
        (params.to_vector(from.0), &[1.0, 0.5])
    } else {
        (x_begin.clone(), &[1.0])
    };
    let mut best: Option<(Condition, TransitionResult, bool)> = None;
    for &f in fractions {
        let x: Vec<f64> = x_from
            .iter()
            .zip(&x_begin)
            .map(|(a, b)| a + (b - a) * f)
            .collect();
        let target = params.apply(begin, &x);
        let (node, leg) = node_and_leg(m, ts, from, &target);
        if leg.is_safe(ts) && leg.min_clearance >= m.path.clear_enough {
            return (node, leg, f == 1.0);
        }
        if best.as_ref().is_none_or(|b| leg.is_better_than(&b.1, ts)) {
            best = Some((node, leg, f == 1.0));
        }
    }
    let (node, leg, _) = best.expect("at least one fraction");
    // Nothing clear this way: go on to the next node from wherever the best leg ends.
    (node, leg, true)
}

/// How far a node may go from its start in each of `params` (scaled units:
/// [`Parametrisation::to_vector`]).
fn node_bounds(params: &Parametrisation, s: &PathSettings) -> Vec<f64> {
    params
        .parameters()
        .iter()
        .map(|p| match p {
            Parameter::X(_) | Parameter::Y(_) => s.node_offset * 1e3,
            Parameter::Angle(_) => s.node_offset_turn,
            Parameter::Bx | Parameter::By => s.node_offset_em * 1e3,
        })
        .collect()
}

/// The node to go to from `(cond, state)` towards `begin`, and the leg there: `begin`
/// where its leg stays clear, else the best-ranked of it, `begin` refined within the
/// node's bounds, and (where neither leg is clear) each parameter pushed to either bound.
fn node_and_leg(
    m: &PathMove,
    ts: &TransitionSettings,
    (cond, state): (&Condition, &SampleState),
    begin: &Condition,
) -> (Condition, TransitionResult) {
    let leg = simulate(m.ev, cond, begin, m.pose, state, ts);
    if leg.is_safe(ts) && leg.min_clearance >= m.path.clear_enough {
        return (begin.clone(), leg);
    }
    // The refinement's own parameters (refine_within), so the bounds match them.
    let em_free = m.em_allowed && m.ev.rig.electromagnet.max_field_mt > 0.0;
    let params = Parametrisation::for_condition(begin, m.ev.rig, em_free);
    let x = params.to_vector(begin);
    let half = node_bounds(&params, m.path);
    let bounds = ParameterBounds {
        lower: x.iter().zip(&half).map(|(v, h)| v - h).collect(),
        upper: x.iter().zip(&half).map(|(v, h)| v + h).collect(),
    };
    let step = StepSamples {
        poses: std::slice::from_ref(m.pose),
        first: Some(&state.eq),
        em_allowed: m.em_allowed,
        counted: None,
    };
    let refined = refine_within(m.ev, begin, &step, Some(&bounds), &m.path.refine);
    let mut best = (begin.clone(), leg);
    if refined.accepted > 0 {
        let other = simulate(m.ev, cond, &refined.condition, m.pose, state, ts);
        if other.is_better_than(&best.1, ts) {
            best = (refined.condition, other);
        }
    }
    if best.1.is_safe(ts) && best.1.min_clearance >= m.path.clear_enough {
        return best;
    }
    // Where the robot lies on a wall the linearisation is flat: each parameter pushed to
    // either end of the node's bounds (a pattern search), every leg simulated.
    let tried: Vec<(Condition, TransitionResult)> = (0..2 * x.len())
        .into_par_iter()
        .map(|j| {
            let mut xj = x.clone();
            xj[j / 2] += if j % 2 == 0 {
                half[j / 2]
            } else {
                -half[j / 2]
            };
            let mut c = params.apply(begin, &xj);
            clamp_to_rig(m.ev, &mut c);
            let leg = simulate(m.ev, cond, &c, m.pose, state, ts);
            (c, leg)
        })
        .collect();
    for t in tried {
        if t.1.is_better_than(&best.1, ts) {
            best = t;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::condition::PlacedMagnet;
    use crate::plan::test_lumen::ChannelBench;
    use crate::plan::transition::replay;
    use nalgebra::{Point3, Vector2};

    fn one_magnet(x: f64, y: f64, angle: f64) -> Condition {
        Condition {
            magnets: vec![PlacedMagnet {
                arm: 0,
                center: Point3::new(x, y, 0.0),
                angle,
            }],
            em: Vector2::zeros(),
        }
    }

    #[test]
    fn a_path_ends_at_the_new_condition_in_short_legs_and_replays_exactly() {
        let bench = ChannelBench::new(0.0);
        let (_, ev) = bench.free_and_walled(2e-3);
        let pose = ev.pose(0.05);
        let a = one_magnet(0.04, 0.014, 1.5);
        let b = one_magnet(0.035, -0.016, -1.2);
        let start = ev.sample(&a, &ev.sources(&a), &pose, None);
        let (ts, path) = (TransitionSettings::default(), PathSettings::default());
        for lift in [0.0, low_lift(&bench.rig)] {
            for sequence in Sequence::ALL {
                let m = PathMove {
                    ev: &ev,
                    pose: &pose,
                    start: &start,
                    em_allowed: false,
                    lift,
                    sequence,
                    transition: &ts,
                    path: &path,
                    give_up_below: f64::NEG_INFINITY,
                };
                let made = path_move(&m, &a, &b).expect("never given up");
                assert_eq!(made.legs.last().map(|l| &l.to), Some(&b));
                assert!(made.legs.len() >= 2 && made.legs.len() <= 2 * path.max_legs + 1);
                // No leg moves a magnet further than a node's spacing and the two nodes'
                // offsets from their references (each within twice the bounds, per
                // coordinate).
                let mut at = a.clone();
                let most = path.node_travel + 2.0 * (2.0 * path.node_offset) * 2f64.sqrt();
                for leg in &made.legs {
                    let travel = at.travel_to(&leg.to);
                    assert!(
                        travel <= most + 1e-9,
                        "{travel} m, lift {lift} {sequence:?}"
                    );
                    at = leg.to.clone();
                }
                let again = replay(&ev, &a, &made.legs, &pose, &start, &ts).expect("legs");
                assert_eq!(again.min_clearance, made.min_clearance);
                assert_eq!(again.end.eq.centerline, made.end.eq.centerline);
            }
        }
    }

    #[test]
    fn a_path_keeps_off_the_wall_a_move_that_presses_the_robot_on_it() {
        let bench = ChannelBench::new(0.0);
        let (_, ev) = bench.free_and_walled(2e-3);
        let pose = ev.pose(0.05);
        // The magnet goes from below the free part's middle to below and beyond its tip,
        // turning an eighth of a turn, lifted just over the phantom on the way: moved so
        // it pulls the tip onto the wall.
        let a = one_magnet(0.030, -0.014, 1.5 * std::f64::consts::PI);
        let b = one_magnet(0.060, -0.020, 1.25 * std::f64::consts::PI);
        let start = ev.sample(&a, &ev.sources(&a), &pose, None);
        let (ts, path) = (TransitionSettings::default(), PathSettings::default());
        let lift = low_lift(&bench.rig);
        let lifted = TransitionSettings { lift, ..ts };
        let plain = simulate(&ev, &a, &b, &pose, &start, &lifted);
        assert!(start.clearance > 1.5e-3 && plain.end.clearance > 1.2e-3);
        assert!(plain.is_safe(&ts) && plain.min_clearance <= ts.contact_clearance + 1e-6);
        let m = PathMove {
            ev: &ev,
            pose: &pose,
            start: &start,
            em_allowed: false,
            lift,
            sequence: Sequence::Together,
            transition: &ts,
            path: &path,
            give_up_below: f64::NEG_INFINITY,
        };
        let made = path_move(&m, &a, &b).expect("never given up");
        assert!(made.is_clean(&ts), "{} mm", made.min_clearance * 1e3);
        assert!(made.min_clearance > plain.min_clearance + 0.8e-3);
        // Given up where it cannot beat a move that touches.
        let strict = PathMove {
            give_up_below: made.min_clearance + 1e-6,
            ..m
        };
        assert!(path_move(&strict, &a, &b).is_none());
    }
}
