//! Seeding from the shape database: the entries whose equilibrium shape is nearest the
//! wanted one (the centerline the free part should occupy at the anchor), moved from their
//! base frame to the anchor's clamp, added to the global search's candidates.
//!
//! Entries are stored in the robot's base frame (clamp at the origin, heading +x); one
//! rigid motion puts their magnets and field at any clamp. Each magnet then goes to an arm
//! that reaches it (either assignment for two), at the rig's magnet height and the arm's
//! nearest allowed orientation. Entries needing sources the strategy lacks, or the
//! electromagnet where it may not be on, are skipped. Every candidate is scored at the
//! anchor like the search's, so a database miss costs nothing but the look-up.

use nalgebra::{Point2, Rotation2, Vector2};

use super::condition::{Condition, PlacedMagnet, Strategy};
use super::evaluate::Evaluator;
use super::insertion::{SamplePose, centred_free_part};
use super::search::{Candidate, SampledSeeder, Seeder};
use crate::database::{Actuation, Entry, ShapeIndex};
use crate::rig::Rig;
use crate::units::{mm_to_m, mt_to_t};

/// The global search's candidates plus the database's nearest shapes.
pub struct DatabaseSeeder<'a> {
    /// The database's entries (as indexed).
    pub entries: &'a [Entry],
    /// Their shape index.
    pub index: &'a ShapeIndex,
    /// Nearest entries looked up per anchor.
    pub neighbours: usize,
    /// The sampled global search it adds to.
    pub search: SampledSeeder,
}

/// An entry's actuation at clamp `pose` on `rig`, or `None` if the strategy or the rig
/// cannot make it (too many magnets, no arm reaches, the electromagnet not allowed).
pub fn to_condition(
    actuation: &Actuation,
    pose: &SamplePose,
    rig: &Rig,
    strategy: Strategy,
    em_allowed: bool,
) -> Option<Condition> {
    let rot = Rotation2::new(pose.heading);
    let em = rot * Vector2::from(actuation.em_field_mt.map(mt_to_t));
    if em != Vector2::zeros() && !(strategy.uses_em() && em_allowed) {
        return None;
    }
    let n = actuation.magnets.len();
    if n > strategy.magnets() || n > rig.arms.len() {
        return None;
    }
    let placed = |k: usize, arm: usize| {
        let m = &actuation.magnets[k];
        let xy = pose.base + rot * Vector2::from(m.position_mm.map(mm_to_m));
        let center = rig.magnet_center(Point2::from(xy));
        let a = &rig.arms[arm];
        a.reaches(&center).then(|| PlacedMagnet {
            arm,
            center,
            angle: a.nearest_orientation(pose.heading + m.direction_deg.to_radians()),
        })
    };
    let assignments: Vec<Vec<usize>> = match n {
        0 => vec![vec![]],
        1 => (0..rig.arms.len().min(2)).map(|a| vec![a]).collect(),
        _ => vec![vec![0, 1], vec![1, 0]],
    };
    assignments.into_iter().find_map(|arms| {
        let mut magnets: Vec<PlacedMagnet> = arms
            .iter()
            .enumerate()
            .map(|(k, &arm)| placed(k, arm))
            .collect::<Option<_>>()?;
        magnets.sort_by_key(|m| m.arm);
        Some(Condition { magnets, em })
    })
}

impl Seeder for DatabaseSeeder<'_> {
    fn seeds(
        &self,
        ev: &Evaluator,
        strategy: Strategy,
        anchor: &SamplePose,
        em_allowed: bool,
    ) -> Vec<Candidate> {
        let mut pool = self.search.seeds(ev, strategy, anchor, em_allowed);
        let wanted = centred_free_part(ev.lumen.centerline(), anchor, 1e-3);
        for nb in self.index.nearest(&wanted, anchor.heading, self.neighbours) {
            let Some(e) = self.entries.get(nb.entry) else {
                continue;
            };
            if let Some(condition) =
                to_condition(&e.actuation, anchor, ev.rig, strategy, em_allowed)
            {
                let score = SampledSeeder::score(ev, &condition, anchor, em_allowed);
                if score > f64::NEG_INFINITY {
                    pool.push(Candidate { condition, score });
                }
            }
        }
        pool.sort_by(|a, b| b.score.total_cmp(&a.score));
        pool.truncate(self.search.settings.keep);
        pool
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::database::MagnetPose;

    #[test]
    fn an_entry_moves_rigidly_to_the_clamp_and_onto_a_reaching_arm() {
        let rig = Rig::default();
        // Clamp at (5, -10) mm heading +90°: base-frame (30, -20) mm lands at
        // (5 + 20, -10 + 30) mm; the direction turns by 90° too.
        let pose = SamplePose {
            insertion: 0.04,
            free_length: 0.025,
            base_s: 0.015,
            base: Point2::new(0.005, -0.01),
            heading: std::f64::consts::FRAC_PI_2,
        };
        let act = Actuation {
            magnets: vec![MagnetPose {
                position_mm: [30.0, -20.0],
                direction_deg: 0.0,
            }],
            em_field_mt: [0.0, 0.0],
        };
        let c = to_condition(&act, &pose, &rig, Strategy::Pm1, false).expect("reachable");
        let m = c.magnets[0];
        assert!((m.center.x - 0.025).abs() < 1e-12 && (m.center.y - 0.02).abs() < 1e-12);
        assert_eq!(m.center.z, rig.magnet_height());
        let arm = &rig.arms[m.arm];
        assert!(arm.reaches(&m.center));
        assert_eq!(
            m.angle,
            arm.nearest_orientation(std::f64::consts::FRAC_PI_2)
        );
        // The electromagnet: rotated with the clamp, refused where it may not be on.
        let em = Actuation {
            magnets: vec![],
            em_field_mt: [2.0, 0.0],
        };
        let c = to_condition(&em, &pose, &rig, Strategy::Hybrid, true).unwrap();
        assert!(c.em.x.abs() < 1e-15 && (c.em.y - 2e-3).abs() < 1e-15);
        assert!(to_condition(&em, &pose, &rig, Strategy::Hybrid, false).is_none());
        assert!(to_condition(&em, &pose, &rig, Strategy::Pm2, true).is_none());
        // Two magnets for a one-magnet strategy: refused.
        let two = Actuation {
            magnets: vec![act.magnets[0], act.magnets[0].mirrored()],
            em_field_mt: [0.0, 0.0],
        };
        assert!(to_condition(&two, &pose, &rig, Strategy::Pm1, false).is_none());
    }
}
