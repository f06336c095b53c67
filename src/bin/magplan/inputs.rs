//! Reading the robot and rig files that several commands take (`--robot`, `--rig`).

use std::path::Path;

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
