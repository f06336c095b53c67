//! The database file: a versioned binary format that records what it was built with.
//!
//! Layout: the 16-byte magic `MAGPLAN-SHAPEDB\n`, then [postcard](https://docs.rs/postcard)
//! (a stable, documented serde wire format) encodings of the format version (`u32`), the
//! [`Header`] and the entries. The header keeps the robot and rig as their JSON text and
//! the model settings, so a database is never used with a robot or model it was not built
//! for: [`Database::load_for`] names the first value that differs. The encoding has
//! no maps, timestamps or thread-dependent order, so the same build gives the same bytes.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::entry::{Entry, Family};
use super::families::SweepSettings;
use super::sweep::RejectionCounts;
use crate::report::{WriteError, write_atomic_bytes};

/// First bytes of every database file.
pub const MAGIC: &[u8; 16] = b"MAGPLAN-SHAPEDB\n";
/// Version of the file layout; bumped when [`Header`] or [`Entry`] change.
pub const FORMAT_VERSION: u32 = 1;
/// Version of the physics behind simulated entries (field, rod, shape models); bumped when
/// a change there would change the entries, so old databases are refused.
pub const MODEL_VERSION: u32 = 1;

/// The model settings an entry depends on (recorded, and compared on load).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelSettings {
    /// [`MODEL_VERSION`] of the build.
    pub model_version: u32,
    /// Magnet field model: `exact` or `dipole`.
    pub field_model: String,
    /// Free length of the swept free part, mm.
    pub free_length_mm: f64,
    /// Largest rod element, mm, and the fewest elements.
    pub max_element_mm: f64,
    /// Fewest rod elements.
    pub min_elements: usize,
    /// Solver convergence tolerance, rad.
    pub tolerance_rad: f64,
    /// Length of straight body behind the base included in the gap check, mm.
    pub body_gap_check_mm: f64,
}

/// Per-family outcome of a build.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FamilySummary {
    /// The family.
    pub family: Family,
    /// Conditions solved (each one equilibrium, or a rejection before solving).
    pub conditions: u64,
    /// Entries kept from solves.
    pub accepted: u64,
    /// Mirror entries added.
    pub mirrored: u64,
    /// Conditions kept out, by reason.
    pub rejected: RejectionCounts,
}

/// What a database was built with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// magplan's version that built it (informative; compatibility is by the fields below).
    pub magplan_version: String,
    /// The robot, as robot.json text (every section spelled out).
    pub robot_json: String,
    /// The rig, as rig.json text.
    pub rig_json: String,
    /// Model settings.
    pub model: ModelSettings,
    /// Sweep settings (absent for a database of imported measurements only).
    pub sweep: Option<SweepSettings>,
    /// Per-family summary of the sweep.
    pub families: Vec<FamilySummary>,
}

/// A shape database: its header and entries.
#[derive(Debug, Clone, PartialEq)]
pub struct Database {
    /// What it was built with.
    pub header: Header,
    /// The entries, in build order (simulated, then mirrored, then imported).
    pub entries: Vec<Entry>,
}

/// Why a database cannot be read, written or used.
#[derive(Debug, thiserror::Error)]
pub enum DatabaseError {
    /// The file cannot be read.
    #[error("cannot read database {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file cannot be written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// The file does not start with the database magic.
    #[error(
        "{path} is not a magplan shape database (it does not start with `MAGPLAN-SHAPEDB`); build one with `magplan db build --out FILE`"
    )]
    NotADatabase {
        /// The file.
        path: PathBuf,
    },
    /// The file's layout version is not this magplan's.
    #[error(
        "{path} has database format version {found}, this magplan reads version {expected}; rebuild it with `magplan db build`"
    )]
    FormatVersion {
        /// The file.
        path: PathBuf,
        /// Version in the file.
        found: u32,
        /// Version this build reads.
        expected: u32,
    },
    /// The file is truncated or damaged.
    #[error("{path} is damaged ({reason}); rebuild it with `magplan db build`")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What failed to decode.
        reason: String,
    },
    /// The file was built for another robot.
    #[error(
        "{path} was built for another robot ({detail}); rebuild it for this robot with `magplan db build --robot FILE`"
    )]
    RobotMismatch {
        /// The file.
        path: PathBuf,
        /// The first value that differs.
        detail: String,
    },
    /// The file was built for a rig with other magnets, gap or field limit.
    #[error(
        "{path} was built for another rig ({detail}); rebuild it for this rig with `magplan db build --rig FILE`"
    )]
    RigMismatch {
        /// The file.
        path: PathBuf,
        /// The first value that differs.
        detail: String,
    },
    /// The file was built with another model or model settings.
    #[error(
        "{path} was built with another model ({detail}); rebuild it with this magplan's `magplan db build`"
    )]
    ModelMismatch {
        /// The file.
        path: PathBuf,
        /// The first value that differs.
        detail: String,
    },
}

impl Database {
    /// The file's bytes (deterministic: equal databases give equal bytes).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = MAGIC.to_vec();
        // Encoding plain structs and vectors into a Vec cannot fail.
        out.extend(postcard::to_stdvec(&FORMAT_VERSION).expect("u32 encodes"));
        out.extend(postcard::to_stdvec(&self.header).expect("header encodes"));
        out.extend(postcard::to_stdvec(&self.entries).expect("entries encode"));
        out
    }

    /// Decodes a file's bytes; `path` names the file in errors.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Database, DatabaseError> {
        let path_buf = || path.to_path_buf();
        let body = bytes
            .strip_prefix(MAGIC.as_slice())
            .ok_or_else(|| DatabaseError::NotADatabase { path: path_buf() })?;
        let corrupt = |what: &str, e: postcard::Error| DatabaseError::Corrupt {
            path: path_buf(),
            reason: format!("{what}: {e}"),
        };
        let (version, rest) =
            postcard::take_from_bytes::<u32>(body).map_err(|e| corrupt("format version", e))?;
        if version != FORMAT_VERSION {
            return Err(DatabaseError::FormatVersion {
                path: path_buf(),
                found: version,
                expected: FORMAT_VERSION,
            });
        }
        let (header, rest) =
            postcard::take_from_bytes::<Header>(rest).map_err(|e| corrupt("header", e))?;
        let (entries, rest) =
            postcard::take_from_bytes::<Vec<Entry>>(rest).map_err(|e| corrupt("entries", e))?;
        if !rest.is_empty() {
            return Err(DatabaseError::Corrupt {
                path: path_buf(),
                reason: format!("{} unexpected bytes after the entries", rest.len()),
            });
        }
        Ok(Database { header, entries })
    }

    /// Writes the database atomically (never a partly written file).
    pub fn save(&self, path: &Path) -> Result<(), DatabaseError> {
        Ok(write_atomic_bytes(path, &self.to_bytes())?)
    }

    /// Reads a database for inspection, whatever it was built for (see [`Database::load_for`]).
    pub fn load(path: &Path) -> Result<Database, DatabaseError> {
        let bytes = std::fs::read(path).map_err(|source| DatabaseError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Database::from_bytes(&bytes, path)
    }

    /// Reads a database and refuses it unless it was built for `robot_json`, a rig like
    /// `rig_json` (see [`Database::check_rig`]) and `model`.
    pub fn load_for(
        path: &Path,
        robot_json: &str,
        rig_json: &str,
        model: &ModelSettings,
    ) -> Result<Database, DatabaseError> {
        let db = Database::load(path)?;
        db.check_compatible(path, robot_json, model)?;
        db.check_rig(path, rig_json)?;
        Ok(db)
    }

    /// Refuses a database built for another robot or model; the error names the first
    /// differing value.
    pub fn check_compatible(
        &self,
        path: &Path,
        robot_json: &str,
        model: &ModelSettings,
    ) -> Result<(), DatabaseError> {
        let parse = |s: &str| serde_json::from_str::<serde_json::Value>(s).ok();
        match (parse(&self.header.robot_json), parse(robot_json)) {
            (Some(file), Some(want)) => {
                if let Some(detail) = first_difference("robot", &file, &want) {
                    return Err(DatabaseError::RobotMismatch {
                        path: path.to_path_buf(),
                        detail,
                    });
                }
            }
            _ if self.header.robot_json != robot_json => {
                return Err(DatabaseError::RobotMismatch {
                    path: path.to_path_buf(),
                    detail: "robot descriptions differ".into(),
                });
            }
            _ => {}
        }
        let as_value = |m: &ModelSettings| serde_json::to_value(m).expect("settings encode");
        if let Some(detail) =
            first_difference("model", &as_value(&self.header.model), &as_value(model))
        {
            return Err(DatabaseError::ModelMismatch {
                path: path.to_path_buf(),
                detail,
            });
        }
        Ok(())
    }

    /// Refuses a database built for a rig whose magnets (size, remanence, in arm order),
    /// magnet height, minimum gap or electromagnet limit differ from `rig_json`'s: those
    /// change the entries. Arm bases and reach do not (entries are in the robot's base
    /// frame; the planner checks reach).
    pub fn check_rig(&self, path: &Path, rig_json: &str) -> Result<(), DatabaseError> {
        let relevant = |text: &str| {
            let v: serde_json::Value = serde_json::from_str(text).unwrap_or_default();
            serde_json::json!({
                "magnets": v["arms"].as_array().map(|a| a.iter().map(|arm| arm["magnet"].clone()).collect::<Vec<_>>()),
                "magnet_height_mm": v["magnet_height_mm"],
                "min_magnet_gap_mm": v["min_magnet_gap_mm"],
                "electromagnet_max_field_mT": v["electromagnet"]["max_field_mT"],
            })
        };
        match first_difference("rig", &relevant(&self.header.rig_json), &relevant(rig_json)) {
            Some(detail) => Err(DatabaseError::RigMismatch {
                path: path.to_path_buf(),
                detail,
            }),
            None => Ok(()),
        }
    }
}

/// The first place two JSON values differ, as `where: file X, expected Y`.
fn first_difference(
    at: &str,
    file: &serde_json::Value,
    want: &serde_json::Value,
) -> Option<String> {
    use serde_json::Value;
    match (file, want) {
        (Value::Object(a), Value::Object(b)) => {
            let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
            keys.sort();
            keys.dedup();
            keys.into_iter().find_map(|k| match (a.get(k), b.get(k)) {
                (Some(x), Some(y)) => first_difference(&format!("{at}.{k}"), x, y),
                (x, y) => Some(format!(
                    "{at}.{k}: file has {}, expected {}",
                    x.map_or("nothing".into(), Value::to_string),
                    y.map_or("nothing".into(), Value::to_string)
                )),
            })
        }
        (Value::Array(a), Value::Array(b)) if a.len() == b.len() => a
            .iter()
            .zip(b)
            .enumerate()
            .find_map(|(i, (x, y))| first_difference(&format!("{at}[{i}]"), x, y)),
        (Value::Number(a), Value::Number(b)) if a.as_f64() == b.as_f64() => None,
        (a, b) if a == b => None,
        (a, b) => Some(format!("{at}: file has {a}, expected {b}")),
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::database::entry::{Actuation, MagnetPose, Provenance};

    pub(crate) fn sample() -> Database {
        let entry = |i: usize| Entry {
            family: Family::ALL[i % Family::ALL.len()],
            actuation: Actuation {
                magnets: vec![MagnetPose {
                    position_mm: [i as f64 * 0.1, -20.0],
                    direction_deg: -90.0,
                }],
                em_field_mt: [0.1 * i as f64, 0.0],
            },
            class: (i % 10) as u8 + 1,
            tda_deg: i as f64 * 1.1 - 50.0,
            tip_angle_deg: i as f64 * 0.7,
            centerline_mm: vec![[0.0, 0.0], [12.5, 0.1 * i as f32], [25.0, 0.3]],
            provenance: Provenance::Simulated,
        };
        Database {
            header: Header {
                magplan_version: "test".into(),
                robot_json: r#"{"sections":[{"length_mm":25.0,"youngs_modulus_kPa":150.0}]}"#
                    .into(),
                rig_json: "{}".into(),
                model: ModelSettings {
                    model_version: MODEL_VERSION,
                    field_model: "exact".into(),
                    free_length_mm: 25.0,
                    max_element_mm: 0.5,
                    min_elements: 20,
                    tolerance_rad: 1e-10,
                    body_gap_check_mm: 20.0,
                },
                sweep: Some(SweepSettings::default()),
                families: vec![FamilySummary {
                    family: Family::EmOnly,
                    conditions: 3,
                    accepted: 2,
                    mirrored: 2,
                    rejected: RejectionCounts {
                        unstable: 1,
                        ..Default::default()
                    },
                }],
            },
            entries: (0..50).map(entry).collect(),
        }
    }

    #[test]
    fn round_trips_byte_for_byte() {
        let db = sample();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("shapes.db");
        db.save(&path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let back = Database::load(&path).unwrap();
        assert_eq!(back, db);
        assert_eq!(back.to_bytes(), bytes);
    }

    #[test]
    fn wrong_files_are_named_and_refused() {
        let p = Path::new("x.db");
        let err = Database::from_bytes(b"{\"not\": \"a db\"}", p).unwrap_err();
        assert!(matches!(err, DatabaseError::NotADatabase { .. }), "{err}");
        let mut bytes = sample().to_bytes();
        bytes[MAGIC.len()] = 9; // format version 9
        let err = Database::from_bytes(&bytes, p).unwrap_err();
        assert!(err.to_string().contains("format version 9"), "{err}");
        let good = sample().to_bytes();
        let err = Database::from_bytes(&good[..good.len() - 7], p).unwrap_err();
        assert!(matches!(err, DatabaseError::Corrupt { .. }), "{err}");
    }

    #[test]
    fn another_robot_or_model_is_refused_naming_the_difference() {
        let db = sample();
        let p = Path::new("shapes.db");
        let model = db.header.model.clone();
        let same_robot = r#"{"sections":[{"youngs_modulus_kPa":150,"length_mm":25}]}"#;
        db.check_compatible(p, same_robot, &model).unwrap();
        let stiffer = r#"{"sections":[{"length_mm":25.0,"youngs_modulus_kPa":180.0}]}"#;
        let err = db.check_compatible(p, stiffer, &model).unwrap_err();
        let text = err.to_string();
        assert!(matches!(err, DatabaseError::RobotMismatch { .. }));
        assert!(
            text.contains("robot.sections[0].youngs_modulus_kPa: file has 150.0, expected 180.0"),
            "{text}"
        );
        let newer = ModelSettings {
            model_version: MODEL_VERSION + 1,
            ..model.clone()
        };
        let err = db.check_compatible(p, same_robot, &newer).unwrap_err();
        assert!(err.to_string().contains("model.model_version"), "{err}");
        let dipole = ModelSettings {
            field_model: "dipole".into(),
            ..model
        };
        let err = db.check_compatible(p, same_robot, &dipole).unwrap_err();
        assert!(err.to_string().contains("field_model"), "{err}");
    }
}
