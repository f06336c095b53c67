//! The rig: robot arms holding permanent magnets, and the electromagnet (`rig.json`,
//! SPEC §3).
//!
//! The types mirror `rig.json` key for key, so a rig reads and writes back exactly (plan.json
//! embeds it); the values keep the file's units (mm, degrees, mT, T) and the methods give
//! SI (m, rad, T). Deserialising validates: a rig in hand is a valid one.
//!
//! ```
//! use magplan::rig::Rig;
//! use nalgebra::{Point2, Point3, Vector3};
//! let rig: Rig = serde_json::from_str(r#"{
//!     "arms": [{"name": "left", "base_mm": [-150, 0, 0], "base_yaw_deg": 0,
//!               "reach_mm": [100, 300],
//!               "magnet": {"diameter_mm": 3.5, "length_mm": 7, "remanence_T": 1.42},
//!               "orientations_deg": [0, 180]}]
//! }"#).unwrap();
//! assert_eq!(rig.min_magnet_gap_mm, 3.0); // omitted keys take the SPEC defaults
//! let left = rig.arm("left").unwrap();
//! let center = rig.magnet_center(Point2::new(-0.03, 0.0));
//! assert!(left.reaches(&center) && left.allows_orientation(std::f64::consts::PI));
//! let magnet = left.magnet.body(center, Vector3::x_axis());
//! let robot = [Point2::new(-0.02, 0.0), Point2::new(0.0, 0.0)];
//! // The magnet's tip face is 6.5 mm from the robot: 3.5 mm to spare over the 3 mm gap.
//! assert!((rig.gap_margin(&magnet, &robot) - 3.5e-3).abs() < 1e-12);
//! ```

mod arm;
mod cylinder;
mod electromagnet;
mod orientations;
mod strategy;

pub use arm::{Arm, Magnet};
pub use cylinder::{Approach, Cylinder};
pub use electromagnet::Electromagnet;
pub use orientations::{ORIENTATION_TOLERANCE_RAD, Orientations};
pub use strategy::Strategy;

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Point2, Point3};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::units::mm_to_m;

/// A rig that cannot be used, with where and why.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    /// The file could not be read.
    #[error("{origin}: cannot read the rig file: {source}")]
    Read {
        /// The file.
        origin: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// Not JSON, or not shaped like `rig.json` (the message has the line and column).
    #[error("{origin}: not a valid rig description: {message}")]
    Parse {
        /// The file or input.
        origin: String,
        /// What the JSON reader found, with line and column.
        message: String,
    },
    /// A value out of its range.
    #[error("{origin}: {key}: {problem}; {fix}")]
    Invalid {
        /// The file or input.
        origin: String,
        /// The key, as a path into the JSON (`arms[1] ("arm2").reach_mm`).
        key: String,
        /// What is wrong with it.
        problem: String,
        /// How to fix it.
        fix: String,
    },
}

/// The rig as `rig.json` describes it (SPEC §3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
pub struct Rig {
    /// The arms, each holding one magnet.
    pub arms: Vec<Arm>,
    /// Height of the magnets' centres above the robot's plane (z), mm. Default 0.
    #[serde(default)]
    pub magnet_height_mm: f64,
    /// Smallest allowed distance from a magnet's surface to the robot, mm. Default 3.
    #[serde(default = "default_min_gap_mm")]
    pub min_magnet_gap_mm: f64,
    /// How far outside the lumen a magnet's body (its footprint in the plane) must stay
    /// while its lowest point is below [`Rig::phantom_top_mm`]: the phantom's wall, mm.
    /// Default 1.5.
    #[serde(default = "default_wall_thickness_mm")]
    pub wall_thickness_mm: f64,
    /// Height of the phantom's top above the robot's plane, mm: a magnet whose lowest point
    /// is above it may pass over the phantom (as lifted moves do). Default 10.
    #[serde(default = "default_phantom_top_mm")]
    pub phantom_top_mm: f64,
    /// The electromagnet. Default: the seed's (20 mT in a 30 mm sphere at the origin);
    /// `max_field_mT: 0` describes a rig without one.
    #[serde(default)]
    pub electromagnet: Electromagnet,
}

fn default_min_gap_mm() -> f64 {
    3.0
}

fn default_wall_thickness_mm() -> f64 {
    1.5
}

fn default_phantom_top_mm() -> f64 {
    10.0
}

impl Default for Rig {
    /// The seed's rig, exactly the JSON of SPEC §3.
    fn default() -> Self {
        let arm = |name: &str, x_mm: f64, yaw_deg: f64, orientations_deg| Arm {
            name: name.into(),
            base_mm: [x_mm, -150.0, 0.0],
            base_yaw_deg: yaw_deg,
            reach_mm: [120.0, 320.0],
            magnet: Magnet::default(),
            orientations_deg,
        };
        Self {
            arms: vec![
                arm(
                    "arm1",
                    -150.0,
                    45.0,
                    Orientations::Discrete(vec![0.0, 90.0, 180.0, 270.0]),
                ),
                arm("arm2", 150.0, 135.0, Orientations::Continuous),
            ],
            magnet_height_mm: 0.0,
            min_magnet_gap_mm: default_min_gap_mm(),
            wall_thickness_mm: default_wall_thickness_mm(),
            phantom_top_mm: default_phantom_top_mm(),
            electromagnet: Electromagnet::default(),
        }
    }
}

impl Serialize for Rig {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        Rig::serialize(self, s)
    }
}

impl<'de> Deserialize<'de> for Rig {
    /// Reads and validates ([`Rig::validate`]).
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let rig = Rig::deserialize(d)?;
        rig.validate().map_err(serde::de::Error::custom)?;
        Ok(rig)
    }
}

impl Rig {
    /// Reads and validates a rig from JSON text; `origin` names the input in errors.
    pub fn from_json_str(text: &str, origin: &str) -> Result<Self, RigError> {
        let parse_error = |e: serde_json::Error| RigError::Parse {
            origin: origin.into(),
            message: e.to_string(),
        };
        let mut de = serde_json::Deserializer::from_str(text);
        // The path to a value of the wrong type ("arms[1].reach_mm: invalid type …"), so
        // that the message names the key, as validation's messages do.
        // `Rig::deserialize` is the derive's (serde `remote = "Self"`), without the
        // checks, which follow below as validation errors.
        let mut track = serde_path_to_error::Track::new();
        let rig = Rig::deserialize(serde_path_to_error::Deserializer::new(&mut de, &mut track))
            .map_err(|inner| {
                let path = track.path().to_string();
                match path.as_str() {
                    "." | "" => parse_error(inner),
                    _ => RigError::Parse {
                        origin: origin.into(),
                        message: format!("key \"{path}\": {inner}"),
                    },
                }
            })?;
        de.end().map_err(parse_error)?;
        rig.check().map_err(|e| e.at(origin))?;
        Ok(rig)
    }

    /// Reads and validates `rig.json` from a file.
    pub fn from_file(path: &Path) -> Result<Self, RigError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| RigError::Read {
            origin: origin.clone(),
            source,
        })?;
        Self::from_json_str(&text, &origin)
    }

    /// Checks every value (SPEC §3): unique, non-empty arm names made of letters, digits,
    /// `_` and `-` (they become CSV column names); finite numbers; 0 ≤ min reach < max
    /// reach; positive magnet dimensions and a remanence in (0, 2] T; a non-empty
    /// orientation list; a minimum gap, wall thickness and phantom top ≥ 0; an electromagnet with max field ≥ 0 and
    /// radius > 0. The first problem found is returned.
    pub fn validate(&self) -> Result<(), RigError> {
        self.check().map_err(|e| e.at("rig"))
    }

    /// The arm called `name`.
    pub fn arm(&self, name: &str) -> Option<&Arm> {
        self.arms.iter().find(|a| a.name == name)
    }

    /// Height of the magnets' centres above the robot's plane, m.
    pub fn magnet_height(&self) -> f64 {
        mm_to_m(self.magnet_height_mm)
    }

    /// Minimum magnet-robot gap, m.
    pub fn min_magnet_gap(&self) -> f64 {
        mm_to_m(self.min_magnet_gap_mm)
    }

    /// How far outside the lumen a low magnet's footprint must stay, m.
    pub fn wall_thickness(&self) -> f64 {
        mm_to_m(self.wall_thickness_mm)
    }

    /// Height of the phantom's top above the robot's plane, m.
    pub fn phantom_top(&self) -> f64 {
        mm_to_m(self.phantom_top_mm)
    }

    /// Whether a magnet body must keep out of the lumen and its wall: its lowest point is
    /// below the phantom's top (SPEC §3). Above it, the magnet passes over the phantom.
    pub fn keeps_out_of_lumen(&self, magnet: &Cylinder) -> bool {
        magnet.lowest_z() < self.phantom_top()
    }

    /// Where a magnet placed over the in-plane position `xy` (m) is: at the rig's magnet
    /// height.
    pub fn magnet_center(&self, xy: Point2<f64>) -> Point3<f64> {
        Point3::new(xy.x, xy.y, self.magnet_height())
    }

    /// The magnet's clearance from the robot's centerline (polyline in z = 0) minus the
    /// minimum gap, m: negative when the gap is violated; `+∞` for no points. Measured to
    /// the centerline, so add the robot's radius to the gap to keep its skin clear too.
    pub fn gap_margin(&self, magnet: &Cylinder, robot_centerline: &[Point2<f64>]) -> f64 {
        magnet
            .approach(robot_centerline)
            .map_or(f64::INFINITY, |a| a.distance - self.min_magnet_gap())
    }

    fn check(&self) -> Result<(), Problem> {
        let mut seen: HashMap<&str, usize> = HashMap::new();
        for (i, arm) in self.arms.iter().enumerate() {
            let key = |k: &str| format!("arms[{i}] (\"{}\").{k}", arm.name);
            let name_ok = !arm.name.is_empty()
                && arm
                    .name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
            if !name_ok {
                return Err(Problem::new(
                    format!("arms[{i}].name"),
                    format!("\"{}\" is not a usable name", arm.name),
                    "give each arm a non-empty name of letters, digits, '_' or '-' (it prefixes plan.csv columns)",
                ));
            }
            if let Some(first) = seen.insert(&arm.name, i) {
                return Err(Problem::new(
                    format!("arms[{i}].name"),
                    format!("\"{}\" is also the name of arms[{first}]", arm.name),
                    "give each arm a unique name",
                ));
            }
            finite(&arm.base_mm, &key("base_mm"))?;
            finite(&[arm.base_yaw_deg], &key("base_yaw_deg"))?;
            let [min, max] = arm.reach_mm;
            finite(&arm.reach_mm, &key("reach_mm"))?;
            if !(min >= 0.0 && max > min) {
                return Err(Problem::new(
                    key("reach_mm"),
                    format!("[{min}, {max}] is not a reach range"),
                    "give [min, max] in mm with 0 <= min < max",
                ));
            }
            let m = &arm.magnet;
            positive(m.diameter_mm, &key("magnet.diameter_mm"), "mm")?;
            positive(m.length_mm, &key("magnet.length_mm"), "mm")?;
            if !(m.remanence_t > 0.0 && m.remanence_t <= 2.0) {
                return Err(Problem::new(
                    key("magnet.remanence_T"),
                    format!("{} T is not a permanent magnet's remanence", m.remanence_t),
                    "give B_r in tesla, in (0, 2] (N50 NdFeB is about 1.42 T)",
                ));
            }
            if let Orientations::Discrete(angles) = &arm.orientations_deg {
                if angles.is_empty() {
                    return Err(Problem::new(
                        key("orientations_deg"),
                        "is an empty list".into(),
                        "list the allowed angles in degrees, or write \"continuous\"",
                    ));
                }
                finite(angles, &key("orientations_deg"))?;
            }
        }
        finite(&[self.magnet_height_mm], "magnet_height_mm")?;
        let gap = self.min_magnet_gap_mm;
        if !(gap.is_finite() && gap >= 0.0) {
            return Err(Problem::new(
                "min_magnet_gap_mm".into(),
                format!("{gap} is not a distance"),
                "give the minimum magnet-robot gap in mm, >= 0",
            ));
        }
        for (value, key, fix) in [
            (
                self.wall_thickness_mm,
                "wall_thickness_mm",
                "give how far outside the lumen a magnet's body must stay, in mm, >= 0 (the phantom's wall; default 1.5)",
            ),
            (
                self.phantom_top_mm,
                "phantom_top_mm",
                "give the height of the phantom's top above the robot's plane in mm, >= 0 (default 10)",
            ),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(Problem::new(
                    key.into(),
                    format!("{value} is not a distance"),
                    fix,
                ));
            }
        }
        let em = &self.electromagnet;
        if !(em.max_field_mt.is_finite() && em.max_field_mt >= 0.0) {
            return Err(Problem::new(
                "electromagnet.max_field_mT".into(),
                format!("{} is not a field limit", em.max_field_mt),
                "give the largest field magnitude in mT, >= 0 (0: no electromagnet)",
            ));
        }
        finite(&em.center_mm, "electromagnet.center_mm")?;
        positive(em.radius_mm, "electromagnet.radius_mm", "mm")?;
        Ok(())
    }
}

/// A validation failure before it knows which input it came from.
struct Problem {
    key: String,
    problem: String,
    fix: &'static str,
}

impl Problem {
    fn new(key: String, problem: String, fix: &'static str) -> Self {
        Self { key, problem, fix }
    }

    fn at(self, origin: &str) -> RigError {
        RigError::Invalid {
            origin: origin.into(),
            key: self.key,
            problem: self.problem,
            fix: self.fix.into(),
        }
    }
}

fn finite(values: &[f64], key: &str) -> Result<(), Problem> {
    match values.iter().find(|v| !v.is_finite()) {
        None => Ok(()),
        Some(v) => Err(Problem::new(
            key.into(),
            format!("{v} is not a finite number"),
            "give a finite number",
        )),
    }
}

fn positive(value: f64, key: &str, unit: &str) -> Result<(), Problem> {
    if value.is_finite() && value > 0.0 {
        return Ok(());
    }
    Err(Problem::new(
        key.into(),
        format!("{value} {unit} is not a positive size"),
        "give a positive, finite number",
    ))
}
