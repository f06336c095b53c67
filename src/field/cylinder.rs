//! The exact field of an axially magnetised cylinder (an ideal solenoid), after Derby &
//! Olbert, "Cylindrical magnets and ideal solenoids", Am. J. Phys. 78, 229 (2010).

use nalgebra::{IsometryMatrix3, Point3, Unit, Vector3};

use super::dual::{Dual2, Real};
use super::local::{LocalFieldSource, axial_frame};
use super::table::axisymmetric_sample;
use super::{FieldSample, cel::cylinder_cels};
use crate::units::MU_0;

/// Relative distance to the surface below which [`CylinderMagnet`] reports the field as
/// not valid (it jumps or is infinite on the surface).
const SURFACE_TOLERANCE: f64 = 1e-12;

/// Why a [`CylinderMagnet`] could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MagnetError {
    /// The centre has a NaN or infinite coordinate.
    #[error("magnet centre {0:?} m is not finite; give three finite coordinates")]
    Center([f64; 3]),
    /// The direction is zero or not finite.
    #[error(
        "magnet direction {0:?} is zero or not finite; give the magnetisation (south to north) as a non-zero vector"
    )]
    Direction([f64; 3]),
    /// The diameter is not a positive finite length.
    #[error("magnet diameter {0} m is not a positive finite length")]
    Diameter(f64),
    /// The length is not a positive finite length.
    #[error("magnet length {0} m is not a positive finite length")]
    Length(f64),
    /// The remanence is not positive and finite (reverse `direction` to flip the magnet).
    #[error(
        "magnet remanence {0} T is not positive and finite (to flip the magnet, reverse its direction)"
    )]
    Remanence(f64),
}

/// A uniformly, axially magnetised cylinder (for example the rig's N50 3.5 × 7 mm magnets).
///
/// The field is exact everywhere: outside, inside (B = µ0(H + M), including the
/// magnetisation), on the axis and near the rim. On the surface itself:
/// - side (ρ = a, |z| < b): B_z jumps by B_r; the mean of both sides is returned;
/// - end faces (|z| = b, ρ < a): B is continuous and returned; its gradient jumps;
/// - rim circle (ρ = a, |z| = b exactly): B_ρ is logarithmically infinite; the magnet
///   contributes zero field and gradient there (magpylib's convention).
///
/// [`FieldSource::is_valid_at`](super::FieldSource::is_valid_at) is false within 1e-12
/// of the size of the surface. The gradient is exact (forward-mode dual numbers through
/// the elliptic integrals).
///
/// Accuracy (tests/field_models.rs, against magpylib, the on-axis closed form and a
/// current-loop quadrature): B to about 1e-15 relative near the magnet; far away the two
/// end terms cancel and the error grows like 1e-16 (r/a)³ (1e-13 at 50 mm, 1e-12 at
/// 200 mm from the rig's magnets, 1e-11 on the axis at 100 mm). The gradient is good to
/// 4e-12 within 25 mm and 1e-9 at 100 mm, including on the cylinder ρ = a beyond the
/// ends. Cost: about 80 ns per point for B and 210 ns for B and its gradient on one core
/// (BENCHMARKS.md).
///
/// ```
/// use magplan::field::{CylinderMagnet, FieldSource};
/// use nalgebra::{Point3, Vector3};
/// let m = CylinderMagnet::new(Point3::origin(), Vector3::z(), 3.5e-3, 7e-3, 1.42).unwrap();
/// let b = m.field(&Point3::new(0.0, 0.0, 10e-3));
/// assert!(b.z > 0.0 && b.x.abs() < 1e-18);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct CylinderMagnet {
    center: Point3<f64>,
    direction: Unit<Vector3<f64>>,
    diameter: f64,
    length: f64,
    remanence: f64,
    frame: IsometryMatrix3<f64>,
}

impl CylinderMagnet {
    /// A magnet centred at `center` (m), magnetised along `direction` (south to north; any
    /// non-zero length), `diameter` and `length` in m, `remanence` B_r in T.
    pub fn new(
        center: Point3<f64>,
        direction: Vector3<f64>,
        diameter: f64,
        length: f64,
        remanence: f64,
    ) -> Result<Self, MagnetError> {
        if !center.coords.iter().all(|c| c.is_finite()) {
            return Err(MagnetError::Center(center.coords.into()));
        }
        let norm = direction.norm();
        if !(norm.is_finite() && norm > 0.0) {
            return Err(MagnetError::Direction(direction.into()));
        }
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !positive(diameter) {
            return Err(MagnetError::Diameter(diameter));
        }
        if !positive(length) {
            return Err(MagnetError::Length(length));
        }
        if !positive(remanence) {
            return Err(MagnetError::Remanence(remanence));
        }
        let direction = Unit::new_unchecked(direction / norm);
        Ok(Self {
            center,
            direction,
            diameter,
            length,
            remanence,
            frame: axial_frame(&center, &direction),
        })
    }

    /// Centre, m.
    pub fn center(&self) -> Point3<f64> {
        self.center
    }
    /// Magnetisation direction (south to north).
    pub fn direction(&self) -> Unit<Vector3<f64>> {
        self.direction
    }
    /// Diameter, m.
    pub fn diameter(&self) -> f64 {
        self.diameter
    }
    /// Length along the axis, m.
    pub fn length(&self) -> f64 {
        self.length
    }
    /// Remanence B_r = µ0 M, T.
    pub fn remanence(&self) -> f64 {
        self.remanence
    }
    /// Volume, m³.
    pub fn volume(&self) -> f64 {
        std::f64::consts::PI * 0.25 * self.diameter * self.diameter * self.length
    }
    /// Magnetic moment m = B_r V / µ0 along the direction, A·m².
    pub fn moment(&self) -> Vector3<f64> {
        self.direction.as_ref() * (self.remanence * self.volume() / MU_0)
    }

    /// Signed distance (m) from `p` (phantom frame) to the magnet's surface: positive
    /// outside, negative inside.
    pub fn surface_distance(&self, p: &Point3<f64>) -> f64 {
        let q = self.frame.inverse_transform_point(p);
        let d_rho = (q.x * q.x + q.y * q.y).sqrt() - 0.5 * self.diameter;
        let d_z = q.z.abs() - 0.5 * self.length;
        d_rho.max(0.0).hypot(d_z.max(0.0)) + d_rho.max(d_z).min(0.0)
    }

    /// `(B_ρ/ρ, B_z)` at local cylindrical coordinates (ρ, z), generic so that dual numbers
    /// seeded in (ρ, z) give their derivatives. `None` on the rim circle.
    ///
    /// Lengths are scaled by the radius a; with ζ± = (z ± b)/a, r = ρ/a, kc± the
    /// complementary moduli and γ = (1 − r)/(1 + r) (Derby & Olbert eq. 17-18):
    /// `B_ρ = B_r/π Σ± ±cel(kc±,1,1,−1)/√(ζ±² + (1+r)²)`,
    /// `B_z = B_r/π/(1+r) Σ± ±ζ± cel(kc±,γ²,1,γ)/√(ζ±² + (1+r)²)`.
    /// Since `cel(kc,1,1,−1) = (kc − 1)·Ĉ = −4r/(den (1+kc)) Ĉ`, `B_ρ/ρ` is evaluated
    /// without cancellation and without a special case on the axis.
    #[inline(always)]
    fn cylindrical<T: Real>(&self, rho: T, z: T) -> Option<(T, T)> {
        let a = 0.5 * self.diameter;
        let b = 0.5 * self.length;
        let inv_a = 1.0 / a;
        let r = rho * inv_a;
        let dpr = r + 1.0;
        // a − ρ and z ∓ b in metres first: exact near the surface (Sterbenz), so the rim's
        // logarithm keeps its digits down to a few ulps from the edge.
        let dmr = (T::cst(a) - rho) * inv_a;
        let gamma = dmr / dpr;
        let mut radial = T::cst(0.0);
        let mut axial = T::cst(0.0);
        for (end, sign) in [(-b, 1.0), (b, -1.0)] {
            let zs = (z + (-end)) * inv_a;
            let z2 = zs * zs;
            let num = z2 + dmr * dmr;
            if num.val() == 0.0 {
                return None;
            }
            let den = z2 + dpr * dpr;
            let sq = den.sqrt();
            let kc = (num / den).sqrt();
            let (c_radial, c_axial) = cylinder_cels(kc, gamma);
            radial = radial + c_radial / (den * sq * (kc + 1.0)) * (-4.0 * sign);
            axial = axial + zs * c_axial / sq * sign;
        }
        let scale = self.remanence / std::f64::consts::PI;
        Some((radial * (scale * inv_a), axial / dpr * scale))
    }

    /// `[g, ∂g/∂ρ, ∂g/∂z, B_z, ∂B_z/∂ρ, ∂B_z/∂z]` at local (ρ, z), `g = B_ρ/ρ` (smooth
    /// through the axis); `None` on the rim circle.
    #[inline]
    pub(crate) fn meridian(&self, rho: f64, z: f64) -> Option<[f64; 6]> {
        let (g, bz) = self.cylindrical(Dual2::var(rho, 0), Dual2::var(z, 1))?;
        Some([g.v, g.d[0], g.d[1], bz.v, bz.d[0], bz.d[1]])
    }
}

impl LocalFieldSource for CylinderMagnet {
    fn frame(&self) -> &IsometryMatrix3<f64> {
        &self.frame
    }

    #[inline]
    fn local_field(&self, p: &Point3<f64>) -> Vector3<f64> {
        let rho = (p.x * p.x + p.y * p.y).sqrt();
        match self.cylindrical(rho, p.z) {
            Some((g, bz)) => Vector3::new(g * p.x, g * p.y, bz),
            None => Vector3::zeros(),
        }
    }

    #[inline]
    fn local_field_and_gradient(&self, p: &Point3<f64>) -> FieldSample {
        let rho = (p.x * p.x + p.y * p.y).sqrt();
        match self.meridian(rho, p.z) {
            Some(m) => axisymmetric_sample(p, rho, m),
            None => FieldSample::zero(),
        }
    }

    fn local_is_valid_at(&self, p: &Point3<f64>) -> bool {
        let a = 0.5 * self.diameter;
        let b = 0.5 * self.length;
        let tol = SURFACE_TOLERANCE * a.max(b);
        let d_rho = (p.x * p.x + p.y * p.y).sqrt() - a;
        let d_z = p.z.abs() - b;
        let on_side = d_rho.abs() <= tol && d_z <= tol;
        let on_face = d_z.abs() <= tol && d_rho <= tol;
        !(on_side || on_face)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::FieldSource;

    fn rig_magnet() -> CylinderMagnet {
        CylinderMagnet::new(Point3::origin(), Vector3::z(), 3.5e-3, 7e-3, 1.42).unwrap()
    }

    /// Closed form on the axis: B_z = B_r/2 [(z+b)/√((z+b)²+a²) − (z−b)/√((z−b)²+a²)].
    /// Outside the ends both terms are close to ±1 and their difference is rewritten as
    /// a²(u₁² − u₂²)/(s₁ s₂ (u₁ s₂ + u₂ s₁)) to keep its digits.
    fn on_axis(br: f64, a: f64, b: f64, z: f64) -> f64 {
        let (u1, u2) = (z + b, z - b);
        let (s1, s2) = ((u1 * u1 + a * a).sqrt(), (u2 * u2 + a * a).sqrt());
        let diff = if u1 * u2 > 0.0 {
            a * a * (u1 + u2) * (u1 - u2) / (s1 * s2 * (u1 * s2 + u2 * s1))
        } else {
            u1 / s1 - u2 / s2
        };
        0.5 * br * diff
    }

    #[test]
    fn matches_the_closed_form_on_the_axis_inside_and_outside() {
        let m = rig_magnet();
        for z_mm in [-40.0, -3.6, -3.5, -1.0, 0.0, 0.7, 3.4, 3.5, 5.0, 100.0] {
            let z = z_mm * 1e-3;
            let b = m.field(&Point3::new(0.0, 0.0, z));
            let expect = on_axis(1.42, 1.75e-3, 3.5e-3, z);
            // Far away the two end terms cancel: the relative error grows like (z/a)³ ulp.
            let tol = 1e-14 + 1e-16 * (z / 1.75e-3).abs().powi(3);
            let err = (b.z - expect).abs() / expect.abs();
            assert!(
                err <= tol,
                "z {z_mm} mm: {} vs {expect}, relative error {err:e}",
                b.z
            );
            assert_eq!((b.x, b.y), (0.0, 0.0));
        }
    }

    #[test]
    fn gradient_is_right_on_the_cylinder_rho_a_beyond_the_ends() {
        // There γ = 0 exactly; the field is smooth across, so central differences of B
        // must match (the mean-of-both-sides branch once dropped ∂/∂ρ of the end terms).
        let m = rig_magnet();
        let a = 0.5 * m.diameter();
        for z in [4.0e-3, 7.1875e-3, -12e-3] {
            let p = Point3::new(a, 0.0, z);
            let g = m.local_field_and_gradient(&p).gradient;
            let h = 1e-8;
            let d = (m.local_field(&Point3::new(a + h, 0.0, z))
                - m.local_field(&Point3::new(a - h, 0.0, z)))
                / (2.0 * h);
            for i in 0..3 {
                assert!(
                    (g[(i, 0)] - d[i]).abs() <= 1e-6 * g.norm(),
                    "z {z}: row {i}: {} vs {}",
                    g[(i, 0)],
                    d[i]
                );
            }
        }
    }

    #[test]
    fn axis_limit_is_smooth() {
        let m = rig_magnet();
        let z = 5e-3;
        let on = m.field_and_gradient(&Point3::new(0.0, 0.0, z));
        let near = m.field_and_gradient(&Point3::new(1e-9, 0.0, z));
        // B_x and the off-diagonal terms are O(ρ); B_z and the diagonal are even in ρ.
        assert!((on.b.z - near.b.z).abs() < 1e-12 * on.b.z);
        for i in 0..3 {
            let (g0, g1) = (on.gradient[(i, i)], near.gradient[(i, i)]);
            assert!(
                (g0 - g1).abs() < 1e-10 * g0.abs(),
                "diagonal {i}: {g0} vs {g1}"
            );
        }
        assert!((near.b.x / 1e-9 - on.gradient[(0, 0)]).abs() < 1e-10 * on.gradient[(0, 0)].abs());
        // On the axis, ∂Bx/∂x = ∂By/∂y = −½ ∂Bz/∂z (div B = 0, axisymmetry).
        let g = on.gradient;
        assert!((g[(0, 0)] + 0.5 * g[(2, 2)]).abs() < 1e-12 * g[(2, 2)].abs());
        assert!((g[(0, 0)] - g[(1, 1)]).abs() < 1e-12 * g[(2, 2)].abs());
    }

    #[test]
    fn side_surface_returns_the_mean_of_the_jump() {
        let m = rig_magnet();
        let eps = 1e-13;
        let at = m.field(&Point3::new(1.75e-3, 0.0, 1e-3));
        let inside = m.field(&Point3::new(1.75e-3 - eps, 0.0, 1e-3));
        let outside = m.field(&Point3::new(1.75e-3 + eps, 0.0, 1e-3));
        assert!((inside.z - outside.z - 1.42).abs() < 1e-6, "jump = B_r");
        assert!((at.z - 0.5 * (inside.z + outside.z)).abs() < 1e-6);
        assert!(!m.is_valid_at(&Point3::new(1.75e-3, 0.0, 1e-3)));
        for p in [
            Point3::new(1.75e-3, 0.0, 1e-3),
            Point3::new(0.5e-3, 0.2e-3, 3.5e-3),
        ] {
            let s = m.field_and_gradient(&p);
            assert!(
                s.b.iter().chain(s.gradient.iter()).all(|v| v.is_finite()),
                "{p:?}"
            );
        }
        assert!(m.is_valid_at(&Point3::new(1.76e-3, 0.0, 1e-3)));
    }

    #[test]
    fn finite_near_and_on_the_rim() {
        let m = rig_magnet();
        let rim = Point3::new(1.75e-3, 0.0, 3.5e-3);
        assert_eq!(m.field_and_gradient(&rim), FieldSample::zero());
        assert!(!m.is_valid_at(&rim));
        let mut last = 0.0;
        // d = 1e-3 … 1e-15 m approach the rim along the bisector; from 1e-16 m on the
        // point rounds onto the rim itself.
        for k in 1..=20 {
            let d = 1e-3 * 10f64.powi(-k);
            let s = m.field_and_gradient(&Point3::new(1.75e-3 + d, 0.0, 3.5e-3 + d));
            assert!(s.b.iter().chain(s.gradient.iter()).all(|v| v.is_finite()));
            // B_ρ grows like ln(1/d): each decade adds B_r ln(10)/(2π) ≈ 0.52 T.
            if (3..=12).contains(&k) {
                let step = s.b.x - last;
                assert!((step - 1.42 * 10f64.ln() / (2.0 * std::f64::consts::PI)).abs() < 0.01);
            }
            last = s.b.x;
        }
    }

    #[test]
    fn surface_distance_is_signed() {
        let m = rig_magnet();
        assert!((m.surface_distance(&Point3::new(0.0, 0.0, 5e-3)) - 1.5e-3).abs() < 1e-15);
        assert!((m.surface_distance(&Point3::new(3.0e-3, 0.0, 0.0)) - 1.25e-3).abs() < 1e-15);
        assert!((m.surface_distance(&Point3::origin()) + 1.75e-3).abs() < 1e-15);
        let corner = m.surface_distance(&Point3::new(4.75e-3, 0.0, 7.5e-3));
        assert!((corner - 5e-3).abs() < 1e-15);
    }

    #[test]
    fn rejects_bad_parameters() {
        let c = Point3::origin();
        let bad =
            |d: Vector3<f64>, dia: f64, len: f64, br: f64| CylinderMagnet::new(c, d, dia, len, br);
        assert!(matches!(
            bad(Vector3::zeros(), 1.0, 1.0, 1.0),
            Err(MagnetError::Direction(_))
        ));
        assert!(matches!(
            bad(Vector3::new(f64::NAN, 0.0, 1.0), 1.0, 1.0, 1.0),
            Err(MagnetError::Direction(_))
        ));
        assert!(matches!(
            bad(Vector3::z(), 0.0, 1.0, 1.0),
            Err(MagnetError::Diameter(_))
        ));
        assert!(matches!(
            bad(Vector3::z(), 1.0, -1.0, 1.0),
            Err(MagnetError::Length(_))
        ));
        assert!(matches!(
            bad(Vector3::z(), 1.0, 1.0, f64::INFINITY),
            Err(MagnetError::Remanence(_))
        ));
        assert!(matches!(
            CylinderMagnet::new(Point3::new(f64::NAN, 0.0, 0.0), Vector3::z(), 1.0, 1.0, 1.0),
            Err(MagnetError::Center(_))
        ));
    }
}
