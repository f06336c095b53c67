//! The trait every field source implements, and the torque and force it exerts.

use nalgebra::{Matrix3, Point3, Vector3};

/// Field and gradient at one point.
///
/// `gradient[(i, j)] = ∂B_i/∂x_j` in T/m; `b` in T.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldSample {
    /// Flux density B in tesla.
    pub b: Vector3<f64>,
    /// Jacobian of B, `gradient[(i, j)] = ∂B_i/∂x_j`, in T/m.
    pub gradient: Matrix3<f64>,
}

impl FieldSample {
    /// A zero field with zero gradient, the identity of superposition.
    pub fn zero() -> Self {
        Self {
            b: Vector3::zeros(),
            gradient: Matrix3::zeros(),
        }
    }
}

impl std::ops::Add for FieldSample {
    type Output = Self;
    fn add(self, rhs: Self) -> Self {
        Self {
            b: self.b + rhs.b,
            gradient: self.gradient + rhs.gradient,
        }
    }
}

impl std::ops::AddAssign for FieldSample {
    fn add_assign(&mut self, rhs: Self) {
        self.b += rhs.b;
        self.gradient += rhs.gradient;
    }
}

/// A source of magnetic flux density, evaluated in the phantom frame (SI units).
pub trait FieldSource: Send + Sync + std::fmt::Debug {
    /// Flux density B (T) at `p` (m).
    fn field(&self, p: &Point3<f64>) -> Vector3<f64> {
        self.field_and_gradient(p).b
    }

    /// Flux density and its exact Jacobian at `p` (m).
    fn field_and_gradient(&self, p: &Point3<f64>) -> FieldSample;

    /// Whether the source's model is valid at `p` (for example inside the electromagnet's
    /// uniform sphere). Sources valid everywhere keep the default.
    fn is_valid_at(&self, _p: &Point3<f64>) -> bool {
        true
    }
}

/// Magnetic torque τ = m × B (N·m) on a moment `m` (A·m²) in a field `b` (T).
#[inline]
pub fn torque(m: &Vector3<f64>, b: &Vector3<f64>) -> Vector3<f64> {
    m.cross(b)
}

/// Magnetic force F = (m·∇)B (N) on a moment `m` (A·m²) where the field Jacobian is
/// `gradient[(i, j)] = ∂B_i/∂x_j`: F_i = Σ_j m_j ∂B_i/∂x_j.
///
/// In a current-free region ∇×B = 0, so this equals ∇(m·B).
#[inline]
pub fn force(m: &Vector3<f64>, gradient: &Matrix3<f64>) -> Vector3<f64> {
    gradient * m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn torque_is_perpendicular_and_follows_the_right_hand_rule() {
        let m = Vector3::new(1.0, 0.0, 0.0);
        let b = Vector3::new(0.0, 2.0, 0.0);
        assert_eq!(torque(&m, &b), Vector3::new(0.0, 0.0, 2.0));
    }

    #[test]
    fn force_contracts_the_moment_with_the_columns() {
        // B = (0, 0, g x) has ∂Bz/∂x = g; a moment along x feels F_z = m_x g.
        let mut grad = Matrix3::zeros();
        grad[(2, 0)] = 3.0;
        let f = force(&Vector3::new(2.0, 0.0, 0.0), &grad);
        assert_eq!(f, Vector3::new(0.0, 0.0, 6.0));
    }
}
