//! Links simulated as the rig makes them: the robot advances while every axis moves.

use super::{ContinuousSettings, LOAD_TOLERANCE, change_in_increments};
use crate::plan::condition::Condition;
use crate::plan::evaluate::{Evaluator, Placed, SampleState};
use crate::plan::insertion::SamplePose;
use crate::plan::transition::{
    Leg, SweepPoint, Transition, TransitionResult, TransitionSettings, Watch,
};

/// The largest movement of a point of the robot from `a` to `b` beyond the insertion's
/// `advance` (m): nodes compared from the tip back (the tip is the same material point at
/// every depth), so what inserting alone moves is not a jump.
fn advance_jump(a: &SampleState, b: &SampleState, advance: f64) -> f64 {
    let most =
        a.eq.centerline
            .iter()
            .rev()
            .zip(b.eq.centerline.iter().rev())
            .map(|(p, q)| (p - q).norm())
            .fold(0.0, f64::max);
    (most - advance.abs()).max(0.0)
}

/// The link from `start` (the equilibrium under `from` at `a`) to `to` at `b`: the robot
/// advances from `a` to `b` while every axis moves linearly from `from` to `to`, in
/// increments of at most [`ContinuousSettings::link_increment`] of insertion and one move
/// increment of `ts`, each equilibrium continued from the one before. A link over
/// [`ContinuousSettings::link_limit`] is lifted over the robot ([`advancing_link`]).
#[allow(clippy::too_many_arguments)]
pub fn simulate_link(
    ev: &Evaluator,
    from: &Condition,
    to: &Condition,
    a: &SamplePose,
    b: &SamplePose,
    start: &SampleState,
    ts: &TransitionSettings,
    settings: &ContinuousSettings,
) -> TransitionResult {
    let advance = b.insertion - a.insertion;
    // A link over the limit is a fast move: lifted over the robot, as the step plans'
    // moves that would pass through it are.
    let over = settings
        .link_load(from, to, advance)
        .is_none_or(|l| l > 1.0 + LOAD_TOLERANCE);
    let ts = &TransitionSettings {
        lift: if over { ts.lift_height } else { 0.0 },
        ..*ts
    };
    advancing_link(ev, (from, to), (a, b), start, ts, settings.link_increment)
}

/// The link from `start` (the equilibrium under `from` at `a`) to `to` at `b`, every axis
/// moving linearly with the insertion and the magnets lifted by `ts.lift`, in increments
/// of at most `increment` of insertion (m) and half one move increment of `ts`: what
/// plan.json's link records, made again.
pub fn advancing_link(
    ev: &Evaluator,
    (from, to): (&Condition, &Condition),
    (a, b): (&SamplePose, &SamplePose),
    start: &SampleState,
    ts: &TransitionSettings,
    increment: f64,
) -> TransitionResult {
    let advance = b.insertion - a.insertion;
    let tr = Transition::new(from, to, ts.park_height).lifted(ts.lift);
    let m = tr.movers();
    let by_insertion = (advance.abs() / increment).ceil();
    // Half the moves' increments: the magnets and the insertion move together.
    let subs = (by_insertion.max(2.0 * link_move_increments(from, to, ts)) as usize).max(1);
    let mut prev = start.clone();
    let mut watch = Watch::new(start);
    let (mut jump, mut lumen) = (0.0f64, start.lumen_margin);
    // Each increment's end is placed once: its magnets' keep-out margins serve the sweep
    // to it, its sample and the sweep from it.
    let mut from_point = SweepPoint::new(ev, &tr, &vec![0.0; m]);
    for i in 1..=subs {
        let t = i as f64 / subs as f64;
        let point = SweepPoint::new(ev, &tr, &vec![t; m]);
        lumen = lumen.min(tr.sweep_between(ev, &from_point, &point));
        let (pose, cond, lumen_margin) = if i == subs {
            (*b, to, ev.lumen_margin(to))
        } else {
            let pose = ev.pose(a.insertion + advance * t);
            (pose, &point.cond, point.margin())
        };
        let placed = Placed {
            sources: ev.sources(cond),
            lumen_margin,
        };
        let s = ev.sample_placed(cond, &placed, &pose, Some(&prev.eq));
        jump = jump.max(advance_jump(&prev, &s, advance / subs as f64));
        watch.see(&s);
        prev = s;
        from_point = point;
    }
    TransitionResult {
        min_clearance: watch.min_clearance,
        max_jump: jump,
        max_wall_force: watch.max_wall_force,
        increments: subs,
        legs: vec![Leg {
            to: to.clone(),
            order: None,
            lift: ts.lift,
        }],
        end: prev,
        sound: watch.sound,
        off_route: watch.off_route,
        gap_margin: watch.gap_margin,
        lumen_margin: lumen,
        insertion_held_at: None,
    }
}

/// Increments of `ts` the move from `from` to `to` needs: for magnets on other arms, each
/// parked or fetched from its park at the moves' pace.
fn link_move_increments(from: &Condition, to: &Condition, ts: &TransitionSettings) -> f64 {
    let arms = |c: &Condition| c.magnets.iter().map(|m| m.arm).collect::<Vec<_>>();
    let n = if arms(from) == arms(to) {
        change_in_increments(from, to, ts)
    } else {
        let em = (to.em - from.em).norm() / ts.max_em_change;
        (2.0 * ts.park_height / ts.max_move).max(em)
    };
    n.ceil()
}

/// Two equilibria this close (m, largest node distance) are the same state: the run
/// followed on from one is the run followed on from the other (continuation converges to
/// the same equilibrium from either).
pub(super) const SAME_STATE: f64 = 1e-6;

/// A run followed before ([`follow_path_again`]): its conditions, the samples it reached
/// and its links.
pub(super) struct Followed<'a> {
    pub(super) conds: Vec<&'a Condition>,
    pub(super) samples: &'a [SampleState],
    pub(super) links: &'a [TransitionResult],
}

impl Followed<'_> {
    /// Its link `k` where it is the link from `from` to `to` made from `start`'s state
    /// ([`SAME_STATE`]).
    fn link(
        &self,
        k: usize,
        (from, to): (&Condition, &Condition),
        start: &SampleState,
    ) -> Option<&TransitionResult> {
        let same = self.conds.get(k) == Some(&from)
            && self.conds.get(k + 1) == Some(&to)
            && start.eq.largest_node_distance(&self.samples[k].eq) <= SAME_STATE;
        same.then(|| &self.links[k])
    }
}

/// The path `conds` (one per pose) made as the rig makes it: the first sample from the
/// centred shape, then every link in order ([`simulate_link`]). The samples and the links
/// (one fewer).
pub fn follow_path(
    ev: &Evaluator,
    conds: &[Condition],
    poses: &[SamplePose],
    ts: &TransitionSettings,
    settings: &ContinuousSettings,
    tick: &dyn Fn(),
) -> (Vec<SampleState>, Vec<TransitionResult>) {
    follow_path_again(ev, conds, poses, ts, settings, &[], tick)
}

/// [`follow_path`], each link that one of the `earlier` runs made (the same two
/// conditions, from the same state) taken from it: the path rounds change a few depths'
/// conditions at a time, and the run before and after them is the one followed before.
pub(super) fn follow_path_again(
    ev: &Evaluator,
    conds: &[Condition],
    poses: &[SamplePose],
    ts: &TransitionSettings,
    settings: &ContinuousSettings,
    earlier: &[Followed],
    tick: &dyn Fn(),
) -> (Vec<SampleState>, Vec<TransitionResult>) {
    let first = earlier
        .iter()
        .find(|r| r.conds.first() == Some(&&conds[0]))
        .map(|r| r.samples[0].clone())
        .unwrap_or_else(|| ev.run_in_lumen(&conds[0], &poses[..1], None).remove(0));
    let mut samples = vec![first];
    let mut links = Vec::with_capacity(conds.len().saturating_sub(1));
    for k in 1..conds.len() {
        let start = samples.last().expect("a sample");
        let pair = (&conds[k - 1], &conds[k]);
        let link = match earlier.iter().find_map(|r| r.link(k - 1, pair, start)) {
            Some(made) => made.clone(),
            None => simulate_link(
                ev,
                pair.0,
                pair.1,
                &poses[k - 1],
                &poses[k],
                start,
                ts,
                settings,
            ),
        };
        samples.push(link.end.clone());
        links.push(link);
        tick();
    }
    (samples, links)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::test_lumen::{ChannelBench, pull_through_wall};

    /// The test's magnet moved `dy` (m) across the channel, `dx` along it.
    fn moved(dx: f64, dy: f64) -> Condition {
        let mut c = pull_through_wall();
        c.magnets[0].center.x += dx;
        c.magnets[0].center.y += dy;
        c
    }

    #[test]
    fn a_path_followed_again_is_the_path_followed_afresh() {
        let bench = ChannelBench::new(-0.04);
        let (_, walled) = bench.free_and_walled(2e-3);
        let poses: Vec<SamplePose> = (0..7)
            .map(|i| walled.pose(0.046 + i as f64 * 1e-3))
            .collect();
        let conds: Vec<Condition> = (0..7).map(|i| moved(i as f64 * 0.3e-3, 0.0)).collect();
        // One depth's condition changed: the magnet 15 mm further from the channel.
        let mut changed = conds.clone();
        changed[3] = moved(0.9e-3, -15e-3);
        let (ts, cs) = (TransitionSettings::default(), ContinuousSettings::default());
        let (first_samples, first_links) = follow_path(&walled, &conds, &poses, &ts, &cs, &|| {});
        let earlier = [Followed {
            conds: conds.iter().collect(),
            samples: &first_samples,
            links: &first_links,
        }];
        // A link is taken only from the state it was made from: the robot elsewhere (here
        // 0.01 mm across) under the same two conditions is not on the run followed before.
        let pair = (&conds[1], &conds[2]);
        assert!(earlier[0].link(1, pair, &first_samples[1]).is_some());
        let mut elsewhere = first_samples[1].clone();
        for p in elsewhere.eq.centerline.iter_mut() {
            p.y += 1e-5;
        }
        assert!(earlier[0].link(1, pair, &elsewhere).is_none());
        assert!(
            earlier[0]
                .link(1, (&conds[1], &changed[3]), &first_samples[1])
                .is_none()
        );
        let (again, again_links) =
            follow_path_again(&walled, &changed, &poses, &ts, &cs, &earlier, &|| {});
        let (fresh, fresh_links) = follow_path(&walled, &changed, &poses, &ts, &cs, &|| {});
        // The change moves the robot where it is made.
        assert!(fresh[3].eq.largest_node_distance(&first_samples[3].eq) > 1e-5);
        for (k, (a, f)) in again.iter().zip(&fresh).enumerate() {
            let d = a.eq.largest_node_distance(&f.eq);
            assert!(d < 1e-8, "sample {k}: {d} m from the fresh run");
            assert!((a.clearance - f.clearance).abs() < 1e-8, "sample {k}");
        }
        for (k, (a, f)) in again_links.iter().zip(&fresh_links).enumerate() {
            assert!(
                (a.min_clearance - f.min_clearance).abs() < 1e-8
                    && (a.max_jump - f.max_jump).abs() < 1e-8,
                "link {k}"
            );
        }
    }
}
