//! A magnetic condition (magnet poses and the electromagnet field), the strategies that
//! choose which sources exist, and the optimiser's parameter vector.

use nalgebra::{Point3, Unit, Vector2, Vector3};

use crate::field::{CylinderMagnet, FieldModel, Sources, UniformField};
pub use crate::rig::Strategy;
use crate::rig::{Arm, Cylinder, Orientations, Rig};

/// A magnet held by an arm: centre (m, phantom frame) and in-plane direction (rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlacedMagnet {
    /// Index of the arm in the rig.
    pub arm: usize,
    /// Centre, m (z = the rig's magnet height).
    pub center: Point3<f64>,
    /// Magnetisation direction angle in the plane, rad, counter-clockwise from +x.
    pub angle: f64,
}

impl PlacedMagnet {
    /// The unit magnetisation direction.
    pub fn direction(&self) -> Vector3<f64> {
        Vector3::new(self.angle.cos(), self.angle.sin(), 0.0)
    }

    /// The field model of this magnet.
    pub fn cylinder(&self, arm: &Arm) -> CylinderMagnet {
        CylinderMagnet::new(
            self.center,
            self.direction(),
            arm.magnet.diameter(),
            arm.magnet.length(),
            arm.magnet.remanence(),
        )
        .expect("a validated rig makes valid magnets")
    }

    /// The magnet's body, for the gap check.
    pub fn body(&self, arm: &Arm) -> Cylinder {
        arm.magnet
            .body(self.center, Unit::new_normalize(self.direction()))
    }
}

/// One step's magnetic condition.
#[derive(Debug, Clone, PartialEq)]
pub struct Condition {
    /// Placed magnets (at most one per arm).
    pub magnets: Vec<PlacedMagnet>,
    /// Electromagnet field in the plane, T.
    pub em: Vector2<f64>,
}

impl Condition {
    /// No sources at all.
    pub fn none() -> Self {
        Self {
            magnets: Vec::new(),
            em: Vector2::zeros(),
        }
    }

    /// The superposed field of this condition on `rig`.
    pub fn sources(&self, rig: &Rig, model: FieldModel) -> Sources {
        let magnets = self
            .magnets
            .iter()
            .map(|m| m.cylinder(&rig.arms[m.arm]))
            .collect();
        let em: UniformField = rig
            .electromagnet
            .field(Vector3::new(self.em.x, self.em.y, 0.0));
        Sources::new(magnets, em, model)
    }

    /// This condition with only `arm`'s magnet placed (the others parked), the
    /// electromagnet as it is.
    pub fn with_magnet_alone(&self, arm: usize) -> Condition {
        Condition {
            magnets: self
                .magnets
                .iter()
                .filter(|m| m.arm == arm)
                .cloned()
                .collect(),
            em: self.em,
        }
    }

    /// Magnet travel to `other` (m): the sum over arms of centre displacement, an arm that
    /// appears or disappears counting as no travel.
    pub fn travel_to(&self, other: &Condition) -> f64 {
        self.magnets
            .iter()
            .filter_map(|a| {
                other
                    .magnets
                    .iter()
                    .find(|b| b.arm == a.arm)
                    .map(|b| (b.center - a.center).norm())
            })
            .sum()
    }
}

/// Which entries of a [`Condition`] the optimiser moves, and their scaled units:
/// magnet centre x, y in mm, a continuous arm's angle in rad, the electromagnet in mT.
#[derive(Debug, Clone, PartialEq)]
pub struct Parametrisation {
    /// For each magnet: whether its angle is a parameter.
    pub angle_free: Vec<bool>,
    /// Whether the electromagnet field is a parameter.
    pub em_free: bool,
}

/// What one parameter is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Parameter {
    /// Magnet k's centre x (mm).
    X(usize),
    /// Magnet k's centre y (mm).
    Y(usize),
    /// Magnet k's angle (rad).
    Angle(usize),
    /// Electromagnet x (mT).
    Bx,
    /// Electromagnet y (mT).
    By,
}

impl Parametrisation {
    /// The parameters of `condition` on `rig`: continuous arms have a free angle.
    pub fn for_condition(condition: &Condition, rig: &Rig, em_free: bool) -> Self {
        Self {
            angle_free: condition
                .magnets
                .iter()
                .map(|m| matches!(rig.arms[m.arm].orientations_deg, Orientations::Continuous))
                .collect(),
            em_free,
        }
    }

    /// The parameters in order.
    pub fn parameters(&self) -> Vec<Parameter> {
        let mut p = Vec::new();
        for (k, &a) in self.angle_free.iter().enumerate() {
            p.push(Parameter::X(k));
            p.push(Parameter::Y(k));
            if a {
                p.push(Parameter::Angle(k));
            }
        }
        if self.em_free {
            p.push(Parameter::Bx);
            p.push(Parameter::By);
        }
        p
    }

    /// The scaled vector of `c`.
    pub fn to_vector(&self, c: &Condition) -> Vec<f64> {
        self.parameters()
            .iter()
            .map(|p| match *p {
                Parameter::X(k) => c.magnets[k].center.x * 1e3,
                Parameter::Y(k) => c.magnets[k].center.y * 1e3,
                Parameter::Angle(k) => c.magnets[k].angle,
                Parameter::Bx => c.em.x * 1e3,
                Parameter::By => c.em.y * 1e3,
            })
            .collect()
    }

    /// `base` with the parameters set from `x`.
    pub fn apply(&self, base: &Condition, x: &[f64]) -> Condition {
        let mut c = base.clone();
        for (p, v) in self.parameters().iter().zip(x) {
            match *p {
                Parameter::X(k) => c.magnets[k].center.x = v * 1e-3,
                Parameter::Y(k) => c.magnets[k].center.y = v * 1e-3,
                Parameter::Angle(k) => c.magnets[k].angle = *v,
                Parameter::Bx => c.em.x = v * 1e-3,
                Parameter::By => c.em.y = v * 1e-3,
            }
        }
        c
    }

    /// The finite-difference step and trust-region radius of each parameter.
    pub fn scales(&self) -> Vec<(f64, f64)> {
        self.parameters()
            .iter()
            .map(|p| match p {
                Parameter::X(_) | Parameter::Y(_) => (0.05, 3.0),
                Parameter::Angle(_) => (0.005, 0.3),
                Parameter::Bx | Parameter::By => (0.05, 3.0),
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_round_trip() {
        let rig = Rig::default();
        let c = Condition {
            magnets: vec![
                PlacedMagnet {
                    arm: 0,
                    center: Point3::new(0.01, -0.02, 0.0),
                    angle: 0.7,
                },
                PlacedMagnet {
                    arm: 1,
                    center: Point3::new(-0.03, 0.005, 0.0),
                    angle: -1.0,
                },
            ],
            em: Vector2::new(2e-3, -1e-3),
        };
        let p = Parametrisation::for_condition(&c, &rig, true);
        // arm1 has listed orientations (angle fixed), arm2 is continuous.
        assert_eq!(p.parameters().len(), 2 + 3 + 2);
        let x = p.to_vector(&c);
        assert_eq!(x, vec![10.0, -20.0, -30.0, 5.0, -1.0, 2.0, -1.0]);
        let back = p.apply(&c, &x);
        for (a, b) in back.magnets.iter().zip(&c.magnets) {
            assert!((a.center - b.center).norm() < 1e-15 && a.angle == b.angle);
        }
        assert!((back.em - c.em).norm() < 1e-15);
        assert!("pm2".parse::<Strategy>().unwrap() == Strategy::Pm2);
        assert!("pm3".parse::<Strategy>().is_err());
    }
}
