//! The sweep plans: for each experiment family, the chains of actuations to solve.
//!
//! All positions are in the base frame (base at the origin, heading +x, free part along
//! 0 ≤ x ≤ L). Magnets sweep one side (y < 0) on a square grid and the other side comes
//! from the exact mirror symmetry of the planar rig (see [`Entry::mirrored`](super::Entry::mirrored)),
//! as the seed assumed (its §IV.B.1, assumption 1). Each chain approaches from afar: the
//! moving magnet starts at the grid's far row and steps toward the robot, so continuation
//! follows the branch the real robot is on as an arm brings the magnet in.
//!
//! Orientations (seed Fig. 2c, d1-d4 are the four axis directions the first arm allows):
//! a *pull* magnet points away from the robot's axis (its south face toward the robot, so
//! its field there points at the magnet and the tip bends toward it); a *push* magnet
//! points toward the axis.

use serde::{Deserialize, Serialize};

pub use crate::rig::Strategy;

use super::entry::{Actuation, Family, MagnetPose};
use super::grid::{axis, serpentine};

impl Strategy {
    /// The families the strategy sweeps.
    pub fn families(self) -> Vec<Family> {
        use Family::*;
        match self {
            Strategy::Em => vec![EmOnly],
            Strategy::Pm1 => vec![OneMagnetPull, OneMagnetPush],
            Strategy::Pm2 => vec![OneMagnetPull, OneMagnetPush, PushPull, PullPull, PushPush],
            Strategy::Hybrid => Family::ALL.to_vec(),
        }
    }
}

/// What to sweep (mm, mT, degrees: these are recorded in the database file as given).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepSettings {
    /// Families to sweep.
    pub strategy: Strategy,
    /// Magnet position grid step, mm (the seed's 5 mm).
    pub grid_mm: f64,
    /// Range of magnet x in the base frame, mm (the free part spans 0..free length).
    pub x_range_mm: [f64; 2],
    /// Range of magnet |y| on the swept side, mm (the grid runs at y < 0, mirrored to y > 0).
    pub y_range_mm: [f64; 2],
    /// Electromagnet magnitudes of the hybrid families: 0 to this, mT (seed: 15).
    pub hybrid_em_max_mt: f64,
    /// Step of those magnitudes, mT.
    pub hybrid_em_step_mt: f64,
    /// Electromagnet-only magnitudes: 0 to this, mT (capped by the rig's maximum).
    pub em_only_max_mt: f64,
    /// Step of those magnitudes, mT.
    pub em_only_step_mt: f64,
    /// Step of the electromagnet-only direction over 0..=180°, degrees (the rest mirrors).
    pub em_only_angle_step_deg: f64,
    /// Add the mirror image (y → −y) of every simulated entry.
    pub mirror: bool,
}

impl Default for SweepSettings {
    fn default() -> Self {
        Self {
            strategy: Strategy::Hybrid,
            grid_mm: 5.0,
            x_range_mm: [-20.0, 45.0],
            y_range_mm: [5.0, 45.0],
            hybrid_em_max_mt: 15.0,
            hybrid_em_step_mt: 0.5,
            em_only_max_mt: 20.0,
            em_only_step_mt: 0.5,
            em_only_angle_step_deg: 15.0,
            mirror: true,
        }
    }
}

/// Why sweep settings cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("sweep setting `{field}` = {value}: {why}")]
pub struct SweepSettingsError {
    /// The setting.
    pub field: &'static str,
    /// Its value, as text.
    pub value: String,
    /// What is wrong and how to fix it.
    pub why: &'static str,
}

impl SweepSettings {
    /// Checks every value is finite and sensible.
    pub fn validate(&self) -> Result<(), SweepSettingsError> {
        let err = |field, value: String, why| Err(SweepSettingsError { field, value, why });
        let positive = [
            ("grid_mm", self.grid_mm),
            ("hybrid_em_step_mt", self.hybrid_em_step_mt),
            ("em_only_step_mt", self.em_only_step_mt),
            ("em_only_angle_step_deg", self.em_only_angle_step_deg),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return err(field, v.to_string(), "must be a positive number");
            }
        }
        if self.grid_mm < 0.2 {
            return err(
                "grid_mm",
                self.grid_mm.to_string(),
                "is finer than the arms' 0.2 mm resolution; use at least 0.2",
            );
        }
        for (field, r) in [
            ("x_range_mm", self.x_range_mm),
            ("y_range_mm", self.y_range_mm),
        ] {
            if !(r[0].is_finite() && r[1].is_finite() && r[0] <= r[1]) {
                return err(
                    field,
                    format!("{r:?}"),
                    "must be [low, high] with low ≤ high",
                );
            }
        }
        if self.y_range_mm[0] <= 0.0 {
            return err(
                "y_range_mm",
                format!("{:?}", self.y_range_mm),
                "is the distance from the robot's axis on the swept side; must be > 0",
            );
        }
        for (field, v) in [
            ("hybrid_em_max_mt", self.hybrid_em_max_mt),
            ("em_only_max_mt", self.em_only_max_mt),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return err(field, v.to_string(), "must be a field magnitude ≥ 0");
            }
        }
        Ok(())
    }

    /// Magnet grid x values (base frame), mm.
    fn xs(&self) -> Vec<f64> {
        axis(self.x_range_mm[0], self.x_range_mm[1], self.grid_mm)
    }

    /// Magnet grid y values on the swept side, far first, mm (negative).
    fn ys_far_first(&self) -> Vec<f64> {
        axis(self.y_range_mm[0], self.y_range_mm[1], self.grid_mm)
            .into_iter()
            .rev()
            .map(|y| -y)
            .collect()
    }

    /// The chains of actuations for one family (see the module docs for their order).
    /// `free_length_mm` splits the two-magnet grid into the base-side and tip-side halves.
    pub fn chains(&self, family: Family, free_length_mm: f64) -> Vec<Vec<Actuation>> {
        let xs = self.xs();
        let ys = self.ys_far_first();
        let none = [0.0, 0.0];
        match family {
            Family::OneMagnetPull | Family::OneMagnetPush => {
                let pull = family == Family::OneMagnetPull;
                xs.iter()
                    .map(|&x| {
                        ys.iter()
                            .map(|&y| one(side_magnet(x, y, pull), none))
                            .collect()
                    })
                    .collect()
            }
            Family::HybridEm0 | Family::HybridEm90 => {
                let dir = if family == Family::HybridEm0 {
                    [1.0, 0.0]
                } else {
                    [0.0, 1.0]
                };
                let ems = axis(0.0, self.hybrid_em_max_mt, self.hybrid_em_step_mt);
                xs.iter()
                    .map(|&x| {
                        serpentine(&[ys.len(), ems.len()])
                            .into_iter()
                            .map(|ix| {
                                let b = ems[ix[1]];
                                one(side_magnet(x, ys[ix[0]], true), [b * dir[0], b * dir[1]])
                            })
                            .collect()
                    })
                    .collect()
            }
            Family::PullPull | Family::PushPush | Family::PushPull => {
                let split = free_length_mm / 2.0;
                let (first_xs, second_xs): (Vec<f64>, Vec<f64>) = if family == Family::PushPull {
                    (xs.clone(), xs.clone())
                } else {
                    (
                        xs.iter().copied().filter(|&x| x <= split).collect(),
                        xs.iter().copied().filter(|&x| x > split).collect(),
                    )
                };
                let mut chains = Vec::new();
                for &y1 in &ys {
                    for &x1 in &first_xs {
                        let first = match family {
                            // The push magnet sits on the other side (seed: at y = +10 mm).
                            Family::PushPull => side_magnet(x1, y1, false).mirrored(),
                            Family::PullPull => side_magnet(x1, y1, true),
                            _ => side_magnet(x1, y1, false),
                        };
                        let pull_second = family != Family::PushPush;
                        let chain = serpentine(&[ys.len(), second_xs.len()])
                            .into_iter()
                            .map(|ix| Actuation {
                                magnets: vec![
                                    first,
                                    side_magnet(second_xs[ix[1]], ys[ix[0]], pull_second),
                                ],
                                em_field_mt: none,
                            })
                            .collect();
                        chains.push(chain);
                    }
                }
                chains
            }
            Family::EmOnly => {
                let magnitudes = axis(0.0, self.em_only_max_mt, self.em_only_step_mt);
                axis(0.0, 180.0, self.em_only_angle_step_deg)
                    .into_iter()
                    .map(|angle_deg: f64| {
                        let (s, c) = angle_deg.to_radians().sin_cos();
                        magnitudes
                            .iter()
                            .map(|&b| Actuation {
                                magnets: Vec::new(),
                                em_field_mt: [b * c, b * s],
                            })
                            .collect()
                    })
                    .collect()
            }
        }
    }
}

/// A magnet at (x, y < 0) perpendicular to the robot's axis, pulling or pushing.
fn side_magnet(x_mm: f64, y_mm: f64, pull: bool) -> MagnetPose {
    MagnetPose {
        position_mm: [x_mm, y_mm],
        // Pull: magnetisation points away from the axis (−y on the y < 0 side).
        direction_deg: if pull { -90.0 } else { 90.0 },
    }
}

fn one(magnet: MagnetPose, em_field_mt: [f64; 2]) -> Actuation {
    Actuation {
        magnets: vec![magnet],
        em_field_mt,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step_mm(a: &Actuation, b: &Actuation) -> f64 {
        let mut d: f64 = 0.0;
        for (m, n) in a.magnets.iter().zip(&b.magnets) {
            d = d.max((m.position_mm[0] - n.position_mm[0]).abs());
            d = d.max((m.position_mm[1] - n.position_mm[1]).abs());
        }
        d
    }

    #[test]
    fn chains_step_between_neighbours_and_approach_from_afar() {
        let s = SweepSettings::default();
        for family in Family::ALL {
            let chains = s.chains(family, 25.0);
            assert!(!chains.is_empty(), "{family}");
            for chain in &chains {
                for w in chain.windows(2) {
                    let moved = step_mm(&w[0], &w[1]);
                    let em = (w[0].em_field_mt[0] - w[1].em_field_mt[0])
                        .hypot(w[0].em_field_mt[1] - w[1].em_field_mt[1]);
                    // One grid step of one magnet, or one field step, never both.
                    assert!(
                        (moved - 5.0).abs() < 1e-9 && em == 0.0
                            || moved == 0.0 && em > 0.0 && em <= 0.5 + 1e-9,
                        "{family}: {w:?}"
                    );
                }
                if family.magnet_count() > 0 {
                    let last = chain[0].magnets.len() - 1;
                    assert_eq!(chain[0].magnets[last].position_mm[1], -45.0, "{family}");
                }
            }
        }
    }

    #[test]
    fn families_have_the_seed_orientations_and_sides() {
        let s = SweepSettings::default();
        let pp = s.chains(Family::PushPull, 25.0);
        let first = &pp[0][0].magnets;
        // Push magnet on the +y side pointing at the axis (−y); pull on −y pointing away.
        assert!(first[0].position_mm[1] > 0.0 && first[0].direction_deg == -90.0);
        assert!(first[1].position_mm[1] < 0.0 && first[1].direction_deg == -90.0);
        let pull = s.chains(Family::PullPull, 25.0);
        assert!(
            pull.iter()
                .flatten()
                .all(|a| a.magnets[0].position_mm[0] <= 12.5 && a.magnets[1].position_mm[0] > 12.5)
        );
        let counts: usize = s.chains(Family::PullPull, 25.0).iter().map(Vec::len).sum();
        assert_eq!(counts, (7 * 9) * (7 * 9));
    }

    #[test]
    fn bad_settings_name_the_field() {
        let s = SweepSettings {
            grid_mm: 0.0,
            ..SweepSettings::default()
        };
        assert_eq!(s.validate().unwrap_err().field, "grid_mm");
        let s = SweepSettings {
            y_range_mm: [0.0, 10.0],
            ..SweepSettings::default()
        };
        assert_eq!(s.validate().unwrap_err().field, "y_range_mm");
        assert!(SweepSettings::default().validate().is_ok());
    }
}
