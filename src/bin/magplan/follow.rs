//! `magplan follow PLAN.json --frame FRAME --step K [--insertion MM] --out DIR`: the rig's
//! loop (SPEC §10). Measures the frame (the robot after step K), adds it to
//! DIR/history.json, refits the robot and room to the whole history, narrows the
//! uncertainty set and re-plans the steps after K from the measured shape; writes
//! DIR/history.json, DIR/plan.json and DIR/program.csv as one set. Every input is checked
//! before DIR is touched: bad input exits 2 and leaves DIR as it was.
//!
//! PLAN.json is the plan the run started from, every time; the steps the rig executes are
//! DIR/plan.json's once it exists (the step K of a later call is looked up there).

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use magplan::check::PlanRun;
use magplan::follow::{
    FollowError, FollowSettings, Followed, History, HistoryFrame, follow, plan_id,
};
use magplan::measure::read_plan;
use magplan::plan::Objective;
use magplan::report::program::{ProgramSettings, program_csv};
use magplan::report::{ArmFrame, PlanFile, write_set};

use crate::exit::{Failure, bad_input, internal};
use crate::inputs::{RobotRigArgs, read_uncertainty};
use crate::measure::{Setup, read_gray, read_sidecar};

/// Arguments of `magplan follow`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The plan the run started from (plan.json).
    pub plan: PathBuf,
    /// The camera frame of the robot after step K (PNG or JPEG; registered by its sidecar
    /// as for `magplan measure`).
    #[arg(long, value_name = "FRAME")]
    pub frame: PathBuf,
    /// The step (its `index`) the rig just executed.
    #[arg(long, value_name = "K")]
    pub step: usize,
    /// Insertion depth of the frame, mm (default: the step's last sample).
    #[arg(long, value_name = "MM", allow_hyphen_values = true)]
    pub insertion: Option<f64>,
    /// The run's directory: history.json, plan.json and program.csv.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Phantom image of the camera's view without the robot (default: the plan's image).
    #[arg(long, value_name = "IMAGE")]
    pub phantom: Option<PathBuf>,
    #[command(flatten)]
    pub models: RobotRigArgs,
    /// The prior uncertainty set (uncertainty.json, SPEC §8; default: the SPEC's, or the
    /// one `magplan calibrate` wrote).
    #[arg(long, value_name = "FILE")]
    pub uncertainty: Option<PathBuf>,
    /// What the re-plan maximises: `robust` (over the narrowed set) or `nominal`.
    #[arg(long, value_name = "OBJECTIVE", default_value = "robust")]
    pub objective: Objective,
    /// How many of the next steps get their condition refined (the others are re-solved
    /// for the refitted robot as they are).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub refine_steps: usize,
    /// How many of the next moves are planned again in full where the followed plan's
    /// legs are not clean for the refitted robot (0: every move along those legs; a move
    /// planned again as a path or relayed takes a few seconds).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub plan_moves: usize,
}

fn read_plan_file(path: &Path) -> Result<PlanFile, Failure> {
    PlanFile::read(path).map_err(bad_input)
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    if let Some(d) = args.insertion {
        if !(d.is_finite() && d > 0.0) {
            return Err(bad_input(anyhow!(
                "--insertion must be a positive number of mm, got {d}"
            )));
        }
    }
    if args.out.is_file() {
        return Err(bad_input(anyhow!(
            "--out {} is a file; give the run's directory",
            args.out.display()
        )));
    }
    let prior = read_uncertainty(args.uncertainty.as_deref())?;
    let original = read_plan_file(&args.plan)?;
    let id = plan_id(&original);
    let history_path = args.out.join("history.json");
    let history = History::read(&history_path, &id).map_err(bad_input)?;
    // The plan the rig is following: the last re-plan of this run, else the original.
    let followed_path = match &history {
        Some(_) if args.out.join("plan.json").is_file() => args.out.join("plan.json"),
        _ => args.plan.clone(),
    };
    let followed_file = read_plan_file(&followed_path)?;
    let robot = args
        .models
        .robot
        .as_ref()
        .map(|_| args.models.robot())
        .transpose()?;
    let rig = args
        .models
        .rig
        .as_ref()
        .map(|_| args.models.rig())
        .transpose()?;
    let run = PlanRun::new(&original, &args.plan, robot, rig).map_err(bad_input)?;
    let followed = run
        .steps_of(&followed_file, &followed_path)
        .map_err(bad_input)?;
    let Some(step) = followed_file.steps.iter().find(|s| s.index == args.step) else {
        let e = FollowError::NoStep {
            step: args.step,
            first: followed_file.steps.first().map_or(0, |s| s.index),
            last: followed_file.steps.last().map_or(0, |s| s.index),
        };
        return Err(bad_input(anyhow!("{}: {e}", followed_path.display())));
    };
    let insertion = args.insertion.map(|d| d * 1e-3).unwrap_or_else(|| {
        step.samples
            .last()
            .map_or(step.insertion_mm[1], |s| s.insertion_mm)
            * 1e-3
    });
    let measured = measure_frame(&args, &followed_path, insertion)?;
    let mut history = history.unwrap_or_else(|| History::new(&id));
    history.push(HistoryFrame::new(
        &args.frame.display().to_string(),
        step,
        insertion,
        &measured,
    ));
    let settings = FollowSettings {
        replan: magplan::follow::ReplanSettings {
            refine_steps: args.refine_steps,
            plan_moves: args.plan_moves,
            robust: args.objective == Objective::Robust,
            ..Default::default()
        },
        ..Default::default()
    };
    let done = follow(
        &run,
        &followed_file,
        &followed,
        &mut history,
        args.step,
        &prior,
        &settings,
    )
    .map_err(|e| match e {
        FollowError::Refit(_) => bad_input(anyhow!("{}: {e}", args.frame.display())),
        other => bad_input(anyhow!("{}: {other}", followed_path.display())),
    })?;
    let arms: Vec<ArmFrame> = run.rig.arms.iter().map(ArmFrame::from).collect();
    let program = ProgramSettings {
        park_height_mm: settings.replan.plan.transition.park_height * 1e3,
    };
    let csv = program_csv(&done.file, &arms, &program);
    write_set(
        &args.out,
        &[
            ("history.json", history.to_json().as_bytes()),
            ("plan.json", done.file.to_json().as_bytes()),
            ("program.csv", csv.as_bytes()),
        ],
    )
    .map_err(internal)?;
    println!("{}", console_line(&done, args.step, &args.out));
    Ok(())
}

/// The frame measured against the followed plan's step K, its free part (m).
fn measure_frame(
    args: &Args,
    plan_path: &Path,
    insertion: f64,
) -> Result<Vec<nalgebra::Point2<f64>>, Failure> {
    let plan = read_plan(plan_path).map_err(bad_input)?;
    let samples = plan.step(args.step).map_err(bad_input)?;
    let image = read_gray(&args.frame, "frame").map_err(bad_input)?;
    let sidecar = read_sidecar(&args.frame).map_err(bad_input)?;
    let setup = Setup::load(
        args.phantom.as_deref(),
        None,
        Some((plan_path, plan.phantom.as_ref())),
        None,
        None,
    )?;
    let (frame, _) = setup.frame(&args.frame, image, sidecar.as_ref())?;
    let (m, _, _) = setup
        .measure(&frame, Some(samples), Some(insertion), None)
        .map_err(|e| {
            bad_input(anyhow!(
                "frame {}: cannot be measured: {e}",
                args.frame.display()
            ))
        })?;
    Ok(m.free.centerline)
}

/// The one console line: the refit, the predicted next clearance, what changed.
fn console_line(done: &Followed, step: usize, out: &Path) -> String {
    let r = &done.refit;
    let kept: Vec<&str> = magplan::follow::PARAMETERS
        .iter()
        .zip(r.kept_prior)
        .filter(|(_, k)| *k)
        .map(|(n, _)| *n)
        .collect();
    let next = done.replanned.plan.steps.first();
    let next_index = done.replanned.indices.first().copied().unwrap_or(step + 1);
    let changed: Vec<String> = done
        .replanned
        .indices
        .iter()
        .zip(&done.replanned.changed)
        .filter(|(_, c)| **c)
        .map(|(i, _)| i.to_string())
        .collect();
    format!(
        "after step {step}, {} frame(s): stiffness x{:.3}, magnetisation x{:.3} (ratio {:.3}), background ({:.4}, {:.4}) mT, shapes within {:.3} mm (was {:.3}){}; step {next_index} predicted {:.2} mm from the walls; {}; refit {:.1} s, re-plan {:.1} s; wrote {}",
        r.frames,
        r.stiffness_factor,
        r.magnetization_factor,
        r.ratio(),
        r.background.x * 1e3,
        r.background.y * 1e3,
        r.rms * 1e3,
        r.rms_start * 1e3,
        if kept.is_empty() {
            String::new()
        } else {
            format!(", prior kept for {}", kept.join(", "))
        },
        next.map_or(f64::NAN, |s| s.min_clearance * 1e3),
        if changed.is_empty() {
            "conditions unchanged".to_string()
        } else {
            format!("condition changed in step {}", changed.join(", "))
        },
        done.refit_time_s,
        done.replanned.plan.planning_time_s,
        out.display()
    )
}
