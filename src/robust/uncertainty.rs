//! The uncertainty set (`uncertainty.json`, SPEC §8): how far the rig and the robot may be
//! from their model.
//!
//! The type mirrors the file key for key (mm, mT, degrees, relative half-ranges); methods
//! give SI. Deserialising validates, so a set in hand is a usable one.
//!
//! ```
//! use magplan::robust::Uncertainty;
//! let set = Uncertainty::from_json_str(r#"{"stiffness_rel": 0.03}"#, "cal.json").unwrap();
//! assert_eq!(set.stiffness_rel, 0.03);
//! assert_eq!(set.magnetization_rel, 0.15); // omitted keys take the SPEC defaults
//! assert!((set.magnet_position() - 0.2e-3).abs() < 1e-15);
//! ```

use std::path::Path;

use nalgebra::Vector3;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::units::{mm_to_m, mt_to_t};

/// An uncertainty set that cannot be used, with where and why.
#[derive(Debug, thiserror::Error)]
pub enum UncertaintyError {
    /// The file could not be read.
    #[error("{origin}: cannot read the uncertainty file: {source}")]
    Read {
        /// The file.
        origin: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// Not JSON, or not shaped like `uncertainty.json` (the message has the line and column).
    #[error("{origin}: not a valid uncertainty set: {message}")]
    Parse {
        /// The file or input.
        origin: String,
        /// What the JSON reader found.
        message: String,
    },
    /// A value out of its range.
    #[error("{origin}: {key}: {problem}; {fix}")]
    Invalid {
        /// The file or input.
        origin: String,
        /// The key.
        key: &'static str,
        /// What is wrong with it.
        problem: String,
        /// How to fix it.
        fix: &'static str,
    },
}

/// The uncertainty set as `uncertainty.json` describes it (SPEC §8). Robot parameters and
/// the background hold for a whole run; magnet and electromagnet errors are drawn afresh
/// at every step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields, default)]
pub struct Uncertainty {
    /// Relative half-range of the tip's bending stiffness (0.15: ±15%).
    pub stiffness_rel: f64,
    /// Relative half-range of the tip's magnetisation.
    pub magnetization_rel: f64,
    /// Relative half-range of each permanent magnet's remanence.
    pub remanence_rel: f64,
    /// Half-range of each in-plane coordinate of every magnet centre, mm.
    pub magnet_position_mm: f64,
    /// Half-range of every magnet's in-plane direction, degrees.
    pub magnet_angle_deg: f64,
    /// Half-range of each in-plane component of the electromagnet's field while it is on, mT.
    #[serde(rename = "em_field_mT")]
    pub em_field_mt: f64,
    /// Known uniform background field added to every sample (as measured in the lab), mT.
    #[serde(rename = "background_field_mT")]
    pub background_field_mt: [f64; 3],
    /// Radius of the in-plane disc of background fields around the known one, mT.
    #[serde(rename = "background_uncertainty_mT")]
    pub background_uncertainty_mt: f64,
}

impl Default for Uncertainty {
    /// The SPEC §8 defaults: an uncalibrated rig in a room with an unknown background.
    fn default() -> Self {
        Self {
            stiffness_rel: 0.15,
            magnetization_rel: 0.15,
            remanence_rel: 0.03,
            magnet_position_mm: 0.2,
            magnet_angle_deg: 1.0,
            em_field_mt: 0.1,
            background_field_mt: [0.0; 3],
            background_uncertainty_mt: 0.05,
        }
    }
}

impl Serialize for Uncertainty {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        Uncertainty::serialize(self, s)
    }
}

impl<'de> Deserialize<'de> for Uncertainty {
    /// Reads and validates ([`Uncertainty::validate`]).
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let set = Uncertainty::deserialize(d)?;
        set.check().map_err(|(key, problem, fix)| {
            serde::de::Error::custom(format!("{key}: {problem}; {fix}"))
        })?;
        Ok(set)
    }
}

/// A validation failure before it knows which input it came from: key, problem, fix.
type Problem = (&'static str, String, &'static str);

impl Uncertainty {
    /// The set with no uncertainty at all (and no background): the nominal model.
    pub fn none() -> Self {
        Self {
            stiffness_rel: 0.0,
            magnetization_rel: 0.0,
            remanence_rel: 0.0,
            magnet_position_mm: 0.0,
            magnet_angle_deg: 0.0,
            em_field_mt: 0.0,
            background_field_mt: [0.0; 3],
            background_uncertainty_mt: 0.0,
        }
    }

    /// Reads and validates a set from JSON text; `origin` names the input in errors.
    pub fn from_json_str(text: &str, origin: &str) -> Result<Self, UncertaintyError> {
        let parse_error = |e: serde_json::Error| UncertaintyError::Parse {
            origin: origin.into(),
            message: e.to_string(),
        };
        let mut de = serde_json::Deserializer::from_str(text);
        let set = <Uncertainty as Deserialize>::deserialize(&mut de).map_err(parse_error)?;
        de.end().map_err(parse_error)?;
        Ok(set)
    }

    /// Reads and validates `uncertainty.json` from a file.
    pub fn from_file(path: &Path) -> Result<Self, UncertaintyError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| UncertaintyError::Read {
            origin: origin.clone(),
            source,
        })?;
        Self::from_json_str(&text, &origin)
    }

    /// Checks every value: finite; half-ranges ≥ 0; relative half-ranges below 1 (a
    /// stiffness or magnetisation that may vanish is no model). The first problem found
    /// is returned.
    pub fn validate(&self) -> Result<(), UncertaintyError> {
        self.check()
            .map_err(|(key, problem, fix)| UncertaintyError::Invalid {
                origin: "uncertainty".into(),
                key,
                problem,
                fix,
            })
    }

    /// The same set with every half-range (not the known background) times `k` ≥ 0.
    pub fn scaled(&self, k: f64) -> Self {
        Self {
            stiffness_rel: self.stiffness_rel * k,
            magnetization_rel: self.magnetization_rel * k,
            remanence_rel: self.remanence_rel * k,
            magnet_position_mm: self.magnet_position_mm * k,
            magnet_angle_deg: self.magnet_angle_deg * k,
            em_field_mt: self.em_field_mt * k,
            background_field_mt: self.background_field_mt,
            background_uncertainty_mt: self.background_uncertainty_mt * k,
        }
    }

    /// Whether every half-range is zero (the known background may still be set).
    pub fn is_nominal(&self) -> bool {
        self.scaled(0.0) == *self
    }

    /// Half-range of each in-plane coordinate of a magnet centre, m.
    pub fn magnet_position(&self) -> f64 {
        mm_to_m(self.magnet_position_mm)
    }

    /// Half-range of a magnet's in-plane direction, rad.
    pub fn magnet_angle(&self) -> f64 {
        self.magnet_angle_deg.to_radians()
    }

    /// Half-range of each in-plane component of the electromagnet's field, T.
    pub fn em_field(&self) -> f64 {
        mt_to_t(self.em_field_mt)
    }

    /// The known background field, T.
    pub fn background_field(&self) -> Vector3<f64> {
        Vector3::from(self.background_field_mt.map(mt_to_t))
    }

    /// Radius of the in-plane disc of background fields around the known one, T.
    pub fn background_uncertainty(&self) -> f64 {
        mt_to_t(self.background_uncertainty_mt)
    }

    fn check(&self) -> Result<(), Problem> {
        let rel = |v: f64, key: &'static str| -> Result<(), Problem> {
            if v.is_finite() && (0.0..1.0).contains(&v) {
                Ok(())
            } else {
                Err((
                    key,
                    format!("{v} is not a relative half-range"),
                    "give a fraction in [0, 1), e.g. 0.15 for ±15%",
                ))
            }
        };
        let half = |v: f64, key: &'static str, fix: &'static str| -> Result<(), Problem> {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err((key, format!("{v} is not a half-range"), fix))
            }
        };
        rel(self.stiffness_rel, "stiffness_rel")?;
        rel(self.magnetization_rel, "magnetization_rel")?;
        rel(self.remanence_rel, "remanence_rel")?;
        half(
            self.magnet_position_mm,
            "magnet_position_mm",
            "give the half-range of each magnet coordinate in mm, >= 0",
        )?;
        half(
            self.magnet_angle_deg,
            "magnet_angle_deg",
            "give the half-range of each magnet's direction in degrees, >= 0",
        )?;
        half(
            self.em_field_mt,
            "em_field_mT",
            "give the half-range of each electromagnet field component in mT, >= 0",
        )?;
        half(
            self.background_uncertainty_mt,
            "background_uncertainty_mT",
            "give the radius of the background field's disc in mT, >= 0",
        )?;
        if let Some(v) = self.background_field_mt.iter().find(|v| !v.is_finite()) {
            return Err((
                "background_field_mT",
                format!("{v} is not a finite field component"),
                "give the measured background as [x, y, z] in mT",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_object_is_the_spec_default() {
        let set = Uncertainty::from_json_str("{}", "t").unwrap();
        assert_eq!(set, Uncertainty::default());
        let text = serde_json::to_string(&set).unwrap();
        assert!(text.contains("\"em_field_mT\":0.1"), "{text}");
        assert_eq!(Uncertainty::from_json_str(&text, "t").unwrap(), set);
    }

    #[test]
    fn bad_values_name_their_key() {
        for (text, key) in [
            (r#"{"stiffness_rel": -0.1}"#, "stiffness_rel"),
            (r#"{"magnetization_rel": 1.5}"#, "magnetization_rel"),
            (r#"{"magnet_position_mm": -1}"#, "magnet_position_mm"),
            (
                r#"{"background_uncertainty_mT": -0.01}"#,
                "background_uncertainty_mT",
            ),
        ] {
            let e = Uncertainty::from_json_str(text, "u.json")
                .unwrap_err()
                .to_string();
            assert!(e.contains(key) && e.contains("u.json"), "{text}: {e}");
        }
        let e = Uncertainty::from_json_str(r#"{"stiffnes_rel": 0.1}"#, "u.json")
            .unwrap_err()
            .to_string();
        assert!(e.contains("stiffnes_rel"), "{e}");
    }

    #[test]
    fn scaling_keeps_the_known_background() {
        let set = Uncertainty {
            background_field_mt: [0.03, -0.02, 0.0],
            ..Uncertainty::default()
        };
        let zero = set.scaled(0.0);
        assert!(zero.is_nominal());
        assert_eq!(zero.background_field_mt, set.background_field_mt);
        assert!(!set.is_nominal());
        assert!((set.scaled(2.0).stiffness_rel - 0.3).abs() < 1e-15);
    }
}
