//! Seeding: candidate conditions for a stretch of the insertion, from a coarse global
//! search over magnet positions, orientations and electromagnet fields laid out in the base
//! frame of a sample (the seed's shape/TDA database sweeps, done on the spot).
//!
//! [`Seeder`] is the seam: a database query that turns the wanted class and TDA into
//! conditions can replace [`GridSeeder`] without touching the planner.

use nalgebra::{Point2, Vector2};

use super::condition::{Condition, PlacedMagnet, Strategy};
use super::evaluate::{Evaluator, SampleState};
use super::insertion::SamplePose;
use crate::rig::{Orientations, Rig};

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

/// Settings of [`GridSeeder`] (lengths in m, fields in T).
#[derive(Debug, Clone, PartialEq)]
pub struct GridSeedSettings {
    /// Distances of candidate magnet centres from the middle of the centred free part.
    pub radii: Vec<f64>,
    /// Bearings around it (evenly spaced, relative to the base heading).
    pub bearings: usize,
    /// Directions tried for an arm with continuous orientation (evenly spaced).
    pub directions: usize,
    /// Electromagnet magnitudes tried (besides zero).
    pub em_fields: Vec<f64>,
    /// Electromagnet directions tried (evenly spaced).
    pub em_directions: usize,
    /// Candidates kept.
    pub keep: usize,
    /// Single-magnet candidates extended by a second magnet (two-magnet strategies).
    pub extend: usize,
}

impl Default for GridSeedSettings {
    fn default() -> Self {
        Self {
            radii: vec![0.018, 0.026, 0.036],
            bearings: 8,
            directions: 8,
            em_fields: vec![0.002, 0.005, 0.01],
            em_directions: 8,
            keep: 3,
            extend: 2,
        }
    }
}

/// The coarse global search: a polar grid of magnet positions around the free part, the
/// rig's orientations, then a second magnet and electromagnet fields on top of the best.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GridSeeder {
    /// Grid settings.
    pub settings: GridSeedSettings,
}

impl GridSeeder {
    /// Every single-magnet placement for `arm` on the grid around `anchor`.
    fn placements(
        &self,
        rig: &Rig,
        arm: usize,
        ev: &Evaluator,
        anchor: &SamplePose,
    ) -> Vec<PlacedMagnet> {
        let c = ev.lumen.centerline();
        let mid = c.point_at(anchor.base_s + anchor.free_length / 2.0);
        let a = &rig.arms[arm];
        let dirs: Vec<f64> = match &a.orientations_deg {
            Orientations::Discrete(v) => v.iter().map(|d| d.to_radians()).collect(),
            Orientations::Continuous => {
                let n = self.settings.directions;
                (0..n)
                    .map(|k| std::f64::consts::TAU * k as f64 / n as f64)
                    .collect()
            }
        };
        let mut out = Vec::new();
        for &r in &self.settings.radii {
            for b in 0..self.settings.bearings {
                let phi = anchor.heading
                    + std::f64::consts::TAU * b as f64 / self.settings.bearings as f64;
                let center =
                    rig.magnet_center(Point2::new(mid.x + r * phi.cos(), mid.y + r * phi.sin()));
                if !a.reaches(&center)
                    || ev.lumen.wall_distance(&center.xy()) > -0.5 * a.magnet.length()
                {
                    continue;
                }
                for &angle in &dirs {
                    out.push(PlacedMagnet { arm, center, angle });
                }
            }
        }
        out
    }

    /// The clearance of `cond` at `anchor` (−∞ when infeasible).
    pub fn score(ev: &Evaluator, cond: &Condition, anchor: &SamplePose, em_allowed: bool) -> f64 {
        let sources = cond.sources(ev.rig, ev.model);
        let s: SampleState = ev.sample(cond, &sources, anchor, None);
        if feasible(&s, cond, em_allowed) {
            s.clearance
        } else {
            f64::NEG_INFINITY
        }
    }

    fn best(
        &self,
        ev: &Evaluator,
        conds: Vec<Condition>,
        anchor: &SamplePose,
        em_allowed: bool,
        keep: usize,
    ) -> Vec<Candidate> {
        let mut scored: Vec<Candidate> = conds
            .into_iter()
            .map(|condition| {
                let score = Self::score(ev, &condition, anchor, em_allowed);
                Candidate { condition, score }
            })
            .filter(|c| c.score > f64::NEG_INFINITY)
            .collect();
        scored.sort_by(|a, b| b.score.total_cmp(&a.score));
        scored.truncate(keep);
        scored
    }
}

/// Whether an evaluated sample meets the rig limits: a sound equilibrium, the magnet gap,
/// and the electromagnet only where the whole free part is inside its sphere.
pub fn feasible(s: &SampleState, cond: &Condition, em_allowed: bool) -> bool {
    s.is_sound()
        && s.gap_margin >= 0.0
        && (cond.em == Vector2::zeros() || (em_allowed && s.inside_em))
}

impl Seeder for GridSeeder {
    fn seeds(
        &self,
        ev: &Evaluator,
        strategy: Strategy,
        anchor: &SamplePose,
        em_allowed: bool,
    ) -> Vec<Candidate> {
        let rig = ev.rig;
        let set = &self.settings;
        let mut pool: Vec<Candidate> = vec![Candidate {
            condition: Condition::none(),
            score: Self::score(ev, &Condition::none(), anchor, em_allowed),
        }];
        let arms = rig.arms.len().min(strategy.magnets());
        if arms >= 1 {
            let mut singles = Vec::new();
            for arm in 0..rig.arms.len().min(2) {
                for m in self.placements(rig, arm, ev, anchor) {
                    singles.push(Condition {
                        magnets: vec![m],
                        em: Vector2::zeros(),
                    });
                }
            }
            let best1 = self.best(ev, singles, anchor, em_allowed, set.extend.max(set.keep));
            if arms >= 2 && rig.arms.len() >= 2 {
                let mut pairs = Vec::new();
                for c in best1.iter().take(set.extend) {
                    let other = 1 - c.condition.magnets[0].arm;
                    for m in self.placements(rig, other, ev, anchor) {
                        let mut cc = c.condition.clone();
                        cc.magnets.push(m);
                        cc.magnets.sort_by_key(|m| m.arm);
                        pairs.push(cc);
                    }
                }
                pool.extend(self.best(ev, pairs, anchor, em_allowed, set.keep.max(set.extend)));
            }
            // A strategy with more sources can always leave one out.
            pool.extend(best1);
        }
        if strategy.uses_em() && em_allowed {
            let bases: Vec<Condition> = pool
                .iter()
                .take(set.extend)
                .map(|c| c.condition.clone())
                .collect();
            let mut with_em = Vec::new();
            for base in bases {
                for &b in &set.em_fields {
                    for k in 0..set.em_directions {
                        let a = std::f64::consts::TAU * k as f64 / set.em_directions as f64;
                        let mut c = base.clone();
                        c.em = Vector2::new(b * a.cos(), b * a.sin());
                        with_em.push(c);
                    }
                }
            }
            pool.extend(self.best(ev, with_em, anchor, em_allowed, set.keep));
        }
        pool.retain(|c| c.score > f64::NEG_INFINITY);
        pool.sort_by(|a, b| b.score.total_cmp(&a.score));
        pool.truncate(set.keep);
        pool
    }
}
