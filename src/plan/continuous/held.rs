//! Links made with the insertion held. A link that the rig cannot make cleanly while the
//! robot advances (it touches a wall, snaps through, or is over the link limit and so a
//! fast move) is made as the step plans make their moves: the insertion held at the
//! link's first depth, the move made in full there ([`MoveSite::full_move`]: straight or
//! lifted, through a waypoint, as a path, relayed), then the insertion advanced under the
//! new condition. The held link replaces the advancing one where it ranks above it
//! ([`TransitionResult::is_better_than`]); the samples after it are then followed again
//! from where it leaves the robot.

use super::link::simulate_link;
use super::pools::Node;
use super::{ContinuousSettings, LOAD_TOLERANCE};
use crate::plan::condition::Condition;
use crate::plan::evaluate::{Evaluator, SampleState};
use crate::plan::full_move::MoveSite;
use crate::plan::insertion::SamplePose;
use crate::plan::planner::{PlanSettings, Progress};
use crate::plan::transition::{TransitionResult, chain, replay};

/// Two equilibria this close (m, largest node distance) are the same state: the samples
/// followed on from them need not be followed again.
const SAME_STATE: f64 = 1e-9;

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
    /// with every link that is not clean tried again with the insertion held, the better
    /// of the two kept; the samples and links after a changed state followed again.
    pub(super) fn hold_links(
        &self,
        conds: &[Condition],
        samples: Vec<SampleState>,
        links: Vec<TransitionResult>,
        progress: &dyn Progress,
    ) -> (Vec<SampleState>, Vec<TransitionResult>) {
        let ts = &self.settings.transition;
        let mut out_samples = Vec::with_capacity(samples.len());
        let mut out_links = Vec::with_capacity(links.len());
        let mut samples = samples.into_iter();
        out_samples.push(samples.next().expect("a run has samples"));
        // Whether the robot is still where the run had it.
        let mut same = true;
        for (k, (old_sample, old_link)) in samples.zip(links).enumerate() {
            let start = out_samples.last().expect("a sample");
            let (a, b) = (&self.poses[k], &self.poses[k + 1]);
            let (from, to) = (&conds[k], &conds[k + 1]);
            let mut link = if same {
                old_link
            } else {
                simulate_link(self.fin, from, to, a, b, start, ts, self.continuous)
            };
            if !link.is_clean(ts)
                && let Some(held) = self.held(k, start, (from, to))
                && held.is_better_than(&link, ts)
            {
                link = held;
            }
            same = same && link.end.eq.largest_node_distance(&old_sample.eq) <= SAME_STATE;
            out_samples.push(link.end.clone());
            out_links.push(link);
            progress.tick();
        }
        (out_samples, out_links)
    }

    /// The link `k` (from sample `k`, the robot in `start`, to `k + 1`) made with the
    /// insertion held at either end ([`Holding::held_at`]), whichever ranks higher; its
    /// move lifted over the robot first where the link is over the link limit.
    fn held(
        &self,
        k: usize,
        start: &SampleState,
        conds: (&Condition, &Condition),
    ) -> Option<TransitionResult> {
        let ts = &self.settings.transition;
        let (first, last) = rayon::join(
            || self.held_at(k, start, conds, false),
            || self.held_at(k, start, conds, true),
        );
        match (first, last) {
            (Some(f), Some(l)) => Some(if l.is_better_than(&f, ts) { l } else { f }),
            (f, l) => f.or(l),
        }
    }

    /// The link `k` made with the insertion held at its first depth (`at_end` false: the
    /// move there, then the insertion advanced under `to`) or at its last (the insertion
    /// advanced under `from`, then the move). The move is made in full
    /// ([`MoveSite::full_move`]) with the moves' evaluator, and its legs made again with
    /// the plan's own; the advance is a link within any limit ([`simulate_link`]). `None`
    /// where the move has no legs.
    fn held_at(
        &self,
        k: usize,
        start: &SampleState,
        (from, to): (&Condition, &Condition),
        at_end: bool,
    ) -> Option<TransitionResult> {
        let (fin, ts, cs) = (self.fin, &self.settings.transition, self.continuous);
        let (a, b) = (&self.poses[k], &self.poses[k + 1]);
        let lifted = cs
            .link_load(from, to, b.insertion - a.insertion)
            .is_none_or(|l| l > 1.0 + LOAD_TOLERANCE);
        let before = at_end.then(|| simulate_link(fin, from, from, a, b, start, ts, cs));
        let (at, site_start) = match &before {
            Some(advance) => (k + 1, &advance.end),
            None => (k, start),
        };
        let site = MoveSite {
            ev: self.mover,
            pose: &self.poses[at],
            start: site_start,
            em_allowed: self.em_ok[at],
            settings: self.settings,
        };
        let planned = site.full_move(from, to, lifted, &|| self.waypoints(at));
        let made = replay(fin, from, &planned.legs, site.pose, site_start, ts)?;
        let depth = site.pose.insertion;
        let legs = made.legs.clone();
        let link = match before {
            Some(advance) => chain(advance, made),
            None => {
                let advance = simulate_link(fin, to, to, a, b, &made.end, ts, cs);
                chain(made, advance)
            }
        };
        Some(TransitionResult {
            legs,
            insertion_held_at: Some(depth),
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
