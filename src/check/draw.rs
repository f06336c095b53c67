//! One draw from the uncertainty set (SPEC §8): the rig and robot as they really are in
//! one run. Robot parameters, each arm's magnet and the background hold for the whole run;
//! every step's placement of the arms brings its own magnet and electromagnet errors. A
//! move's waypoints are poses the arms pass through on their way from one step's
//! placement to the next, so their errors run from the one step's to the other's
//! ([`Placement::between`]): an arm's error is a smooth function of its pose (kinematic
//! calibration, backlash), not a new throw at every point of its path.
//!
//! Each parameter is drawn uniformly over its half-range, the background uniformly over
//! its disc about the known field.

use nalgebra::{Vector2, Vector3};

use crate::database::scaled_robot;
use crate::phantom::synthetic::SplitMix;
use crate::plan::{Condition, PlacedMagnet};
use crate::rig::Rig;
use crate::robust::Uncertainty;
use crate::rod::Robot;

/// The errors of one placement of the arms and the electromagnet (SI).
#[derive(Debug, Clone, PartialEq)]
pub struct Placement {
    /// Per arm (rig order): the magnet centre's in-plane offset, m.
    pub magnet_offset: Vec<Vector2<f64>>,
    /// Per arm: the magnet direction's in-plane turn, rad.
    pub magnet_turn: Vec<f64>,
    /// The electromagnet's in-plane field error while it is on, T.
    pub em_error: Vector2<f64>,
}

impl Placement {
    /// No error on any of `arms` arms.
    pub fn exact(arms: usize) -> Self {
        Self {
            magnet_offset: vec![Vector2::zeros(); arms],
            magnet_turn: vec![0.0; arms],
            em_error: Vector2::zeros(),
        }
    }

    /// The errors part `t` of the way from `self` (t = 0) to `next` (t = 1), each linearly:
    /// where the arms are between two placements.
    ///
    /// ```
    /// use magplan::check::Placement;
    /// let (a, mut b) = (Placement::exact(1), Placement::exact(1));
    /// b.magnet_turn[0] = 0.02;
    /// assert!((a.between(&b, 0.25).magnet_turn[0] - 0.005).abs() < 1e-15);
    /// ```
    pub fn between(&self, next: &Placement, t: f64) -> Placement {
        let lerp2 = |a: &Vector2<f64>, b: &Vector2<f64>| a * (1.0 - t) + b * t;
        Placement {
            magnet_offset: (self.magnet_offset.iter().zip(&next.magnet_offset))
                .map(|(a, b)| lerp2(a, b))
                .collect(),
            magnet_turn: (self.magnet_turn.iter().zip(&next.magnet_turn))
                .map(|(a, b)| a * (1.0 - t) + b * t)
                .collect(),
            em_error: lerp2(&self.em_error, &next.em_error),
        }
    }

    /// `condition` as the rig really makes it with these errors, in a room whose uniform
    /// in-plane `background` (T) adds to the electromagnet's field. (For the planar rod a
    /// uniform field is the same wherever it comes from; its out-of-plane part exerts no
    /// in-plane torque on in-plane magnetisation, so it is left out.)
    pub fn apply(&self, condition: &Condition, background: Vector2<f64>) -> Condition {
        let magnets = condition
            .magnets
            .iter()
            .map(|m| {
                let d = self.magnet_offset[m.arm];
                PlacedMagnet {
                    center: m.center + Vector3::new(d.x, d.y, 0.0),
                    angle: m.angle + self.magnet_turn[m.arm],
                    ..*m
                }
            })
            .collect();
        let on = condition.em != Vector2::zeros();
        let error = if on { self.em_error } else { Vector2::zeros() };
        Condition {
            magnets,
            em: condition.em + error + background,
        }
    }
}

/// What the rig and robot are in one run.
#[derive(Debug, Clone, PartialEq)]
pub struct Draw {
    /// The tip's bending stiffness over its nominal value.
    pub stiffness_factor: f64,
    /// The tip's magnetisation over its nominal value.
    pub magnetization_factor: f64,
    /// Each arm's magnet's remanence over its nominal value.
    pub remanence_factor: Vec<f64>,
    /// The room's in-plane background field, T (the known one plus its error).
    pub background: Vector2<f64>,
    /// The errors of each step's placement, in the order the run makes them.
    pub placements: Vec<Placement>,
}

impl Draw {
    /// The nominal run (no error) in the set's known background, for `arms` arms and
    /// `placements` placements (one per step).
    pub fn nominal(set: &Uncertainty, arms: usize, placements: usize) -> Self {
        Self {
            stiffness_factor: 1.0,
            magnetization_factor: 1.0,
            remanence_factor: vec![1.0; arms],
            background: set.background_field().xy(),
            placements: vec![Placement::exact(arms); placements],
        }
    }

    /// A random run from `set` for `arms` arms and `placements` placements (one per step).
    pub fn random(set: &Uncertainty, arms: usize, placements: usize, rng: &mut Rng) -> Self {
        let stiffness_factor = 1.0 + set.stiffness_rel * rng.symmetric();
        let magnetization_factor = 1.0 + set.magnetization_rel * rng.symmetric();
        let remanence_factor = (0..arms)
            .map(|_| 1.0 + set.remanence_rel * rng.symmetric())
            .collect();
        // Uniform over the disc: radius ∝ √u.
        let (r, phi) = (
            set.background_uncertainty() * rng.unit().sqrt(),
            std::f64::consts::TAU * rng.unit(),
        );
        let background = set.background_field().xy() + Vector2::new(phi.cos(), phi.sin()) * r;
        let mut placement = || Placement {
            magnet_offset: (0..arms)
                .map(|_| Vector2::new(rng.symmetric(), rng.symmetric()) * set.magnet_position())
                .collect(),
            magnet_turn: (0..arms)
                .map(|_| rng.symmetric() * set.magnet_angle())
                .collect(),
            em_error: Vector2::new(rng.symmetric(), rng.symmetric()) * set.em_field(),
        };
        let placements = (0..placements).map(|_| placement()).collect();
        Self {
            stiffness_factor,
            magnetization_factor,
            remanence_factor,
            background,
            placements,
        }
    }

    /// The robot of this run.
    pub fn robot(&self, nominal: &Robot) -> Robot {
        scaled_robot(nominal, self.stiffness_factor, self.magnetization_factor)
    }

    /// The rig of this run: each arm's magnet with its remanence.
    pub fn rig(&self, nominal: &Rig) -> Rig {
        let mut rig = nominal.clone();
        for (arm, f) in rig.arms.iter_mut().zip(&self.remanence_factor) {
            arm.magnet.remanence_t *= f;
        }
        rig
    }
}

/// A small deterministic generator: the phantoms' [`SplitMix`] (SplitMix64), so the same
/// seed gives the same draws on every machine and thread count.
#[derive(Debug, Clone)]
pub struct Rng(SplitMix);

impl Rng {
    /// The generator of draw `index` under `seed` (independent streams per draw, so draws
    /// can run in any order).
    pub fn for_draw(seed: u64, index: u64) -> Self {
        let skip = SplitMix(seed ^ 0x5851_F42D_4C95_7F2D).next_u64();
        Rng(SplitMix(skip ^ index.wrapping_mul(0x9E37_79B9_7F4A_7C15)))
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [−1, 1).
    pub fn symmetric(&mut self) -> f64 {
        2.0 * self.unit() - 1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    #[test]
    fn draws_stay_in_the_set_and_fill_it() {
        let set = Uncertainty {
            background_field_mt: [0.02, -0.01, 0.0],
            ..Uncertainty::default()
        };
        let n = 2000;
        let draws: Vec<Draw> = (0..n)
            .map(|i| Draw::random(&set, 2, 3, &mut Rng::for_draw(7, i)))
            .collect();
        let known = set.background_field().xy();
        let mut top: f64 = 0.0;
        for d in &draws {
            assert!((d.stiffness_factor - 1.0).abs() <= set.stiffness_rel);
            assert!((d.magnetization_factor - 1.0).abs() <= set.magnetization_rel);
            assert!(d.remanence_factor.iter().all(|f| (f - 1.0).abs() <= 0.03));
            assert!((d.background - known).norm() <= set.background_uncertainty() + 1e-18);
            for p in &d.placements {
                assert!(
                    p.magnet_offset
                        .iter()
                        .all(|o| o.amax() <= set.magnet_position())
                );
                assert!(p.magnet_turn.iter().all(|t| t.abs() <= set.magnet_angle()));
                assert!(p.em_error.amax() <= set.em_field());
            }
            top = top.max(d.stiffness_factor);
        }
        // Uniform: the mean is the nominal and the draws reach near the edge.
        let mean = draws.iter().map(|d| d.stiffness_factor).sum::<f64>() / n as f64;
        assert!((mean - 1.0).abs() < 0.01, "{mean}");
        assert!(top > 1.14, "{top}");
        // Uniform over the disc: half the draws lie within 1/√2 of its radius.
        let inner = draws
            .iter()
            .filter(|d| (d.background - known).norm() < set.background_uncertainty() / 2f64.sqrt())
            .count();
        assert!((inner as f64 / n as f64 - 0.5).abs() < 0.05, "{inner}");
        // The same seed gives the same draw.
        assert_eq!(Draw::random(&set, 2, 3, &mut Rng::for_draw(7, 5)), draws[5]);
    }

    #[test]
    fn a_waypoint_lies_between_the_placements_of_its_two_steps() {
        let set = Uncertainty::default();
        let d = Draw::random(&set, 2, 2, &mut Rng::for_draw(3, 0));
        let (a, b) = (&d.placements[0], &d.placements[1]);
        assert_ne!(a, b, "two steps draw two placements");
        assert_eq!(&a.between(b, 0.0), a);
        assert_eq!(&a.between(b, 1.0), b);
        let mid = a.between(b, 0.5);
        for arm in 0..2 {
            let want = (a.magnet_offset[arm] + b.magnet_offset[arm]) / 2.0;
            assert!((mid.magnet_offset[arm] - want).norm() < 1e-18);
            let turn = (a.magnet_turn[arm] + b.magnet_turn[arm]) / 2.0;
            assert!((mid.magnet_turn[arm] - turn).abs() < 1e-15);
            // Inside the set wherever along the move.
            assert!(mid.magnet_offset[arm].amax() <= set.magnet_position());
        }
        assert!((mid.em_error - (a.em_error + b.em_error) / 2.0).norm() < 1e-18);
    }

    #[test]
    fn a_placement_moves_the_magnets_and_the_em_only_when_on() {
        let cond = Condition {
            magnets: vec![PlacedMagnet {
                arm: 1,
                center: Point3::new(0.01, 0.02, 0.0),
                angle: 0.5,
            }],
            em: Vector2::zeros(),
        };
        let p = Placement {
            magnet_offset: vec![Vector2::new(1.0, 1.0), Vector2::new(1e-4, -2e-4)],
            magnet_turn: vec![1.0, 0.01],
            em_error: Vector2::new(1e-4, 0.0),
        };
        let bg = Vector2::new(0.0, 3e-5);
        let made = p.apply(&cond, bg);
        assert!((made.magnets[0].center - Point3::new(0.0101, 0.0198, 0.0)).norm() < 1e-15);
        assert!((made.magnets[0].angle - 0.51).abs() < 1e-15);
        assert_eq!(made.em, bg);
        let on = Condition {
            em: Vector2::new(2e-3, 0.0),
            ..cond
        };
        assert!((p.apply(&on, bg).em - Vector2::new(2.1e-3, 3e-5)).norm() < 1e-15);
    }
}
