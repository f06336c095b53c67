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
use magplan::follow::{History, HistoryFrame, RefitSettings, plan_id, refit_frames};
use magplan::phantom::{Phantom, PhantomOverrides};
use magplan::plan::export::{PhantomInfo, to_plan_file};
use magplan::plan::{NoProgress, Strategy, plan};
use magplan::report::PlanFile;
use magplan::rig::Rig;
use magplan::robust::Uncertainty;
use magplan::rod::Robot;

struct Case {
    run: PlanRun,
    file: PlanFile,
    mask: image::GrayImage,
    /// Per step of the run in the true world: its samples.
    states: Vec<Vec<magplan::plan::evaluate::SampleState>>,
    world: World,
    _dir: common::Dir,
}

/// The S-bend planned quickly, run by a robot 12 % stiffer and 10 % weaker in a
/// (0.03, −0.02) mT room.
fn case() -> Case {
    let dir = common::Dir::new();
    let image = common::s_bend_phantom(&dir.path(""));
    let phantom = Phantom::load(&image, &PhantomOverrides::default()).unwrap();
    let (robot, rig) = (Robot::default(), Rig::default());
    let settings = common::quick_plan_settings(Strategy::Pm2);
    let planned = plan(&phantom, &robot, &rig, &settings, &NoProgress).unwrap();
    let info = PhantomInfo::of(&phantom, &image.display().to_string());
    let file = to_plan_file(&planned, &info, &robot, &rig, &settings);
    let path = dir.path("plan.json");
    file.write(&path).unwrap();
    let run = PlanRun::new(&file, &path, None, None).unwrap();
    let world = World::new(&robot, 1.12, 0.90, [0.03, -0.02]);
    let mut states = vec![world.first_step(&run, &run.steps[0])];
    let end = states[0].last().unwrap().clone();
    let rest = world.execute(&run, &run.steps[1..], &run.steps[0].condition, &end);
    states.extend(rest.into_iter().map(|s| s.samples));
    let mask = image::open(&image).unwrap().into_luma8();
    Case {
        run,
        file,
        mask,
        states,
        world,
        _dir: dir,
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
