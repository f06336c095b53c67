//! The per-depth bound: the best minimum wall distance any condition found reaches at one
//! insertion depth on its own, with no step around it.
//!
//! A step must hold one condition over a range of depths and the robot must get there by
//! continuation, so a plan can only do worse than this at each depth. Where even this bound
//! is small or negative, the bend is too sharp for the free part under the rig's limits, and
//! the plan says so with numbers instead of hiding it.
//!
//! The search at one depth: every condition of the planner's pool (the coarse grid searches
//! at nearby anchors) is scored there at the coarse fidelity, and the best
//! [`BoundSettings::candidates`] are refined for that depth alone at the refinement's
//! fidelity ([`super::refine`], same rig limits and search gap as the plan).

use rayon::prelude::*;

use super::condition::Condition;
use super::evaluate::Evaluator;
use super::insertion::SamplePose;
use super::refine::{RefineSettings, refine};

/// Settings of [`depth_bounds`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundSettings {
    /// A bound is computed every this many samples (and at the last).
    pub every: usize,
    /// Best pool conditions (by coarse score at the depth) refined there.
    pub candidates: usize,
    /// The one-depth refinement.
    pub refine: RefineSettings,
}

impl Default for BoundSettings {
    fn default() -> Self {
        Self {
            every: 1,
            candidates: 2,
            refine: RefineSettings {
                max_iterations: 5,
                ..RefineSettings::default()
            },
        }
    }
}

/// The best clearance found at each sample, m (`None` where no bound was computed or no
/// condition is feasible there).
///
/// `coarse[c][k]` is condition `pool[c]`'s coarse clearance at sample `k` (−∞ where it is
/// infeasible or was not evaluated); `em_ok[k]` whether the electromagnet may be on there.
pub fn depth_bounds(
    ev: &Evaluator,
    pool: &[Condition],
    coarse: &[Vec<f64>],
    poses: &[SamplePose],
    em_ok: &[bool],
    settings: &BoundSettings,
    tick: &(dyn Fn() + Sync),
) -> Vec<Option<f64>> {
    let n = poses.len();
    let every = settings.every.max(1);
    (0..n)
        .into_par_iter()
        .map(|k| {
            if k % every != 0 && k + 1 != n {
                return None;
            }
            let mut order: Vec<usize> = (0..pool.len())
                .filter(|&c| coarse[c][k] > f64::NEG_INFINITY)
                .collect();
            order.sort_by(|&a, &b| coarse[b][k].total_cmp(&coarse[a][k]));
            order.truncate(settings.candidates);
            let best = order
                .iter()
                .map(|&c| {
                    refine(ev, &pool[c], &poses[k..=k], em_ok[k], &settings.refine).min_clearance
                })
                .filter(|v| v.is_finite())
                .reduce(f64::max);
            tick();
            best
        })
        .collect()
}

/// The larger of a bound and a clearance the plan reached (either may be missing): the plan
/// is itself a witness of what one condition can do at that depth.
pub fn with_witness(bound: Option<f64>, reached: Option<f64>) -> Option<f64> {
    match (bound, reached) {
        (Some(a), Some(b)) => Some(a.max(b)),
        (a, b) => a.or(b),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phantom::Centerline;
    use crate::plan::insertion::{InsertionModel, Lumen};
    use crate::rig::Rig;
    use crate::rod::Robot;
    use nalgebra::Point2;

    /// A straight 6 mm channel along x.
    struct Channel(Centerline);
    impl Lumen for Channel {
        fn centerline(&self) -> &Centerline {
            &self.0
        }
        fn wall_distance(&self, p: &Point2<f64>) -> f64 {
            3e-3 - p.y.abs()
        }
    }

    #[test]
    fn the_bound_is_at_least_the_pools_best_and_at_most_centred() {
        let pts: Vec<Point2<f64>> = (0..=80)
            .map(|i| Point2::new(i as f64 * 1e-3, 0.0))
            .collect();
        let lumen = Channel(Centerline::from_points(pts, vec![3e-3; 81]));
        let robot = Robot::default();
        let mut rig = Rig::default();
        rig.electromagnet.center_mm = [40.0, 0.0, 0.0];
        rig.electromagnet.radius_mm = 60.0;
        let insertion = InsertionModel::new(&robot, lumen.centerline());
        let ev = Evaluator {
            robot: &robot,
            rig: &rig,
            lumen: &lumen,
            insertion,
            solver: Default::default(),
            model: crate::field::FieldModel::Dipole,
            extra_gap: 0.0,
        };
        let poses: Vec<SamplePose> = [0.03, 0.05].iter().map(|&d| ev.pose(d)).collect();
        // Two conditions: none (the robot stays centred, 3 mm), and an electromagnet field
        // across the channel that bends the tip towards the wall.
        let bent = Condition {
            magnets: vec![],
            em: nalgebra::Vector2::new(0.0, 5e-3),
        };
        let pool = vec![bent.clone(), Condition::none()];
        let coarse = vec![vec![2.0e-3, 2.0e-3], vec![f64::NEG_INFINITY, 3e-3]];
        let only_bent = BoundSettings {
            candidates: 1,
            ..Default::default()
        };
        let b = depth_bounds(
            &ev,
            &pool,
            &coarse,
            &poses,
            &[true, true],
            &only_bent,
            &|| {},
        );
        // Sample 0: only the bent condition is tried; sample 1: none is the coarse best.
        let b0 = b[0].unwrap();
        let b1 = b[1].unwrap();
        assert!((b1 - 3e-3).abs() < 1e-9, "{b1}");
        let raw = ev.run(&bent, &poses[..1], None)[0].clearance;
        assert!(b0 >= raw - 1e-12 && b0 <= 3e-3 + 1e-9, "{raw} {b0}");
        assert_eq!(with_witness(Some(1.0), Some(2.0)), Some(2.0));
        assert_eq!(with_witness(None, Some(2.0)), Some(2.0));
        assert_eq!(with_witness(None, None), None);
    }
}
