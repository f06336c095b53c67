//! `magplan measure --run FRAMES.csv --plan plan.json --out DIR`: every frame of a rig run
//! measured (in parallel) against its plan step; DIR/run.csv and DIR/run.png written as a
//! set. Every input is checked before DIR is touched: a frame that is missing, of another
//! size than the phantom image, or of a step the plan lacks exits 2 and leaves DIR as it was.

use std::path::Path;

use anyhow::anyhow;
use indicatif::{ProgressBar, ProgressStyle};
use magplan::measure::{
    Comparison, RunFrame, RunRow, read_plan, read_run_frames, run_csv, run_picture,
};
use magplan::report::pictures::png_bytes;
use magplan::report::write_set;
use rayon::prelude::*;

use super::{Args, Setup, read_gray, read_sidecar};
use crate::exit::{Failure, bad_input, internal};

/// Runs `measure --run`.
pub fn run(args: &Args, list: &Path) -> Result<(), Failure> {
    let (Some(plan_path), Some(out)) = (&args.plan, &args.out) else {
        return Err(bad_input(anyhow!(
            "--run needs --plan plan.json and --out DIR"
        )));
    };
    let frames = read_run_frames(list).map_err(bad_input)?;
    let plan = read_plan(plan_path).map_err(bad_input)?;
    for f in &frames {
        plan.step(f.step).map_err(|e| {
            bad_input(anyhow!(
                "{} line {} ({}): {e}",
                list.display(),
                f.line,
                f.name
            ))
        })?;
    }
    let setup = Setup::load(
        args.phantom.as_deref(),
        args.mm_per_px,
        Some((plan_path.as_path(), plan.phantom.as_ref())),
        None,
        None,
    )?;
    let bar = ProgressBar::new(frames.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("measure [{bar:30}] {pos}/{len} frames {elapsed}")
            .map_err(|e| internal(anyhow!("progress bar template: {e}")))?
            .progress_chars("=> "),
    );
    let rows: Vec<Result<RunRow, Failure>> = frames
        .par_iter()
        .map(|f| {
            let row = measure_one(&setup, &plan, f, list);
            bar.inc(1);
            row
        })
        .collect();
    bar.finish_and_clear();
    let rows = rows.into_iter().collect::<Result<Vec<_>, _>>()?;
    let radius = 0.5 * setup.settings.body_diameter;
    let png = png_bytes(&run_picture(&rows, radius)).map_err(internal)?;
    let csv = run_csv(&rows);
    write_set(out, &[("run.csv", csv.as_bytes()), ("run.png", &png)]).map_err(internal)?;
    print_summary(&rows, radius, out);
    Ok(())
}

/// Measures one listed frame against the plan's sample at its insertion.
fn measure_one(
    setup: &Setup,
    plan: &magplan::measure::PredictedPlan,
    f: &RunFrame,
    list: &Path,
) -> Result<RunRow, Failure> {
    let at = |e: anyhow::Error| bad_input(anyhow!("{} line {}: {e:#}", list.display(), f.line));
    let samples = plan.step(f.step).map_err(|e| at(e.into()))?;
    let image = read_gray(&f.frame, "frame").map_err(at)?;
    let sidecar = read_sidecar(&f.frame).map_err(at)?;
    let (frame, _) = setup
        .frame(&f.frame, image, sidecar.as_ref())
        .map_err(|e| match e {
            Failure::BadInput(e) => at(e),
            other => other,
        })?;
    let (m, sample, _) = setup
        .measure(&frame, Some(samples), Some(f.insertion), None)
        .map_err(|e| at(anyhow!("{}: {e}", f.frame.display())))?;
    let sample = sample.expect("a plan step gives a sample");
    Ok(RunRow::new(f, &m, &Comparison::new(f.step, sample, &m)))
}

/// One line per frame and the run's totals on the console.
fn print_summary(rows: &[RunRow], radius: f64, out: &Path) {
    println!(
        "{:>4} {:>9} {:>8} {:>5} {:>7} {:>9} {:>9} {:>8}  frame",
        "step", "insert_mm", "tda_deg", "class", "margin", "clear_mm", "plan_mm", "dev_mm"
    );
    let mm = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{:.3}", v * 1e3));
    for r in rows {
        let margin = r
            .class_margin
            .map_or("-".to_string(), |v| format!("{:.0}%", 100.0 * v));
        println!(
            "{:>4} {:>9.2} {:>8.2} {:>5} {:>7} {:>9} {:>9} {:>8.3}  {}{}",
            r.step,
            r.insertion * 1e3,
            r.tda_rad.to_degrees(),
            r.class,
            margin,
            mm(r.free_min_wall),
            mm(r.planned_min_wall),
            r.deviation_max * 1e3,
            r.frame,
            if r.touches(radius) { "  TOUCHES" } else { "" }
        );
    }
    let touching = rows.iter().filter(|r| r.touches(radius)).count();
    let matches = rows
        .iter()
        .filter(|r| r.planned_class == Some(r.class))
        .count();
    let worst = rows.iter().map(|r| r.deviation_max).fold(0.0, f64::max);
    println!(
        "{} frames: {touching} touch a wall, class as planned in {matches}, largest deviation from the plan's shape {:.3} mm; wrote {}/run.csv and run.png",
        rows.len(),
        worst * 1e3,
        out.display()
    );
}
