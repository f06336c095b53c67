//! A move between two conditions at one insertion depth, made in full: straight or lifted,
//! through a waypoint, planned as a path ([`super::path_move`]) and, where no path of
//! those is clean, relayed through a holder ([`super::relay`]). The step plans' moves
//! between steps are made so, and so are a continuous plan's links that cannot be made
//! while the robot advances ([`super::continuous`]).

use super::condition::Condition;
use super::evaluate::{Evaluator, SampleState};
use super::insertion::SamplePose;
use super::path_move::{PathMove, Sequence, best_path_move};
use super::planner::PlanSettings;
use super::relay::{Relay, relay_move};
use super::transition::{TransitionResult, TransitionSettings, simulate, split_move};

/// Where and with what a move is made.
#[derive(Clone, Copy)]
pub(crate) struct MoveSite<'a> {
    /// The moves' evaluator (walls pushing back).
    pub(crate) ev: &'a Evaluator<'a>,
    /// The insertion depth the move is made at.
    pub(crate) pose: &'a SamplePose,
    /// The robot's equilibrium under the old condition there.
    pub(crate) start: &'a SampleState,
    /// Whether the electromagnet may be on at this depth.
    pub(crate) em_allowed: bool,
    /// The moves' simulation, path and relay settings.
    pub(crate) settings: &'a PlanSettings,
}

/// A move made so far ([`MoveSite::direct_move`], [`MoveSite::further`]): the best of it
/// and what its later stages need.
pub(crate) struct MoveSoFar {
    /// The best move made so far.
    pub(crate) best: TransitionResult,
    /// The waypoints it was split through: the relay's helpers.
    via: Vec<Condition>,
    /// The next stage to try.
    next: Stage,
}

/// The stages of a full move after the direct one, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stage {
    Path,
    Relay,
    Done,
}

impl MoveSite<'_> {
    /// The move from `from` to `to` in full, first on the route `lifted` says (over the
    /// robot, or straight): bisected and reordered where it jumps. Where it is still not
    /// clean (it jumps, leaves the route, brings a magnet inside the minimum gap or presses
    /// the robot on a wall), the best of it, the move split through a waypoint (one of
    /// `waypoints()`, conditions that hold the robot best at this depth, best first) and
    /// the move on the other route: safe first, then the furthest from the walls; then,
    /// while still not clean, the move planned as a path ([`best_path_move`]) and relayed
    /// through a holder ([`relay_move`]). `waypoints` is only called where the first move
    /// is not clean.
    pub(crate) fn full_move(
        &self,
        from: &Condition,
        to: &Condition,
        lifted: bool,
        waypoints: &dyn Fn() -> Vec<Condition>,
    ) -> TransitionResult {
        let mut made = self.direct_move(from, to, lifted, waypoints);
        while !made.is_made() {
            made = self.further(made, from, to);
        }
        made.best
    }

    /// The first stage of [`MoveSite::full_move`]: the move on the route `lifted` says,
    /// and where that is not clean the best of it, the move through a waypoint and the
    /// move on the other route.
    pub(crate) fn direct_move(
        &self,
        from: &Condition,
        to: &Condition,
        lifted: bool,
        waypoints: &dyn Fn() -> Vec<Condition>,
    ) -> MoveSoFar {
        let ts = &self.settings.transition;
        let run = |ts: &TransitionSettings| simulate(self.ev, from, to, self.pose, self.start, ts);
        let (straight, over) = (*ts, ts.lifted());
        let (first, other) = if lifted {
            (over, straight)
        } else {
            (straight, over)
        };
        let ranked = run(&first);
        if ranked.is_clean(ts) {
            return MoveSoFar {
                best: ranked,
                via: Vec::new(),
                next: Stage::Done,
            };
        }
        let via = waypoints();
        let (split, other) = rayon::join(
            || split_move(self.ev, from, to, &via, self.pose, self.start, ts),
            || run(&other),
        );
        let best = [split, Some(other)]
            .into_iter()
            .flatten()
            .fold(
                ranked,
                |best, m| {
                    if m.is_better_than(&best, ts) { m } else { best }
                },
            );
        // No path from a robot on a wall can be clean, nor a relay (its first leg).
        let next = if best.is_clean(ts)
            || self.settings.path_move.is_none()
            || self.start.clearance < ts.contact_clearance
        {
            Stage::Done
        } else {
            Stage::Path
        };
        MoveSoFar { best, via, next }
    }

    /// The next stage of the move `made` from `from` to `to`, where it is not clean yet:
    /// planned as a path, then relayed ([`MoveSoFar::is_made`] once none is left).
    pub(crate) fn further(&self, made: MoveSoFar, from: &Condition, to: &Condition) -> MoveSoFar {
        let ts = &self.settings.transition;
        let (stage, path) = match (made.next, self.settings.path_move.as_ref()) {
            (Stage::Done, _) | (_, None) => return made.done(),
            _ if made.best.is_clean(ts) => return made.done(),
            (stage, Some(path)) => (stage, path),
        };
        let m = PathMove {
            ev: self.ev,
            pose: self.pose,
            start: self.start,
            em_allowed: self.em_allowed,
            lift: 0.0,
            sequence: Sequence::Together,
            transition: ts,
            path,
            give_up_below: ts.contact_clearance,
        };
        let MoveSoFar { best, via, .. } = made;
        match stage {
            // Planned as a path only where the robot ends the move clear: no path to a
            // robot on a wall can be clean.
            Stage::Path => MoveSoFar {
                best: if best.end.clearance >= ts.contact_clearance {
                    best_path_move(&m, from, to, best)
                } else {
                    best
                },
                via,
                next: Stage::Relay,
            },
            _ => {
                let relay = Relay {
                    path: m,
                    refine: &self.settings.refine,
                };
                MoveSoFar {
                    best: relay_move(&relay, from, to, &via, best),
                    via,
                    next: Stage::Done,
                }
            }
        }
    }
}

impl MoveSoFar {
    /// Whether every stage the move needs is made.
    pub(crate) fn is_made(&self) -> bool {
        self.next == Stage::Done
    }

    fn done(self) -> MoveSoFar {
        MoveSoFar {
            next: Stage::Done,
            ..self
        }
    }
}
