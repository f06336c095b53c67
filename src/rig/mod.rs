//! The rig: robot arms holding permanent magnets, and the electromagnet (`rig.json`,
//! SPEC §3).
//!
//! The file's units (mm, mT, degrees) are kept in the serde model; the methods answer in
//! SI. An arm's frame has its origin at `base_mm`, x turned by `base_yaw_deg` from the
//! phantom's x, z up: a phantom-frame point p is R(−yaw)·(p − base) in the arm frame.
//! Listed orientations are in-plane magnet directions in the arm's own frame (the same
//! frame as `plan.csv`'s `r_deg`).

use std::path::Path;

use nalgebra::{Point2, Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::units::{mm_to_m, mt_to_t};

/// The size and strength of an arm's magnet (an axially magnetised cylinder).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MagnetSize {
    /// Diameter, mm.
    pub diameter_mm: f64,
    /// Length along the magnetisation, mm.
    pub length_mm: f64,
    /// Remanence B_r, T.
    #[serde(rename = "remanence_T")]
    pub remanence_t: f64,
}

/// The magnet orientations an arm can hold.
#[derive(Debug, Clone, PartialEq)]
pub enum Orientations {
    /// Any in-plane angle.
    Continuous,
    /// Only these in-plane angles (degrees, arm frame).
    Listed(Vec<f64>),
}

impl Serialize for Orientations {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Orientations::Continuous => s.serialize_str("continuous"),
            Orientations::Listed(v) => v.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for Orientations {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Word(String),
            List(Vec<f64>),
        }
        match Raw::deserialize(d).map_err(|_| {
            serde::de::Error::custom(
                "orientations_deg must be a list of angles in degrees or \"continuous\"",
            )
        })? {
            Raw::Word(w) if w == "continuous" => Ok(Orientations::Continuous),
            Raw::Word(w) => Err(serde::de::Error::custom(format!(
                "orientations_deg is {w:?}; use a list of angles in degrees or \"continuous\""
            ))),
            Raw::List(v) => Ok(Orientations::Listed(v)),
        }
    }
}

/// One arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Arm {
    /// Name (the `plan.csv` column prefix).
    pub name: String,
    /// Base position in the phantom frame, mm.
    pub base_mm: [f64; 3],
    /// Base yaw from the phantom's x, degrees.
    pub base_yaw_deg: f64,
    /// Smallest and largest distance from the base to the magnet centre, mm.
    pub reach_mm: [f64; 2],
    /// The magnet it holds.
    pub magnet: MagnetSize,
    /// Allowed magnet orientations.
    pub orientations_deg: Orientations,
}

/// The electromagnet: a uniform field up to `max_field_mT` inside a sphere.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Electromagnet {
    /// Largest field magnitude, mT.
    #[serde(rename = "max_field_mT")]
    pub max_field_mt: f64,
    /// Centre of the uniform sphere, phantom frame, mm.
    pub center_mm: [f64; 3],
    /// Radius of the uniform sphere, mm.
    pub radius_mm: f64,
}

impl Electromagnet {
    /// Largest field, T.
    pub fn max_field_t(&self) -> f64 {
        mt_to_t(self.max_field_mt)
    }

    /// Centre, m.
    pub fn center(&self) -> Point3<f64> {
        Point3::from(self.center_mm.map(mm_to_m))
    }

    /// Radius, m.
    pub fn radius(&self) -> f64 {
        mm_to_m(self.radius_mm)
    }

    /// Whether a point (m) lies inside the uniform sphere.
    pub fn contains(&self, p: &Point3<f64>) -> bool {
        (p - self.center()).norm() <= self.radius()
    }
}

/// The whole rig.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rig {
    /// The arms (at most two are used by the strategies).
    pub arms: Vec<Arm>,
    /// Height of the magnets' centres above the robot plane, mm.
    #[serde(default)]
    pub magnet_height_mm: f64,
    /// Smallest allowed distance from a magnet's surface to any robot point, mm.
    #[serde(default = "default_gap")]
    pub min_magnet_gap_mm: f64,
    /// The electromagnet.
    pub electromagnet: Electromagnet,
}

fn default_gap() -> f64 {
    3.0
}

impl Default for Rig {
    /// The seed's rig (SPEC §3).
    fn default() -> Self {
        let magnet = MagnetSize {
            diameter_mm: 3.5,
            length_mm: 7.0,
            remanence_t: 1.42,
        };
        Rig {
            arms: vec![
                Arm {
                    name: "arm1".into(),
                    base_mm: [-150.0, -150.0, 0.0],
                    base_yaw_deg: 45.0,
                    reach_mm: [120.0, 320.0],
                    magnet,
                    orientations_deg: Orientations::Listed(vec![0.0, 90.0, 180.0, 270.0]),
                },
                Arm {
                    name: "arm2".into(),
                    base_mm: [150.0, -150.0, 0.0],
                    base_yaw_deg: 135.0,
                    reach_mm: [120.0, 320.0],
                    magnet,
                    orientations_deg: Orientations::Continuous,
                },
            ],
            magnet_height_mm: 0.0,
            min_magnet_gap_mm: 3.0,
            electromagnet: Electromagnet {
                max_field_mt: 20.0,
                center_mm: [0.0, 0.0, 0.0],
                radius_mm: 15.0,
            },
        }
    }
}

/// A `rig.json` that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    /// The file cannot be read.
    #[error("cannot read rig file {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Cause.
        #[source]
        source: std::io::Error,
    },
    /// Not valid JSON for a rig.
    #[error("{origin}: not a valid rig.json: {message}")]
    Parse {
        /// The file.
        origin: String,
        /// serde's message (with line and column).
        message: String,
    },
    /// A value is out of range.
    #[error("{origin}: {field} is {value}; {fix}")]
    Value {
        /// The file.
        origin: String,
        /// The key, e.g. `arms[1].reach_mm`.
        field: String,
        /// The offending value.
        value: String,
        /// What would be right.
        fix: &'static str,
    },
}

impl Rig {
    /// Parses and validates `rig.json` text; `origin` names it in errors.
    pub fn from_json_str(text: &str, origin: &str) -> Result<Rig, RigError> {
        let rig: Rig = serde_json::from_str(text).map_err(|e| RigError::Parse {
            origin: origin.into(),
            message: e.to_string(),
        })?;
        rig.validate(origin)?;
        Ok(rig)
    }

    /// Reads and validates a `rig.json`.
    pub fn read(path: &Path) -> Result<Rig, RigError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| RigError::Io {
            path: origin.clone(),
            source,
        })?;
        Self::from_json_str(&text, &origin)
    }

    /// Checks every value is finite and sensible.
    pub fn validate(&self, origin: &str) -> Result<(), RigError> {
        let bad = |field: String, value: String, fix| RigError::Value {
            origin: origin.into(),
            field,
            value,
            fix,
        };
        let mut names = std::collections::HashSet::new();
        for (i, a) in self.arms.iter().enumerate() {
            let f = |k: &str| format!("arms[{i}].{k}");
            if a.name.is_empty() || !names.insert(a.name.clone()) {
                return Err(bad(
                    f("name"),
                    format!("{:?}", a.name),
                    "give every arm its own non-empty name",
                ));
            }
            if a.base_mm.iter().any(|x| !x.is_finite()) || !a.base_yaw_deg.is_finite() {
                return Err(bad(
                    f("base_mm"),
                    format!("{:?}", a.base_mm),
                    "use finite numbers (mm, degrees)",
                ));
            }
            let [lo, hi] = a.reach_mm;
            if !(lo.is_finite() && hi.is_finite() && lo >= 0.0 && hi > lo) {
                return Err(bad(
                    f("reach_mm"),
                    format!("{:?}", a.reach_mm),
                    "use [min, max] with 0 <= min < max (mm)",
                ));
            }
            let m = a.magnet;
            for (k, v) in [
                ("diameter_mm", m.diameter_mm),
                ("length_mm", m.length_mm),
                ("remanence_T", m.remanence_t),
            ] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(bad(
                        f(&format!("magnet.{k}")),
                        v.to_string(),
                        "use a positive number",
                    ));
                }
            }
            if let Orientations::Listed(v) = &a.orientations_deg {
                if v.is_empty() || v.iter().any(|x| !x.is_finite()) {
                    return Err(bad(
                        f("orientations_deg"),
                        format!("{v:?}"),
                        "list at least one finite angle, or write \"continuous\"",
                    ));
                }
            }
        }
        if !self.magnet_height_mm.is_finite() {
            return Err(bad(
                "magnet_height_mm".into(),
                self.magnet_height_mm.to_string(),
                "use a finite height in mm",
            ));
        }
        if !(self.min_magnet_gap_mm.is_finite() && self.min_magnet_gap_mm >= 0.0) {
            return Err(bad(
                "min_magnet_gap_mm".into(),
                self.min_magnet_gap_mm.to_string(),
                "use a gap >= 0 mm",
            ));
        }
        let e = self.electromagnet;
        if !(e.max_field_mt.is_finite() && e.max_field_mt >= 0.0) {
            return Err(bad(
                "electromagnet.max_field_mT".into(),
                e.max_field_mt.to_string(),
                "use a field >= 0 mT",
            ));
        }
        if !(e.radius_mm.is_finite() && e.radius_mm > 0.0)
            || e.center_mm.iter().any(|x| !x.is_finite())
        {
            return Err(bad(
                "electromagnet.radius_mm".into(),
                e.radius_mm.to_string(),
                "use a positive radius and a finite centre (mm)",
            ));
        }
        Ok(())
    }

    /// The rig as `rig.json` text.
    pub fn to_json_string(&self) -> String {
        serde_json::to_string_pretty(self).expect("a rig always serialises")
    }

    /// The magnets' height above the robot plane, m.
    pub fn magnet_height(&self) -> f64 {
        mm_to_m(self.magnet_height_mm)
    }

    /// The smallest magnet-robot gap, m.
    pub fn min_gap(&self) -> f64 {
        mm_to_m(self.min_magnet_gap_mm)
    }

    /// The arm with this name.
    pub fn arm(&self, name: &str) -> Option<&Arm> {
        self.arms.iter().find(|a| a.name == name)
    }
}

impl Arm {
    /// Base position, m.
    pub fn base(&self) -> Point3<f64> {
        Point3::from(self.base_mm.map(mm_to_m))
    }

    /// A phantom-frame point (m) in the arm's frame (m).
    pub fn to_arm_frame(&self, p: &Point3<f64>) -> Point3<f64> {
        let (s, c) = self.base_yaw_deg.to_radians().sin_cos();
        let d = p - self.base();
        Point3::new(c * d.x + s * d.y, -s * d.x + c * d.y, d.z)
    }

    /// An arm-frame point (m) in the phantom frame (m).
    pub fn from_arm_frame(&self, p: &Point3<f64>) -> Point3<f64> {
        let (s, c) = self.base_yaw_deg.to_radians().sin_cos();
        self.base() + Vector3::new(c * p.x - s * p.y, s * p.x + c * p.y, p.z)
    }

    /// Reach limits (min, max), m.
    pub fn reach(&self) -> (f64, f64) {
        (mm_to_m(self.reach_mm[0]), mm_to_m(self.reach_mm[1]))
    }

    /// Signed reach margin (m) of a magnet centre: ≥ 0 when reachable; the distance to the
    /// nearer reach limit otherwise negative.
    pub fn reach_margin(&self, center: &Point3<f64>) -> f64 {
        let d = (center - self.base()).norm();
        let (lo, hi) = self.reach();
        (d - lo).min(hi - d)
    }

    /// Whether the arm reaches a magnet centre (m).
    pub fn reaches(&self, center: &Point3<f64>) -> bool {
        self.reach_margin(center) >= 0.0
    }

    /// The allowed in-plane magnet directions in the phantom frame, rad, or `None` when any
    /// direction is allowed.
    pub fn allowed_directions_rad(&self) -> Option<Vec<f64>> {
        match &self.orientations_deg {
            Orientations::Continuous => None,
            Orientations::Listed(v) => Some(
                v.iter()
                    .map(|a| (a + self.base_yaw_deg).to_radians())
                    .collect(),
            ),
        }
    }

    /// Whether the arm may hold its magnet along the phantom-frame angle `angle_rad`.
    pub fn allows_direction(&self, angle_rad: f64) -> bool {
        match self.allowed_directions_rad() {
            None => true,
            Some(v) => v.iter().any(|a| {
                let d = (angle_rad - a).rem_euclid(std::f64::consts::TAU);
                d.min(std::f64::consts::TAU - d) < 1e-6
            }),
        }
    }
}

/// Distance (m) from a point to the surface of a cylinder (centre, unit axis, radius, half
/// length); negative inside. Used for the minimum magnet-robot gap.
pub fn cylinder_surface_distance(
    center: &Point3<f64>,
    axis: &Vector3<f64>,
    radius: f64,
    half_length: f64,
    p: &Point3<f64>,
) -> f64 {
    let d = p - center;
    let a = d.dot(axis).abs() - half_length;
    let r = (d - axis * d.dot(axis)).norm() - radius;
    if a > 0.0 && r > 0.0 {
        a.hypot(r)
    } else {
        a.max(r)
    }
}

/// The smallest surface distance from a magnet to planar robot points (z = 0), m.
pub fn min_gap_to_points(
    size: &MagnetSize,
    center: &Point3<f64>,
    axis: &Vector3<f64>,
    points: &[Point2<f64>],
) -> f64 {
    let (r, h) = (
        mm_to_m(size.diameter_mm) / 2.0,
        mm_to_m(size.length_mm) / 2.0,
    );
    points
        .iter()
        .map(|p| cylinder_surface_distance(center, axis, r, h, &Point3::new(p.x, p.y, 0.0)))
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_round_trips_and_matches_the_spec_text() {
        let spec = r#"{
          "arms": [
            {"name": "arm1", "base_mm": [-150.0, -150.0, 0.0], "base_yaw_deg": 45.0, "reach_mm": [120.0, 320.0],
             "magnet": {"diameter_mm": 3.5, "length_mm": 7.0, "remanence_T": 1.42},
             "orientations_deg": [0, 90, 180, 270]},
            {"name": "arm2", "base_mm": [150.0, -150.0, 0.0], "base_yaw_deg": 135.0, "reach_mm": [120.0, 320.0],
             "magnet": {"diameter_mm": 3.5, "length_mm": 7.0, "remanence_T": 1.42},
             "orientations_deg": "continuous"}
          ],
          "magnet_height_mm": 0.0,
          "min_magnet_gap_mm": 3.0,
          "electromagnet": {"max_field_mT": 20.0, "center_mm": [0.0, 0.0, 0.0], "radius_mm": 15.0}
        }"#;
        let rig = Rig::from_json_str(spec, "spec").unwrap();
        assert_eq!(rig, Rig::default());
        let back = Rig::from_json_str(&rig.to_json_string(), "again").unwrap();
        assert_eq!(back, rig);
    }

    #[test]
    fn arm_frames_invert_and_follow_the_spec() {
        let rig = Rig::default();
        let arm = &rig.arms[0];
        // The phantom centre is 212 mm straight ahead of arm1 (yaw 45°).
        let c = arm.to_arm_frame(&Point3::origin());
        assert!((c.x - 0.15 * 2f64.sqrt()).abs() < 1e-12 && c.y.abs() < 1e-12);
        let p = Point3::new(0.01, -0.02, 0.003);
        let back = arm.from_arm_frame(&arm.to_arm_frame(&p));
        assert!((back - p).norm() < 1e-15);
        assert!(arm.reaches(&Point3::origin()));
        assert!(!arm.reaches(&Point3::new(-0.1, -0.1, 0.0)));
        // Orientation 0 of arm1 points along 45° in the phantom frame.
        assert!(arm.allows_direction(45f64.to_radians()));
        assert!(arm.allows_direction(-135f64.to_radians()));
        assert!(!arm.allows_direction(0.0));
        assert!(rig.arms[1].allows_direction(0.3));
    }

    #[test]
    fn bad_values_name_the_field() {
        let mut rig = Rig::default();
        rig.arms[1].reach_mm = [300.0, 100.0];
        let text = rig.to_json_string();
        let err = Rig::from_json_str(&text, "my_rig.json")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("my_rig.json") && err.contains("arms[1].reach_mm"),
            "{err}"
        );
        let err = Rig::from_json_str(&text.replace("\"continuous\"", "\"any\""), "r.json")
            .unwrap_err()
            .to_string();
        assert!(err.contains("continuous"), "{err}");
    }

    #[test]
    fn cylinder_distance_on_each_side() {
        let c = Point3::origin();
        let ax = Vector3::x();
        // Beside the mantle, beyond the end face, off the rim, inside.
        assert!(
            (cylinder_surface_distance(&c, &ax, 1.0, 2.0, &Point3::new(0.5, 3.0, 0.0)) - 2.0).abs()
                < 1e-12
        );
        assert!(
            (cylinder_surface_distance(&c, &ax, 1.0, 2.0, &Point3::new(5.0, 0.2, 0.0)) - 3.0).abs()
                < 1e-12
        );
        assert!(
            (cylinder_surface_distance(&c, &ax, 1.0, 2.0, &Point3::new(5.0, 5.0, 0.0)) - 5.0).abs()
                < 1e-12
        );
        assert!(cylinder_surface_distance(&c, &ax, 1.0, 2.0, &Point3::new(0.0, 0.5, 0.0)) < 0.0);
    }

    #[test]
    fn electromagnet_sphere() {
        let e = Rig::default().electromagnet;
        assert!(e.contains(&Point3::new(0.0149, 0.0, 0.0)));
        assert!(!e.contains(&Point3::new(0.0, 0.0151, 0.0)));
        assert!((e.max_field_t() - 0.02).abs() < 1e-15);
    }
}
