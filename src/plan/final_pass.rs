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

use rayon::prelude::*;

use super::bound::{
    CLEAR_ALONE_MARGIN, FromRobot, Witness, better_of, holds_clear, on_avoidable_wall,
};
use super::condition::Condition;
use super::evaluate::{Evaluator, SampleState};
use super::evolve::evolve;
use super::insertion::SamplePose;
use super::path_move::{PathMove, PathSettings, Sequence, low_lift, path_move};
use super::planner::{PlanSettings, PlannedStep, Progress};
use super::refine::{StepSamples, refine_from, refine_over, step_score};
use super::search::feasible;
use super::segment::Interval;
use super::transition::{TransitionResult, TransitionSettings, simulate, split_move};
use crate::field::FieldModel;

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
        let mut options: Vec<(Condition, Option<f64>)> = cands
            .list
            .iter()
            .take(settings.final_candidates.max(1))
            .map(|(c, score)| (c.clone(), Some(*score)))
            .collect();
        if let Some((p, _)) = prev
            && !options.iter().any(|(c, _)| *c == p.condition)
        {
            options.push((p.condition.clone(), None));
        }
        // The previous condition, and the refinement's best `continued_candidates`, each
        // refined over this step from the robot's state at its start (the refinement's
        // candidates start centred): the branch the robot is really on. The previous
        // condition's move is short; where a candidate's move leaves the robot pinned on
        // a wall, these can still hold it clear.
        let continued_from: Vec<&Condition> = prev
            .map(|(p, _)| {
                let best = cands
                    .list
                    .iter()
                    .map(|(c, _)| c)
                    .filter(|c| **c != p.condition);
                std::iter::once(&p.condition)
                    .chain(best.take(settings.continued_candidates))
                    .collect()
            })
            .unwrap_or_default();
        let routes = m.routes();
        let (mut tried, (continued, evolved)): (Vec<Tried>, _) = rayon::join(
            || {
                options
                    .into_par_iter()
                    .flat_map_iter(|o| routes.iter().map(move |&l| m.preview(o.clone(), l)))
                    .collect()
            },
            || {
                let continued: Vec<Tried> = continued_from
                    .par_iter()
                    .filter_map(|c| m.continued(c).map(|o| m.preview(o, false)))
                    .collect();
                (continued, m.evolved())
            },
        );
        tried.extend(continued);
        tried.extend(evolved.into_iter().flatten());
        let best = choose(&tried, settings.transition_tolerance);
        // The kept candidate, made for real ([`Making::make`]); where it does not pass,
        // the others in turn ([`make_first_passing`]); then a lift-off where it rests on
        // a wall that something holds the robot clear of ([`Making::lift_off`]).
        let attempt = |pick: usize| m.make(&tried[pick], pick);
        let clear_at = step_clear_at(self.witness, iv, prev.map(|(_, last)| last));
        let made = make_first_passing(&tried, best, prev.is_none(), settings, attempt);
        let made = m.lift_off(&tried, &clear_at, made);
        // With a beam, runners-up too: the next candidates by step clearance, each made,
        // kept where it passes as the chosen one must.
        let runners: Vec<usize> = fallback_order(&tried, made.pick)
            .into_iter()
            .skip(1)
            .filter(|&i| !tried[..i].iter().any(|t| t.condition == tried[i].condition))
            .filter(|&i| tried[i].condition != tried[made.pick].condition)
            .take(settings.final_beam.saturating_sub(1))
            .collect();
        let runners: Vec<Made> = runners
            .into_par_iter()
            .map(|i| m.lift_off(&tried, &clear_at, attempt(i)))
            .filter(|a| {
                a.limits
                    && !a.snaps
                    && a.min_clearance >= tried[a.pick].step - settings.final_tolerance
            })
            .collect();
        std::iter::once(made)
            .chain(runners)
            .map(|made| {
                let (condition, refined_score) = match made.lift_off.clone() {
                    Some((c, score)) => (c, Some(score)),
                    None => (
                        tried[made.pick].condition.clone(),
                        tried[made.pick].refined_score,
                    ),
                };
                let releases = m.releases(&clear_at, &made);
                Child {
                    ok: made.limits && !made.snaps,
                    avoidable: avoidable_in(&made.samples, &clear_at) + usize::from(releases),
                    releases,
                    into: made.transition,
                    step: PlannedStep {
                        range: (iv.start, iv.end),
                        condition,
                        samples: made.samples,
                        min_clearance: made.min_clearance,
                        ideal_min_clearance: self.ideal[iv.start..=iv.end]
                            .iter()
                            .copied()
                            .fold(f64::INFINITY, f64::min),
                        coarse_score: cands.coarse_score,
                        refined_score,
                        em_allowed: cands.allowed,
                        transition: None,
                        bound: Vec::new(),
                    },
                }
            })
            .collect()
    }
}

/// One step being made from one partial plan: what its candidates are ranked, moved into
/// and made with.
#[derive(Clone, Copy)]
struct Making<'s, 'a> {
    pass: &'s FinalPass<'a>,
    iv: &'s Interval,
    /// The step's sample poses.
    range: &'s [SamplePose],
    /// The step before, and the robot's state at its end, where this step's move begins.
    prev: Option<(&'s PlannedStep, &'s SampleState)>,
    cands: &'s StepCandidates,
}

impl Making<'_, '_> {
    /// The routes a candidate's move is ranked on (whether lifted over the robot). With
    /// the evolution on, both; by default only straight in, for speed (the lifted move
    /// is still made where the straight one is not safe).
    fn routes(&self) -> &'static [bool] {
        if self.pass.settings.evolve.is_some() && self.prev.is_some() {
            &[false, true]
        } else {
            &[false]
        }
    }

    /// `c` refined over the step from the robot's state at its start, where that improves
    /// it: the condition and its refined minimum clearance.
    fn continued(&self, c: &Condition) -> Option<(Condition, Option<f64>)> {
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
    fn preview(&self, (condition, refined_score): (Condition, Option<f64>), lifted: bool) -> Tried {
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
        Tried {
            step: if on_route {
                step_score(&samples, &condition, self.cands.allowed)
            } else {
                f64::NEG_INFINITY
            },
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
    fn evolved(&self) -> Option<Vec<Tried>> {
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
    fn full_move(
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
    fn path_moves(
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
    fn make(&self, t: &Tried, pick: usize) -> Made {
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
    fn lift_off(&self, tried: &[Tried], clear_at: &[f64], m: Made) -> Made {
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
    fn releases(&self, clear_at: &[f64], m: &Made) -> bool {
        self.prev.is_some_and(|(_, last)| {
            let lifted = m
                .samples
                .first()
                .is_some_and(|s| s.is_sound() && holds_clear(s.clearance, last));
            last.wall_force > 0.0 && lifted && !holds_clear(clear_at[0], last)
        })
    }
}

/// One step's refined candidate conditions, best first, with their refined scores (m).
pub(super) struct StepCandidates {
    pub(super) list: Vec<(Condition, f64)>,
    pub(super) coarse_score: f64,
    pub(super) allowed: bool,
}

/// One candidate condition for a step in the final pass, scored after the move into it
/// (its samples at the refinement's rod).
#[derive(Clone)]
struct Tried {
    /// The step's minimum clearance (−∞ where a rig limit is broken), m.
    step: f64,
    /// Whether the move into it is clean (no jump, no wall contact; true for the first).
    clean: bool,
    /// The move's minimum clearance (+∞ for the first step), m.
    move_min: f64,
    /// Samples of the step that rest on a wall (the walls push back).
    touching: usize,
    condition: Condition,
    refined_score: Option<f64>,
    /// Whether the move into it is ranked, and made first, lifted over the robot.
    lifted: bool,
}

/// The candidate to keep: the best step clearance, except that one within `tolerance` (m)
/// of it with fewer samples on a wall, then with a clean move, or failing that a better
/// move, is preferred; the first (best refined) among equals. Where the best step must
/// touch somewhere, its minimum says nothing about the rest of it, and a robot that rests
/// on the wall at fewer depths is the one a lab wants.
fn choose(tried: &[Tried], tolerance: f64) -> usize {
    let top = tried
        .iter()
        .map(|t| t.step)
        .fold(f64::NEG_INFINITY, f64::max);
    let rank = |t: &Tried| {
        let near = t.step > f64::NEG_INFINITY && t.step >= top - tolerance;
        (
            near,
            std::cmp::Reverse(if near { t.touching } else { 0 }),
            near && t.clean,
            if near { t.move_min } else { t.step },
        )
    };
    let better = |a: &Tried, b: &Tried| {
        let (ra, rb) = (rank(a), rank(b));
        (ra.0, ra.1, ra.2) > (rb.0, rb.1, rb.2)
            || ((ra.0, ra.1, ra.2) == (rb.0, rb.1, rb.2) && ra.3 > rb.3)
    };
    (1..tried.len()).fold(0, |b, i| if better(&tried[i], &tried[b]) { i } else { b })
}

/// A step's candidate made for real in the final pass: its move in full, then its samples.
struct Made {
    /// Index of the candidate.
    pick: usize,
    transition: Option<TransitionResult>,
    samples: Vec<SampleState>,
    /// The samples' minimum clearance, m.
    min_clearance: f64,
    /// Whether the move keeps the rig's limits (route, gap).
    limits: bool,
    /// Whether the move is safe (also sound and without a jump).
    safe: bool,
    /// Whether the move is safe and keeps the robot off the walls.
    clean: bool,
    /// Whether the move snaps through: a jump beyond the limit.
    snaps: bool,
    /// The condition a lift-off made instead of the candidate's, and its refined minimum
    /// clearance (m).
    lift_off: Option<(Condition, f64)>,
}

/// The order in which candidates' moves are made in full until one keeps the rig's limits:
/// the chosen one first, then the others that keep the limits over the step, best step
/// clearance first.
fn fallback_order(tried: &[Tried], chosen: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..tried.len())
        .filter(|&i| i != chosen && tried[i].step > f64::NEG_INFINITY)
        .collect();
    order.sort_by(|&a, &b| tried[b].step.total_cmp(&tried[a].step));
    order.insert(0, chosen);
    order
}

/// Makes candidates (`attempt`) in [`fallback_order`] until one passes, and returns the
/// one to keep. Passing: the move keeps the rig's limits, does not snap through, and the
/// step comes within `final_tolerance` of its ranking. A move whose increment failed to
/// converge is traded for another candidate's safe one only within
/// `safe_move_tolerance` of the chosen candidate's ranking, and so is a safe move that
/// touches a wall for a clean one (trying at most `clean_move_attempts` more). One that
/// snaps through is
/// taken only where none passes (the first such that keeps its ranking); failing all, the
/// best made (limits, then no snap, then clearance). The first step has no move: its
/// chosen candidate is kept.
fn make_first_passing(
    tried: &[Tried],
    best: usize,
    first_step: bool,
    settings: &PlanSettings,
    attempt: impl Fn(usize) -> Made,
) -> Made {
    let floor = tried[best].step - settings.safe_move_tolerance;
    let mut fallback: Option<Made> = None;
    let mut passed: Option<Made> = None;
    let mut snapping: Option<Made> = None;
    let mut touching: Option<Made> = None;
    let mut more = 0;
    for i in fallback_order(tried, best) {
        if (passed.is_some() || touching.is_some()) && tried[i].step < floor {
            break;
        }
        if touching.is_some() {
            if more >= settings.clean_move_attempts {
                break;
            }
            more += 1;
        }
        let a = attempt(i);
        if first_step {
            return a;
        }
        let ranked = a.limits && a.min_clearance >= tried[i].step - settings.final_tolerance;
        let passes = ranked && !a.snaps;
        if passes && a.safe && a.min_clearance >= floor {
            if a.clean {
                return a;
            }
            touching.get_or_insert(a);
            continue;
        }
        let key = |m: &Made| (m.limits, !m.snaps, m.min_clearance);
        if passes && passed.is_none() {
            passed = Some(a);
        } else if ranked && a.snaps && snapping.is_none() {
            snapping = Some(a);
        } else if fallback.as_ref().is_none_or(|m| key(&a) > key(m)) {
            fallback = Some(a);
        }
    }
    touching
        .or(passed)
        .or(snapping)
        .or(fallback)
        .expect("the chosen candidate is made")
}

/// How much lower a lift-off may leave the step's minimum, m: a step with contact that
/// nothing avoids keeps its minimum at the contact distance, and pressing there a little
/// harder is no loss.
const LIFT_OFF_SLACK: f64 = 1e-6;

/// The best known clearance at each depth of the step `iv` as it is made, m: the witness,
/// or at its first depth the step before's last sample where that is further out.
fn step_clear_at(
    witness: &[Option<Witness>],
    iv: &Interval,
    prev: Option<&SampleState>,
) -> Vec<f64> {
    (iv.start..=iv.end)
        .map(|k| {
            let w = witness[k]
                .as_ref()
                .map_or(f64::NEG_INFINITY, |w| w.1.clearance);
            match prev {
                Some(last) if k == iv.start && last.is_sound() => w.max(last.clearance),
                _ => w,
            }
        })
        .collect()
}

/// Samples that rest on a wall where `clear_at` (each sample's best known clearance at its
/// depth, m) lies at least [`CLEAR_ALONE_MARGIN`] further out.
fn avoidable_in(samples: &[SampleState], clear_at: &[f64]) -> usize {
    samples
        .iter()
        .zip(clear_at)
        .filter(|&(s, &c)| on_avoidable_wall(s, c))
        .count()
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

/// A step's minimum and ideal minimum clearance made again over its samples and range
/// (`ideal`: every sample's, m), after a handoff or a hold changed them.
fn remeasure(step: &mut PlannedStep, ideal: &[f64]) {
    step.min_clearance = step
        .samples
        .iter()
        .map(|s| s.clearance)
        .fold(f64::INFINITY, f64::min);
    step.ideal_min_clearance = ideal[step.range.0..=step.range.1]
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
}

/// Whether a handoff may take `shift` samples from `step`: it keeps at least two, and the
/// one it takes last rests on a wall that its witness holds the robot clear of, or that the
/// move one sample later releases the robot from (`released`).
fn hands_off(
    step: &PlannedStep,
    witness: &[Option<Witness>],
    shift: usize,
    released: bool,
) -> bool {
    let n = step.samples.len();
    if shift == 0 || n < shift + 2 {
        return false;
    }
    let j = n - shift;
    let s = &step.samples[j];
    let witnessed = witness[step.range.0 + j]
        .as_ref()
        .is_some_and(|w| holds_clear(w.1.clearance, s));
    s.wall_force > 0.0 && (witnessed || released)
}

/// A step made in the final pass for one partial plan: the move into it and the step.
struct Child {
    /// Whether the move keeps the rig's limits and does not snap through.
    ok: bool,
    /// Samples on a wall that something holds clear, as the step is made
    /// ([`step_clear_at`]), and the step before's last if this step's move releases it.
    avoidable: usize,
    /// Whether the move into it lifts the robot off a wall the step before ends on, that
    /// nothing else held it clear of.
    releases: bool,
    into: Option<TransitionResult>,
    step: PlannedStep,
}

/// A partial plan in the final pass's beam.
#[derive(Default, Clone)]
struct Partial {
    steps: Vec<PlannedStep>,
    /// Moves that break a rig limit or snap through.
    broken: usize,
    /// Samples on a wall that something held clear as each step was made.
    avoidable: usize,
}

impl Partial {
    /// The plan with its last step's last `shift` samples taken off, where a handoff
    /// starts: its minimum and ideal made again over what is left (`ideal` as
    /// [`FinalPass`] has it), and its count of avoidable contact without theirs.
    fn without_tail(&self, shift: usize, ideal: &[f64], witness: &[Option<Witness>]) -> Partial {
        let mut p = self.clone();
        let last = p.steps.last_mut().expect("a handoff starts after a step");
        let iv = Interval {
            start: last.range.0,
            end: last.range.1,
        };
        let cut = last.samples.len() - shift;
        let clear = step_clear_at(witness, &iv, None);
        p.avoidable -= avoidable_in(&last.samples[cut..], &clear[cut..]);
        last.samples.truncate(cut);
        last.range.1 -= shift;
        remeasure(last, ideal);
        p
    }

    /// The sum of the steps' minimum clearances, m (the plan's mean, times the steps).
    fn sum(&self) -> f64 {
        self.steps.iter().map(|s| s.min_clearance).sum()
    }

    /// The `width` best partial plans that `children` (each of the parent it extends) make:
    /// fewest broken moves, then fewest samples on walls that something holds clear, then
    /// the largest sum of step minima (the plan's mean); the
    /// parent's order breaks ties, so a beam of one is the greedy pass. Only the kept
    /// ones are built.
    fn select(parents: &[Partial], children: Vec<(usize, Child)>, width: usize) -> Vec<Partial> {
        let key = |(b, c): &(usize, Child)| {
            let p = &parents[*b];
            (
                p.broken + usize::from(!c.ok),
                p.avoidable + c.avoidable,
                p.sum() + c.step.min_clearance,
            )
        };
        let mut ranked = children;
        // Stable: among equals the earlier parent and the earlier child stay first.
        ranked.sort_by(|x, y| {
            let (a, b) = (key(x), key(y));
            (a.0, a.1).cmp(&(b.0, b.1)).then(b.2.total_cmp(&a.2))
        });
        ranked.truncate(width);
        ranked
            .into_iter()
            .map(|(b, c)| {
                let mut p = parents[b].clone();
                if let Some(last) = p.steps.last_mut() {
                    last.transition = c.into;
                }
                p.broken += usize::from(!c.ok);
                p.avoidable += c.avoidable;
                p.steps.push(c.step);
                p
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tried(step: f64, clean: bool, move_min: f64) -> Tried {
        Tried {
            step,
            clean,
            move_min,
            touching: 0,
            condition: Condition::none(),
            refined_score: Some(step),
            lifted: false,
        }
    }

    #[test]
    fn moves_are_made_in_full_chosen_first_then_by_step_clearance() {
        let t = [
            tried(1.0e-3, false, 0.0),
            tried(f64::NEG_INFINITY, true, 1.0),
            tried(2.0e-3, false, 0.0),
            tried(1.5e-3, true, 0.0),
        ];
        // The chosen one first even if others score better; infeasible ones never.
        assert_eq!(fallback_order(&t, 3), [3, 2, 0]);
        assert_eq!(fallback_order(&t, 0), [0, 2, 3]);
    }

    #[test]
    fn a_clean_move_wins_only_within_the_tolerance() {
        let tol = 0.15e-3;
        // The best step has a dirty move; one 0.1 mm worse has a clean one: that one.
        let a = [tried(2.0e-3, false, -5e-3), tried(1.9e-3, true, 0.5e-3)];
        assert_eq!(choose(&a, tol), 1);
        // 0.5 mm worse is too much to give for the move.
        let b = [tried(2.0e-3, false, -5e-3), tried(1.5e-3, true, 0.5e-3)];
        assert_eq!(choose(&b, tol), 0);
        // Both dirty and near: the better move; neither near the top: the better step.
        let c = [
            tried(2.0e-3, false, -5e-3),
            tried(1.95e-3, false, -1e-3),
            tried(1.0e-3, true, 1e-3),
        ];
        assert_eq!(choose(&c, tol), 1);
        // Equal: the first; nothing usable: the first.
        let d = [tried(1e-3, true, 1e-3), tried(1e-3, true, 1e-3)];
        assert_eq!(choose(&d, tol), 0);
        let e = [
            tried(f64::NEG_INFINITY, true, 1e-3),
            tried(f64::NEG_INFINITY, true, 2e-3),
        ];
        assert_eq!(choose(&e, tol), 0);
    }

    #[test]
    fn fewer_samples_on_a_wall_win_within_the_tolerance() {
        let tol = 0.15e-3;
        let on_wall = |step: f64, touching: usize, clean: bool| Tried {
            touching,
            ..tried(step, clean, 0.0)
        };
        // Both touch somewhere; the one resting on the wall at fewer depths wins, even
        // against a clean move and a slightly better minimum.
        let a = [on_wall(0.30e-3, 7, true), on_wall(0.29e-3, 2, false)];
        assert_eq!(choose(&a, tol), 1);
        // Not beyond the tolerance: a clearer step wins however many samples touch.
        let b = [on_wall(0.60e-3, 3, false), on_wall(0.30e-3, 1, true)];
        assert_eq!(choose(&b, tol), 0);
        // Equal contact: the clean move, as before.
        let c = [on_wall(0.30e-3, 2, false), on_wall(0.29e-3, 2, true)];
        assert_eq!(choose(&c, tol), 1);
    }

    /// A candidate made: its step's clearance (mm) and how its move went.
    fn made(pick: usize, clearance_mm: f64, safe: bool, snaps: bool) -> Made {
        Made {
            pick,
            transition: None,
            samples: Vec::new(),
            min_clearance: clearance_mm * 1e-3,
            limits: true,
            safe,
            clean: safe,
            snaps,
            lift_off: None,
        }
    }

    /// Which candidate [`make_first_passing`] keeps when candidate i is made as `made[i]`,
    /// and the candidates it made, in order.
    fn kept(steps_mm: &[f64], made_as: &[(f64, bool, bool)]) -> (usize, Vec<usize>) {
        let t: Vec<Tried> = steps_mm
            .iter()
            .map(|&s| tried(s * 1e-3, false, 0.0))
            .collect();
        let order = std::cell::RefCell::new(Vec::new());
        let m = make_first_passing(&t, 0, false, &PlanSettings::default(), |i| {
            order.borrow_mut().push(i);
            let (c, safe, snaps) = made_as[i];
            made(i, c, safe, snaps)
        });
        (m.pick, order.into_inner())
    }

    #[test]
    fn a_move_that_snaps_through_is_kept_only_where_no_candidate_passes() {
        // The best candidate snaps through; one 1 mm worse does not, and is kept, though
        // it is far outside the safe-move tolerance (0.3 mm).
        let (pick, order) = kept(&[2.0, 1.0], &[(2.0, false, true), (1.0, true, false)]);
        assert_eq!((pick, order), (1, vec![0, 1]));
        // Every candidate snaps through: the first that keeps its ranking.
        let (pick, _) = kept(
            &[2.0, 1.9, 1.8],
            &[(1.0, false, true), (1.9, false, true), (1.8, false, true)],
        );
        assert_eq!(pick, 1);
    }

    #[test]
    fn an_unconverged_move_gives_way_only_within_the_tolerance() {
        // Unsafe without a jump (an increment did not converge), then a safe one 0.2 mm
        // worse: the safe one. 0.5 mm worse: the first, without making the others (their
        // rankings are below the tolerance already).
        let (pick, _) = kept(&[2.0, 1.8], &[(2.0, false, false), (1.8, true, false)]);
        assert_eq!(pick, 1);
        let (pick, order) = kept(
            &[2.0, 1.5, 1.4],
            &[(2.0, false, false), (1.5, true, false), (1.4, true, false)],
        );
        assert_eq!((pick, order), (0, vec![0]));
        // A safe first one is kept at once.
        let (pick, order) = kept(&[2.0, 1.9], &[(2.0, true, false), (1.9, true, false)]);
        assert_eq!((pick, order), (0, vec![0]));
        // Made far below its ranking (over 0.3 mm): the next.
        let (pick, _) = kept(&[2.0, 1.9], &[(1.5, true, false), (1.9, true, false)]);
        assert_eq!(pick, 1);
    }

    /// A child step of `min_mm` whose move is `ok` (keeps the limits, no snap-through).
    fn child(min_mm: f64, ok: bool) -> Child {
        Child {
            ok,
            avoidable: 0,
            releases: false,
            into: None,
            step: PlannedStep {
                range: (0, 1),
                condition: Condition::none(),
                samples: Vec::new(),
                min_clearance: min_mm * 1e-3,
                ideal_min_clearance: 3e-3,
                coarse_score: 0.0,
                refined_score: None,
                em_allowed: false,
                transition: None,
                bound: Vec::new(),
            },
        }
    }

    fn sums_mm(beam: &[Partial]) -> Vec<(usize, f64)> {
        beam.iter()
            .map(|p| (p.broken, (p.sum() * 1e6).round() / 1e3))
            .collect()
    }

    #[test]
    fn the_beam_keeps_the_plans_with_fewest_broken_moves_then_avoidable_contacts_then_the_largest_sum()
     {
        let parents = Partial::select(
            &[Partial::default()],
            vec![(0, child(1.0, true)), (0, child(2.0, true))],
            2,
        );
        assert_eq!(sums_mm(&parents), [(0, 2.0), (0, 1.0)]);
        // The weaker parent's child wins on the sum; a broken move ranks last however
        // clear its step.
        let next = Partial::select(
            &parents,
            vec![
                (0, child(0.5, true)),
                (0, child(3.0, false)),
                (1, child(2.0, true)),
            ],
            2,
        );
        assert_eq!(sums_mm(&next), [(0, 3.0), (0, 2.5)]);
        assert_eq!(next[0].steps.len(), 2);
        assert_eq!(
            next[0].steps[0].min_clearance, 1e-3,
            "the plan of the weaker parent"
        );
        // With nothing better, the broken one is kept over an empty beam.
        let only = Partial::select(&parents, vec![(1, child(3.0, false))], 2);
        assert_eq!(sums_mm(&only), [(1, 4.0)]);
        // Between moves that keep the limits, fewer samples on avoidable walls come first.
        let mut touching = child(3.0, true);
        touching.avoidable = 1;
        let kept = Partial::select(&parents, vec![(0, touching), (1, child(0.5, true))], 2);
        assert_eq!(sums_mm(&kept), [(0, 1.5), (0, 5.0)]);
        assert_eq!((kept[0].avoidable, kept[1].avoidable), (0, 1));
    }

    #[test]
    fn a_beam_of_one_is_the_greedy_choice_first_among_equals() {
        let parents = [Partial::default()];
        let mut kids = vec![
            (0, child(1.5, true)),
            (0, child(1.5, true)),
            (0, child(1.0, true)),
        ];
        kids[1].1.step.coarse_score = 1.0; // a tag: the second of the equals
        let kept = Partial::select(&parents, kids, 1);
        assert_eq!(sums_mm(&kept), [(0, 1.5)]);
        assert_eq!(
            kept[0].steps[0].coarse_score, 0.0,
            "the first of the equals"
        );
    }

    /// Samples at `(clearance mm, wall force N)`, from one real equilibrium.
    fn samples(at: &[(f64, f64)]) -> Vec<SampleState> {
        let bench = crate::plan::test_lumen::ChannelBench::new(0.0);
        let ev = bench.evaluator(Default::default(), crate::field::FieldModel::Dipole);
        let none = Condition::none();
        let base = ev.sample(&none, &ev.sources(&none), &ev.pose(0.05), None);
        assert!(base.is_sound());
        at.iter()
            .map(|&(c, f)| SampleState {
                clearance: c * 1e-3,
                wall_force: f,
                ..base.clone()
            })
            .collect()
    }

    /// A step over samples `start..` at `(clearance mm, wall force N)`.
    fn step_at(start: usize, at: &[(f64, f64)]) -> PlannedStep {
        let mut s = child(0.0, true).step;
        s.samples = samples(at);
        s.range = (start, start + at.len() - 1);
        s.min_clearance = s
            .samples
            .iter()
            .map(|x| x.clearance)
            .fold(f64::INFINITY, f64::min);
        s
    }

    /// A step over samples 0-3, clear at the first and on the wall at the others, and the
    /// witnesses: none at 0 and 3, 0.32 mm at 1 (only 0.02 mm out), 1.0 mm at 2.
    fn on_the_wall() -> (PlannedStep, Vec<Option<Witness>>) {
        let step = step_at(0, &[(1.0, 0.0), (0.3, 1e-5), (0.3, 1e-5), (0.3, 1e-5)]);
        let w = |c_mm: f64| Some((Condition::none(), samples(&[(c_mm, 0.0)]).remove(0)));
        (step, vec![None, w(0.32), w(1.0), None])
    }

    #[test]
    fn contact_is_avoidable_where_the_witness_or_the_step_before_holds_clear() {
        let (step, witness) = on_the_wall();
        let iv = Interval { start: 0, end: 3 };
        let clear = step_clear_at(&witness, &iv, None);
        assert_eq!(clear[0], f64::NEG_INFINITY);
        assert_eq!(
            (clear[1], clear[2], clear[3]),
            (0.32 * 1e-3, 1.0 * 1e-3, f64::NEG_INFINITY)
        );
        // Only sample 2: sample 1's witness is within the margin, sample 3 has none.
        assert_eq!(avoidable_in(&step.samples, &clear), 1);
        // At the step's first depth, the step before's last sample counts too.
        let before = samples(&[(0.9, 0.0)]).remove(0);
        let clear = step_clear_at(&witness, &iv, Some(&before));
        assert_eq!(clear[0], 0.9 * 1e-3);
        assert_eq!(
            avoidable_in(&step.samples[..1], &[0.9 * 1e-3]),
            0,
            "it is clear"
        );
        let mut steps = vec![step];
        assert_eq!(reached(&steps, 5)[4], None);
        steps[0].samples[1].eq.converged = false;
        assert_eq!(
            reached(&steps, 5)[..2],
            [Some(1e-3), None],
            "only sound samples"
        );
    }

    #[test]
    fn a_handoff_takes_the_last_samples_on_an_avoidable_wall_and_leaves_two() {
        let (step, witness) = on_the_wall();
        // The last sample has no witness: it is taken only where the next move releases
        // it; sample 2 whether or not the move at 3 does (its witness); sample 1 only if
        // the move at 2 does.
        assert!(!hands_off(&step, &witness, 1, false));
        assert!(hands_off(&step, &witness, 1, true));
        assert!(hands_off(&step, &witness, 2, false));
        assert!(!hands_off(&step, &witness, 3, false));
        // It leaves the step two samples.
        assert!(!hands_off(&step, &witness, 3, true));
        assert!(!hands_off(&step, &witness, 0, true));
        // Where it starts: the step without those samples, and their contact no longer
        // counted.
        let plan = Partial {
            steps: vec![step],
            broken: 0,
            avoidable: 1,
        };
        let ideal = [3e-3, 2.5e-3, 2e-3, 2e-3];
        let cut = plan.without_tail(2, &ideal, &witness);
        let s = &cut.steps[0];
        assert_eq!((s.range, s.samples.len(), cut.avoidable), ((0, 1), 2, 0));
        assert_eq!(
            (s.min_clearance, s.ideal_min_clearance),
            (0.3 * 1e-3, 2.5e-3)
        );
    }
}
