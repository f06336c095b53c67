//! Links made with the insertion held. A link that the rig cannot make cleanly while the
//! robot advances (it touches a wall or snaps through, [`TransitionResult::is_clean`]) is
//! made as the step plans make their moves: the insertion held at the
//! link's first depth, the move made in full there ([`MoveSite::full_move`]: straight or
//! lifted, through a waypoint, as a path, relayed), then the insertion advanced under the
//! new condition; or the insertion advanced under the old condition first and the move
//! made at the link's last depth. The two ends' moves are made a stage at a time, side
//! by side, and the later stages (a path, a relay: seconds each) only while neither end is
//! clean. Where the held link ranks above the advancing one
//! ([`TransitionResult::is_better_than`]), the run is followed on from where it leaves the
//! robot until it is back where the run had it, and that stretch replaces the run's own
//! where it ranks better: fewer unsafe links, then fewer that touch, then the larger
//! summed clearance (a held link that puts the robot on another branch can cost the
//! samples after it more than it saves).
//!
//! A link that is still not clean is then moved a sample, where the robot is clear at
//! both of its samples: the old condition kept to the next sample and the switch made
//! from there, or the new one taken a sample earlier; each switch advancing or held,
//! ranked the same way. The moved sample's condition is then the one it keeps.

use super::link::{SAME_STATE, simulate_link};
use super::pools::Node;
use super::{ContinuousSettings, LOAD_TOLERANCE};
use crate::plan::condition::Condition;
use crate::plan::evaluate::{Evaluator, SampleState};
use crate::plan::full_move::{MoveSite, MoveSoFar};
use crate::plan::insertion::SamplePose;
use crate::plan::planner::{PlanSettings, Progress};
use crate::plan::transition::{TransitionResult, TransitionSettings, chain, replay};

/// What [`hold_links`] works with.
pub(super) struct Holding<'a> {
    /// The plan's own evaluator (the reported run's).
    pub(super) fin: &'a Evaluator<'a>,
    /// The moves' evaluator the held moves are planned with.
    pub(super) mover: &'a Evaluator<'a>,
    pub(super) settings: &'a PlanSettings,
    pub(super) continuous: &'a ContinuousSettings,
    /// Every sample's pose.
    pub(super) poses: &'a [SamplePose],
    /// Whether the electromagnet may be on at each sample.
    pub(super) em_ok: &'a [bool],
    /// Each depth's pool: the held moves' waypoints.
    pub(super) pools: &'a [Vec<Node>],
}

impl Holding<'_> {
    /// The run of `conds` (its `samples` and `links`, as [`super::follow_path`] made them)
    /// with every link that is not clean tried again with the insertion held
    /// ([`Holding::held`]). Where the held link ranks above the one it would replace, the
    /// run is followed on from it until the robot is where the run had it (or to the end),
    /// and that stretch replaces the run's own where it ranks better ([`stretch_rank`]).
    /// A link still not clean is then moved a sample where that ranks better
    /// ([`Holding::shift_switch`]), and `conds` holds the moved sample's condition.
    pub(super) fn hold_links(
        &self,
        conds: &mut [Condition],
        mut samples: Vec<SampleState>,
        mut links: Vec<TransitionResult>,
        progress: &dyn Progress,
    ) -> (Vec<SampleState>, Vec<TransitionResult>) {
        let ts = &self.settings.transition;
        for k in 0..links.len() {
            progress.tick();
            if links[k].is_clean(ts) {
                continue;
            }
            if let Some(held) = self.held(k, &samples[k], (&conds[k], &conds[k + 1]))
                && held.is_better_than(&links[k], ts)
            {
                self.try_stretch(conds, k, vec![held], &mut samples, &mut links);
            }
            if !links[k].is_clean(ts) {
                self.shift_switch(conds, k, &mut samples, &mut links);
            }
        }
        (samples, links)
    }

    /// The run from link `k` made as `first` (the links from `k` on under `conds`),
    /// followed on until it rejoins ([`Holding::follow_on`]); the stretch replaces the
    /// run's own where it ranks better ([`stretch_rank`]). Whether it did.
    fn try_stretch(
        &self,
        conds: &[Condition],
        k: usize,
        first: Vec<TransitionResult>,
        samples: &mut Vec<SampleState>,
        links: &mut Vec<TransitionResult>,
    ) -> bool {
        let ts = &self.settings.transition;
        let (new_links, new_samples) = self.follow_on(conds, k, first, samples);
        let end = k + new_links.len();
        let new = stretch_rank(&new_links, &new_samples, self.continuous, ts);
        let old = stretch_rank(&links[k..end], &samples[k + 1..=end], self.continuous, ts);
        let better = new.is_better_than(&old);
        if better {
            links.splice(k..end, new_links);
            samples.splice(k + 1..=end, new_samples);
        }
        better
    }

    /// Link `k`, still not clean when held, moved a sample: the old condition kept one
    /// sample longer (the switch made from sample `k + 1`), or the new one taken a sample
    /// earlier (made from sample `k - 1`), each switch made advancing or held, whichever
    /// ranks higher; kept where the stretch ranks better ([`Holding::try_stretch`]), and
    /// `conds` then holds the sample's new condition. Only where the robot is clear of
    /// the walls at both samples: a switch from or to a robot on a wall cannot be clean.
    fn shift_switch(
        &self,
        conds: &mut [Condition],
        k: usize,
        samples: &mut Vec<SampleState>,
        links: &mut Vec<TransitionResult>,
    ) {
        let ts = &self.settings.transition;
        let clear = |s: &SampleState| s.clearance >= ts.contact_clearance;
        if !(clear(&samples[k]) && clear(&samples[k + 1])) {
            return;
        }
        // The old condition kept to sample k + 1, the switch made from there.
        if k + 2 < conds.len() && self.holds_at(&conds[k], k + 1) {
            let mut shifted = conds.to_vec();
            shifted[k + 1] = conds[k].clone();
            let keep = self.link(&shifted, k, &samples[k]);
            let switch = self.best_link(&shifted, k + 1, &keep.end);
            if self.try_stretch(&shifted, k, vec![keep, switch], samples, links) {
                conds[k + 1] = shifted[k + 1].clone();
                return;
            }
        }
        // The new condition taken from sample k, the switch made from sample k - 1.
        if k >= 1 && self.holds_at(&conds[k + 1], k) {
            let mut shifted = conds.to_vec();
            shifted[k] = conds[k + 1].clone();
            let switch = self.best_link(&shifted, k - 1, &samples[k - 1]);
            let keep = self.link(&shifted, k, &switch.end);
            if self.try_stretch(&shifted, k - 1, vec![switch, keep], samples, links) {
                conds[k] = shifted[k].clone();
            }
        }
    }

    /// Whether `cond` may stand at sample `k`: the electromagnet off where it must be.
    fn holds_at(&self, cond: &Condition, k: usize) -> bool {
        self.em_ok[k] || cond.em.norm() == 0.0
    }

    /// Link `k` of `conds` made while the robot advances, from `start`.
    fn link(&self, conds: &[Condition], k: usize, start: &SampleState) -> TransitionResult {
        simulate_link(
            self.fin,
            &conds[k],
            &conds[k + 1],
            &self.poses[k],
            &self.poses[k + 1],
            start,
            &self.settings.transition,
            self.continuous,
        )
    }

    /// Link `k` of `conds` from `start`, made advancing or, where that is not clean,
    /// held ([`Holding::held`]), whichever ranks higher.
    fn best_link(&self, conds: &[Condition], k: usize, start: &SampleState) -> TransitionResult {
        let ts = &self.settings.transition;
        let advancing = self.link(conds, k, start);
        if advancing.is_clean(ts) {
            return advancing;
        }
        match self.held(k, start, (&conds[k], &conds[k + 1])) {
            Some(h) if h.is_better_than(&advancing, ts) => h,
            _ => advancing,
        }
    }

    /// The run from link `k` made as `first` (links `k`, `k + 1`, ...), followed on
    /// link by link ([`simulate_link`]) until the robot is where `samples` had it
    /// ([`SAME_STATE`]) or the last sample: the stretch's links (from `k`) and the
    /// samples they reach (from `k + 1`).
    fn follow_on(
        &self,
        conds: &[Condition],
        k: usize,
        first: Vec<TransitionResult>,
        samples: &[SampleState],
    ) -> (Vec<TransitionResult>, Vec<SampleState>) {
        let mut reached: Vec<SampleState> = first.iter().map(|l| l.end.clone()).collect();
        let mut links = first;
        loop {
            let j = k + links.len();
            let end = reached.last().expect("a link");
            let rejoined = end.eq.largest_node_distance(&samples[j].eq) <= SAME_STATE;
            if rejoined || j + 1 >= samples.len() {
                return (links, reached);
            }
            let link = self.link(conds, j, end);
            reached.push(link.end.clone());
            links.push(link);
        }
    }

    /// The link `k` (from sample `k`, the robot in `start`, to `k + 1`) made with the
    /// insertion held at either end ([`Holding::held_end`]), whichever ranks higher; its
    /// move lifted over the robot first where the link is over the link limit. The two
    /// ends' moves are made a stage at a time ([`MoveSite::direct_move`], then
    /// [`MoveSite::further`]: as a path, then relayed), both ends in parallel, until
    /// either is clean: the later stages cost seconds, and an end that needs them ranks
    /// below a clean one made without.
    fn held(
        &self,
        k: usize,
        start: &SampleState,
        conds: (&Condition, &Condition),
    ) -> Option<TransitionResult> {
        let ts = &self.settings.transition;
        let (first, last) = rayon::join(
            || self.held_end(k, start, conds, 0.0),
            || self.held_end(k, start, conds, 1.0),
        );
        let (sf, sl) = (first.site(self), last.site(self));
        let (from, to) = conds;
        let (mut mf, mut ml) = rayon::join(
            || sf.direct_move(from, to, first.lifted, &|| self.waypoints(first.near)),
            || sl.direct_move(from, to, last.lifted, &|| self.waypoints(last.near)),
        );
        let clean = |m: &MoveSoFar| m.best.is_clean(ts);
        while !(clean(&mf) || clean(&ml) || mf.is_made() && ml.is_made()) {
            (mf, ml) = rayon::join(|| sf.further(mf, from, to), || sl.further(ml, from, to));
        }
        let (first, last) = rayon::join(
            || self.held_link(k, conds, first, mf.best),
            || self.held_link(k, conds, last, ml.best),
        );
        match (first, last) {
            (Some(f), Some(l)) => Some(if l.is_better_than(&f, ts) { l } else { f }),
            (f, l) => f.or(l),
        }
    }

    /// Where link `k` is held at the fraction `f` of the way from its first depth to its
    /// last: the insertion advanced there under `from` (for `f` > 0), from `start`.
    fn held_end(
        &self,
        k: usize,
        start: &SampleState,
        (from, to): (&Condition, &Condition),
        f: f64,
    ) -> HeldEnd {
        let (fin, ts, cs) = (self.fin, &self.settings.transition, self.continuous);
        let (a, b) = (&self.poses[k], &self.poses[k + 1]);
        let lifted = cs
            .link_load(from, to, b.insertion - a.insertion)
            .is_none_or(|l| l > 1.0 + LOAD_TOLERANCE);
        let pose = match f {
            f if f <= 0.0 => *a,
            f if f >= 1.0 => *b,
            f => fin.pose(a.insertion + f * (b.insertion - a.insertion)),
        };
        let before = (f > 0.0).then(|| simulate_link(fin, from, from, a, &pose, start, ts, cs));
        let near = if f < 0.5 { k } else { k + 1 };
        let em_allowed = match f {
            f if f <= 0.0 || f >= 1.0 => self.em_ok[near],
            _ => self.em_ok[k] && self.em_ok[k + 1],
        };
        HeldEnd {
            f,
            pose,
            start: before.as_ref().map_or(start, |l| &l.end).clone(),
            before,
            near,
            em_allowed,
            lifted,
        }
    }

    /// The link `k` held at `end`, its move `planned` with the moves' evaluator: the
    /// move's legs made again with the plan's own evaluator, after the advance to the
    /// held depth and before the advance on to the next sample under the new condition
    /// (for `f` < 1; the advances are links within any limit, [`simulate_link`]). `None`
    /// where the move has no legs.
    fn held_link(
        &self,
        k: usize,
        (from, to): (&Condition, &Condition),
        end: HeldEnd,
        planned: TransitionResult,
    ) -> Option<TransitionResult> {
        let (fin, ts, cs) = (self.fin, &self.settings.transition, self.continuous);
        let made = replay(fin, from, &planned.legs, &end.pose, &end.start, ts)?;
        let legs = made.legs.clone();
        let mut link = match end.before {
            Some(advance) => chain(advance, made),
            None => made,
        };
        if end.f < 1.0 {
            let b = &self.poses[k + 1];
            let advance = simulate_link(fin, to, to, &end.pose, b, &link.end, ts, cs);
            link = chain(link, advance);
        }
        Some(TransitionResult {
            legs,
            insertion_held_at: Some(end.pose.insertion),
            ..link
        })
    }

    /// The pool's conditions that hold the robot best at sample `k` alone, best first
    /// ([`PlanSettings::transition_waypoints`] of them).
    fn waypoints(&self, k: usize) -> Vec<Condition> {
        let mut via: Vec<(f64, &Condition)> = self.pools[k]
            .iter()
            .filter_map(|n| n.clearance.map(|c| (c, &n.condition)))
            .collect();
        via.sort_by(|x, y| y.0.total_cmp(&x.0));
        via.into_iter()
            .take(self.settings.transition_waypoints)
            .map(|(_, c)| c.clone())
            .collect()
    }
}

/// Where a link is held ([`Holding::held_end`]): the depth, the robot's state there and
/// how the move is made there.
struct HeldEnd {
    /// The fraction of the way from the link's first depth to its last.
    f: f64,
    /// The held depth.
    pose: SamplePose,
    /// The advance to it under the old condition (for `f` > 0).
    before: Option<TransitionResult>,
    /// The robot's state there under the old condition.
    start: SampleState,
    /// The nearer sample: its pool gives the move's waypoints.
    near: usize,
    /// Whether the electromagnet may be on there.
    em_allowed: bool,
    /// Whether the move is lifted over the robot first.
    lifted: bool,
}

impl HeldEnd {
    /// Where the move is made, with the moves' evaluator.
    fn site<'a>(&'a self, h: &'a Holding) -> MoveSite<'a> {
        MoveSite {
            ev: h.mover,
            pose: &self.pose,
            start: &self.start,
            em_allowed: self.em_allowed,
            settings: h.settings,
        }
    }
}

/// How a stretch of a run ranks: links that are not safe (snap through, leave the route,
/// come inside the minimum gap or are unsound), then links that touch a wall, fewest
/// first; then the samples' summed utility ([`ContinuousSettings::utility`]), largest
/// first.
#[derive(Debug, Clone, Copy, PartialEq)]
struct StretchRank {
    unsafe_links: usize,
    touching_links: usize,
    utility: f64,
}

impl StretchRank {
    fn is_better_than(&self, other: &StretchRank) -> bool {
        let (a, b) = (
            (self.unsafe_links, self.touching_links),
            (other.unsafe_links, other.touching_links),
        );
        a < b || (a == b && self.utility > other.utility)
    }
}

/// The rank of the stretch `links` and the samples they reach.
fn stretch_rank(
    links: &[TransitionResult],
    samples: &[SampleState],
    cs: &ContinuousSettings,
    ts: &TransitionSettings,
) -> StretchRank {
    StretchRank {
        unsafe_links: links.iter().filter(|l| !l.is_safe(ts)).count(),
        touching_links: links
            .iter()
            .filter(|l| l.min_clearance < ts.contact_clearance)
            .count(),
        utility: samples.iter().map(|s| cs.utility(s.clearance)).sum(),
    }
}

#[cfg(test)]
mod tests {
    use super::StretchRank;

    #[test]
    fn a_stretch_ranks_by_unsafe_links_then_touching_links_then_clearance() {
        let r = |unsafe_links, touching_links, utility| StretchRank {
            unsafe_links,
            touching_links,
            utility,
        };
        // A snap-through costs more than any touching, touching more than any clearance.
        assert!(r(0, 5, 0.0).is_better_than(&r(1, 0, 9.0)));
        assert!(r(0, 0, 0.0).is_better_than(&r(0, 1, 9.0)));
        assert!(r(0, 1, 2.0).is_better_than(&r(0, 1, 1.0)));
        assert!(!r(0, 1, 1.0).is_better_than(&r(0, 1, 1.0)));
    }
}
