//! The sources file (SPEC §7): magnets as in a plan step plus the electromagnet's field, in
//! mm, mT and tesla, with validation and conversion to SI [`Sources`].

use std::path::{Path, PathBuf};

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use super::{CylinderMagnet, FieldModel, MagnetError, Sources, UniformField};
use crate::units::{m_to_mm, mm_to_m, mt_to_t};

/// `{"magnets": [...], "em_field_mT": [x, y, z]}`, as in a plan step (other keys of a
/// plan step are ignored, so a step can be used as a sources file).
///
/// ```
/// use magplan::field::{FieldModel, SourcesSpec};
/// let spec = SourcesSpec::from_json(r#"{"magnets": [{"arm": "arm1", "center_mm": [10, -20, 0],
///     "direction": [0, 1, 0], "diameter_mm": 3.5, "length_mm": 7, "remanence_T": 1.42}],
///     "em_field_mT": [2, 0, 0]}"#).unwrap();
/// let sources = spec.to_sources(FieldModel::Exact).unwrap();
/// assert_eq!(sources.magnets()[0].center().x, 0.01);
/// ```
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SourcesSpec {
    /// The permanent magnets (none, one or two on the rig).
    #[serde(default)]
    pub magnets: Vec<MagnetSpec>,
    /// Electromagnet field in mT (default zero).
    #[serde(rename = "em_field_mT", default)]
    pub em_field_mt: [f64; 3],
}

/// One permanent magnet as written in a plan step and a sources file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MagnetSpec {
    /// The arm holding it (optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub arm: Option<String>,
    /// Centre in the phantom frame, mm.
    pub center_mm: [f64; 3],
    /// Magnetisation direction (south to north); normalised on use.
    pub direction: [f64; 3],
    /// Diameter, mm.
    pub diameter_mm: f64,
    /// Length, mm.
    pub length_mm: f64,
    /// Remanence B_r, T.
    #[serde(rename = "remanence_T")]
    pub remanence_t: f64,
    /// The footprint's distance from the lumen as plan.json records it (accepted so that
    /// a plan step's magnets are a sources file; the field does not use it), mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub magnet_lumen_clearance_mm: Option<f64>,
}

/// A sources file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum SourcesSpecError {
    /// The file could not be read.
    #[error("cannot read sources file {path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The text is not JSON of the expected shape.
    #[error(
        "not a valid sources file: {0}; expected {{\"magnets\": [{{\"center_mm\": [x, y, z], \"direction\": [x, y, z], \"diameter_mm\": d, \"length_mm\": l, \"remanence_T\": br}}], \"em_field_mT\": [x, y, z]}}"
    )]
    Json(#[from] serde_json::Error),
    /// One magnet has an unusable value.
    #[error("{location}: `{field}` = {value} {problem}; {fix}")]
    Magnet {
        /// `magnets[i]`, with the arm when given.
        location: String,
        /// The offending key.
        field: &'static str,
        /// Its value as given.
        value: String,
        /// What is wrong.
        problem: &'static str,
        /// How to fix it.
        fix: &'static str,
    },
    /// The electromagnet field is not finite.
    #[error("`em_field_mT` = {0:?} is not finite; give three finite components in mT")]
    EmField([f64; 3]),
}

impl SourcesSpec {
    /// Parses and validates a sources file's text.
    pub fn from_json(text: &str) -> Result<Self, SourcesSpecError> {
        let spec: Self = serde_json::from_str(text)?;
        spec.validate()?;
        Ok(spec)
    }

    /// Reads, parses and validates a sources file.
    pub fn read(path: &Path) -> Result<Self, SourcesSpecError> {
        let text = std::fs::read_to_string(path).map_err(|source| SourcesSpecError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_json(&text)
    }

    /// Checks every value (finite, positive sizes, non-zero directions).
    pub fn validate(&self) -> Result<(), SourcesSpecError> {
        self.magnets()?;
        Ok(())
    }

    /// The magnets in SI.
    pub fn magnets(&self) -> Result<Vec<CylinderMagnet>, SourcesSpecError> {
        if !self.em_field_mt.iter().all(|b| b.is_finite()) {
            return Err(SourcesSpecError::EmField(self.em_field_mt));
        }
        self.magnets
            .iter()
            .enumerate()
            .map(|(i, m)| m.to_magnet().map_err(|e| m.explain(i, e)))
            .collect()
    }

    /// The electromagnet's field in T.
    pub fn em_field(&self) -> Vector3<f64> {
        Vector3::from(self.em_field_mt).map(mt_to_t)
    }

    /// The sources in SI under `model`. The electromagnet is taken as valid everywhere;
    /// narrow it with [`Sources::with_electromagnet_region`] from the rig.
    pub fn to_sources(&self, model: FieldModel) -> Result<Sources, SourcesSpecError> {
        let magnets = self.magnets()?;
        Ok(Sources::new(
            magnets,
            UniformField::everywhere(self.em_field()),
            model,
        ))
    }
}

impl MagnetSpec {
    /// The magnet in SI.
    pub fn to_magnet(&self) -> Result<CylinderMagnet, MagnetError> {
        CylinderMagnet::new(
            Point3::from(self.center_mm.map(mm_to_m)),
            Vector3::from(self.direction),
            mm_to_m(self.diameter_mm),
            mm_to_m(self.length_mm),
            self.remanence_t,
        )
    }

    /// The spec of `magnet`, held by `arm`, in file units.
    pub fn from_magnet(magnet: &CylinderMagnet, arm: Option<String>) -> Self {
        Self {
            arm,
            center_mm: magnet.center().coords.map(m_to_mm).into(),
            direction: magnet.direction().into_inner().into(),
            diameter_mm: m_to_mm(magnet.diameter()),
            length_mm: m_to_mm(magnet.length()),
            remanence_t: magnet.remanence(),
            magnet_lumen_clearance_mm: None,
        }
    }

    /// Turns a constructor error into one naming this magnet's key, value and fix.
    fn explain(&self, index: usize, e: MagnetError) -> SourcesSpecError {
        let location = match &self.arm {
            Some(arm) => format!("magnets[{index}] (arm `{arm}`)"),
            None => format!("magnets[{index}]"),
        };
        let (field, value, problem, fix) = match e {
            MagnetError::Center(_) => (
                "center_mm",
                format!("{:?}", self.center_mm),
                "is not finite",
                "give the centre as three finite coordinates in mm",
            ),
            MagnetError::Direction(_) => (
                "direction",
                format!("{:?}", self.direction),
                "is zero or not finite",
                "give the magnetisation (south to north) as three finite numbers, not all zero, e.g. [0.0, 1.0, 0.0]",
            ),
            MagnetError::Diameter(_) => (
                "diameter_mm",
                self.diameter_mm.to_string(),
                "is not a positive length",
                "give the diameter in mm as a positive number, e.g. 3.5",
            ),
            MagnetError::Length(_) => (
                "length_mm",
                self.length_mm.to_string(),
                "is not a positive length",
                "give the length in mm as a positive number, e.g. 7.0",
            ),
            MagnetError::Remanence(_) => (
                "remanence_T",
                self.remanence_t.to_string(),
                "is not a positive field",
                "give B_r in tesla as a positive number (N50: about 1.42); reverse `direction` to flip the magnet",
            ),
        };
        SourcesSpecError::Magnet {
            location,
            field,
            value,
            problem,
            fix,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::FieldSource;

    const STEP: &str = r#"{"index": 1, "insertion_mm": [25.0, 33.0],
        "magnets": [{"arm": "arm1", "center_mm": [10.0, -20.0, 0.0], "direction": [0.0, 2.0, 0.0],
                     "diameter_mm": 3.5, "length_mm": 7.0, "remanence_T": 1.42}],
        "em_field_mT": [2.0, 0.0, 0.0]}"#;

    #[test]
    fn a_plan_step_reads_as_sources_in_si() {
        let spec = SourcesSpec::from_json(STEP).unwrap();
        let s = spec.to_sources(FieldModel::Exact).unwrap();
        let m = &s.magnets()[0];
        assert_eq!(m.center(), Point3::new(0.01, -0.02, 0.0));
        assert_eq!(m.direction().into_inner(), Vector3::y());
        assert_eq!(
            (m.diameter(), m.length(), m.remanence()),
            (3.5e-3, 7e-3, 1.42)
        );
        assert_eq!(s.electromagnet().b, Vector3::new(2e-3, 0.0, 0.0));
        assert!(s.is_valid_at(&Point3::new(5.0, 5.0, 5.0)));
    }

    #[test]
    fn em_field_and_arm_are_optional() {
        let spec = SourcesSpec::from_json(
            r#"{"magnets": [{"center_mm": [0,0,0], "direction": [1,0,0], "diameter_mm": 3.5, "length_mm": 7, "remanence_T": 1.42}]}"#,
        )
        .unwrap();
        assert_eq!(spec.em_field_mt, [0.0; 3]);
        assert_eq!(spec.magnets[0].arm, None);
    }

    #[test]
    fn round_trips_through_json_and_from_magnet() {
        let spec = SourcesSpec::from_json(STEP).unwrap();
        let again: SourcesSpec =
            serde_json::from_str(&serde_json::to_string(&spec).unwrap()).unwrap();
        assert_eq!(again, spec);
        let m = spec.magnets().unwrap().remove(0);
        let back = MagnetSpec::from_magnet(&m, Some("arm1".into()));
        assert_eq!(back.to_magnet().unwrap(), m);
    }

    #[test]
    fn bad_values_name_the_magnet_the_key_and_the_fix() {
        let cases = [
            (
                "\"direction\": [0.0, 2.0, 0.0]",
                "\"direction\": [0, 0, 0]",
                "`direction`",
            ),
            (
                "\"diameter_mm\": 3.5",
                "\"diameter_mm\": 0",
                "`diameter_mm`",
            ),
            ("\"length_mm\": 7.0", "\"length_mm\": -7", "`length_mm`"),
            (
                "\"remanence_T\": 1.42",
                "\"remanence_T\": -1.42",
                "`remanence_T`",
            ),
        ];
        for (from, to, key) in cases {
            let err = SourcesSpec::from_json(&STEP.replace(from, to))
                .unwrap_err()
                .to_string();
            assert!(err.starts_with("magnets[0] (arm `arm1`): "), "{err}");
            assert!(err.contains(key) && err.contains("give"), "{err}");
        }
        let err =
            SourcesSpec::from_json(&STEP.replace("\"length_mm\"", "\"lenght_mm\"")).unwrap_err();
        assert!(err.to_string().contains("lenght_mm"), "{err}");
        let err = SourcesSpec::from_json("{\"magnets\": 3}").unwrap_err();
        assert!(err.to_string().contains("line 1"), "{err}");
    }
}
