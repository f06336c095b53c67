//! The point-dipole approximation of a magnet (seed 002): m = B_r V / µ0.

use nalgebra::{IsometryMatrix3, Matrix3, Point3, Unit, Vector3};

use super::local::{LocalFieldSource, axial_frame};
use super::{CylinderMagnet, FieldSample};
use crate::units::MU_0;

/// Why a [`Dipole`] could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DipoleError {
    /// The centre or the moment has a NaN or infinite component.
    #[error("dipole centre {center:?} m or moment {moment:?} A·m² is not finite")]
    NotFinite {
        /// The centre given, m.
        center: [f64; 3],
        /// The moment given, A·m².
        moment: [f64; 3],
    },
}

/// A point dipole of moment `m` (A·m²) at `center`:
/// `B = µ0/(4π) (3 (m·r̂) r̂ − m)/|r|³`, with its exact gradient.
///
/// At the centre itself the field is singular; zero is returned there and
/// [`FieldSource::is_valid_at`](super::FieldSource::is_valid_at) is false.
///
/// ```
/// use magplan::field::{CylinderMagnet, Dipole, FieldSource};
/// use nalgebra::{Point3, Vector3};
/// let magnet = CylinderMagnet::new(Point3::origin(), Vector3::x(), 3.5e-3, 7e-3, 1.42).unwrap();
/// let dipole = Dipole::from(&magnet);
/// let (p, far) = (Point3::new(0.2, 0.0, 0.0), 1e-3);
/// assert!((dipole.field(&p) - magnet.field(&p)).norm() < far * magnet.field(&p).norm());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Dipole {
    moment: Vector3<f64>,
    /// µ0 |m| / (4π), T·m³.
    strength: f64,
    frame: IsometryMatrix3<f64>,
}

impl Dipole {
    /// A dipole of moment `moment` (A·m²) at `center` (m). A zero moment is allowed (no
    /// field).
    pub fn new(center: Point3<f64>, moment: Vector3<f64>) -> Result<Self, DipoleError> {
        let norm = moment.norm();
        if !(norm.is_finite() && center.coords.iter().all(|c| c.is_finite())) {
            return Err(DipoleError::NotFinite {
                center: center.coords.into(),
                moment: moment.into(),
            });
        }
        let axis = if norm > 0.0 {
            Unit::new_unchecked(moment / norm)
        } else {
            Vector3::z_axis()
        };
        Ok(Self {
            moment,
            strength: MU_0 * norm / (4.0 * std::f64::consts::PI),
            frame: axial_frame(&center, &axis),
        })
    }

    /// Centre, m.
    pub fn center(&self) -> Point3<f64> {
        self.frame.translation.vector.into()
    }

    /// Moment, A·m².
    pub fn moment(&self) -> Vector3<f64> {
        self.moment
    }
}

impl From<&CylinderMagnet> for Dipole {
    /// The dipole of the same moment `B_r V/µ0` at the magnet's centre.
    fn from(magnet: &CylinderMagnet) -> Self {
        Dipole::new(magnet.center(), magnet.moment())
            .expect("a valid magnet has a finite centre and moment")
    }
}

impl LocalFieldSource for Dipole {
    fn frame(&self) -> &IsometryMatrix3<f64> {
        &self.frame
    }

    #[inline]
    fn local_field(&self, p: &Point3<f64>) -> Vector3<f64> {
        let r2 = p.coords.norm_squared();
        if r2 == 0.0 {
            return Vector3::zeros();
        }
        let k = self.strength / (r2 * r2 * r2.sqrt());
        Vector3::new(3.0 * p.z * p.x, 3.0 * p.z * p.y, 3.0 * p.z * p.z - r2) * k
    }

    #[inline]
    fn local_field_and_gradient(&self, p: &Point3<f64>) -> FieldSample {
        let r2 = p.coords.norm_squared();
        if r2 == 0.0 {
            return FieldSample::zero();
        }
        let k = self.strength / (r2 * r2 * r2.sqrt());
        let r = p.coords;
        // ∂B_i/∂x_j = 3k [m̂_j r_i + m̂_i r_j + (m̂·r) δ_ij − 5 (m̂·r) r_i r_j / r²], m̂ = ẑ.
        let mut gradient = (r * r.transpose()) * (-5.0 * r.z / r2);
        gradient += Matrix3::identity() * r.z;
        for i in 0..3 {
            gradient[(i, 2)] += r[i];
            gradient[(2, i)] += r[i];
        }
        FieldSample {
            b: Vector3::new(3.0 * r.z * r.x, 3.0 * r.z * r.y, 3.0 * r.z * r.z - r2) * k,
            gradient: gradient * (3.0 * k),
        }
    }

    fn local_is_valid_at(&self, p: &Point3<f64>) -> bool {
        p.coords.norm_squared() > 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::FieldSource;

    #[test]
    fn textbook_values_on_and_across_the_axis() {
        // m = 1 A·m² along x; on the axis at r: B = µ0 m/(2π r³); across it: −µ0 m/(4π r³).
        let d = Dipole::new(Point3::new(1.0, 1.0, 1.0), Vector3::new(1.0, 0.0, 0.0)).unwrap();
        let r: f64 = 0.1;
        let k = MU_0 / (4.0 * std::f64::consts::PI * r.powi(3));
        let on = d.field(&Point3::new(1.0 + r, 1.0, 1.0));
        let across = d.field(&Point3::new(1.0, 1.0, 1.0 - r));
        assert!((on - Vector3::new(2.0 * k, 0.0, 0.0)).norm() < 1e-13 * k);
        assert!((across - Vector3::new(-k, 0.0, 0.0)).norm() < 1e-13 * k);
    }

    #[test]
    fn gradient_is_symmetric_and_traceless() {
        let d = Dipole::new(Point3::origin(), Vector3::new(0.3, -1.0, 2.0)).unwrap();
        let g = d
            .field_and_gradient(&Point3::new(0.02, 0.01, -0.03))
            .gradient;
        assert!((g - g.transpose()).norm() < 1e-12 * g.norm());
        assert!(g.trace().abs() < 1e-12 * g.norm());
    }

    #[test]
    fn centre_is_singular_but_finite() {
        let d = Dipole::new(Point3::origin(), Vector3::z()).unwrap();
        assert_eq!(d.field_and_gradient(&Point3::origin()), FieldSample::zero());
        assert!(!d.is_valid_at(&Point3::origin()));
        assert!(Dipole::new(Point3::origin(), Vector3::new(f64::NAN, 0.0, 0.0)).is_err());
    }
}
