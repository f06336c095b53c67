//! Follow targets (issue 23): a rig run simulated with a perturbed world, open loop (the
//! plan executed as made) against closed loop (`magplan::follow` after every step), and a
//! plan made knowing the true robot and room.
//!
//! `cargo run --release --example follow_run -- [--save DIR] [--refine-steps N] [IMAGE...]` (default: the
//! shipped serpentine and the tests' S-bend, written to a temporary directory). `--save
//! DIR` keeps each phantom's plan (`NAME_plan.json`), the frame after step 1
//! (`NAME_frame1.png`) and the view without the robot (`NAME_background.png`), for timing
//! `magplan follow DIR/NAME_plan.json --frame DIR/NAME_frame1.png --step 1 --phantom
//! DIR/NAME_background.png --out OUT`. `--refine-steps N`: how many of the next steps
//! each follow refines (default 1, as `magplan follow`).
//!
//! The world: the tip 12 % stiffer and 12 % weaker in magnetisation than nominal, a
//! (0.03, −0.02) mT background in the phantom's plane, the walls pushing back. Each step's
//! samples are solved by continuation with the walls, each move along the plan's legs from
//! the condition before (or straight, where that ranks higher in the world's model). After each step the robot is drawn by the tests' independent renderer
//! (tests/measure_support: 0.6 mm capsule, uneven light, blur, noise), measured, and
//! `follow` refits the robot and room to every frame so far and re-plans the rest; the rig
//! executes the re-plan's first step. Prints per step: open and closed loop step minima
//! (mm), touching marks, the refit's errors (magnetisation-over-stiffness ratio, %, and
//! background, mT) and the seconds per follow; then the means against the plan made
//! knowing the truth (planned in the true model, the default settings).

#[path = "../tests/follow_support/mod.rs"]
mod follow_support;
#[path = "../tests/measure_support/mod.rs"]
mod measure_support;

use std::path::{Path, PathBuf};
use std::time::Instant;

use follow_support::{World, measured_free};
use magplan::check::PlanRun;
use magplan::follow::{FollowSettings, History, HistoryFrame, ReplanSettings, follow, plan_id};
use magplan::phantom::{Phantom, PhantomOverrides};
use magplan::plan::evaluate::SampleState;
use magplan::plan::export::{PhantomInfo, to_plan_file};
use magplan::plan::{NoProgress, PlanSettings, plan};
use magplan::rig::Rig;
use magplan::robust::Uncertainty;
use magplan::rod::Robot;

const RADIUS: f64 = 0.3e-3;

/// The S-bend ([`magplan::phantom::s_bend`]) saved as `s_bend.png` in `dir`.
fn s_bend(dir: &Path) -> PathBuf {
    let path = dir.join("s_bend.png");
    magplan::phantom::s_bend::phantom()
        .render()
        .save(&path)
        .expect("writes the S-bend");
    path
}

fn min_of(states: &[SampleState]) -> f64 {
    states
        .iter()
        .map(|s| s.clearance)
        .fold(f64::INFINITY, f64::min)
}

fn mark(v: f64) -> &'static str {
    if v <= RADIUS { "*" } else { " " }
}

/// Mean and worst of step minima, and how many touch.
fn figures(v: &[f64]) -> (f64, f64, usize) {
    let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
    let worst = v.iter().copied().fold(f64::INFINITY, f64::min);
    (mean, worst, v.iter().filter(|&&x| x <= RADIUS).count())
}

fn run_phantom(image: &Path, dir: &Path, refine_steps: usize) {
    let name = image
        .file_stem()
        .map_or("phantom".into(), |s| s.to_string_lossy().into_owned());
    let phantom = Phantom::load(image, &PhantomOverrides::default()).expect("phantom loads");
    let mask = image::open(image).expect("image reads").into_luma8();
    let (robot, rig) = (Robot::default(), Rig::default());
    let settings = PlanSettings::default();
    let t = Instant::now();
    let planned = plan(&phantom, &robot, &rig, &settings, &NoProgress).expect("plans");
    let plan_s = t.elapsed().as_secs_f64();
    let info = PhantomInfo::of(&phantom, &image.display().to_string());
    let file = to_plan_file(&planned, &info, &robot, &rig, &settings);
    let path = dir.join(format!("{name}_plan.json"));
    file.write(&path).expect("writes the plan");
    let run = PlanRun::new(&file, &path, None, None).expect("the plan runs");
    let world = World::new(&robot, 1.12, 0.88, [0.03, -0.02]);

    // Open loop: the plan as made, in the true world.
    let first = world.first_step(&run, &run.steps[0]);
    let end = first.last().expect("samples").clone();
    let rest = world.execute(&run, &run.steps[1..], &run.steps[0], &end);
    let mut open: Vec<f64> = vec![min_of(&first)];
    open.extend(rest.iter().map(|s| min_of(&s.samples)));
    let open_moves: Vec<f64> = rest
        .iter()
        .filter_map(|s| s.transition.as_ref().map(|t| t.min_clearance))
        .collect();

    // Closed loop: follow after every step, the rig executing the re-plan's first step.
    let prior = Uncertainty::default();
    let fs = FollowSettings {
        replan: ReplanSettings {
            refine_steps,
            ..ReplanSettings::default()
        },
        ..FollowSettings::default()
    };
    let mut history = History::new(&plan_id(&file));
    let mut file_now = file.clone();
    let mut steps_now = run.steps.clone();
    let mut state = end;
    let mut held = run.steps[0].clone();
    let (frame1, background) = follow_support::photograph_state(&run.phantom, &mask, &state, 100);
    frame1
        .save(dir.join(format!("{name}_frame1.png")))
        .expect("writes the frame");
    background
        .save(dir.join(format!("{name}_background.png")))
        .expect("writes the background");
    let mut closed = vec![open[0]];
    let mut closed_moves = Vec::new();
    let mut rows = Vec::new();
    let true_ratio = world.magnetization_factor / world.stiffness_factor;
    for k in 0..run.steps.len() - 1 {
        let index = steps_now[0].index;
        let step_file = file_now
            .steps
            .iter()
            .find(|s| s.index == index)
            .expect("the step is in the plan");
        let measured = measured_free(&run.phantom, &mask, &state, 100 + k as u64);
        history.push(HistoryFrame::new(
            &format!("frame{index}.png"),
            step_file,
            state.pose.insertion,
            &measured,
        ));
        let t = Instant::now();
        let done = follow(
            &run,
            &file_now,
            &steps_now,
            &mut history,
            index,
            &prior,
            &fs,
        )
        .expect("follows");
        let secs = t.elapsed().as_secs_f64();
        let r = &done.refit;
        let ratio_err = 100.0 * (r.ratio() / true_ratio - 1.0);
        let b_err = (r.background - world.background).norm() * 1e3;
        let next = run.steps_of(&done.file, &path).expect("the re-plan runs");
        let executed = world.execute_from(&run, &next[..1], &held, &state);
        let samples = &executed.plan.steps[0].samples;
        closed.push(min_of(samples));
        if let Some(m) = &executed.entry_move {
            closed_moves.push(m.min_clearance);
        }
        rows.push((next[0].index, ratio_err, b_err, secs, r.kept_prior));
        state = samples.last().expect("samples").clone();
        held = next[0].clone();
        steps_now = next;
        file_now = done.file;
    }

    // Known robot: planned in the true model.
    let known_robot = world.robot.clone();
    let known = plan(
        &phantom,
        &known_robot,
        &rig,
        &PlanSettings {
            uncertainty: world.room(),
            ..PlanSettings::default()
        },
        &NoProgress,
    )
    .expect("plans");
    let known_steps: Vec<f64> = known.steps.iter().map(|s| s.min_clearance).collect();

    println!(
        "\n{name}: {} steps (planned in {plan_s:.1} s); world stiffness x{}, magnetisation x{}, background ({}, {}) mT",
        run.steps.len(),
        world.stiffness_factor,
        world.magnetization_factor,
        world.background.x * 1e3,
        world.background.y * 1e3
    );
    println!(
        "{:>4} {:>9} {:>9} {:>10} {:>10} {:>7}  prior kept",
        "step", "open_mm", "closed_mm", "ratio_err%", "bg_err_mT", "follow_s"
    );
    println!(
        "{:>4} {:>8.3}{} {:>8.3}{}",
        run.steps[0].index,
        open[0] * 1e3,
        mark(open[0]),
        closed[0] * 1e3,
        mark(closed[0])
    );
    for (j, (index, ratio_err, b_err, secs, kept)) in rows.iter().enumerate() {
        let (o, c) = (open[j + 1], closed[j + 1]);
        println!(
            "{index:>4} {:>8.3}{} {:>8.3}{} {ratio_err:>10.2} {b_err:>10.4} {secs:>7.2}  {kept:?}",
            o * 1e3,
            mark(o),
            c * 1e3,
            mark(c)
        );
    }
    let (om, ow, ot) = figures(&open);
    let (cm, cw, ct) = figures(&closed);
    let (km, kw, kt) = figures(&known_steps);
    let moves = |v: &[f64]| v.iter().filter(|&&x| x <= RADIUS).count();
    let mean_s = rows.iter().map(|r| r.3).sum::<f64>() / rows.len().max(1) as f64;
    let max_s = rows.iter().map(|r| r.3).fold(0.0, f64::max);
    println!(
        "{name}: open loop mean {:.3} mm, worst {:.3} mm, {ot} steps and {} moves touching",
        om * 1e3,
        ow * 1e3,
        moves(&open_moves)
    );
    println!(
        "{name}: closed loop mean {:.3} mm, worst {:.3} mm, {ct} steps and {} moves touching; follow {mean_s:.2} s mean, {max_s:.2} s max",
        cm * 1e3,
        cw * 1e3,
        moves(&closed_moves)
    );
    println!(
        "{name}: known-robot plan mean {:.3} mm, worst {:.3} mm, {kt} steps touching ({} steps); closed loop mean - known {:+.3} mm",
        km * 1e3,
        kw * 1e3,
        known_steps.len(),
        (cm - km) * 1e3
    );
}

fn main() {
    let temp = tempfile::tempdir().expect("a temporary directory");
    let mut dir = temp.path().to_path_buf();
    let mut images: Vec<PathBuf> = Vec::new();
    let mut refine_steps = 1;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--save" => {
                dir = PathBuf::from(args.next().expect("--save DIR"));
                std::fs::create_dir_all(&dir).expect("creates --save DIR");
            }
            "--refine-steps" => {
                refine_steps = args
                    .next()
                    .and_then(|n| n.parse().ok())
                    .expect("--refine-steps N");
            }
            _ => images.push(PathBuf::from(a)),
        }
    }
    if images.is_empty() {
        images = vec![
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("phantoms/serpentine.png"),
            s_bend(&dir),
        ];
    }
    for image in &images {
        run_phantom(image, &dir, refine_steps);
    }
}
