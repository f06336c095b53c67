//! `magplan check PLAN.json`: the plan run again under random draws from the uncertainty
//! set, every step and move in order (SPEC §8); writes check.json and check.png as one set
//! and prints a table. Exit 0 whatever it finds: the numbers are the verdict.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::anyhow;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use magplan::check::{CheckFile, CheckSettings, PlanRun, check, check_picture};
use magplan::report::pictures::png_bytes;
use magplan::report::{PlanFile, PlanFileError, write_set};

use crate::exit::{Failure, bad_input, internal};
use crate::inputs::{read_rig, read_robot, read_uncertainty};

/// Arguments of `magplan check`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The plan.json to check (any, also one edited by hand).
    plan: PathBuf,
    /// Uncertainty set (uncertainty.json, SPEC §8); the SPEC defaults without it.
    #[arg(long, value_name = "FILE")]
    uncertainty: Option<PathBuf>,
    /// Check against this robot.json instead of the plan's own robot.
    #[arg(long, value_name = "FILE")]
    robot: Option<PathBuf>,
    /// Check on this rig.json instead of the plan's own rig.
    #[arg(long, value_name = "FILE")]
    rig: Option<PathBuf>,
    /// Random draws from the set.
    #[arg(
        long,
        visible_alias = "scenarios",
        value_name = "N",
        default_value_t = 200
    )]
    draws: usize,
    /// Seed of the draws (the same seed gives the same verdict).
    #[arg(long, value_name = "S", default_value_t = 1)]
    seed: u64,
    /// Output directory for check.json and check.png, written as one set (default: `check/`
    /// beside the plan).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    let started = Instant::now();
    if args.draws == 0 {
        return Err(bad_input(anyhow!(
            "--draws 0: give at least one draw (200 by default)"
        )));
    }
    let set = read_uncertainty(args.uncertainty.as_deref())?;
    let robot = args
        .robot
        .as_deref()
        .map(|p| read_robot(Some(p)))
        .transpose()?;
    let rig = args.rig.as_deref().map(|p| read_rig(Some(p))).transpose()?;
    let file = PlanFile::read(&args.plan).map_err(|e| match e {
        PlanFileError::Io { .. } | PlanFileError::Parse { .. } | PlanFileError::Format { .. } => {
            bad_input(e)
        }
    })?;
    let plan = PlanRun::new(&file, &args.plan, robot, rig).map_err(bad_input)?;
    let settings = CheckSettings {
        draws: args.draws,
        seed: args.seed,
    };
    let bar = ProgressBar::with_draw_target(Some(args.draws as u64), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template("check {bar:40} {pos}/{len} draws, {elapsed} (eta {eta})")
            .map_err(internal)?,
    );
    let runs = check(&plan, &set, &settings, &|| bar.inc(1));
    bar.finish_and_clear();
    let verdict = runs.to_file(
        &args.plan,
        &plan.steps,
        &set,
        &settings,
        started.elapsed().as_secs_f64(),
    );
    let png = png_bytes(&check_picture(&verdict)).map_err(internal)?;
    let out = args.out.clone().unwrap_or_else(|| {
        let beside = args
            .plan
            .parent()
            .map(|d| d.to_path_buf())
            .unwrap_or_default();
        beside.join("check")
    });
    let json = verdict.to_json();
    write_set(
        &out,
        &[("check.json", json.as_bytes()), ("check.png", &png)],
    )
    .map_err(internal)?;
    print_table(&verdict);
    println!("wrote {} (check.json, check.png)", out.display());
    Ok(())
}

/// One line per step and per move, then the summary.
fn print_table(v: &CheckFile) {
    println!(
        "{} draws from the set; wall distance [mm] nominal | median, 5th percentile, minimum | touching | per-depth bound (the best any condition found reaches at the step's depths alone, nominal)",
        v.draws
    );
    println!(
        "{:>10} {:>8} {:>8} {:>8} {:>8} {:>9} {:>8}",
        "", "nominal", "median", "p5", "min", "touching", "bound"
    );
    let line = |name: String, i: &magplan::check::CheckItem| {
        let d = &i.min_wall_distance_mm;
        let bound = i
            .bound_min_wall_distance_mm
            .map_or(String::new(), |b| format!("{b:.2}"));
        println!(
            "{name:>10} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>8.0}% {bound:>8}",
            i.nominal_min_wall_distance_mm,
            d.median,
            d.p5,
            d.min,
            100.0 * i.touching_share
        );
    };
    for (k, s) in v.steps.iter().enumerate() {
        line(format!("step {}", s.step), s);
        if let Some(m) = v.moves.get(k) {
            line("  move".into(), m);
        }
    }
    let s = &v.summary;
    println!(
        "touching in {:.1}% of draws (steps alone {:.1}%); mean nominal {:.2} mm, median {:.2} mm, \
         robust (5th percentile) {:.2} mm; robust worst step {:.2} mm, worst draw {:.2} mm; \
         unsound equilibria in {:.1}% of draws; {:.1} s",
        100.0 * s.touching_share,
        100.0 * s.steps_touching_share,
        s.nominal_mean_min_wall_distance_mm,
        s.median_mean_min_wall_distance_mm,
        s.robust_mean_min_wall_distance_mm,
        s.robust_worst_min_wall_distance_mm,
        s.worst_min_wall_distance_mm,
        100.0 * s.unsound_share,
        v.time_s
    );
}
