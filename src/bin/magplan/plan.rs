//! `magplan plan` (SPEC §7): parse, validate (bad input → exit 2, nothing written), plan,
//! then write plan.json, plan.csv, program.csv and the pictures (the directory as a set,
//! [`OutputDir`]), and print a table.

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use image::GrayImage;
use indicatif::{ProgressBar, ProgressStyle};
use magplan::phantom::{Phantom, PhantomOverrides, builtin};
use magplan::plan::continuous::ContinuousSettings;
use magplan::plan::evolve::EvolveSettings;
use magplan::plan::export::{
    PhantomInfo, record_lumen_clearances, record_robustness, to_plan_file,
};
use magplan::plan::robustness::plan_robustness;
use magplan::plan::{PlanSettings, Progress, Strategy, plan};
use magplan::report::pictures::{
    Backdrop, PictureSettings, clearance_picture, hatch_keep_out, overview_picture, png_bytes,
    step_picture,
};
use magplan::report::program::{ProgramSettings, write_program_csv};
use magplan::report::{
    ArmFrame, CLEAR_ALONE_MARGIN_MM, KEEP_OUT_TOLERANCE_MM, OutputDir, OwnFiles, PLAN_FILES,
    PlanStep, write_atomic_bytes, write_plan_csv,
};
use magplan::rig::Rig;

use crate::exit::{Failure, bad_input, internal};
use crate::inputs::{PlannerArgs, RobotRigArgs, parse_point_mm};

/// Arguments of `magplan plan`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Phantom image (PNG or JPEG), with its sidecar beside it if any; default: the
    /// built-in serpentine (the shipped phantoms/serpentine.png and its sidecar, built into
    /// the binary, so it works from any directory).
    image: Option<PathBuf>,
    /// Output directory for plan.json, plan.csv and the pictures (default: out/<image stem>/).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// `--robot` and `--rig`.
    #[command(flatten)]
    inputs: RobotRigArgs,
    /// Sources to use: hybrid (two magnets + electromagnet), pm2, pm1 or em. The
    /// electromagnet may only be on while the whole free part (the 25 mm tip by default)
    /// lies inside its uniform sphere (15 mm radius by default, rig.json `electromagnet`):
    /// on a phantom whose path never stays that long inside it (the default serpentine),
    /// hybrid plans with the two magnets alone and em cannot steer; phantoms/tortuous.png
    /// is small enough to show what the electromagnet adds.
    #[arg(long, default_value = "hybrid")]
    strategy: Strategy,
    /// `--max-steps` and `--beam`.
    #[command(flatten)]
    planner: PlannerArgs,
    /// Search each weak step's conditions by differential evolution as well, and rank
    /// every move both straight and lifted: usually clearer plans, at some twenty times
    /// the default's time. Use it for a plan you will run on the rig, not while trying
    /// phantoms or settings.
    #[arg(long)]
    thorough: bool,
    /// Plan a condition per sample (at most 1 mm apart) instead of held steps, for rigs
    /// that move the magnets while the robot advances: consecutive conditions within the
    /// moves' increments per mm of insertion, each link simulated as the robot advances
    /// while every axis moves linearly; plan.json has one step per sample and program.csv
    /// one row per sample. It has no steps to count, lay out or beam-search, so
    /// --max-steps, --beam, --step-mean and --thorough do not apply to it.
    #[arg(long, conflicts_with_all = ["max_steps", "beam", "step_mean", "thorough"])]
    continuous: bool,
    /// Image scale, mm per pixel (overrides the sidecar; default: the image is 120 mm
    /// wide). Give it when the image has no sidecar and another width.
    #[arg(long, value_name = "X", allow_hyphen_values = true)]
    mm_per_px: Option<f64>,
    /// Entry point X,Y in mm, phantom frame, snapped to the centerline (overrides the
    /// sidecar; default: the leftmost opening of the lumen on the image border).
    #[arg(long, value_name = "X,Y", value_parser = parse_point_mm, allow_hyphen_values = true)]
    entry: Option<[f64; 2]>,
    /// Target point X,Y in mm, phantom frame, snapped to the centerline (overrides the
    /// sidecar; default: the opening farthest along the lumen). Set it to choose a branch.
    #[arg(long, value_name = "X,Y", value_parser = parse_point_mm, allow_hyphen_values = true)]
    target: Option<[f64; 2]>,
}

/// The phantom to plan, its grey image (for the pictures) and the name it goes by.
fn load_phantom(
    image: Option<&Path>,
    overrides: &PhantomOverrides,
) -> Result<(Phantom, GrayImage, PathBuf), Failure> {
    match image {
        Some(path) => {
            let phantom = Phantom::load(path, overrides).map_err(bad_input)?;
            let gray = image::open(path)
                .map_err(|e| internal(anyhow!("cannot re-read {}: {e}", path.display())))?
                .to_luma8();
            Ok((phantom, gray, path.to_path_buf()))
        }
        None => {
            let phantom = builtin::load(overrides).map_err(bad_input)?;
            let gray = builtin::image().map_err(internal)?;
            Ok((phantom, gray, PathBuf::from(builtin::NAME)))
        }
    }
}

/// An indicatif bar per stage (hidden when stderr is not a terminal).
struct Bar(ProgressBar);

impl Progress for Bar {
    fn stage(&self, name: &str, total: u64) {
        self.0.set_length(total);
        self.0.set_position(0);
        self.0.set_message(name.to_string());
    }
    fn tick(&self) {
        self.0.inc(1);
    }
}

/// Everything `run` needs, parsed and validated before any work.
struct Job {
    out: PathBuf,
    robot: magplan::rod::Robot,
    rig: Rig,
    phantom: Phantom,
    gray: GrayImage,
    image: PathBuf,
    settings: PlanSettings,
}

/// A plan and what is reported of it: the file, the robustness re-solves and their time.
struct Planned {
    plan: magplan::plan::Plan,
    file: magplan::report::PlanFile,
    robust: Vec<magplan::plan::robustness::StepRobustness>,
    robust_time_s: f64,
}

/// Runs the command: validate, plan, write the directory, then report.
pub fn run(args: Args) -> Result<(), Failure> {
    let job = validate(&args)?;
    let planned = plan_job(&job)?;
    write_outputs(&job, &planned)?;
    print_table(&planned.file);
    if std::env::var_os("MAGPLAN_STAGE_TIMES").is_some() {
        for (name, t) in &planned.plan.stage_times_s {
            eprintln!("{name}: {t:.2} s");
        }
    }
    print_warnings(&job, &planned);
    print_summary(&job, &planned);
    Ok(())
}

/// Parses and checks every input (bad input → exit 2 before anything is written).
fn validate(args: &Args) -> Result<Job, Failure> {
    let planner = args.planner.settings()?;
    if let Some(x) = args.mm_per_px {
        if !(x.is_finite() && x > 0.0) {
            return Err(bad_input(anyhow!(
                "--mm-per-px is {x}; give a positive scale in mm per pixel"
            )));
        }
    }
    let out = args.out.clone().unwrap_or_else(|| {
        let name = args.image.as_deref().unwrap_or(Path::new(builtin::NAME));
        let stem = name
            .file_stem()
            .map_or("phantom".into(), |s| s.to_string_lossy().into_owned());
        PathBuf::from("out").join(stem)
    });
    if out.exists() && !out.is_dir() {
        return Err(bad_input(anyhow!(
            "--out {} is a file; give a directory (it is written as a whole: plan.json, plan.csv, program.csv and the pictures)",
            out.display()
        )));
    }
    let robot = args.inputs.robot()?;
    let rig = args.inputs.rig()?;
    let overrides = PhantomOverrides {
        mm_per_px: args.mm_per_px,
        entry_mm: args.entry,
        target_mm: args.target,
    };
    let (phantom, gray, image) = load_phantom(args.image.as_deref(), &overrides)?;
    if args.image.is_none() {
        eprintln!(
            "note: no image given: planning the built-in default phantom ({}, the shipped phantoms/serpentine.png and its sidecar)",
            builtin::NAME
        );
    }
    let settings = PlanSettings {
        strategy: args.strategy,
        evolve: args.thorough.then(EvolveSettings::default),
        continuous: args.continuous.then(ContinuousSettings::default),
        ..planner
    };
    magplan::plan::planner::check_input(&phantom, &robot, &rig, &settings)
        .map_err(|e| bad_input(anyhow!("{}: {e}", image.display())))?;
    Ok(Job {
        out,
        robot,
        rig,
        phantom,
        gray,
        image,
        settings,
    })
}

/// Plans with a progress bar, re-solves its robustness and builds plan.json's contents.
fn plan_job(job: &Job) -> Result<Planned, Failure> {
    let Job {
        robot,
        rig,
        phantom,
        image,
        settings,
        ..
    } = job;
    let bar = ProgressBar::new(1);
    bar.set_style(
        ProgressStyle::with_template("{msg:>14} [{bar:40}] {pos}/{len} {elapsed}")
            .map_err(|e| internal(anyhow!("progress bar template: {e}")))?
            .progress_chars("=> "),
    );
    let progress = Bar(bar);
    let result = plan(phantom, robot, rig, settings, &progress);
    progress.0.finish_and_clear();
    let planned = result.map_err(|e| bad_input(anyhow!("{}: {e}", image.display())))?;
    let t_robust = std::time::Instant::now();
    let robust = plan_robustness(&planned, phantom, robot, rig, settings);
    let robust_time_s = t_robust.elapsed().as_secs_f64();
    let info = PhantomInfo::of(phantom, &image.display().to_string());
    let mut file = to_plan_file(&planned, &info, robot, rig, settings);
    record_lumen_clearances(&mut file, &planned, rig, phantom);
    record_robustness(&mut file, &robust, &settings.uncertainty);
    Ok(Planned {
        plan: planned,
        file,
        robust,
        robust_time_s,
    })
}

/// Writes plan.json, plan.csv, program.csv and the pictures into a staged directory and
/// swaps it into place at the end: `out` is either as it was or holds this plan whole.
fn write_outputs(job: &Job, planned: &Planned) -> Result<(), Failure> {
    let Job {
        rig,
        phantom,
        settings,
        ..
    } = job;
    let file = &planned.file;
    let dir = OutputDir::stage(&job.out, OwnFiles::new(PLAN_FILES)).map_err(internal)?;
    let staged = dir.path();
    let arms: Vec<ArmFrame> = rig.arms.iter().map(ArmFrame::from).collect();
    write_plan_csv(&staged.join("plan.csv"), file, &arms).map_err(internal)?;
    let program = ProgramSettings {
        park_height_mm: settings.transition.park_height * 1e3,
    };
    write_program_csv(&staged.join("program.csv"), file, &arms, &program).map_err(internal)?;
    let mut gray = job.gray.clone();
    hatch_keep_out(&mut gray, phantom.mm_per_px(), rig.wall_thickness(), &|p| {
        phantom.wall_distance(p)
    });
    let backdrop = Backdrop {
        image: &gray,
        mm_per_px: phantom.mm_per_px(),
    };
    let field_at = |step: &PlanStep, p: [f64; 2]| step_field_mt(rig, step, p);
    let pics = PictureSettings::default();
    let ideal: Vec<f64> = planned
        .plan
        .steps
        .iter()
        .map(|s| s.ideal_min_clearance * 1e3)
        .collect();
    let png = |img| png_bytes(&img).map_err(|e| internal(anyhow!("cannot encode a picture: {e}")));
    write_atomic_bytes(
        &staged.join("overview.png"),
        &png(overview_picture(&backdrop, file, &field_at, &pics))?,
    )
    .map_err(internal)?;
    write_atomic_bytes(
        &staged.join("clearance.png"),
        &png(clearance_picture(file, &ideal))?,
    )
    .map_err(internal)?;
    for k in 0..file.steps.len() {
        let name = format!("step_{:02}.png", k + 1);
        write_atomic_bytes(
            &staged.join(name),
            &png(step_picture(&backdrop, file, k, &field_at, &pics))?,
        )
        .map_err(internal)?;
    }
    file.write(&staged.join("plan.json")).map_err(internal)?;
    dir.commit().map_err(internal)
}

/// The step table on stdout.
fn print_table(file: &magplan::report::PlanFile) {
    println!(
        "step  insertion_mm    magnets                         em_mT          class  tda_deg  min_wall_mm  move_min/jump/gap_mm  wall_mN  robust_mm"
    );
    for s in &file.steps {
        let mags: Vec<String> = s
            .magnets
            .iter()
            .map(|m| format!("{}({:.0},{:.0})", m.arm, m.center_mm[0], m.center_mm[1]))
            .collect();
        let last = s.samples.last();
        let tr = s.transition.as_ref().map_or("-".to_string(), |t| {
            let gap = t
                .min_gap_margin_mm
                .map_or("-".to_string(), |g| format!("{g:+.1}"));
            let force = t
                .max_wall_force_mn
                .map_or("-".to_string(), |f| format!("{f:.2}"));
            format!(
                "{:<20}  {force}",
                format!("{:.2}/{:.2}/{gap}", t.min_wall_distance_mm, t.max_jump_mm)
            )
        });
        let robust_mm = s
            .robust_min_wall_distance_mm
            .map_or("-".to_string(), |c| format!("{c:.2}"));
        println!(
            "{:>4}  {:>5.1}-{:<6.1}  {:<30}  ({:>5.1},{:>5.1})  {:>5}  {:>7.1}  {:>11.2}  {:<29}  {:>9}",
            s.index,
            s.insertion_mm[0],
            s.insertion_mm[1],
            mags.join(" "),
            s.em_field_mt[0],
            s.em_field_mt[1],
            last.map_or(0, |x| x.shape_class),
            last.map_or(f64::NAN, |x| x.tda_deg),
            s.min_wall_distance_mm,
            tr,
            robust_mm
        );
    }
}

/// Warnings on stderr: never hidden, whatever the plan's figures.
fn print_warnings(job: &Job, planned: &Planned) {
    let Job {
        robot,
        rig,
        settings,
        ..
    } = job;
    let file = &planned.file;
    // Never hidden: samples in a branch that does not lead to the target, and moves that
    // are not safe.
    let off: Vec<f64> = file
        .steps
        .iter()
        .flat_map(|s| &s.samples)
        .filter(|x| x.off_route)
        .map(|x| x.insertion_mm)
        .collect();
    if let (Some(first), Some(last)) = (off.first(), off.last()) {
        eprintln!(
            "warning: at {} samples ({first:.1}-{last:.1} mm insertion) part of the robot is in a branch that does not lead to the target: no condition found keeps it out",
            off.len()
        );
    }
    let unsound = file.unsound_samples_mm();
    if let (Some(first), Some(last)) = (unsound.first(), unsound.last()) {
        eprintln!(
            "warning: at {} samples ({first:.1}-{last:.1} mm insertion) the robot's equilibrium is not converged and stable (converged/stable false in plan.json): their shapes and wall distances are not to be trusted",
            unsound.len()
        );
    }
    // Contact, and how much of it another condition found would keep clear at that depth
    // alone (a step holds one condition; the per-depth bound has one per depth), and how
    // much of that from the robot's own state.
    if let Some(c) = file.contact(CLEAR_ALONE_MARGIN_MM) {
        eprintln!(
            "warning: at {} samples ({:.1}-{:.1} mm insertion) the robot touches a wall (wall force up to {:.3} mN; wall_force_mN in plan.json); at {} of them a condition found for that depth alone holds it at least {CLEAR_ALONE_MARGIN_MM} mm further out from the centred shape (best_possible_min_wall_distance_mm), and at {} of those from where the robot is one depth earlier too (best_possible_from_robot), though not over the whole step",
            c.samples, c.first_mm, c.last_mm, c.max_force_mn, c.clear_alone, c.clear_from_robot
        );
    }
    let tolerance_mm = settings.transition.gap_tolerance * 1e3;
    let close = file
        .steps
        .iter()
        .filter_map(|s| s.transition.as_ref())
        .filter(|t| t.min_gap_margin_mm.is_some_and(|g| g < -tolerance_mm))
        .count();
    if close > 0 {
        eprintln!(
            "warning: {close} move(s) bring a magnet inside the rig's minimum gap, where the robot may snap to it (min_gap_margin_mm < 0 in plan.json)"
        );
    }
    let limit_mm = settings.transition.max_jump * 1e3;
    let snaps: Vec<f64> = file
        .steps
        .iter()
        .filter_map(|s| s.transition.as_ref())
        .map(|t| t.max_jump_mm)
        .filter(|&j| j > limit_mm)
        .collect();
    if !snaps.is_empty() {
        let most = snaps.iter().copied().fold(0.0, f64::max);
        eprintln!(
            "warning: {} move(s) snap through: a point of the robot jumps up to {most:.2} mm between increments (max_jump_mm > {limit_mm:.1} in plan.json); no candidate found avoids it",
            snaps.len()
        );
    }
    if let Some(note) = em_off_note(&planned.plan, robot, rig, settings) {
        eprintln!("{note}");
    }
    let keep_out = file.keep_out_violations(KEEP_OUT_TOLERANCE_MM);
    if keep_out > 0 {
        eprintln!(
            "warning: {keep_out} placement(s) bring a magnet's body within the rig's wall_thickness_mm of the lumen (magnet_lumen_clearance_mm on the steps' magnets, min_magnet_lumen_clearance_mm on the moves in plan.json); no condition found keeps them out"
        );
    }
}

/// The summary lines on stdout: the steps, the whole run and, when re-solved, robustness.
fn print_summary(job: &Job, planned: &Planned) {
    let file = &planned.file;
    let (out, settings) = (&job.out, &job.settings);
    let (robust, robust_time_s) = (&planned.robust, planned.robust_time_s);
    let sm = &file.summary;
    let moves = file.steps.iter().filter(|s| s.transition.is_some()).count();
    println!(
        "{} steps, strategy {}: mean min wall distance {:.2} mm (ideal {:.2}), worst {:.2} mm; whole run (samples and moves) min {:.2} mm, {} of {moves} moves touch a wall; planned in {:.1} s; wrote {}",
        sm.steps,
        file.strategy,
        sm.mean_min_wall_distance_mm,
        sm.ideal_mean_min_wall_distance_mm,
        sm.worst_min_wall_distance_mm,
        file.run_min_wall_distance_mm(),
        file.moves_touching(),
        sm.planning_time_s,
        out.display()
    );
    if let (Some(mean), Some(worst)) = (
        sm.robust_mean_min_wall_distance_mm,
        sm.robust_worst_min_wall_distance_mm,
    ) {
        let jumped = file
            .steps
            .iter()
            .flat_map(|s| &s.samples)
            .filter(|x| x.robust_jumped)
            .count();
        let solves: usize = robust.iter().map(|r| r.solves).sum();
        println!(
            "robust (objective {}; re-solved over the uncertainty set with the walls, followed along each step, {solves} solves in {robust_time_s:.1} s): mean min wall distance {mean:.2} mm, worst {worst:.2} mm; {jumped} sample(s) jump at a fold in their worst case",
            settings.objective,
        );
    }
}

/// Why a plan that may use the electromagnet kept it off at every step, as one line; `None`
/// when the strategy has no electromagnet or some step switches it on.
fn em_off_note(
    planned: &magplan::plan::Plan,
    robot: &magplan::rod::Robot,
    rig: &Rig,
    settings: &PlanSettings,
) -> Option<String> {
    let steps = &planned.steps;
    if !settings.strategy.uses_em() || steps.iter().any(|s| s.condition.em.norm() > 0.0) {
        return None;
    }
    let em = &rig.electromagnet;
    let allowed = steps.iter().filter(|s| s.em_allowed).count();
    let why = if em.max_field_mt <= 0.0 {
        "the rig's electromagnet has max_field_mT 0".to_string()
    } else if allowed == 0 {
        let free_mm = magplan::plan::insertion::distal_magnetised_length(robot) * 1e3;
        let c = em.center();
        format!(
            "the {free_mm:.0} mm free part never lies wholly inside its uniform sphere ({:.0} mm \
             radius about ({:.0}, {:.0}) mm, less a {:.0} mm margin), and it may only be on while \
             it does; phantoms/tortuous.png is small enough to fit",
            em.radius() * 1e3,
            c.x * 1e3,
            c.y * 1e3,
            settings.em_margin * 1e3
        )
    } else {
        format!(
            "at the {allowed} of {} steps whose free part lies inside its uniform sphere the \
             permanent magnets alone held the robot clearer",
            steps.len()
        )
    };
    Some(format!("note: the electromagnet stayed off: {why}"))
}

/// The in-plane field (mT) of a plan step at a point (mm), for the pictures' arrows.
fn step_field_mt(rig: &Rig, step: &PlanStep, p: [f64; 2]) -> [f64; 2] {
    use magplan::field::{FieldModel, FieldSource, Sources};
    let magnets = step
        .magnets
        .iter()
        .filter_map(|m| {
            magplan::field::CylinderMagnet::new(
                nalgebra::Point3::new(
                    m.center_mm[0] * 1e-3,
                    m.center_mm[1] * 1e-3,
                    m.center_mm[2] * 1e-3,
                ),
                nalgebra::Vector3::from(m.direction),
                m.diameter_mm * 1e-3,
                m.length_mm * 1e-3,
                m.remanence_t,
            )
            .ok()
        })
        .collect();
    let em = rig
        .electromagnet
        .field(nalgebra::Vector3::from(step.em_field_mt) * 1e-3);
    let b = Sources::new(magnets, em, FieldModel::Exact).field(&nalgebra::Point3::new(
        p[0] * 1e-3,
        p[1] * 1e-3,
        0.0,
    ));
    [b.x * 1e3, b.y * 1e3]
}
