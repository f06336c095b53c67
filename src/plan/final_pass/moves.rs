//! The move into a step's kept candidate, made in full: straight or lifted, through a
//! waypoint, planned as a path ([`super::super::path_move`]) and, where no path of those
//! is clean, relayed through a holder ([`super::super::relay`]).

use super::super::condition::Condition;
use super::super::evaluate::SampleState;
use super::super::path_move::{PathMove, Sequence, best_path_move};
use super::super::planner::PlannedStep;
use super::super::relay::{Relay, relay_move};
use super::super::transition::{TransitionResult, TransitionSettings, simulate, split_move};
use super::FinalPass;
use super::making::Making;

impl Making<'_, '_> {
    /// The move into `cond` in full on the route it was ranked on (straight, or lifted
    /// over the robot): bisected and reordered where it jumps. Where it is still not clean
    /// (it jumps, leaves the route, brings a magnet inside the minimum gap or presses the
    /// robot on a wall), the best of it, the move split through a waypoint (one of the
    /// pool's conditions that hold the robot best at this depth) and the move on the
    /// other route: safe first, then the furthest from the walls; then, while still not
    /// clean, the move planned as a path ([`best_path_move`]) and relayed through a
    /// holder ([`relay_move`]).
    pub(super) fn full_move(
        &self,
        (prev, start): (&PlannedStep, &SampleState),
        cond: &Condition,
        lifted: bool,
    ) -> TransitionResult {
        let FinalPass {
            settings, mover, ..
        } = self.pass;
        let range = self.range;
        let run =
            |ts: &TransitionSettings| simulate(mover, &prev.condition, cond, &range[0], start, ts);
        let (straight, over) = (settings.transition, settings.transition.lifted());
        let (first, other) = if lifted {
            (over, straight)
        } else {
            (straight, over)
        };
        let ranked = run(&first);
        if ranked.is_clean(&settings.transition) {
            return ranked;
        }
        let via = self.waypoints();
        let (split, other) = rayon::join(
            || {
                split_move(
                    mover,
                    &prev.condition,
                    cond,
                    &via,
                    &range[0],
                    start,
                    &settings.transition,
                )
            },
            || run(&other),
        );
        let best = [split, Some(other)]
            .into_iter()
            .flatten()
            .fold(ranked, |best, m| {
                if m.is_better_than(&best, &settings.transition) {
                    m
                } else {
                    best
                }
            });
        let ts = &settings.transition;
        let Some(path) = settings.path_move.as_ref() else {
            return best;
        };
        if best.is_clean(ts) || start.clearance < ts.contact_clearance {
            return best;
        }
        let m = PathMove {
            ev: mover,
            pose: &range[0],
            start,
            em_allowed: self.cands.allowed,
            lift: 0.0,
            sequence: Sequence::Together,
            transition: ts,
            path,
            give_up_below: ts.contact_clearance,
        };
        // Planned as a path only where the robot ends the move clear: no path to a robot
        // on a wall can be clean.
        let best = if best.end.clearance >= ts.contact_clearance {
            best_path_move(&m, &prev.condition, cond, best)
        } else {
            best
        };
        if best.is_clean(ts) {
            return best;
        }
        let relay = Relay {
            path: m,
            refine: &settings.refine,
        };
        relay_move(&relay, &prev.condition, cond, &via, best)
    }

    /// The pool's conditions that hold the robot best at the step's first depth: the
    /// waypoints of a split move and the relay's helpers, best first
    /// ([`PlanSettings::transition_waypoints`](super::super::planner::PlanSettings) of them).
    fn waypoints(&self) -> Vec<Condition> {
        let FinalPass {
            settings,
            rows,
            pool,
            ..
        } = self.pass;
        let k = self.iv.start;
        let mut via: Vec<(f64, usize)> = rows
            .iter()
            .enumerate()
            .filter(|(_, row)| row[k] > f64::NEG_INFINITY)
            .map(|(ci, row)| (row[k], ci))
            .collect();
        via.sort_by(|a, b| b.0.total_cmp(&a.0));
        via.iter()
            .take(settings.transition_waypoints)
            .map(|&(_, ci)| pool[ci].clone())
            .collect()
    }
}
