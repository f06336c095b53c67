//! A robot arm holding a cylindrical permanent magnet, and its base frame.

use nalgebra::{Point3, Rotation3, Unit, Vector3};
use serde::{Deserialize, Serialize};

use crate::units::mm_to_m;

use super::cylinder::Cylinder;
use super::orientations::{Orientations, normalize_angle};

/// An axially magnetised cylindrical permanent magnet, as `rig.json` describes it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Magnet {
    /// Diameter, mm.
    pub diameter_mm: f64,
    /// Length along the magnetisation, mm.
    pub length_mm: f64,
    /// Remanence B_r, T.
    #[serde(rename = "remanence_T")]
    pub remanence_t: f64,
}

impl Default for Magnet {
    /// The seed's N50 magnet: 3.5 mm × 7 mm, B_r = 1.42 T.
    fn default() -> Self {
        Self {
            diameter_mm: 3.5,
            length_mm: 7.0,
            remanence_t: 1.42,
        }
    }
}

impl Magnet {
    /// Diameter, m.
    pub fn diameter(&self) -> f64 {
        mm_to_m(self.diameter_mm)
    }

    /// Length, m.
    pub fn length(&self) -> f64 {
        mm_to_m(self.length_mm)
    }

    /// Remanence, T.
    pub fn remanence(&self) -> f64 {
        self.remanence_t
    }

    /// The magnet's body placed at `center` (m) with magnetisation along `direction`.
    pub fn body(&self, center: Point3<f64>, direction: Unit<Vector3<f64>>) -> Cylinder {
        Cylinder {
            center,
            axis: direction,
            radius: 0.5 * self.diameter(),
            half_length: 0.5 * self.length(),
        }
    }
}

/// A robot arm: its base pose in the phantom frame, reach, magnet and the orientations
/// it can hold the magnet at, as `rig.json` describes it (mm and degrees; SI through the
/// methods).
///
/// The arm's frame has its origin at the base, x rotated by the base yaw from the
/// phantom's x and z up: a phantom point p is R(−yaw)·(p − base) in it.
///
/// ```
/// use magplan::rig::Rig;
/// use nalgebra::Point3;
/// let rig = Rig::default();
/// let arm1 = rig.arm("arm1").unwrap(); // base (−150, −150, 0) mm, yaw 45°
/// let q = arm1.to_arm_frame(&Point3::new(-0.05, -0.05, 0.0));
/// assert!((q.x - 0.1 * 2f64.sqrt()).abs() < 1e-12 && q.y.abs() < 1e-12);
/// assert!(arm1.reaches(&Point3::new(-0.05, -0.05, 0.0))); // 141 mm, in [120, 320]
/// // A magnet pointing along +y (90° in the phantom) is at 45° in arm1's frame.
/// let r = arm1.angle_in_arm_frame(90f64.to_radians());
/// assert!((r.to_degrees() - 45.0).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Arm {
    /// Unique name; plan.csv's columns are prefixed with it.
    pub name: String,
    /// Base position in the phantom frame, mm.
    pub base_mm: [f64; 3],
    /// Rotation of the arm frame's x from the phantom's x about z, degrees.
    pub base_yaw_deg: f64,
    /// Smallest and largest distance of the magnet's centre from the base, mm.
    pub reach_mm: [f64; 2],
    /// The magnet it holds.
    pub magnet: Magnet,
    /// Directions it can point the magnet at, in the phantom frame.
    pub orientations_deg: Orientations,
}

impl Arm {
    /// Base position, m.
    pub fn base(&self) -> Point3<f64> {
        Point3::from(self.base_mm.map(mm_to_m))
    }

    /// Base yaw, rad.
    pub fn yaw(&self) -> f64 {
        self.base_yaw_deg.to_radians()
    }

    /// Smallest and largest reach, m.
    pub fn reach(&self) -> (f64, f64) {
        (mm_to_m(self.reach_mm[0]), mm_to_m(self.reach_mm[1]))
    }

    /// A phantom-frame point (m) in the arm's frame (m): R(−yaw)·(p − base).
    pub fn to_arm_frame(&self, p: &Point3<f64>) -> Point3<f64> {
        Point3::from(self.rotation().inverse() * (p - self.base()))
    }

    /// An arm-frame point (m) in the phantom frame (m): base + R(yaw)·q.
    pub fn from_arm_frame(&self, q: &Point3<f64>) -> Point3<f64> {
        self.base() + self.rotation() * q.coords
    }

    /// An in-plane direction angle of the phantom frame in the arm's frame (plan.csv's
    /// `r_deg`): phantom angle − yaw, in (−π, π].
    pub fn angle_in_arm_frame(&self, phantom_angle_rad: f64) -> f64 {
        normalize_angle(phantom_angle_rad - self.yaw())
    }

    /// An in-plane direction angle of the arm frame in the phantom frame, in (−π, π].
    pub fn angle_in_phantom_frame(&self, arm_angle_rad: f64) -> f64 {
        normalize_angle(arm_angle_rad + self.yaw())
    }

    /// Distance of a phantom-frame point from the base, m.
    pub fn distance_from_base(&self, p: &Point3<f64>) -> f64 {
        (p - self.base()).norm()
    }

    /// How far inside its reach the arm holds a magnet centred at `p`, m: the smaller of
    /// (distance − min) and (max − distance); negative when out of reach.
    pub fn reach_margin(&self, p: &Point3<f64>) -> f64 {
        let (min, max) = self.reach();
        let d = self.distance_from_base(p);
        (d - min).min(max - d)
    }

    /// Whether the arm can place the magnet's centre at `p` (m, phantom frame).
    pub fn reaches(&self, p: &Point3<f64>) -> bool {
        self.reach_margin(p) >= 0.0
    }

    /// Whether the arm can point the magnet at `phantom_angle_rad`.
    pub fn allows_orientation(&self, phantom_angle_rad: f64) -> bool {
        self.orientations_deg.allows_rad(phantom_angle_rad)
    }

    /// The allowed direction nearest to `phantom_angle_rad`, rad in (−π, π].
    pub fn nearest_orientation(&self, phantom_angle_rad: f64) -> f64 {
        self.orientations_deg.nearest_rad(phantom_angle_rad)
    }

    fn rotation(&self) -> Rotation3<f64> {
        Rotation3::from_axis_angle(&Vector3::z_axis(), self.yaw())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn arm(base_mm: [f64; 3], yaw_deg: f64) -> Arm {
        Arm {
            name: "a".into(),
            base_mm,
            base_yaw_deg: yaw_deg,
            reach_mm: [10.0, 100.0],
            magnet: Magnet::default(),
            orientations_deg: Orientations::Continuous,
        }
    }

    #[test]
    fn frame_matches_hand_rotation() {
        // Yaw 90°: the arm's x is the phantom's y, its y the phantom's −x.
        let a = arm([10.0, 20.0, 5.0], 90.0);
        let q = a.to_arm_frame(&Point3::new(0.010, 0.050, 0.005));
        assert!((q.x - 0.030).abs() < 1e-15 && q.y.abs() < 1e-15);
        let q = a.to_arm_frame(&Point3::new(0.0, 0.020, 0.007));
        assert!((q.y - 0.010).abs() < 1e-15 && q.x.abs() < 1e-15 && (q.z - 0.002).abs() < 1e-15);
        assert!((a.angle_in_arm_frame(0.0).to_degrees() + 90.0).abs() < 1e-12);
        assert!(
            (a.angle_in_arm_frame(-std::f64::consts::FRAC_PI_2)
                .to_degrees()
                - 180.0)
                .abs()
                < 1e-12
        );
    }

    #[test]
    fn reach_limits_are_inclusive_distances() {
        let a = arm([0.0, 0.0, 0.0], 30.0);
        assert!(a.reaches(&Point3::new(0.0, 0.010, 0.0)));
        assert!(a.reaches(&Point3::new(0.06, 0.08, 0.0)));
        assert!(!a.reaches(&Point3::new(0.0, 0.0099, 0.0)));
        assert!(!a.reaches(&Point3::new(0.0, 0.0, 0.1001)));
        assert!((a.reach_margin(&Point3::new(0.05, 0.0, 0.0)) - 0.04).abs() < 1e-15);
    }

    proptest! {
        #[test]
        fn arm_frame_round_trips_and_keeps_distances(
            base in (-200.0..200.0f64, -200.0..200.0f64, -10.0..10.0f64),
            yaw in -360.0..360.0f64,
            p in (-0.2..0.2f64, -0.2..0.2f64, -0.02..0.02f64),
            angle in -10.0..10.0f64,
        ) {
            let a = arm([base.0, base.1, base.2], yaw);
            let p = Point3::new(p.0, p.1, p.2);
            let q = a.to_arm_frame(&p);
            prop_assert!((a.from_arm_frame(&q) - p).norm() < 1e-15);
            prop_assert!((q.coords.norm() - a.distance_from_base(&p)).abs() < 1e-15);
            // A direction's angle in the arm frame is the angle of its rotated vector.
            let d = Vector3::new(angle.cos(), angle.sin(), 0.0);
            let rotated = a.to_arm_frame(&(a.base() + d));
            let r = a.angle_in_arm_frame(angle);
            prop_assert!((rotated.y.atan2(rotated.x) - r).abs() < 1e-9
                || (r - std::f64::consts::PI).abs() < 1e-9);
            prop_assert!((normalize_angle(a.angle_in_phantom_frame(r) - angle)).abs() < 1e-9);
        }
    }
}
