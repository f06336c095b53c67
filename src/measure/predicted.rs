//! The predicted shapes of a plan step, read from `plan.json` (`magplan.plan/1`, SPEC §6).
//!
//! Only the fields a measurement is compared with are read; everything else in the file
//! is ignored, so this reader follows the format without depending on the planner.

use std::path::{Path, PathBuf};

use nalgebra::Point2;
use serde::Deserialize;

/// `plan.json` cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum PlanReadError {
    /// The file cannot be read.
    #[error("cannot read plan {path}: {source}")]
    Read {
        /// The plan path.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// Not a `magplan.plan/1` file, or a field has the wrong type.
    #[error(
        "{path} is not a valid magplan.plan/1 file: {detail}; give the plan.json `magplan plan` wrote"
    )]
    Format {
        /// The plan path.
        path: PathBuf,
        /// What is wrong (serde's message names line and column).
        detail: String,
    },
    /// The step is not in the plan.
    #[error(
        "{path} has no step {step} (its steps are {first}..={last}); give --step within that range"
    )]
    NoStep {
        /// The plan path.
        path: PathBuf,
        /// The step asked for.
        step: usize,
        /// First step index.
        first: usize,
        /// Last step index.
        last: usize,
    },
    /// The step has no samples with a centerline.
    #[error("{path}: step {step} has no sample with a centerline (at least two points)")]
    NoSamples {
        /// The plan path.
        path: PathBuf,
        /// The step.
        step: usize,
    },
}

#[derive(Debug, Deserialize)]
struct PlanFile {
    format: String,
    #[serde(default)]
    phantom: Option<PlanPhantom>,
    steps: Vec<PlanStep>,
}

/// The plan's phantom (SPEC §6 `phantom`).
#[derive(Debug, Clone, Deserialize, PartialEq)]
pub struct PlanPhantom {
    /// The image the plan was made on.
    #[serde(default)]
    pub image: Option<PathBuf>,
    /// Its scale, mm per pixel.
    #[serde(default)]
    pub mm_per_px: Option<f64>,
}

#[derive(Debug, Deserialize)]
struct PlanStep {
    index: usize,
    #[serde(default)]
    samples: Vec<SampleFile>,
}

#[derive(Debug, Deserialize)]
struct SampleFile {
    insertion_mm: f64,
    base_mm: [f64; 2],
    base_heading_deg: f64,
    centerline_mm: Vec<[f64; 2]>,
    #[serde(default)]
    tda_deg: Option<f64>,
    #[serde(default)]
    shape_class: Option<u8>,
    #[serde(default)]
    min_wall_distance_mm: Option<f64>,
}

/// One predicted equilibrium of a step, SI.
#[derive(Debug, Clone, PartialEq)]
pub struct PredictedSample {
    /// Insertion depth, m.
    pub insertion: f64,
    /// Clamp point, phantom frame, m.
    pub base: Point2<f64>,
    /// Clamp heading, rad.
    pub base_heading_rad: f64,
    /// Free-part centerline, base first, m.
    pub centerline: Vec<Point2<f64>>,
    /// The plan's TDA, rad.
    pub tda_rad: Option<f64>,
    /// The plan's shape class (1–10).
    pub shape_class: Option<u8>,
    /// The plan's minimum wall distance, m.
    pub min_wall_distance: Option<f64>,
}

/// A plan's predicted shapes, every step's (read by [`read_plan`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PredictedPlan {
    /// The file it was read from.
    pub path: PathBuf,
    /// The plan's phantom.
    pub phantom: Option<PlanPhantom>,
    /// (step index, its samples with a centerline), in the file's order.
    pub steps: Vec<(usize, Vec<PredictedSample>)>,
}

impl PredictedPlan {
    /// The samples of step `step`: an error naming the plan if it has no such step, or
    /// no sample with a centerline in it.
    pub fn step(&self, step: usize) -> Result<&[PredictedSample], PlanReadError> {
        let Some((_, samples)) = self.steps.iter().find(|(k, _)| *k == step) else {
            let first = self.steps.iter().map(|s| s.0).min().unwrap_or(0);
            let last = self.steps.iter().map(|s| s.0).max().unwrap_or(0);
            return Err(PlanReadError::NoStep {
                path: self.path.clone(),
                step,
                first,
                last,
            });
        };
        if samples.is_empty() {
            return Err(PlanReadError::NoSamples {
                path: self.path.clone(),
                step,
            });
        }
        Ok(samples)
    }
}

/// The samples of step `step` of a plan, and the plan's phantom.
pub fn read_plan_step(
    path: &Path,
    step: usize,
) -> Result<(Option<PlanPhantom>, Vec<PredictedSample>), PlanReadError> {
    let plan = read_plan(path)?;
    let samples = plan.step(step)?.to_vec();
    Ok((plan.phantom, samples))
}

/// Every step's predicted samples of a plan (`magplan.plan/1`).
pub fn read_plan(path: &Path) -> Result<PredictedPlan, PlanReadError> {
    let text = std::fs::read_to_string(path).map_err(|source| PlanReadError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let format = |detail: String| PlanReadError::Format {
        path: path.to_path_buf(),
        detail,
    };
    let plan: PlanFile = serde_json::from_str(&text).map_err(|e| format(e.to_string()))?;
    if plan.format != "magplan.plan/1" {
        return Err(format(format!(
            "its format is {:?}, not \"magplan.plan/1\"",
            plan.format
        )));
    }
    let steps = plan
        .steps
        .iter()
        .map(|st| Ok((st.index, step_samples(st, &format)?)))
        .collect::<Result<_, PlanReadError>>()?;
    Ok(PredictedPlan {
        path: path.to_path_buf(),
        phantom: plan.phantom,
        steps,
    })
}

/// A step's samples with a centerline (at least two points), SI.
fn step_samples(
    st: &PlanStep,
    format: &dyn Fn(String) -> PlanReadError,
) -> Result<Vec<PredictedSample>, PlanReadError> {
    let step = st.index;
    let mm = |p: &[f64; 2]| Point2::new(p[0] * 1e-3, p[1] * 1e-3);
    let mut samples = Vec::new();
    for (i, s) in st.samples.iter().enumerate() {
        let finite = s.insertion_mm.is_finite()
            && s.base_heading_deg.is_finite()
            && s.base_mm
                .iter()
                .chain(s.centerline_mm.iter().flatten())
                .all(|v| v.is_finite());
        if !finite {
            return Err(format(format!(
                "step {step} sample {i} has a value that is not a finite number"
            )));
        }
        if s.centerline_mm.len() < 2 {
            continue;
        }
        samples.push(PredictedSample {
            insertion: s.insertion_mm * 1e-3,
            base: mm(&s.base_mm),
            base_heading_rad: s.base_heading_deg.to_radians(),
            centerline: s.centerline_mm.iter().map(mm).collect(),
            tda_rad: s.tda_deg.map(f64::to_radians),
            shape_class: s.shape_class,
            min_wall_distance: s.min_wall_distance_mm.map(|v| v * 1e-3),
        });
    }
    Ok(samples)
}
