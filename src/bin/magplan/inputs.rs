//! What several commands take: the robot and rig files (`--robot`, `--rig`), and the
//! planner's options (`--max-steps`, `--beam`).

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use magplan::plan::segment::StepMean;
use magplan::plan::{Objective, PlanSettings};
use magplan::rig::Rig;
use magplan::robust::Uncertainty;
use magplan::rod::Robot;

use crate::exit::{Failure, bad_input};

/// The robot from `path`, or the built-in default robot; bad files are bad input.
pub fn read_robot(path: Option<&Path>) -> Result<Robot, Failure> {
    let Some(path) = path else {
        return Ok(Robot::default());
    };
    let text = std::fs::read_to_string(path)
        .map_err(|e| bad_input(anyhow!("cannot read robot file {}: {e}", path.display())))?;
    Robot::from_json_str(&text)
        .map_err(|e| bad_input(anyhow!("robot file {}: {e}", path.display())))
}

/// The rig from `path`, or the built-in default rig (the seed's); bad files are bad input.
pub fn read_rig(path: Option<&Path>) -> Result<Rig, Failure> {
    match path {
        None => Ok(Rig::default()),
        Some(path) => Rig::from_file(path).map_err(bad_input),
    }
}

/// The uncertainty set from `path` (`uncertainty.json`, SPEC §8), or the SPEC defaults;
/// bad files (unknown keys, negative or non-finite values) are bad input naming the key.
pub fn read_uncertainty(path: Option<&Path>) -> Result<Uncertainty, Failure> {
    match path {
        None => Ok(Uncertainty::default()),
        Some(path) => Uncertainty::from_file(path).map_err(bad_input),
    }
}

/// Parses `X,Y` (mm).
pub fn parse_point_mm(s: &str) -> Result<[f64; 2], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let bad = || format!("expected two numbers in mm as X,Y (e.g. -59.9,0), got {s:?}");
    if parts.len() != 2 {
        return Err(bad());
    }
    let x: f64 = parts[0].parse().map_err(|_| bad())?;
    let y: f64 = parts[1].parse().map_err(|_| bad())?;
    if !(x.is_finite() && y.is_finite()) {
        return Err(bad());
    }
    Ok([x, y])
}

/// `--robot` and `--rig`, for every command that simulates.
#[derive(Debug, clap::Args)]
pub struct RobotRigArgs {
    /// Robot description (robot.json: sections of length, diameter, stiffness and
    /// magnetisation; docs/formats.md); default: the built-in robot, a 100 mm body and the
    /// 25 mm magnetic tip. Give the calibrated one (`magplan calibrate --out`) for real plans.
    #[arg(long, value_name = "FILE")]
    pub robot: Option<PathBuf>,
    /// Rig description (rig.json: arms, their reach and magnets, the minimum magnet gap, the
    /// electromagnet; docs/formats.md); default: the seed's rig.
    #[arg(long, value_name = "FILE")]
    pub rig: Option<PathBuf>,
}

impl RobotRigArgs {
    /// Reads and validates the robot.
    pub fn robot(&self) -> Result<Robot, Failure> {
        read_robot(self.robot.as_deref())
    }

    /// Reads and validates the rig.
    pub fn rig(&self) -> Result<Rig, Failure> {
        read_rig(self.rig.as_deref())
    }
}

/// `--max-steps`, `--beam`, `--step-mean`, `--objective` and `--uncertainty`, for every
/// command that plans.
#[derive(Debug, clap::Args)]
pub struct PlannerArgs {
    /// Largest number of steps of each plan. More steps let each hold its condition over
    /// less of a bend; fewer mean fewer magnet moves on the rig.
    #[arg(long, value_name = "N", default_value_t = 20)]
    pub max_steps: usize,
    /// Partial plans carried through the final pass: 1 takes each step's best candidate;
    /// N also makes runners-up and keeps the N best plans (fewest broken moves, then
    /// fewest samples on walls something holds clear, then the largest sum of step
    /// minima), at about N times the final pass's time. Use 2 when a slightly clearer
    /// plan is worth a longer run; more than 2 rarely adds anything (BENCHMARKS.md).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub beam: usize,
    /// How the step layout's mean weighs the steps, after the worst step: `by-length`
    /// (each by the share of the insertion it covers, so the step budget goes to the
    /// bends) or `per-step` (each once: the plain mean the summary reports). `per-step`
    /// raises that mean by cutting easy straight stretches into short steps, and usually
    /// lowers the worst step; keep the default unless the plain mean is what you are
    /// judged on (figures in BENCHMARKS.md).
    #[arg(long, value_name = "MEAN", default_value = "by-length")]
    pub step_mean: StepMean,
    /// What the planner maximises: `robust` (the first-order worst case over the
    /// uncertainty set, near-fold samples re-solved) or `nominal` (the nominal model's
    /// clearance: in about 0.6 of the time, a plan clearer in the model that the rig's
    /// errors undo more often; `magplan check` measures both). The reported samples are
    /// nominal either way.
    #[arg(long, value_name = "OBJECTIVE", default_value = "robust")]
    pub objective: Objective,
    /// Uncertainty set (uncertainty.json, SPEC §8); default: the SPEC's defaults. Its known
    /// background field is added to every field the planner computes.
    #[arg(long, value_name = "FILE")]
    pub uncertainty: Option<PathBuf>,
}

impl PlannerArgs {
    /// The default planner settings with these options; a zero is bad input.
    pub fn settings(&self) -> Result<PlanSettings, Failure> {
        if self.max_steps == 0 {
            return Err(bad_input(anyhow!("--max-steps is 0; give at least 1")));
        }
        if self.beam == 0 {
            return Err(bad_input(anyhow!(
                "--beam is 0; give at least 1 (1: each step takes its best candidate)"
            )));
        }
        Ok(PlanSettings {
            max_steps: self.max_steps,
            final_beam: self.beam,
            step_mean: self.step_mean,
            objective: self.objective,
            uncertainty: read_uncertainty(self.uncertainty.as_deref())?,
            ..PlanSettings::default()
        })
    }
}
