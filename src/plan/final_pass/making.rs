//! One step being made from one partial plan ([`Making`]): its candidates previewed, the
//! kept one made (its move in full: [`super::moves`]),
//! its samples, and the lift-off.

use rayon::prelude::*;

use super::super::bound::{CLEAR_ALONE_MARGIN, holds_clear};
use super::super::condition::Condition;
use super::super::evaluate::SampleState;
use super::super::evolve::evolve;
use super::super::insertion::SamplePose;
use super::super::planner::PlannedStep;
use super::super::refine::{StepSamples, refine_from, refine_over, step_score};
use super::super::segment::Interval;
use super::super::transition::simulate;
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
            sound: samples.iter().all(SampleState::is_sound),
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
        let keeps = l.limits
            && !l.snaps
            && (l.sound || !m.sound)
            && l.min_clearance >= m.min_clearance - LIFT_OFF_SLACK;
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
