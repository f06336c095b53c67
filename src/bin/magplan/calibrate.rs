//! `magplan calibrate`: fit the robot's tip stiffness and magnetisation (and optionally a
//! strength factor per magnet) to TDAs measured on the rig.

use std::path::PathBuf;

use anyhow::anyhow;
use magplan::database::{CalibrationError, CalibrationSettings, calibrate, read_measurements};
use magplan::report::write_atomic_bytes;

use crate::db::ModelArgs;
use crate::exit::{Failure, bad_input, internal};

/// Arguments of `magplan calibrate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Measurements CSV (the columns of `magplan db import`).
    measurements: PathBuf,
    /// What to fit, comma-separated: stiffness, magnetization, magnet-strength (a strength
    /// factor per magnet: add it when the magnets' remanence is not known well).
    #[arg(long, value_delimiter = ',', default_value = "stiffness,magnetization")]
    fit: Vec<String>,
    /// Write the calibrated robot.json here.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    #[command(flatten)]
    model: ModelArgs,
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    let mut settings = CalibrationSettings {
        stiffness: false,
        magnetization: false,
        magnet_strength: false,
        ..CalibrationSettings::default()
    };
    for f in &args.fit {
        match f.trim() {
            "stiffness" => settings.stiffness = true,
            "magnetization" | "magnetisation" => settings.magnetization = true,
            "magnet-strength" => settings.magnet_strength = true,
            other => {
                return Err(bad_input(anyhow!(
                    "--fit: unknown parameter `{other}`; use stiffness, magnetization, magnet-strength"
                )));
            }
        }
    }
    let robot = args.model.robot()?;
    let rig = args.model.rig()?;
    let build = args.model.build_settings()?;
    let measurements = read_measurements(&args.measurements).map_err(bad_input)?;
    let report =
        calibrate(&robot, &rig, &build, &measurements, &settings).map_err(|e| match e {
            CalibrationError::Unsolvable { .. }
            | CalibrationError::NothingToFit
            | CalibrationError::Build(_) => {
                bad_input(anyhow!("{}: {e}", args.measurements.display()))
            }
            CalibrationError::Fit(_) => bad_input(anyhow!("{}: {e}", args.measurements.display())),
        })?;
    if let Some(out) = &args.out {
        write_atomic_bytes(out, report.robot.to_json_string().as_bytes()).map_err(internal)?;
    }
    println!(
        "{}",
        serde_json::to_string_pretty(&report).map_err(internal)?
    );
    Ok(())
}
