//! Reading the robot and rig files that several commands take (`--robot`, `--rig`).

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use magplan::rig::Rig;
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
    /// Robot description (robot.json); default: the built-in robot of SPEC §3.
    #[arg(long, value_name = "FILE")]
    pub robot: Option<PathBuf>,
    /// Rig description (rig.json); default: the seed's rig of SPEC §3.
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
