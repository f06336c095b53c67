//! The refit recovers a perturbed robot and room from frames of its own run: the run
//! simulated with the true robot, each frame drawn by the tests' independent renderer and
//! measured, then refitted (`magplan::follow::refit`).

#[path = "follow_support/mod.rs"]
mod follow_support;
#[path = "measure_support/mod.rs"]
mod measure_support;

mod common;

use follow_support::{World, measured_free};
use magplan::check::PlanRun;
use magplan::follow::refit::refit;
use magplan::follow::{
    History, HistoryFrame, RefitSettings, ReplanSettings, plan_id, refit_frames,
};
use magplan::plan::Strategy;
use magplan::plan::transition::Leg;
use magplan::report::PlanFile;
use magplan::robust::Uncertainty;
use magplan::rod::Robot;

struct Case {
    run: PlanRun,
    file: PlanFile,
    mask: image::GrayImage,
    /// Per step of the run in the true world: its samples.
    states: Vec<Vec<magplan::plan::evaluate::SampleState>>,
    world: World,
}

/// The S-bend planned quickly, once for the tests here: its directory, image and plan.
fn planned() -> &'static (common::Dir, std::path::PathBuf, PlanFile) {
    static PLAN: std::sync::OnceLock<(common::Dir, std::path::PathBuf, PlanFile)> =
        std::sync::OnceLock::new();
    PLAN.get_or_init(|| {
        let dir = common::Dir::new();
        let settings = common::quick_plan_settings(Strategy::Pm2);
        let (image, file) = common::plan_s_bend(&dir.path(""), &settings);
        (dir, image, file)
    })
}

/// The S-bend planned quickly, run by a robot 12 % stiffer and 10 % weaker in a
/// (0.03, −0.02) mT room.
fn case() -> Case {
    let (dir, image, file) = planned();
    let path = dir.path("plan.json");
    let run = PlanRun::new(file, &path, None, None).unwrap();
    let robot = Robot::default();
    let world = World::new(&robot, 1.12, 0.90, [0.03, -0.02]);
    let mut states = vec![world.first_step(&run, &run.steps[0])];
    let end = states[0].last().unwrap().clone();
    let rest = world.execute(&run, &run.steps[1..], &run.steps[0], &end);
    states.extend(rest.into_iter().map(|s| s.samples));
    let mask = image::open(image).unwrap().into_luma8();
    Case {
        run,
        file: file.clone(),
        mask,
        states,
        world,
    }
}

/// History frames at the given (step, sample) places of the true run.
fn history(c: &Case, places: &[(usize, usize)]) -> History {
    let mut h = History::new(&plan_id(&c.file));
    for (n, &(k, j)) in places.iter().enumerate() {
        let state = &c.states[k][j];
        let measured = measured_free(&c.run.phantom, &c.mask, state, 11 + n as u64);
        h.push(HistoryFrame::new(
            &format!("frame{n}.png"),
            &c.file.steps[k],
            state.pose.insertion,
            &measured,
        ));
    }
    h
}

#[test]
fn refit_recovers_the_ratio_and_background_from_five_frames_and_keeps_the_prior_from_one() {
    let c = case();
    let steps = c.states.len();
    eprintln!(
        "{steps} steps; samples {:?}",
        c.states.iter().map(Vec::len).collect::<Vec<_>>()
    );
    let last = |k: usize| c.states[k].len() - 1;
    let places: Vec<(usize, usize)> = (0..5)
        .map(|n| {
            let k = n * steps / 5;
            (k, if n % 2 == 0 { last(k) } else { last(k) / 2 })
        })
        .collect();
    let prior = Uncertainty::default();
    let settings = RefitSettings::default();
    let five = history(&c, &places);
    let frames = refit_frames(&c.run, &five).unwrap();
    let t = std::time::Instant::now();
    let r = refit(
        &c.run.robot,
        &c.run.rig,
        &c.run.phantom,
        &frames,
        &prior,
        None,
        &settings,
    )
    .unwrap();
    eprintln!(
        "five frames {places:?}: {r:?} in {:.2} s",
        t.elapsed().as_secs_f64()
    );
    let true_ratio = c.world.magnetization_factor / c.world.stiffness_factor;
    let ratio_error = r.ratio() / true_ratio - 1.0;
    let b_error = (r.background - c.world.background).norm();
    eprintln!(
        "ratio error {:.3} %, background error {:.5} mT",
        100.0 * ratio_error,
        b_error * 1e3
    );
    // The shapes fix magnetisation over stiffness, not each (the module's physics note):
    // the magnetisation keeps its prior, the stiffness factor carries the ratio.
    assert_eq!(r.kept_prior, [false, true, false, false], "{r:?}");
    assert!(r.ratio_only);
    assert!(
        ratio_error.abs() < 0.03,
        "ratio off by {:.2} %",
        100.0 * ratio_error
    );
    assert!(
        b_error < 0.005e-3,
        "background off by {:.4} mT",
        b_error * 1e3
    );
    assert!(r.rms < 0.1e-3 && r.rms < 0.2 * r.rms_start, "{r:?}");
    // Two standard errors bound the errors (the narrowed set holds the truth).
    let set = r.uncertainty(&prior);
    assert!(set.stiffness_rel < prior.stiffness_rel && set.background_uncertainty_mt < 0.01);

    // One frame of the whole free part: the robot's factors are not determined (a
    // background and a ratio explain one shape alike); both keep the prior.
    let one = history(&c, &places[..1]);
    let frames = refit_frames(&c.run, &one).unwrap();
    let r1 = refit(
        &c.run.robot,
        &c.run.rig,
        &c.run.phantom,
        &frames,
        &prior,
        None,
        &settings,
    )
    .unwrap();
    eprintln!("one frame: {r1:?}");
    assert!(r1.kept_prior[0] && r1.kept_prior[1], "{r1:?}");
    assert_eq!((r1.stiffness_factor, r1.magnetization_factor), (1.0, 1.0));
    assert_eq!(r1.uncertainty(&prior).stiffness_rel, prior.stiffness_rel);

    // One frame of a 5 mm free part: nothing is determined; everything keeps the prior.
    let short = history(&c, &[(0, 4)]);
    let frames = refit_frames(&c.run, &short).unwrap();
    let r2 = refit(
        &c.run.robot,
        &c.run.rig,
        &c.run.phantom,
        &frames,
        &prior,
        None,
        &settings,
    )
    .unwrap();
    eprintln!("one short frame: {r2:?}");
    assert_eq!(r2.kept_prior, [true; 4], "{r2:?}");
    assert_eq!(r2.uncertainty(&prior), prior);
}

/// In the model's own world the rest of the plan, re-planned without refinement, makes
/// every move along the plan's recorded legs (or straight where that ranks higher): each
/// move keeps the clearance the plan reports for it, to 0.05 mm or better. The plan's first
/// move is made through a waypoint; straight, the robot touches the wall there.
#[test]
fn a_replan_makes_the_moves_along_the_plans_legs() {
    let (dir, _, file) = planned();
    let run = PlanRun::new(file, &dir.path("plan.json"), None, None).unwrap();
    assert!(
        run.steps[0].legs.len() > 1,
        "the test needs a move with legs"
    );
    let world = World::new(&Robot::default(), 1.0, 1.0, [0.0, 0.0]);
    let first = world.first_step(&run, &run.steps[0]);
    let done = world.execute_from(&run, &run.steps[1..], &run.steps[0], first.last().unwrap());
    let made = std::iter::once(done.entry_move.as_ref())
        .chain(done.plan.steps.iter().map(|s| s.transition.as_ref()))
        .flatten();
    let recorded = file.steps.iter().filter_map(|s| s.transition.as_ref());
    let mut n = 0;
    for (got, want) in made.zip(recorded) {
        let (got, want) = (got.min_clearance * 1e3, want.min_wall_distance_mm);
        assert!(
            got >= want - 0.05,
            "move {n}: {got} mm, the plan's {want} mm"
        );
        n += 1;
    }
    assert_eq!(n, file.steps.len() - 1);
}

/// A move whose recorded legs are lost (a hand-edited plan: one straight leg) is planned
/// again in full by the re-plan ([`ReplanSettings::plan_moves`]): the robot keeps off the
/// walls, where made along that leg (straight) it touches.
#[test]
fn a_replan_plans_the_next_move_again_where_its_legs_are_not_clean() {
    let (dir, _, file) = planned();
    let run = PlanRun::new(file, &dir.path("plan.json"), None, None).unwrap();
    let world = World::new(&Robot::default(), 1.0, 1.0, [0.0, 0.0]);
    let first = world.first_step(&run, &run.steps[0]);
    let mut held = run.steps[0].clone();
    held.legs = vec![Leg {
        to: run.steps[1].condition.clone(),
        order: None,
        lift: 0.0,
    }];
    let entry = |plan_moves: usize| {
        let settings = ReplanSettings {
            refine_steps: 0,
            plan_moves,
            ..ReplanSettings::default()
        };
        world
            .execute_with(
                &run,
                &run.steps[1..],
                &held,
                first.last().unwrap(),
                &settings,
            )
            .entry_move
            .expect("a move into the first step")
    };
    let ts = &run.settings.transition;
    let along = entry(0);
    assert!(
        !along.is_clean(ts),
        "the test needs a leg that touches: {} mm",
        along.min_clearance * 1e3
    );
    let planned = entry(1);
    assert!(
        planned.is_clean(ts),
        "planned again: {} mm, jump {} mm",
        planned.min_clearance * 1e3,
        planned.max_jump * 1e3
    );
}
