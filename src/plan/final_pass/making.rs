//! One step being made from one partial plan ([`Making`]): its candidates previewed, the
//! kept one's move in full (straight, lifted, through a waypoint, or planned as a path),
//! its samples, and the lift-off.

use rayon::prelude::*;

use super::super::bound::{CLEAR_ALONE_MARGIN, holds_clear};
use super::super::condition::Condition;
use super::super::evaluate::SampleState;
use super::super::evolve::evolve;
use super::super::insertion::SamplePose;
use super::super::path_move::{PathMove, PathSettings, Sequence, low_lift, path_move};
use super::super::planner::PlannedStep;
use super::super::refine::{StepSamples, refine_from, refine_over, step_score};
use super::super::segment::Interval;
use super::super::transition::{TransitionResult, TransitionSettings, simulate, split_move};
use super::beam::avoidable_in;
use super::choice::{Made, Tried};
use super::{FinalPass, StepCandidates};

/// One step being made from one partial plan: what its candidates are ranked, moved into
/// and made with.
#[derive(Clone, Copy)]
pub(super) struct Making<'s, 'a> {
    pub(super) pass: &'s FinalPass<'a>,
    pub(super) iv: &'s Interval,
    /// The step's sample poses.
    pub(super) range: &'s [SamplePose],
    /// The step before, and the robot's state at its end, where this step's move begins.
    pub(super) prev: Option<(&'s PlannedStep, &'s SampleState)>,
    pub(super) cands: &'s StepCandidates,
}

impl Making<'_, '_> {
    /// The routes a candidate's move is ranked on (whether lifted over the robot). With
    /// the evolution on, both; by default only straight in, for speed (the lifted move
    /// is still made where the straight one is not safe).
    pub(super) fn routes(&self) -> &'static [bool] {
        if self.pass.settings.evolve.is_some() && self.prev.is_some() {
            &[false, true]
        } else {
            &[false]
        }
    }

    /// `c` refined over the step from the robot's state at its start, where that improves
    /// it: the condition and its refined minimum clearance.
    pub(super) fn continued(&self, c: &Condition) -> Option<(Condition, Option<f64>)> {
        let (_, start) = self.prev?;
        let settings = self.pass.settings;
        let r = refine_from(
            self.pass.fine_ev,
            c,
            self.range,
            Some(&start.eq),
            self.cands.allowed,
            &settings.refine,
        );
        (r.accepted > 0).then_some((r.condition, Some(r.min_clearance)))
    }

    /// A candidate ranked: its move previewed, its samples followed on from there.
    pub(super) fn preview(
        &self,
        (condition, refined_score): (Condition, Option<f64>),
        lifted: bool,
    ) -> Tried {
        let FinalPass {
            settings,
            mover,
            rank_ev,
            ..
        } = self.pass;
        let range = self.range;
        let (samples, transition) = match self.prev {
            None => (rank_ev.run_in_lumen(&condition, range, None), None),
            Some((prev, start)) => {
                // The magnets move at the previous step's last depth (simulated at the
                // search's fidelity, for speed; previewed here, in full for the one kept).
                let tr = simulate(
                    mover,
                    &prev.condition,
                    &condition,
                    &range[0],
                    start,
                    &if lifted {
                        settings.transition.lifted().preview()
                    } else {
                        settings.transition.preview()
                    },
                );
                let v = rank_ev.run_in_lumen(&condition, range, Some(&tr.end.eq));
                (v, Some(tr))
            }
        };
        // A move that takes the robot into another branch is as bad as a step that does.
        let on_route = transition.as_ref().is_none_or(|t| !t.off_route);
        let step = if on_route {
            step_score(&samples, &condition, self.cands.allowed)
        } else {
            f64::NEG_INFINITY
        };
        let nominal = if step > f64::NEG_INFINITY {
            samples
                .iter()
                .map(|s| s.nominal_clearance)
                .fold(f64::INFINITY, f64::min)
        } else {
            step
        };
        Tried {
            step,
            nominal,
            clean: transition
                .as_ref()
                .is_none_or(|t| t.is_clean(&settings.transition)),
            move_min: transition
                .as_ref()
                .map_or(f64::INFINITY, |t| t.min_clearance),
            touching: samples.iter().filter(|s| s.wall_force > 0.0).count(),
            condition,
            refined_score,
            lifted,
        }
    }

    /// The evolutionary search (when on) for a step the refinement holds poorly, followed
    /// from the robot's state at the step's start: from the centred shape its optima are
    /// often branches the robot cannot reach (from where it is, it snaps towards a magnet
    /// instead). Even switched on at once from there, the best often cannot be reached by
    /// moving the magnets, so each run's best few join the candidates, each ranked on
    /// both routes, and the best of those refined from the robot's state as well.
    pub(super) fn evolved(&self) -> Option<Vec<Tried>> {
        let FinalPass {
            settings,
            sampler,
            fine_ev,
            ..
        } = self.pass;
        let (range, cands) = (self.range, self.cands);
        let es = settings.evolve.as_ref()?;
        if cands.list.first().is_some_and(|c| c.1 >= es.below) {
            return None;
        }
        let first = self.prev.map(|(_, s)| &s.eq);
        let found = evolve(sampler, settings.strategy, range, cands.allowed, first, es);
        let routes = self.routes();
        let mut ranked: Vec<Tried> = found
            .found
            .par_iter()
            .flat_map_iter(|c| {
                routes
                    .iter()
                    .map(|&lifted| self.preview((c.condition.clone(), None), lifted))
            })
            .collect();
        let top = (0..ranked.len()).max_by(|&a, &b| ranked[a].step.total_cmp(&ranked[b].step))?;
        if ranked[top].step == f64::NEG_INFINITY {
            return None;
        }
        let r = refine_from(
            fine_ev,
            &ranked[top].condition,
            range,
            first,
            cands.allowed,
            &settings.refine,
        );
        let lifted = ranked[top].lifted;
        ranked.push(self.preview((r.condition, Some(r.min_clearance)), lifted));
        Some(ranked)
    }

    /// The move into `cond` in full on the route it was ranked on (straight, or lifted
    /// over the robot): bisected and reordered where it jumps. Where it is still not clean
    /// (it jumps, leaves the route, brings a magnet inside the minimum gap or presses the
    /// robot on a wall), the best of it, the move split through a waypoint (one of the
    /// pool's conditions that hold the robot best at this depth) and the move on the
    /// other route: safe first, then the furthest from the walls.
    pub(super) fn full_move(
        &self,
        (prev, start): (&PlannedStep, &SampleState),
        cond: &Condition,
        lifted: bool,
    ) -> TransitionResult {
        let FinalPass {
            settings,
            rows,
            pool,
            mover,
            ..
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
        let k = self.iv.start;
        let mut via: Vec<(f64, usize)> = rows
            .iter()
            .enumerate()
            .filter(|(_, row)| row[k] > f64::NEG_INFINITY)
            .map(|(ci, row)| (row[k], ci))
            .collect();
        via.sort_by(|a, b| b.0.total_cmp(&a.0));
        let via: Vec<Condition> = via
            .iter()
            .take(settings.transition_waypoints)
            .map(|&(_, ci)| pool[ci].clone())
            .collect();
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
        let ends_clear = |s: &SampleState| s.clearance >= settings.transition.contact_clearance;
        match &settings.path_move {
            Some(path)
                if !best.is_clean(&settings.transition)
                    && ends_clear(start)
                    && ends_clear(&best.end) =>
            {
                self.path_moves((prev, start), cond, path, best)
            }
            _ => best,
        }
    }

    /// The move into `cond` planned as a path ([`path_move`]) along the reference routes
    /// (lifted just over the phantom ([`low_lift`]), lifted in full and straight, the
    /// sources together or one at a time either way), two at a time in parallel until one
    /// is clean; the best of them and `best`. A route is given up as soon as it touches a
    /// wall. None is tried where the robot touches one before the move or where the move
    /// leaves it: no path between can be clean.
    pub(super) fn path_moves(
        &self,
        (prev, start): (&PlannedStep, &SampleState),
        cond: &Condition,
        path: &PathSettings,
        best: TransitionResult,
    ) -> TransitionResult {
        let ts = &self.pass.settings.transition;
        let low = low_lift(self.pass.mover.rig);
        let full = (ts.lift_height > low).then_some(ts.lift_height);
        let routes: Vec<(f64, Sequence)> = Sequence::ALL
            .into_iter()
            .flat_map(|q| [Some(low), full, Some(0.0)].map(|l| l.map(|l| (l, q))))
            .flatten()
            .collect();
        // A route that touches a wall is no cleaner than `best`: given up there.
        let give_up_below = ts.contact_clearance;
        let along = |&(lift, sequence): &(f64, Sequence)| {
            let m = PathMove {
                ev: self.pass.mover,
                pose: &self.range[0],
                start,
                em_allowed: self.cands.allowed,
                lift,
                sequence,
                transition: ts,
                path,
                give_up_below,
            };
            path_move(&m, &prev.condition, cond)
        };
        let mut best = best;
        for pair in routes.chunks(2) {
            let made: Vec<TransitionResult> = pair.par_iter().filter_map(along).collect();
            for m in made {
                if m.is_better_than(&best, ts) {
                    best = m;
                }
            }
            if best.is_clean(ts) {
                break;
            }
        }
        best
    }

    /// The candidate `t` (index `pick`) made for real: its move in full, then its samples
    /// with the plan's own solver from wherever that move leaves the robot (candidates
    /// were ranked on a preview of the move, with the refinement's 1 mm rod).
    pub(super) fn make(&self, t: &Tried, pick: usize) -> Made {
        let ts = &self.pass.settings.transition;
        let cond = &t.condition;
        let transition = self.prev.map(|p| self.full_move(p, cond, t.lifted));
        let samples =
            self.pass
                .fin
                .run_in_lumen(cond, self.range, transition.as_ref().map(|t| &t.end.eq));
        Made {
            pick,
            min_clearance: samples
                .iter()
                .map(|s| s.clearance)
                .fold(f64::INFINITY, f64::min),
            limits: transition.as_ref().is_none_or(|t| t.keeps_rig_limits(ts)),
            safe: transition.as_ref().is_none_or(|t| t.is_safe(ts)),
            clean: transition.as_ref().is_none_or(|t| t.is_clean(ts)),
            snaps: transition.as_ref().is_some_and(|t| t.snaps_through(ts)),
            transition,
            samples,
            lift_off: None,
        }
    }

    /// A lift-off, where the made step `m` rests on a wall at a depth that something holds
    /// the robot clear of (`clear_at`, [`step_clear_at`]): its condition refined again
    /// over the step, from where the move leaves the robot, with the walls and their
    /// reaction charged, the depths that nothing holds clear left out; made, and kept if
    /// it rests on such walls at fewer samples, keeps the move's limits and holds the
    /// step's minimum.
    pub(super) fn lift_off(&self, tried: &[Tried], clear_at: &[f64], m: Made) -> Made {
        let FinalPass {
            settings,
            fin,
            rank_ev,
            ..
        } = self.pass;
        let before = avoidable_in(&m.samples, clear_at);
        let Some(start) = m.transition.as_ref().filter(|_| before > 0) else {
            return m;
        };
        let radius = fin.robot_radius();
        let counted: Vec<bool> = clear_at
            .iter()
            .map(|&c| c >= radius + CLEAR_ALONE_MARGIN)
            .collect();
        let step = StepSamples {
            poses: self.range,
            first: Some(&start.end.eq),
            em_allowed: self.cands.allowed,
            counted: Some(&counted),
        };
        let r = refine_over(rank_ev, &tried[m.pick].condition, &step, &settings.refine);
        if r.accepted == 0 {
            return m;
        }
        let refit = Tried {
            condition: r.condition,
            ..tried[m.pick].clone()
        };
        let l = Made {
            lift_off: Some((refit.condition.clone(), r.min_clearance)),
            ..self.make(&refit, m.pick)
        };
        let keeps = l.limits && !l.snaps && l.min_clearance >= m.min_clearance - LIFT_OFF_SLACK;
        if keeps && avoidable_in(&l.samples, clear_at) < before {
            l
        } else {
            m
        }
    }

    /// Whether the step before ends on a wall that nothing else held the robot clear of
    /// (`clear_at[0]`) and the move into `m` lifts it off at the same depth: that contact
    /// is avoidable too, and known only now.
    pub(super) fn releases(&self, clear_at: &[f64], m: &Made) -> bool {
        self.prev.is_some_and(|(_, last)| {
            let lifted = m
                .samples
                .first()
                .is_some_and(|s| s.is_sound() && holds_clear(s.clearance, last));
            last.wall_force > 0.0 && lifted && !holds_clear(clear_at[0], last)
        })
    }
}

/// How much lower a lift-off may leave the step's minimum, m: a step with contact that
/// nothing avoids keeps its minimum at the contact distance, and pressing there a little
/// harder is no loss.
const LIFT_OFF_SLACK: f64 = 1e-6;
