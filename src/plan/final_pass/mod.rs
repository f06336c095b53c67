//! The final pass: the robot's real branch through every step and transition, in order.
//! Each step takes the candidate whose move from the step before, and whose samples
//! followed on from wherever that move leaves the robot, keep it furthest from the walls
//! (holding the previous condition, and conditions refined from the robot's own state,
//! among the candidates); with a beam, the few best partial plans go on instead of one.
//! What it makes is what the plan reports, solved with the walls pushing back.
//!
//! Contact is avoided wherever something holds the robot clear at that depth: the
//! per-depth witness, or the plan's own sample there. A step made resting on a wall at
//! such a depth has its condition refined once more with the walls, from the robot's state
//! (a lift-off); where a step's last samples rest on such a wall, the next step is also
//! made from a sample or more earlier (a handoff), and the beam keeps whichever leaves
//! fewer of them.

mod beam;
mod candidates;
mod choice;
mod making;
mod moves;

use rayon::prelude::*;

use super::bound::{FromRobot, Witness, better_of, on_avoidable_wall};
use super::condition::Condition;
use super::evaluate::{Evaluator, SampleState};
use super::insertion::SamplePose;
use super::planner::{PlanSettings, PlannedStep, Progress};
use super::search::feasible;
use super::segment::Interval;
use super::transition::{TransitionResult, simulate};
use crate::field::FieldModel;
use beam::{Child, Partial, hands_off, remeasure, step_clear_at};
use choice::{choose, make_first_passing};
use making::Making;

/// What the final pass works with: the plan's settings and samples, the pool the
/// segmentation scored, and the evaluators of each fidelity.
pub(super) struct FinalPass<'a> {
    pub(super) settings: &'a PlanSettings,
    /// Every sample's pose, in insertion order.
    pub(super) poses: &'a [SamplePose],
    /// Every sample's clearance with the robot on the centerline, m.
    pub(super) ideal: &'a [f64],
    /// Each pool condition's clearance at every sample (the segmentation's rows), m.
    pub(super) rows: &'a [Vec<f64>],
    /// The pool's conditions, in the order of `rows`.
    pub(super) pool: &'a [Condition],
    /// The global search's evaluator (for the evolution, when on).
    pub(super) sampler: &'a Evaluator<'a>,
    /// The fine refinement's evaluator (no walls).
    pub(super) fine_ev: &'a Evaluator<'a>,
    /// The plan's own: exact field, default rod, walls.
    pub(super) fin: &'a Evaluator<'a>,
    /// The moves': the search's rod, with walls.
    pub(super) mover: &'a Evaluator<'a>,
    /// The candidates' ranking: the refinement's rod, with walls.
    pub(super) rank_ev: &'a Evaluator<'a>,
    /// Each depth's witness of the per-depth bound ([`super::bound::witnesses`]).
    pub(super) witness: &'a [Option<Witness>],
    /// Whether the electromagnet may be on at each sample.
    pub(super) em_ok: &'a [bool],
}

impl FinalPass<'_> {
    /// The plan's steps over `steps` (the segmentation's), each from its `refined`
    /// candidates, carrying the beam. Where a partial plan's last step ends resting on a
    /// wall that something holds the robot clear of (the witness, or the next step's move
    /// lifting it off), the next step is also made as handoffs: moved into 1, 2, ... up
    /// to [`PlanSettings::max_boundary_shift`] samples earlier, the step before ending
    /// there; where the move into it puts the robot on such a wall, also as holds: the
    /// step before held that many samples longer ([`FinalPass::extend`]). They compete in
    /// the beam like any candidates.
    pub(super) fn run(
        &self,
        steps: &[Interval],
        refined: &[StepCandidates],
        progress: &dyn Progress,
    ) -> Vec<PlannedStep> {
        let mut beam: Vec<Partial> = vec![Partial::default()];
        for (iv, cands) in steps.iter().zip(refined) {
            let extended: Vec<Vec<(Option<Partial>, Vec<Child>)>> =
                beam.par_iter().map(|p| self.extend(p, iv, cands)).collect();
            let mut parents = beam;
            let mut children: Vec<(usize, Child)> = Vec::new();
            for (b, made) in extended.into_iter().enumerate() {
                for (from, made) in made {
                    let j = match from {
                        None => b,
                        Some(q) => {
                            parents.push(q);
                            parents.len() - 1
                        }
                    };
                    children.extend(made.into_iter().map(|c| (j, c)));
                }
            }
            beam = Partial::select(&parents, children, self.settings.final_beam.max(1));
            progress.tick();
        }
        beam.swap_remove(0).steps
    }

    /// [`super::bound::DepthBound::from_robot`] at each sample (indexed as the plan's
    /// samples) where a sample of the plan `steps` rests on a wall that its depth's bound
    /// (the witness, or the plan's own sample there, `reached[k]` its clearance) holds
    /// clear of. The bound's condition (the witness's, or that of the plan's own sample
    /// reaching it) is moved into one depth earlier from the plan's last sample there, the
    /// robot's state before it reached this depth, and followed on with the plan's own
    /// solver ([`FinalPass::reach`]).
    pub(super) fn reach_from_robot(
        &self,
        steps: &[PlannedStep],
        reached: &[Option<f64>],
    ) -> Vec<Option<FromRobot>> {
        // Each depth's plan samples, with their steps; the last is the robot's state there
        // (after the move, where a step ends).
        let mut at: Vec<Vec<(&PlannedStep, &SampleState)>> = vec![Vec::new(); reached.len()];
        for step in steps {
            for (j, s) in step.samples.iter().enumerate() {
                at[step.range.0 + j].push((step, s));
            }
        }
        let wanted: Vec<(usize, Condition)> = (0..reached.len())
            .filter_map(|k| {
                let witness = self.witness[k].as_ref();
                let (clear, by_witness) = better_of(witness, reached[k])?;
                if !at[k].iter().any(|(_, s)| on_avoidable_wall(s, clear)) {
                    return None;
                }
                let condition = if by_witness {
                    &witness?.0
                } else {
                    let own = at[k]
                        .iter()
                        .find(|(_, s)| s.is_sound() && s.clearance == clear);
                    &own?.0.condition
                };
                Some((k, condition.clone()))
            })
            .collect();
        let solved: Vec<(usize, FromRobot)> = wanted
            .into_par_iter()
            .map(|(k, condition)| {
                let before = k.checked_sub(1).and_then(|i| at[i].last().copied());
                let (state, feasible, transition) = self.reach(before, k, &condition);
                let f = FromRobot {
                    condition,
                    state,
                    feasible,
                    transition,
                };
                (k, f)
            })
            .collect();
        let mut out = vec![None; reached.len()];
        for (k, f) in solved {
            out[k] = Some(f);
        }
        out
    }

    /// The robot at sample `k` under `c`, moved into it one depth earlier from `before`
    /// (the plan's step there and its last sample; the centred shape at `k` without it),
    /// straight in or lifted over the robot, whichever keeps the rig's limits and holds
    /// the robot further out; and whether it keeps them (the move too: sound, within the
    /// limits, no snap-through), and the move.
    fn reach(
        &self,
        before: Option<(&PlannedStep, &SampleState)>,
        k: usize,
        c: &Condition,
    ) -> (SampleState, bool, Option<TransitionResult>) {
        let Some((step, last)) = before else {
            let s = self.fin.run_in_lumen(c, &self.poses[k..=k], None);
            let s = s.into_iter().next().expect("one pose, one sample");
            let ok = feasible(&s, c, self.em_ok[k]);
            return (s, ok, None);
        };
        let ts = &self.settings.transition;
        // The moves' rod in the exact field, not its table: this move is reported as a
        // check and only one is made per such sample, so it costs the fidelity nothing.
        let exact = Evaluator {
            model: FieldModel::Exact,
            ..*self.mover
        };
        [*ts, ts.lifted()]
            .iter()
            .map(|route| {
                let pose = &self.poses[k - 1];
                let m = simulate(&exact, &step.condition, c, pose, last, route);
                let v = self
                    .fin
                    .run_in_lumen(c, &self.poses[k - 1..=k], Some(&m.end.eq));
                let ok = m.sound
                    && m.keeps_rig_limits(ts)
                    && !m.snaps_through(ts)
                    && v.iter()
                        .zip(&self.em_ok[k - 1..=k])
                        .all(|(s, &em)| feasible(s, c, em));
                (
                    v.into_iter().nth(1).expect("two poses, two samples"),
                    ok,
                    Some(m),
                )
            })
            .max_by(|a, b| a.1.cmp(&b.1).then(a.0.clearance.total_cmp(&b.0.clearance)))
            .expect("two routes")
    }

    /// The partial plan `p` extended by the step `iv`: its children, then those of each
    /// handoff (`p` without its last step's last 1, 2, ... samples, as the new parent),
    /// then those of each hold (`p` with its last step held 1, 2, ... samples longer).
    /// A handoff takes one more sample while that sample rests on a wall that its witness
    /// holds the robot clear of, or that the last handoff's move (the step's own, first)
    /// releases the robot from; the step before keeps at least two samples, and this
    /// step's electromagnet must be allowed at the samples it takes over. A hold is made
    /// where this step, moved into, starts on a wall that something holds the robot clear
    /// of (the witness, or the step before's last sample): one sample longer per such
    /// sample, while the held condition keeps the robot off the walls and within the
    /// rig's limits there; this step keeps at least two samples.
    fn extend(
        &self,
        p: &Partial,
        iv: &Interval,
        cands: &StepCandidates,
    ) -> Vec<(Option<Partial>, Vec<Child>)> {
        let mut made = vec![(None, self.expand(&p.steps, iv, cands))];
        let Some(last) = p.steps.last() else {
            return made;
        };
        if cands.allowed && !last.em_allowed {
            return made;
        }
        for shift in 1..=self.settings.max_boundary_shift {
            let released = made
                .last()
                .and_then(|(_, c)| c.first())
                .is_some_and(|c| c.releases);
            if !hands_off(last, self.witness, shift, released) {
                break;
            }
            let q = p.without_tail(shift, self.ideal, self.witness);
            let at = Interval {
                start: iv.start - shift,
                end: iv.end,
            };
            let children = self.expand(&q.steps, &at, cands);
            made.push((Some(q), children));
        }
        let lead = made[0].1.first().map_or(0, |c| {
            let clear = step_clear_at(self.witness, iv, last.samples.last());
            c.step
                .samples
                .iter()
                .zip(&clear)
                .take_while(|&(s, &c)| on_avoidable_wall(s, c))
                .count()
        });
        // This step keeps at least two samples. The held condition is followed once over
        // the longest hold; a shorter hold is its start (continuation is sample by sample).
        let longest = lead
            .min(self.settings.max_boundary_shift)
            .min((iv.end - iv.start).saturating_sub(1));
        let more = if longest > 0 {
            self.held_samples(last, longest)
        } else {
            Vec::new()
        };
        for hold in 1..=longest {
            let Some(q) = self.held(p, &more[..hold]) else {
                break;
            };
            let at = Interval {
                start: iv.start + hold,
                end: iv.end,
            };
            let children = self.expand(&q.steps, &at, cands);
            made.push((Some(q), children));
        }
        made
    }

    /// The samples of `last`'s condition held `hold` samples beyond it, continued from its
    /// last sample with the plan's own solver.
    fn held_samples(&self, last: &PlannedStep, hold: usize) -> Vec<SampleState> {
        let end = last.range.1;
        let from = last.samples.last().map(|s| &s.eq);
        self.fin
            .run_in_lumen(&last.condition, &self.poses[end + 1..=end + hold], from)
    }

    /// `p` with its last step held over `more` ([`FinalPass::held_samples`]); `None` where
    /// the robot would rest on a wall there or break a rig limit.
    fn held(&self, p: &Partial, more: &[SampleState]) -> Option<Partial> {
        let mut q = p.clone();
        let last = q.steps.last_mut()?;
        let end = last.range.1;
        let em_ok = &self.em_ok[end + 1..=end + more.len()];
        let clear = more
            .iter()
            .zip(em_ok)
            .all(|(s, &em)| s.wall_force == 0.0 && feasible(s, &last.condition, em));
        if !clear {
            return None;
        }
        last.em_allowed &= em_ok.iter().all(|&x| x);
        last.samples.extend_from_slice(more);
        last.range.1 += more.len();
        remeasure(last, self.ideal);
        Some(q)
    }

    /// One partial plan (`steps`) extended by the step `iv`: the candidates it keeps, each
    /// made (the chosen one first; runners-up with a beam).
    fn expand(&self, steps: &[PlannedStep], iv: &Interval, cands: &StepCandidates) -> Vec<Child> {
        let settings = self.settings;
        // The step before, and the robot's state at its end, where this step's move begins.
        let prev = steps
            .last()
            .map(|p| (p, p.samples.last().expect("a step has samples")));
        let m = Making {
            pass: self,
            iv,
            range: &self.poses[iv.start..=iv.end],
            prev,
            cands,
        };
        let tried = m.candidates();
        let best = choose(&tried, settings.transition_tolerance);
        // The kept candidate, made for real ([`Making::make`]); where it does not pass,
        // the others in turn ([`make_first_passing`]); then a lift-off where it rests on
        // a wall that something holds the robot clear of ([`Making::lift_off`]).
        let attempt = |pick: usize| m.make(&tried[pick], pick);
        let clear_at = step_clear_at(self.witness, iv, prev.map(|(_, last)| last));
        let made = make_first_passing(&tried, best, prev.is_none(), settings, attempt);
        let made = m.lift_off(&tried, &clear_at, made);
        let runners = m.runners(&tried, &clear_at, &made);
        std::iter::once(made)
            .chain(runners)
            .map(|made| m.child(&tried, &clear_at, made))
            .collect()
    }
}

/// One step's refined candidate conditions, best first, with their refined scores (m).
pub(super) struct StepCandidates {
    pub(super) list: Vec<(Condition, f64)>,
    pub(super) coarse_score: f64,
    pub(super) allowed: bool,
}

/// The best clearance of a plan's own sound samples at each depth they cover, m (indices
/// as the plan's samples; `None` where none is sound).
pub(super) fn reached(steps: &[PlannedStep], n: usize) -> Vec<Option<f64>> {
    let mut reached: Vec<Option<f64>> = vec![None; n];
    for step in steps {
        for (j, s) in step.samples.iter().enumerate() {
            let r = &mut reached[step.range.0 + j];
            if s.is_sound() && r.is_none_or(|v| s.clearance > v) {
                *r = Some(s.clearance);
            }
        }
    }
    reached
}
