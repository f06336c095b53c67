//! The electromagnetic field generator: a uniform field of bounded magnitude inside a sphere.

use nalgebra::{Point2, Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::field::UniformField;
use crate::units::{mm_to_m, mt_to_t, t_to_mt};

use super::RigError;

/// The electromagnet as `rig.json` describes it (mT and mm; SI through the methods).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Electromagnet {
    /// Largest field magnitude it can make, mT.
    #[serde(rename = "max_field_mT")]
    pub max_field_mt: f64,
    /// Centre of its uniform sphere in the phantom frame, mm.
    pub center_mm: [f64; 3],
    /// Radius of that sphere, mm.
    pub radius_mm: f64,
}

impl Default for Electromagnet {
    /// The seed's MFG100: up to 20 mT, uniform in a 30 mm sphere centred on the phantom.
    fn default() -> Self {
        Self {
            max_field_mt: 20.0,
            center_mm: [0.0; 3],
            radius_mm: 15.0,
        }
    }
}

/// Field magnitudes within this fraction of the maximum count as within it (rounding).
const FIELD_TOLERANCE: f64 = 1e-9;

impl Electromagnet {
    /// Largest field magnitude, T.
    pub fn max_field(&self) -> f64 {
        mt_to_t(self.max_field_mt)
    }

    /// Centre of the uniform sphere, m.
    pub fn center(&self) -> Point3<f64> {
        Point3::from(self.center_mm.map(mm_to_m))
    }

    /// Radius of the uniform sphere, m.
    pub fn radius(&self) -> f64 {
        mm_to_m(self.radius_mm)
    }

    /// Whether `p` (m, phantom frame) is inside the uniform sphere (boundary included).
    ///
    /// ```
    /// use magplan::rig::Electromagnet;
    /// use nalgebra::Point3;
    /// let em = Electromagnet::default(); // 15 mm sphere at the origin
    /// assert!(em.contains(&Point3::new(0.0149, 0.0, 0.0)));
    /// assert!(!em.contains(&Point3::new(0.0, 0.0151, 0.0)));
    /// ```
    pub fn contains(&self, p: &Point3<f64>) -> bool {
        (p - self.center()).norm() <= self.radius()
    }

    /// Whether every point of a robot centerline (m, in z = 0) is inside the sphere: the
    /// electromagnet may only be on while the whole free part is.
    pub fn contains_all(&self, centerline: &[Point2<f64>]) -> bool {
        centerline
            .iter()
            .all(|p| self.contains(&Point3::new(p.x, p.y, 0.0)))
    }

    /// Whether it can make field `b` (T): |b| ≤ max (to 10⁻⁹ relative).
    pub fn allows_field(&self, b: &Vector3<f64>) -> bool {
        b.norm() <= self.max_field() * (1.0 + FIELD_TOLERANCE)
    }

    /// `b` (T) scaled down, keeping its direction, to the largest magnitude allowed.
    ///
    /// ```
    /// use magplan::rig::Electromagnet;
    /// use nalgebra::Vector3;
    /// let em = Electromagnet::default();
    /// let b = em.clamp_field(&Vector3::new(0.03, 0.04, 0.0)); // 50 mT asked
    /// assert!((b.norm() - 0.02).abs() < 1e-15 && (b.y / b.x - 4.0 / 3.0).abs() < 1e-12);
    /// ```
    pub fn clamp_field(&self, b: &Vector3<f64>) -> Vector3<f64> {
        let (norm, max) = (b.norm(), self.max_field());
        if norm > max { b * (max / norm) } else { *b }
    }

    /// `Ok` if it can make `b` (T), else an error naming `key` (the input that asked for
    /// it, e.g. `"steps[3].em_field_mT"`) with the magnitude and the limit.
    pub fn check_field(&self, b: &Vector3<f64>, key: &str) -> Result<(), RigError> {
        if self.allows_field(b) {
            return Ok(());
        }
        Err(RigError::Invalid {
            origin: "electromagnet".into(),
            key: key.into(),
            problem: format!(
                "field magnitude {} mT exceeds the electromagnet's max_field_mT {}",
                t_to_mt(b.norm()),
                self.max_field_mt
            ),
            fix: "lower the field or raise electromagnet.max_field_mT in the rig".into(),
        })
    }

    /// The field model of the electromagnet set to `b` (T), valid inside its sphere.
    pub fn field(&self, b: Vector3<f64>) -> UniformField {
        UniformField {
            b,
            center: self.center(),
            radius: self.radius(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::FieldSource;

    #[test]
    fn limits_and_sphere() {
        let em = Electromagnet {
            max_field_mt: 10.0,
            center_mm: [5.0, 0.0, 0.0],
            radius_mm: 10.0,
        };
        assert!(em.allows_field(&Vector3::new(0.0, 0.01, 0.0)));
        assert!(!em.allows_field(&Vector3::new(0.0, 0.0101, 0.0)));
        let err = em
            .check_field(&Vector3::new(0.0, 0.0, 0.012), "em_field_mT")
            .unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("em_field_mT") && msg.contains("12") && msg.contains("10"),
            "{msg}"
        );
        let small = Vector3::new(0.001, 0.0, 0.0);
        assert_eq!(em.clamp_field(&small), small);
        assert!(em.contains_all(&[Point2::new(-0.0049, 0.0), Point2::new(0.0149, 0.0)]));
        assert!(!em.contains_all(&[Point2::new(0.0, 0.0), Point2::new(-0.0051, 0.0)]));
        let f = em.field(small);
        assert!(f.is_valid_at(&Point3::new(0.014, 0.0, 0.0)));
        assert!(!f.is_valid_at(&Point3::new(-0.006, 0.0, 0.0)));
    }
}
