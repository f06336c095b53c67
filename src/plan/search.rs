//! Seeding: candidate conditions for a stretch of the insertion, from a global search over
//! magnet positions, orientations and electromagnet fields laid out around a sample (the
//! seed's shape/TDA database sweeps, done on the spot).
//!
//! [`Seeder`] is the seam: a database query that turns the wanted class and TDA into
//! conditions ([`super::database_seed`]) adds to [`SampledSeeder`] without touching the
//! planner.

use nalgebra::{Point2, Point3, Vector2};

use super::condition::{Condition, PlacedMagnet, Strategy};
use super::evaluate::{Evaluator, SampleState};
use super::insertion::SamplePose;
use super::refine::step_score;
use crate::rig::{Arm, Orientations};

/// Where a candidate came from, scored at the anchor sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// The condition.
    pub condition: Condition,
    /// Its clearance at the anchor sample, m (−∞ when infeasible).
    pub score: f64,
}

/// Proposes conditions for the insertion around one sample.
pub trait Seeder: Sync {
    /// The best few conditions for `anchor`, best first. `em_allowed` says whether the
    /// electromagnet may be on there.
    fn seeds(
        &self,
        ev: &Evaluator,
        strategy: Strategy,
        anchor: &SamplePose,
        em_allowed: bool,
    ) -> Vec<Candidate>;
}

/// Settings of [`SampledSeeder`] (lengths in m).
#[derive(Debug, Clone, PartialEq)]
pub struct SampledSeedSettings {
    /// Conditions sampled per anchor.
    pub samples: usize,
    /// Magnet centres are spread uniformly over the annulus between these distances from
    /// the middle of the centred free part, m.
    pub inner_radius: f64,
    /// Outer radius of that annulus, m.
    pub outer_radius: f64,
    /// Fraction of samples with a single magnet in the two-magnet strategies.
    pub single_fraction: f64,
    /// Candidates kept.
    pub keep: usize,
    /// Under the robust objective ([`Evaluator::robust`]), only this many of the best by
    /// nominal clearance are scored robustly (the estimate costs several solves; a
    /// condition that holds the robot poorly nominally holds it no better under the set).
    pub robust_shortlist: usize,
}

impl Default for SampledSeedSettings {
    fn default() -> Self {
        Self {
            samples: 1500,
            inner_radius: 0.006,
            outer_radius: 0.05,
            single_fraction: 1.0 / 3.0,
            keep: 6,
            robust_shortlist: 30,
        }
    }
}

/// The global search at one anchor: a low-discrepancy (Halton) sample of the whole
/// condition space the strategy allows (magnet centres over an annulus around the free
/// part, the arms' orientations, electromagnet fields over the rig's disc), each solved
/// from the centred shape and scored by its clearance; the best are kept.
///
/// A grid of the same size leaves gaps along every axis it does not refine; the Halton
/// points fill all of them at once and give the same conditions every run.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SampledSeeder {
    /// Sampling settings.
    pub settings: SampledSeedSettings,
}

/// The radical inverse of `i` in base `b`: the `i`-th Halton coordinate, in [0, 1).
///
/// Written out because it is four lines; a crate would add a dependency for nothing.
fn halton(mut i: u64, b: u64) -> f64 {
    let (mut f, mut r) = (1.0, 0.0);
    while i > 0 {
        f /= b as f64;
        r += f * (i % b) as f64;
        i /= b;
    }
    r
}

/// The first primes, one Halton base per sampled coordinate.
const BASES: [u64; 9] = [2, 3, 5, 7, 11, 13, 17, 19, 23];

/// Whether arm `a` may hold its magnet at `center` in a search: within the arm's reach,
/// and outside the lumen by at least half the magnet's length.
pub(crate) fn placeable(ev: &Evaluator, a: &Arm, center: &Point3<f64>) -> bool {
    a.reaches(center) && ev.lumen.wall_distance(&center.xy()) <= -0.5 * a.magnet.length()
}

/// The listed angle (rad) that a coordinate `u` in [0, 1) picks from `listed_deg`, each
/// taking an equal share of the interval.
pub(crate) fn listed_angle(u: f64, listed_deg: &[f64]) -> f64 {
    let j = ((u * listed_deg.len() as f64) as usize).min(listed_deg.len() - 1);
    listed_deg[j].to_radians()
}

impl SampledSeeder {
    /// The `i`-th sampled condition around `anchor`, or `None` where a magnet falls out
    /// of its arm's reach or inside the lumen.
    fn condition(
        &self,
        i: usize,
        ev: &Evaluator,
        strategy: Strategy,
        anchor: &SamplePose,
        em_allowed: bool,
    ) -> Option<Condition> {
        let rig = ev.rig;
        let set = &self.settings;
        let u: Vec<f64> = BASES.iter().map(|&b| halton(i as u64 + 1, b)).collect();
        let arms = rig.arms.len().min(strategy.magnets());
        // Which arms hold a magnet: singles alternate between the arms. The parity of `i`
        // also sets the first magnet's radius coordinate (base 2: i even, u[0] >= 0.5), so
        // arm 1's singles lie in the outer half of the annulus (by area) and arm 2's in the
        // inner half, and with the electromagnet on the first magnet is in the inner half.
        // Giving both choices their own Halton coordinates was measured (BENCHMARKS.md,
        // "Defaults chosen by measurement"): no better in mean, and more contact on every
        // phantom that has any; so this sampling stays as it is.
        let holders: Vec<usize> = match arms {
            0 => vec![],
            1 => vec![i % rig.arms.len().min(2)],
            _ if u[8] < set.single_fraction => vec![i % 2],
            _ => vec![0, 1],
        };
        let mid = ev
            .lumen
            .centerline()
            .point_at(anchor.base_s + anchor.free_length / 2.0);
        let (r0, r1) = (set.inner_radius, set.outer_radius);
        let mut magnets = Vec::with_capacity(holders.len());
        for (k, &arm) in holders.iter().enumerate() {
            let (ur, ub, ua) = (u[3 * k], u[3 * k + 1], u[3 * k + 2]);
            // Uniform over the annulus's area.
            let r = (r0 * r0 + ur * (r1 * r1 - r0 * r0)).sqrt();
            let phi = anchor.heading + std::f64::consts::TAU * ub;
            let center =
                rig.magnet_center(Point2::new(mid.x + r * phi.cos(), mid.y + r * phi.sin()));
            let a = &rig.arms[arm];
            if !placeable(ev, a, &center) {
                return None;
            }
            let angle = match &a.orientations_deg {
                Orientations::Discrete(v) => listed_angle(ua, v),
                Orientations::Continuous => anchor.heading + std::f64::consts::TAU * ua,
            };
            magnets.push(PlacedMagnet { arm, center, angle });
        }
        let mut em = Vector2::zeros();
        // The electromagnet on in half the samples (all for the electromagnet alone),
        // uniform over its disc.
        if strategy.uses_em() && em_allowed && (arms == 0 || i % 2 == 1) {
            let b = rig.electromagnet.max_field_mt * 1e-3 * u[6].sqrt();
            let a = std::f64::consts::TAU * u[7];
            em = Vector2::new(b * a.cos(), b * a.sin());
        }
        Some(Condition { magnets, em })
    }

    /// The clearance of `cond` at `anchor` (−∞ when infeasible).
    pub fn score(ev: &Evaluator, cond: &Condition, anchor: &SamplePose, em_allowed: bool) -> f64 {
        let sources = ev.sources(cond);
        let s: SampleState = ev.sample(cond, &sources, anchor, None);
        if feasible(&s, cond, em_allowed) {
            s.clearance
        } else {
            f64::NEG_INFINITY
        }
    }
}

/// Whether `strategy` has a source that may act (a magnet, or the electromagnet where it is
/// allowed); without one, no field is the only condition.
fn any_source(ev: &Evaluator, strategy: Strategy, em_allowed: bool) -> bool {
    strategy.magnets().min(ev.rig.arms.len()) > 0 || (strategy.uses_em() && em_allowed)
}

/// Whether an evaluated sample meets the rig limits and keeps to the route: a sound
/// equilibrium, the magnet gap, the magnets out of the lumen and its wall, the
/// electromagnet only where the whole free part is inside its sphere, and no node in a
/// branch that does not lead to the target.
pub fn feasible(s: &SampleState, cond: &Condition, em_allowed: bool) -> bool {
    s.is_sound() && within_limits(s, cond, em_allowed)
}

/// [`feasible`] but for convergence: for a solve stopped early on purpose.
fn within_limits(s: &SampleState, cond: &Condition, em_allowed: bool) -> bool {
    !s.off_route
        && s.gap_margin >= 0.0
        && s.lumen_margin >= 0.0
        && (cond.em == Vector2::zeros() || (em_allowed && s.inside_em))
}

impl Seeder for SampledSeeder {
    fn seeds(
        &self,
        ev: &Evaluator,
        strategy: Strategy,
        anchor: &SamplePose,
        em_allowed: bool,
    ) -> Vec<Candidate> {
        // With no source that may act here, "nothing" is the only condition.
        let samples = if any_source(ev, strategy, em_allowed) {
            self.settings.samples
        } else {
            0
        };
        // Ranked nominally first; under the robust objective the best few then robustly.
        let nominal = Evaluator {
            robust: None,
            ..*ev
        };
        let mut pool: Vec<(Candidate, SampleState)> = std::iter::once(Condition::none())
            .chain((0..samples).filter_map(|i| self.condition(i, ev, strategy, anchor, em_allowed)))
            .filter_map(|condition| {
                let s = nominal.sample(&condition, &nominal.sources(&condition), anchor, None);
                feasible(&s, &condition, em_allowed).then(|| {
                    let c = Candidate {
                        score: s.clearance,
                        condition,
                    };
                    (c, s)
                })
            })
            .collect();
        pool.sort_by(|a, b| b.0.score.total_cmp(&a.0.score));
        if ev.robust.is_some() {
            pool.truncate(self.settings.robust_shortlist.max(self.settings.keep));
            for (c, s) in &mut pool {
                c.score = ev.measure(&c.condition, anchor, s.eq.clone()).clearance;
            }
            pool.sort_by(|a, b| b.0.score.total_cmp(&a.0.score));
        }
        pool.truncate(self.settings.keep);
        pool.into_iter().map(|(c, _)| c).collect()
    }
}

/// Settings of [`window_search`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowSearchSettings {
    /// Conditions sampled (Halton, as [`SampledSeeder`]) around the step's middle depth.
    pub samples: usize,
    /// Newton iterations of the proxy that ranks them (from the centred shape).
    pub proxy_iterations: usize,
    /// How many of the best by the proxy are followed over the whole step.
    pub followed: usize,
    /// How many of those are returned, best first.
    pub keep: usize,
    /// Under the robust objective ([`Evaluator::robust`]), the followed conditions are
    /// scored nominally and only this many of the best of them robustly.
    pub robust_shortlist: usize,
}

impl Default for WindowSearchSettings {
    fn default() -> Self {
        Self {
            samples: 4000,
            proxy_iterations: 2,
            followed: 100,
            keep: 2,
            robust_shortlist: 10,
        }
    }
}

/// A global search over one step's samples (`poses`): conditions sampled around the middle
/// depth are ranked by a proxy, the clearance after a few Newton iterations from the
/// centred shape, and the best of them followed over the whole step along the insertion
/// and scored by its minimum clearance.
///
/// The proxy costs a fraction of a converged solve and ranks well exactly the conditions
/// that matter, those that hold the robot near the centred shape (where the first Newton
/// steps already land close to the equilibrium); conditions it ranks badly would have
/// scored badly anyway. It lets the search look at several times more conditions than
/// [`SampledSeeder`] in the same time, which is what a step through a bend needs: the
/// conditions that hold one there are rare.
pub fn window_search(
    ev: &Evaluator,
    seeder: &SampledSeeder,
    strategy: Strategy,
    poses: &[SamplePose],
    em_allowed: bool,
    settings: &WindowSearchSettings,
) -> Vec<Candidate> {
    let Some(mid) = poses.get(poses.len() / 2) else {
        return Vec::new();
    };
    if !any_source(ev, strategy, em_allowed) {
        return Vec::new();
    }
    let mut proxy = Evaluator {
        robust: None,
        ..*ev
    };
    proxy.solver.max_iterations = settings.proxy_iterations;
    proxy.solver.continuation = false;
    let mut ranked: Vec<(f64, Condition)> = (0..settings.samples)
        .filter_map(|i| seeder.condition(i, ev, strategy, mid, em_allowed))
        .filter_map(|c| {
            let s = proxy.sample(&c, &ev.sources(&c), mid, None);
            within_limits(&s, &c, em_allowed).then_some((s.clearance, c))
        })
        .collect();
    ranked.sort_by(|a, b| b.0.total_cmp(&a.0));
    ranked.truncate(settings.followed);
    // Followed nominally; under the robust objective the best few then scored robustly.
    let nominal = Evaluator {
        robust: None,
        ..*ev
    };
    let mut out: Vec<(Candidate, Vec<SampleState>)> = ranked
        .into_iter()
        .map(|(_, condition)| {
            let states = nominal.run(&condition, poses, None);
            let c = Candidate {
                score: step_score(&states, &condition, em_allowed),
                condition,
            };
            (c, states)
        })
        .filter(|c| c.0.score > f64::NEG_INFINITY)
        .collect();
    out.sort_by(|a, b| b.0.score.total_cmp(&a.0.score));
    if ev.robust.is_some() {
        out.truncate(settings.robust_shortlist.max(settings.keep));
        for (c, states) in &mut out {
            let scored: Vec<SampleState> = states
                .drain(..)
                .map(|s| ev.measure(&c.condition, &s.pose, s.eq))
                .collect();
            c.score = step_score(&scored, &c.condition, em_allowed);
        }
        out.sort_by(|a, b| b.0.score.total_cmp(&a.0.score));
    }
    out.truncate(settings.keep);
    out.into_iter().map(|(c, _)| c).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::insertion::Lumen;
    use crate::plan::test_lumen::ChannelBench;
    use crate::rod::Walls;

    #[test]
    fn window_search_matches_the_exhaustive_search_it_prunes() {
        let bench = ChannelBench::new(-0.04);
        let ev = bench.evaluator(Default::default(), crate::field::FieldModel::Dipole);
        let poses: Vec<SamplePose> = (0..4).map(|k| ev.pose(0.05 + k as f64 * 1e-3)).collect();
        let seeder = SampledSeeder::default();
        let samples = 160;
        // The slow reference: every sampled condition followed over the step.
        let mut all: Vec<f64> = (0..samples)
            .filter_map(|i| seeder.condition(i, &ev, Strategy::Pm2, &poses[2], false))
            .map(|c| step_score(&ev.run(&c, &poses, None), &c, false))
            .filter(|s| *s > f64::NEG_INFINITY)
            .collect();
        all.sort_by(|a, b| b.total_cmp(a));
        let search = |followed: usize| {
            let settings = WindowSearchSettings {
                samples,
                followed,
                keep: 5,
                ..WindowSearchSettings::default()
            };
            window_search(&ev, &seeder, Strategy::Pm2, &poses, false, &settings)
        };
        // Without pruning it is the exhaustive search, best first.
        let full: Vec<f64> = search(samples).iter().map(|c| c.score).collect();
        assert_eq!(full, all[..5]);
        // The proxy keeps the best condition among its best quarter.
        let pruned = search(samples / 4);
        assert_eq!(pruned[0].score, all[0]);
        assert!(pruned.windows(2).all(|w| w[0].score >= w[1].score));
    }

    #[test]
    fn halton_is_the_radical_inverse() {
        // Base 2: 1/2, 1/4, 3/4, 1/8, 5/8; base 3: 1/3, 2/3, 1/9.
        let b2: Vec<f64> = (1..=5).map(|i| halton(i, 2)).collect();
        assert_eq!(b2, [0.5, 0.25, 0.75, 0.125, 0.625]);
        for (i, want) in [(1, 1.0 / 3.0), (2, 2.0 / 3.0), (3, 1.0 / 9.0)] {
            assert!((halton(i, 3) - want).abs() < 1e-15);
        }
        // A slow reference: the digits of i in base b, mirrored about the point.
        for b in BASES {
            for i in 0..500u64 {
                let mut digits = Vec::new();
                let mut k = i;
                while k > 0 {
                    digits.push(k % b);
                    k /= b;
                }
                let r: f64 = digits
                    .iter()
                    .enumerate()
                    .map(|(j, &d)| d as f64 / (b as f64).powi(j as i32 + 1))
                    .sum();
                assert!((halton(i, b) - r).abs() < 1e-14, "{i} in base {b}");
            }
        }
    }

    #[test]
    fn samples_keep_to_the_annulus_the_reach_and_the_orientations() {
        let bench = ChannelBench::new(-0.04);
        let (lumen, rig) = (&bench.lumen, &bench.rig);
        let ev = bench.evaluator(Default::default(), crate::field::FieldModel::Dipole);
        let pose = ev.pose(0.05);
        let mid = lumen
            .centerline()
            .point_at(pose.base_s + pose.free_length / 2.0);
        let seeder = SampledSeeder::default();
        let set = &seeder.settings;
        let (mut singles, mut pairs, mut em_on) = (0, 0, 0);
        for i in 0..400 {
            let Some(c) = seeder.condition(i, &ev, Strategy::Hybrid, &pose, true) else {
                continue;
            };
            match c.magnets.len() {
                1 => singles += 1,
                2 => pairs += 1,
                n => panic!("{n} magnets"),
            }
            em_on += usize::from(c.em != Vector2::zeros());
            assert!(c.em.norm() <= rig.electromagnet.max_field_mt * 1e-3 + 1e-15);
            for m in &c.magnets {
                let r = (m.center.xy() - mid).norm();
                assert!(r >= set.inner_radius - 1e-12 && r <= set.outer_radius + 1e-12);
                let arm = &rig.arms[m.arm];
                assert!(arm.reaches(&m.center) && arm.allows_orientation(m.angle));
                assert!(lumen.wall_distance(&m.center.xy()) <= -0.5 * arm.magnet.length());
            }
        }
        // About a third single, half with the electromagnet.
        let n = (singles + pairs) as f64;
        assert!(
            (singles as f64 / n - set.single_fraction).abs() < 0.1,
            "{singles} {pairs}"
        );
        assert!((em_on as f64 / n - 0.5).abs() < 0.1, "{em_on} of {n}");
        // One magnet for pm1, none and no field when the electromagnet may not be on.
        let c = seeder.condition(7, &ev, Strategy::Pm1, &pose, true);
        assert!(c.is_none_or(|c| c.magnets.len() == 1 && c.em == Vector2::zeros()));
        let e = seeder
            .condition(7, &ev, Strategy::Em, &pose, false)
            .unwrap();
        assert_eq!(e, Condition::none());
    }
}
