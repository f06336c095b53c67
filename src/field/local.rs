//! Sources written in their own frame, parry style: an implementor gives its pose and its
//! field in local coordinates (origin at its centre, z along its axis) and gets the
//! phantom-frame [`FieldSource`] for free.

use nalgebra::{IsometryMatrix3, Matrix3, Point3, Rotation3, Translation3, Unit, Vector3};

use super::{FieldSample, FieldSource};

/// A field source described in its local frame.
///
/// The world-frame methods of [`FieldSource`] follow by default: the point is taken into
/// the local frame, B is rotated back out, and the Jacobian transforms as `R·G·Rᵀ`.
pub trait LocalFieldSource: Send + Sync + std::fmt::Debug {
    /// Pose of the local frame in the phantom frame (`p_world = frame · p_local`).
    fn frame(&self) -> &IsometryMatrix3<f64>;

    /// Flux density B (T) at the local point `p` (m), in local coordinates.
    fn local_field(&self, p: &Point3<f64>) -> Vector3<f64>;

    /// Flux density and Jacobian at the local point `p`, in local coordinates.
    fn local_field_and_gradient(&self, p: &Point3<f64>) -> FieldSample;

    /// Whether the model is valid at the local point `p`.
    fn local_is_valid_at(&self, _p: &Point3<f64>) -> bool {
        true
    }
}

impl<S: LocalFieldSource> FieldSource for S {
    #[inline]
    fn field(&self, p: &Point3<f64>) -> Vector3<f64> {
        let frame = self.frame();
        frame.rotation * self.local_field(&frame.inverse_transform_point(p))
    }

    #[inline]
    fn field_and_gradient(&self, p: &Point3<f64>) -> FieldSample {
        let frame = self.frame();
        let local = self.local_field_and_gradient(&frame.inverse_transform_point(p));
        let r = frame.rotation.matrix();
        FieldSample {
            b: r * local.b,
            gradient: r * local.gradient * r.transpose(),
        }
    }

    #[inline]
    fn is_valid_at(&self, p: &Point3<f64>) -> bool {
        self.local_is_valid_at(&self.frame().inverse_transform_point(p))
    }
}

/// The frame of an axisymmetric source: origin at `center`, local z along `axis`. The
/// rotation about the axis is arbitrary (the field does not depend on it); the basis is
/// the branch-free one of Duff et al. (2017), well conditioned for every axis.
pub fn axial_frame(center: &Point3<f64>, axis: &Unit<Vector3<f64>>) -> IsometryMatrix3<f64> {
    let n = axis.as_ref();
    let sign = 1.0f64.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    let x = Vector3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
    let y = Vector3::new(b, sign + n.y * n.y * a, -n.y);
    let rotation = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, *n]));
    IsometryMatrix3::from_parts(Translation3::from(center.coords), rotation)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axial_frame_is_a_proper_rotation_taking_z_to_the_axis() {
        for v in [
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::new(0.0, 0.0, -1.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.3, -0.8, -1e-12),
            Vector3::new(-2.0, 5.0, 0.7),
        ] {
            let axis = Unit::new_normalize(v);
            let f = axial_frame(&Point3::new(1.0, 2.0, 3.0), &axis);
            let r = f.rotation.matrix();
            assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-15);
            assert!((r.determinant() - 1.0).abs() < 1e-15);
            assert!((f.rotation * Vector3::z() - axis.into_inner()).norm() < 1e-15);
            assert!((f * Point3::origin() - Point3::new(1.0, 2.0, 3.0)).norm() == 0.0);
        }
    }
}
