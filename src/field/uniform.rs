//! The electromagnet: a uniform field, valid inside a sphere.

use nalgebra::{Matrix3, Point3, Vector3};

use super::{FieldSample, FieldSource};

/// A uniform field `b` (T), as the electromagnetic generator makes inside a sphere of
/// `radius` (m) about `center`. Outside the sphere the model is not valid
/// ([`FieldSource::is_valid_at`] says so); the value returned there is still `b`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UniformField {
    /// Flux density in tesla.
    pub b: Vector3<f64>,
    /// Centre of the sphere where the field is uniform, m.
    pub center: Point3<f64>,
    /// Radius of that sphere, m; `f64::INFINITY` for a field valid everywhere.
    pub radius: f64,
}

impl UniformField {
    /// A uniform field valid everywhere (for analysis and tests).
    pub fn everywhere(b: Vector3<f64>) -> Self {
        Self {
            b,
            center: Point3::origin(),
            radius: f64::INFINITY,
        }
    }
}

impl FieldSource for UniformField {
    fn field(&self, _p: &Point3<f64>) -> Vector3<f64> {
        self.b
    }

    fn field_and_gradient(&self, _p: &Point3<f64>) -> FieldSample {
        FieldSample {
            b: self.b,
            gradient: Matrix3::zeros(),
        }
    }

    fn is_valid_at(&self, p: &Point3<f64>) -> bool {
        (p - self.center).norm() <= self.radius
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn valid_only_inside_its_sphere() {
        let em = UniformField {
            b: Vector3::new(0.01, 0.0, 0.0),
            center: Point3::origin(),
            radius: 0.015,
        };
        assert!(em.is_valid_at(&Point3::new(0.0149, 0.0, 0.0)));
        assert!(!em.is_valid_at(&Point3::new(0.0, 0.0151, 0.0)));
        assert_eq!(em.field(&Point3::new(1.0, 2.0, 3.0)), em.b);
    }
}
