//! What the robust examples share: a plan made and written as `magplan plan` writes it
//! (with its re-solved robust figures), and `magplan check`'s verdict of it.

use std::path::Path;
use std::time::Instant;

use magplan::check::{CheckSettings, CheckSummary, PlanRun, check};
use magplan::phantom::Phantom;
use magplan::plan::export::{
    PhantomInfo, record_lumen_clearances, record_robustness, to_plan_file,
};
use magplan::plan::robustness::plan_robustness;
use magplan::plan::{NoProgress, PlanSettings, plan};
use magplan::report::PlanFile;
use magplan::rig::Rig;
use magplan::robust::Uncertainty;
use magplan::rod::Robot;

/// Plans `phantom` (loaded from `image`) with `settings`, writes plan.json to `out` and
/// returns it, printing how long the planning and the robust re-solve took.
pub fn plan_and_write(
    phantom: &Phantom,
    image: &str,
    robot: &Robot,
    rig: &Rig,
    settings: &PlanSettings,
    out: &Path,
) -> PlanFile {
    let planned = plan(phantom, robot, rig, settings, &NoProgress).expect("the phantom plans");
    let t = Instant::now();
    let robust = plan_robustness(&planned, phantom, robot, rig, settings);
    let robust_s = t.elapsed().as_secs_f64();
    let mut file = to_plan_file(
        &planned,
        &PhantomInfo::of(phantom, image),
        robot,
        rig,
        settings,
    );
    record_lumen_clearances(&mut file, &planned, rig, phantom);
    record_robustness(&mut file, &robust, &settings.uncertainty);
    file.write(out).expect("plan.json written");
    let sm = &file.summary;
    println!(
        "{} plan (objective {}): planned in {:.1} s, robust re-solve {robust_s:.1} s; nominal mean {:.2} mm, worst {:.2} mm; robust mean {:.2} mm, worst {:.2} mm",
        out.display(),
        settings.objective,
        sm.planning_time_s,
        sm.mean_min_wall_distance_mm,
        sm.worst_min_wall_distance_mm,
        sm.robust_mean_min_wall_distance_mm.unwrap_or(f64::NAN),
        sm.robust_worst_min_wall_distance_mm.unwrap_or(f64::NAN),
    );
    file
}

/// `magplan check`'s summary of the plan at `path` over `draws` draws from `set`, run with
/// `robot` (plan.json's own when `None`); and the seconds it took.
pub fn check_summary(
    file: &PlanFile,
    path: &Path,
    robot: Option<Robot>,
    set: &Uncertainty,
    draws: usize,
) -> (CheckSummary, f64) {
    let t = Instant::now();
    let run = PlanRun::new(file, path, robot, None).expect("the plan runs");
    let settings = CheckSettings {
        draws,
        ..CheckSettings::default()
    };
    let runs = check(&run, set, &settings, &|| {});
    let secs = t.elapsed().as_secs_f64();
    (
        runs.to_file(path, &run.steps, set, &settings, secs).summary,
        secs,
    )
}
