//! The calibrate → plan → check loop (issue 20 part 6): measurements of a robot 10% stiffer
//! than nominal (TDAs predicted for it, 0.3° of noise) → `calibrate` (its fitted robot and
//! the narrower uncertainty set it writes) → a plan with the calibrated robot and set, and
//! one with the nominal robot and the default set → each checked against the true robot
//! (its stiffness and magnetisation known exactly; the rig's errors, magnets, electromagnet
//! and background, drawn from the default set). Prints both verdicts.
//!
//! `cargo run --release --example calibrated_loop [IMAGE] [DRAWS] [OBJECTIVE] [OUT_DIR]`
//!
//! DRAWS default 200; OBJECTIVE `robust` (default) or `nominal`, for both plans; the plans
//! are written to OUT_DIR (default `out/calibrated_loop`) as `default_set.json` and
//! `calibrated.json`.

use std::path::{Path, PathBuf};

use magplan::database::{BuildSettings, CalibrationSettings, calibrate, scaled_robot};
use magplan::phantom::{Phantom, PhantomOverrides};
use magplan::plan::{Objective, PlanSettings};
use magplan::rig::Rig;
use magplan::robust::Uncertainty;
use magplan::rod::Robot;

#[path = "support/args.rs"]
mod args;
#[path = "../tests/calibration_support/mod.rs"]
mod calibration_support;
#[path = "support/robust_run.rs"]
mod robust_run;

/// The true robot's stiffness over the nominal one.
const TRUE_STIFFNESS: f64 = 1.1;

fn main() {
    let mut args = args::Args::new();
    let image = args.image();
    let draws = args.number(200.0) as usize;
    let objective: Objective = args.word("robust").parse().expect("robust or nominal");
    let dir = PathBuf::from(args.word("out/calibrated_loop"));
    std::fs::create_dir_all(&dir).expect("the output directory");
    let (nominal, rig) = (Robot::default(), Rig::default());
    let truth = scaled_robot(&nominal, TRUE_STIFFNESS, 1.0);

    let measurements = calibration_support::synthetic(TRUE_STIFFNESS, 1.0);
    let report = calibrate(
        &nominal,
        &rig,
        &BuildSettings::default(),
        &measurements,
        &CalibrationSettings::default(),
    )
    .expect("the calibration runs");
    let calibrated_set = report.uncertainty();
    println!(
        "calibrated from {} measurements: stiffness x{:.4} ± {:.4}, magnetisation x{:.4}{}; TDA RMSE {:.2}° → {:.2}°; set: stiffness ±{:.1}%, magnetisation ±{:.1}%",
        report.measurements,
        report.stiffness_factor,
        report.stiffness_factor_se.unwrap_or(f64::NAN),
        report.magnetization_factor,
        if report.ratio_only {
            " (held: only the ratio is identifiable)"
        } else {
            ""
        },
        report.rmse_before_deg,
        report.rmse_after_deg,
        100.0 * calibrated_set.stiffness_rel,
        100.0 * calibrated_set.magnetization_rel,
    );

    let phantom = Phantom::load(Path::new(&image), &PhantomOverrides::default()).expect("phantom");
    // The true robot is what the check runs; only the rig's errors are drawn.
    let rig_errors = Uncertainty {
        stiffness_rel: 0.0,
        magnetization_rel: 0.0,
        ..Uncertainty::default()
    };
    for (name, robot, set) in [
        ("default_set", &nominal, Uncertainty::default()),
        ("calibrated", &report.robot, calibrated_set.clone()),
    ] {
        let settings = PlanSettings {
            objective,
            uncertainty: set.clone(),
            ..PlanSettings::default()
        };
        let path = dir.join(format!("{name}.json"));
        let file = robust_run::plan_and_write(&phantom, &image, robot, &rig, &settings, &path);
        let (own, _) = robust_run::check_summary(&file, &path, None, &set, draws);
        let (true_run, secs) =
            robust_run::check_summary(&file, &path, Some(truth.clone()), &rig_errors, draws);
        for (what, sm) in [("its own robot and set", own), ("the true robot", true_run)] {
            println!(
                "  {name} plan, checked with {what} ({draws} draws): touching in {:.1}% of draws (steps alone {:.1}%), robust mean {:.2} mm, robust worst {:.2} mm, nominal mean {:.2} mm, worst draw {:.2} mm",
                100.0 * sm.touching_share,
                100.0 * sm.steps_touching_share,
                sm.robust_mean_min_wall_distance_mm,
                sm.robust_worst_min_wall_distance_mm,
                sm.nominal_mean_min_wall_distance_mm,
                sm.worst_min_wall_distance_mm,
            );
        }
        println!("  (the true-robot check took {secs:.1} s)");
    }
}
