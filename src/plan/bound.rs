//! The per-depth bound: the best minimum wall distance a condition found reaches at one
//! insertion depth on its own, with no step around it.
//!
//! A step must hold one condition over a range of depths and the robot must get there by
//! continuation, so a plan can only do worse than this at each depth. Where even this bound
//! is small or negative, the bend is too sharp for the free part under the rig's limits, and
//! the plan says so with numbers instead of hiding it.
//!
//! The search at one depth ([`track`]): the best refined condition of the global search at
//! an anchor is followed along the insertion to the next anchor, refined for each depth
//! alone starting from the previous depth's optimum (the optimum moves little per
//! millimetre, so a few iterations follow it). Each depth's optimum is then re-solved from
//! the centred shape with the plan's own solver and exact field ([`witnesses`]): that
//! equilibrium is the witness stored in plan.json, so the bound is as reproducible as any
//! sample. The final pass uses the witnesses to tell contact it should avoid; the bound
//! the plan reports is the better of the witness and the plan's own samples
//! ([`depth_bounds`]).
//!
//! The bound is solved from the centred shape, but the robot's equilibrium depends on its
//! history: pressed on a wall one depth earlier, it may have no way onto the bound's branch.
//! So where a plan's sample rests on a wall that the bound holds clear of, the bound's
//! condition is also reached from where the plan's robot is one depth earlier
//! ([`FromRobot`]): contact the robot could have left from its own state.

use rayon::prelude::*;

use super::condition::Condition;
use super::evaluate::{Evaluator, SampleState};
use super::insertion::SamplePose;
use super::refine::{RefineSettings, refine};
use super::search::feasible;
use super::transition::TransitionResult;
use crate::report::CLEAR_ALONE_MARGIN_MM;

/// Something holds the robot clear of a wall where it holds it this much further out than
/// a sample at the same depth, m (the margin `magplan plan` warns by).
pub(super) const CLEAR_ALONE_MARGIN: f64 = CLEAR_ALONE_MARGIN_MM * 1e-3;

/// Whether something that holds the robot `clear` (m) out at a sample's depth holds it
/// clear of where the sample `s` is: at least [`CLEAR_ALONE_MARGIN`] further out.
pub(super) fn holds_clear(clear: f64, s: &SampleState) -> bool {
    clear >= s.clearance + CLEAR_ALONE_MARGIN
}

/// Whether `s` rests on a wall that something holding the robot `clear` (m) out at its
/// depth holds it clear of.
pub(super) fn on_avoidable_wall(s: &SampleState, clear: f64) -> bool {
    s.wall_force > 0.0 && holds_clear(clear, s)
}

/// Settings of [`track`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundSettings {
    /// The one-depth refinement at each depth, from the previous depth's optimum.
    pub refine: RefineSettings,
}

impl Default for BoundSettings {
    fn default() -> Self {
        Self {
            refine: RefineSettings {
                max_iterations: 2,
                ..RefineSettings::default()
            },
        }
    }
}

/// The bound at one depth and what reaches it.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthBound {
    /// Minimum wall distance reached, m.
    pub clearance: f64,
    /// The condition and its equilibrium (solved from the centred shape), or `None` when
    /// the plan's own sample at this depth is the best witness.
    pub witness: Option<(Condition, SampleState)>,
    /// Where a plan's sample rests on a wall this bound holds clear of, the bound's
    /// condition reached from the plan's robot one depth earlier; `None` elsewhere.
    pub from_robot: Option<FromRobot>,
}

/// A bound's condition reached from where the plan's robot is one depth earlier: the
/// magnets moved into it there from the plan's last sample (simulated straight in and
/// lifted over the robot; the feasible one, then the one holding the robot further out),
/// then the robot followed to the bound's depth (from the centred shape at the first
/// depth).
#[derive(Debug, Clone, PartialEq)]
pub struct FromRobot {
    /// The bound's condition.
    pub condition: Condition,
    /// The equilibrium at the bound's depth.
    pub state: SampleState,
    /// Whether it is sound and keeps the rig's limits there, and the move into it keeps
    /// them and does not snap through.
    pub feasible: bool,
    /// The move into the condition one depth earlier (`None` at the first depth).
    pub transition: Option<TransitionResult>,
}

/// Each depth's optimum, followed from the anchors: `starts[j] = (k, c)` starts at sample `k`
/// with condition `c` and runs up to the next start's sample. `ev` is the refinement's
/// evaluator; `em_ok[k]` says whether the electromagnet may be on at sample `k`.
pub fn track(
    ev: &Evaluator,
    starts: &[(usize, Condition)],
    poses: &[SamplePose],
    em_ok: &[bool],
    settings: &BoundSettings,
    tick: &(dyn Fn() + Sync),
) -> Vec<Option<Condition>> {
    let n = poses.len();
    let runs: Vec<Vec<(usize, Condition)>> = starts
        .par_iter()
        .enumerate()
        .map(|(j, (k0, c0))| {
            let end = starts.get(j + 1).map_or(n, |s| s.0);
            let mut cond = c0.clone();
            let mut out = Vec::new();
            for k in *k0..end {
                let r = refine(ev, &cond, &poses[k..=k], em_ok[k], &settings.refine);
                if r.min_clearance > f64::NEG_INFINITY {
                    cond = r.condition;
                    out.push((k, cond.clone()));
                }
                tick();
            }
            out
        })
        .collect();
    let mut tracked = vec![None; n];
    for (k, c) in runs.into_iter().flatten() {
        tracked[k] = Some(c);
    }
    tracked
}

/// A tracked optimum and its equilibrium at one depth.
pub type Witness = (Condition, SampleState);

/// Each depth's tracked optimum re-solved from the centred shape by `ev` (the plan's final
/// solver), where it keeps the rig's limits.
pub fn witnesses(
    ev: &Evaluator,
    tracked: &[Option<Condition>],
    poses: &[SamplePose],
    em_ok: &[bool],
    tick: &(dyn Fn() + Sync),
) -> Vec<Option<Witness>> {
    (0..poses.len())
        .into_par_iter()
        .map(|k| {
            let witness = tracked[k].as_ref().and_then(|c| {
                let s = ev.sample(c, &ev.sources(c), &poses[k], None);
                feasible(&s, c, em_ok[k]).then(|| (c.clone(), s))
            });
            tick();
            witness
        })
        .collect()
}

/// The bound at each sample: its [`witnesses`], or the plan's own sample (`reached[k]`,
/// its clearance) where that is better or there is no witness (`better_of`).
pub fn depth_bounds(
    witnesses: Vec<Option<Witness>>,
    reached: &[Option<f64>],
) -> Vec<Option<DepthBound>> {
    witnesses
        .into_iter()
        .zip(reached)
        .map(|(witness, &reached)| {
            let (clearance, by_witness) = better_of(witness.as_ref(), reached)?;
            Some(DepthBound {
                clearance,
                witness: witness.filter(|_| by_witness),
                from_robot: None,
            })
        })
        .collect()
}

/// The bound at one depth, m, and whether the witness (rather than the plan's own sample,
/// of clearance `reached`) reaches it; `None` with neither.
pub(super) fn better_of(witness: Option<&Witness>, reached: Option<f64>) -> Option<(f64, bool)> {
    match (witness, reached) {
        (Some((_, s)), own) if own.is_none_or(|o| s.clearance > o) => Some((s.clearance, true)),
        (_, own) => own.map(|o| (o, false)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::test_lumen::ChannelBench;

    #[test]
    fn tracking_improves_on_its_start_and_the_bound_takes_the_better_witness() {
        let mut bench = ChannelBench::new(0.0);
        bench.rig.electromagnet.center_mm = [40.0, 0.0, 0.0];
        bench.rig.electromagnet.radius_mm = 60.0;
        let ev = bench.evaluator(Default::default(), crate::field::FieldModel::Exact);
        let poses: Vec<SamplePose> = [0.03, 0.031, 0.032].iter().map(|&d| ev.pose(d)).collect();
        // A field across the straight channel bends the tip towards the wall; the optimum
        // is no field (3 mm, centred), which tracking must approach from there.
        let bent = Condition {
            magnets: vec![],
            em: nalgebra::Vector2::new(0.0, 1e-3),
        };
        let start = ev.run(&bent, &poses[..1], None)[0].clearance;
        let tracked = track(
            &ev,
            &[(0, bent.clone())],
            &poses,
            &[true; 3],
            &Default::default(),
            &|| {},
        );
        assert!(tracked.iter().all(Option::is_some));
        let found = witnesses(&ev, &tracked, &poses, &[true; 3], &|| {});
        let b = depth_bounds(found, &[None, Some(2.9e-3), Some(3.5e-3)]);
        let b0 = b[0].as_ref().unwrap();
        assert!(
            b0.clearance > start + 0.3e-3 && b0.clearance <= 3e-3 + 1e-9,
            "{start} {}",
            b0.clearance
        );
        // The witness is what the plan's solver gives from the centred shape.
        let (c, s) = b0.witness.as_ref().unwrap();
        let again = ev.sample(c, &ev.sources(c), &poses[0], None);
        assert_eq!(again.clearance, s.clearance);
        assert_eq!(s.clearance, b0.clearance);
        // Sample 2: the plan's own sample is better (an impossible 3.5 mm stands in for it).
        let b2 = b[2].as_ref().unwrap();
        assert_eq!((b2.clearance, b2.witness.is_none()), (3.5e-3, true));
    }

    #[test]
    fn the_bound_is_the_better_of_the_witness_and_the_plans_own_sample() {
        let bench = ChannelBench::new(0.0);
        let ev = bench.evaluator(Default::default(), crate::field::FieldModel::Exact);
        let pose = ev.pose(0.03);
        let none = Condition::none();
        let w = ev.sample(&none, &ev.sources(&none), &pose, None);
        let c = w.clearance;
        let witness = (none, w);
        assert_eq!(better_of(Some(&witness), None), Some((c, true)));
        assert_eq!(better_of(Some(&witness), Some(c - 1e-4)), Some((c, true)));
        // A tie goes to the plan's own sample: it needs no other condition.
        assert_eq!(better_of(Some(&witness), Some(c)), Some((c, false)));
        assert_eq!(better_of(None, Some(1e-3)), Some((1e-3, false)));
        assert_eq!(better_of(None, None), None);
    }
}
