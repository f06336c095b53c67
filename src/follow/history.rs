//! A run's history (`DIR/history.json`, format `magplan.history/1`): every frame measured
//! so far in a closed-loop run, each with its step, insertion, the condition the rig held
//! (as plan.json writes it) and the measured free part, and the identity of the plan the
//! run follows, so that a history from another plan is refused.

use std::path::Path;

use nalgebra::Point2;
use serde::{Deserialize, Serialize};

use crate::report::{PlanFile, PlanMagnet, PlanStep};

/// The format name of `history.json`.
pub const HISTORY_FORMAT: &str = "magplan.history/1";

/// Why a history cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum HistoryError {
    /// The file cannot be read.
    #[error("cannot read run history {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Cause.
        #[source]
        source: std::io::Error,
    },
    /// Not a valid history.
    #[error(
        "{path}: not a valid {HISTORY_FORMAT} run history ({message}); remove it to start a new run"
    )]
    Parse {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// The history belongs to another plan.
    #[error(
        "{path} is the history of another plan (plan id {found}, this plan's is {expected}); \
         give the plan this run started from, or another --out DIR to start a new run"
    )]
    OtherPlan {
        /// The file.
        path: String,
        /// The id the history records.
        found: String,
        /// The id of the plan given.
        expected: String,
    },
}

/// One measured frame of the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HistoryFrame {
    /// The frame file as given.
    pub frame: String,
    /// The plan step (its `index`) the frame shows the robot after.
    pub step: usize,
    /// Insertion depth of the frame.
    pub insertion_mm: f64,
    /// The magnets of the condition the rig held (as in plan.json).
    pub magnets: Vec<PlanMagnet>,
    /// The electromagnet's field of that condition.
    #[serde(rename = "em_field_mT")]
    pub em_field_mt: [f64; 3],
    /// The measured free part, base to tip, in the phantom frame.
    pub centerline_mm: Vec<[f64; 2]>,
}

impl HistoryFrame {
    /// A frame of `step` at `insertion` (m) with its measured free part (m).
    pub fn new(frame: &str, step: &PlanStep, insertion: f64, centerline: &[Point2<f64>]) -> Self {
        Self {
            frame: frame.to_string(),
            step: step.index,
            insertion_mm: insertion * 1e3,
            magnets: step.magnets.clone(),
            em_field_mt: step.em_field_mt,
            centerline_mm: centerline.iter().map(|p| [p.x * 1e3, p.y * 1e3]).collect(),
        }
    }

    /// The measured free part, m.
    pub fn centerline(&self) -> Vec<Point2<f64>> {
        self.centerline_mm
            .iter()
            .map(|p| Point2::new(p[0] * 1e-3, p[1] * 1e-3))
            .collect()
    }
}

/// The last refit, where the next one starts (file units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HistoryRefit {
    /// Tip stiffness over its nominal value.
    pub stiffness_factor: f64,
    /// Tip magnetisation over its nominal value.
    pub magnetization_factor: f64,
    /// In-plane background field.
    #[serde(rename = "background_field_mT")]
    pub background_field_mt: [f64; 2],
}

/// `history.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct History {
    /// [`HISTORY_FORMAT`].
    pub format: String,
    /// The identity of the plan the run follows ([`plan_id`]).
    pub plan_id: String,
    /// Every frame so far, in the order measured.
    pub frames: Vec<HistoryFrame>,
    /// The last refit (absent before the first).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refit: Option<HistoryRefit>,
}

impl History {
    /// An empty history of the plan with id `plan_id`.
    pub fn new(plan_id: &str) -> Self {
        Self {
            format: HISTORY_FORMAT.into(),
            plan_id: plan_id.into(),
            frames: Vec::new(),
            refit: None,
        }
    }

    /// The history at `path` for the plan `plan_id`: `None` when there is none yet.
    pub fn read(path: &Path, plan_id: &str) -> Result<Option<Self>, HistoryError> {
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(source) => {
                return Err(HistoryError::Io {
                    path: path.display().to_string(),
                    source,
                });
            }
        };
        let parse = |message: String| HistoryError::Parse {
            path: path.display().to_string(),
            message,
        };
        let h: History = serde_json::from_str(&text).map_err(|e| parse(e.to_string()))?;
        if h.format != HISTORY_FORMAT {
            return Err(parse(format!("format is {:?}", h.format)));
        }
        if h.plan_id != plan_id {
            return Err(HistoryError::OtherPlan {
                path: path.display().to_string(),
                found: h.plan_id,
                expected: plan_id.into(),
            });
        }
        Ok(Some(h))
    }

    /// Adds `frame`; a frame of the same step and insertion (measured again) replaces the
    /// earlier one.
    pub fn push(&mut self, frame: HistoryFrame) {
        self.frames.retain(|f| {
            !(f.step == frame.step && (f.insertion_mm - frame.insertion_mm).abs() < 1e-9)
        });
        self.frames.push(frame);
    }

    /// The file's text.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a history serialises")
    }
}

/// The identity of a plan: a 64-bit FNV-1a hash of its steps' JSON, in hex. Two plans with
/// the same steps (conditions, samples, moves) have the same id.
pub fn plan_id(file: &PlanFile) -> String {
    let text = serde_json::to_string(&file.steps).expect("steps serialise");
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn history_round_trips_and_refuses_another_plan() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("history.json");
        let mut h = History::new("00aa");
        h.push(HistoryFrame {
            frame: "f1.png".into(),
            step: 1,
            insertion_mm: 20.0,
            magnets: vec![],
            em_field_mt: [1.0, 0.0, 0.0],
            centerline_mm: vec![[0.0, 0.0], [1.0, 0.5]],
        });
        let mut again = h.frames[0].clone();
        again.centerline_mm[1] = [1.0, 0.6];
        h.push(again);
        assert_eq!(
            h.frames.len(),
            1,
            "the same frame measured again replaces it"
        );
        std::fs::write(&path, h.to_json()).unwrap();
        assert_eq!(History::read(&path, "00aa").unwrap(), Some(h));
        let e = History::read(&path, "00bb").unwrap_err();
        assert!(matches!(e, HistoryError::OtherPlan { .. }), "{e}");
        assert!(
            History::read(&dir.path().join("none.json"), "00aa")
                .unwrap()
                .is_none()
        );
    }
}
