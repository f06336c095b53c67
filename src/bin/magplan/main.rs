//! `magplan`: the command-line layer over the library. Each subcommand lives in its own
//! file and runs in three stages: parse (clap), validate (into library types, exit 2 on
//! bad input), work (library calls, exit 1 on internal failure).

mod bench;
mod calibrate;
mod centerline;
mod check;
mod db;
mod exit;
mod field;
mod follow;
mod inputs;
mod measure;
mod plan;
mod shape;

use clap::{Parser, Subcommand};

/// Plans contact-minimising navigation for fully soft continuum magnetic robots.
#[derive(Debug, Parser)]
#[command(name = "magplan", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Plan the steps that steer the robot through a phantom (the main job).
    Plan(plan::Args),
    /// Extract a phantom's centerline and half-width as CSV.
    Centerline(centerline::Args),
    /// Evaluate the field (and gradient) of magnets and the electromagnet at points.
    Field(field::Args),
    /// Solve the robot's equilibrium shape under given sources.
    Shape(shape::Args),
    /// Build, inspect, draw and extend the shape/TDA database.
    Db(db::Args),
    /// Fit the robot's stiffness and magnetisation to measured TDAs.
    Calibrate(calibrate::Args),
    /// Measure the robot in a camera frame: centerline, TDA, class, wall distance.
    Measure(measure::Args),
    /// Run a plan again under random draws from the uncertainty set: touching share and
    /// clearance spread per step and move.
    Check(check::Args),
    /// The rig's closed loop: measure the frame after step K, refit the robot to the run's
    /// frames and re-plan the steps after K.
    Follow(follow::Args),
    /// Plan every phantom of a directory with every strategy and compare them.
    Bench(bench::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Plan(a) => plan::run(a),
        Command::Centerline(a) => centerline::run(a),
        Command::Field(a) => field::run(a),
        Command::Shape(a) => shape::run(a),
        Command::Db(a) => db::run(a),
        Command::Calibrate(a) => calibrate::run(a),
        Command::Measure(a) => measure::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Check(a) => check::run(a),
        Command::Follow(a) => follow::run(a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(failure) => failure.report(),
    }
}
