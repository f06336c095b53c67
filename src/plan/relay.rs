//! Moves relayed through a holder. A magnet cannot pass over the vessel in the plane (it
//! must keep out of the lumen, [`super::keep_out`]), so where a move takes a magnet to the
//! other side of the vessel it is lifted over it, and while it is away its field is gone.
//! Where both magnets cross, or the one that stays cannot hold the robot by itself where it
//! stands, the direct move and every path near it ([`super::path_move`]) leave the robot
//! unheld for a while, and in a bend it relaxes onto a wall. A relay moves the robot into
//! a holder first: one of the two conditions' magnets alone (the other parked), placed to
//! hold the robot by itself at this depth ([`holders`]), and from there on into the new
//! condition, so that one magnet moves at a time while the other holds the robot.
//!
//! Written by hand: which magnet holds and where follows from the robot's equilibrium on
//! its branch at this depth, which no general motion planner knows.

use rayon::prelude::*;

use super::condition::Condition;
use super::evaluate::SampleState;
use super::path_move::{PathMove, best_path_move};
use super::refine::{RefineSettings, refine_from};
use super::transition::{TransitionResult, chain, simulate};

/// What [`relay_move`] needs besides the two conditions.
#[derive(Debug, Clone, Copy)]
pub struct Relay<'a> {
    /// The move's evaluator, depth, starting state, electromagnet permission, legs'
    /// simulation and path settings ([`PathMove`]; its lift, sequence and give-up are
    /// chosen by [`best_path_move`] for each leg).
    pub path: PathMove<'a>,
    /// How a holder is refined from its seed.
    pub refine: &'a RefineSettings,
}

/// A condition that holds the robot by itself (one magnet) at a move's depth.
#[derive(Debug, Clone, PartialEq)]
pub struct Holder {
    /// The condition: one magnet, the electromagnet as in the condition it came from.
    pub condition: Condition,
    /// The robot's clearance under it, continued from its state before the move, m.
    pub clearance: f64,
}

/// Most holders a relay tries ([`holders`]): on the default serpentine four leave a move
/// touching that six keep clear, and all of them (up to ten) cost a quarter more planning
/// time for the same figures.
pub const MAX_HOLDERS: usize = 6;

/// The holders of the move from `from` to `to`: each magnet of either condition alone, and
/// each magnet of `helpers` (conditions that hold the robot well at this depth) alone (a
/// magnet fetched to hold the robot while the other moves); each refined at the move's
/// depth from the robot's state before it ([`refine_from`]) so that it holds the robot as
/// far from the walls as it can by itself. Those that do not hold it clear of them are
/// left out; of the rest, the [`MAX_HOLDERS`] that hold it furthest from the walls, best
/// first.
pub fn holders(r: &Relay, from: &Condition, to: &Condition, helpers: &[Condition]) -> Vec<Holder> {
    let m = &r.path;
    let mut seeds: Vec<Condition> = [from, to]
        .into_iter()
        .chain(helpers)
        .flat_map(|c| c.magnets.iter().map(|g| c.with_magnet_alone(g.arm)))
        .filter(|h| h != from && h != to)
        .collect();
    seeds.dedup();
    let pose = std::slice::from_ref(m.pose);
    let mut found: Vec<Holder> = seeds
        .par_iter()
        .map(|seed| {
            let h = refine_from(m.ev, seed, pose, Some(&m.start.eq), m.em_allowed, r.refine);
            Holder {
                condition: h.condition,
                clearance: h.min_clearance,
            }
        })
        .filter(|h| h.clearance >= m.transition.contact_clearance)
        .collect();
    found.sort_by(|a, b| b.clearance.total_cmp(&a.clearance));
    found.truncate(MAX_HOLDERS);
    found
}

/// The move from `from` (the robot in `r.path.start`) to `to` relayed through each of its
/// [`holders`] (with `helpers`) in parallel ([`relay_through`]); a holder whose leg in is
/// not clean is dropped. The best of the relays and `best`, the move it would replace.
pub fn relay_move(
    r: &Relay,
    from: &Condition,
    to: &Condition,
    helpers: &[Condition],
    best: TransitionResult,
) -> TransitionResult {
    let ts = r.path.transition;
    let relays: Vec<TransitionResult> = holders(r, from, to, helpers)
        .par_iter()
        .filter_map(|h| relay_through(r, from, h, to))
        .collect();
    let mut best = best;
    for m in relays {
        if m.is_better_than(&best, ts) {
            best = m;
        }
    }
    best
}

/// The move from `from` (the robot in `r.path.start`) to `to` through `holder`: into it,
/// then on from wherever that leaves the robot, each leg straight or, where that is not
/// clean, planned as a path ([`best_path_move`]). `None` where the leg into the holder is
/// not clean.
pub fn relay_through(
    r: &Relay,
    from: &Condition,
    holder: &Holder,
    to: &Condition,
) -> Option<TransitionResult> {
    let into = leg(r, from, r.path.start, &holder.condition);
    into.is_clean(r.path.transition).then(|| {
        let on = leg(r, &holder.condition, &into.end, to);
        chain(into, on)
    })
}

/// One leg of a relay: straight, all sources together (reordered where one jumps), or
/// planned as a path where that is not clean and the robot ends it clear of the walls.
fn leg(r: &Relay, from: &Condition, start: &SampleState, to: &Condition) -> TransitionResult {
    let m = PathMove { start, ..r.path };
    let ts = m.transition;
    let straight = simulate(m.ev, from, to, m.pose, start, ts);
    if straight.is_clean(ts) || straight.end.clearance < ts.contact_clearance {
        return straight;
    }
    best_path_move(&m, from, to, straight)
}
