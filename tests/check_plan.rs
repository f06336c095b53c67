//! `magplan check` (SPEC §8): a plan run again from plan.json alone reproduces the plan's
//! own figures with no uncertainty; the physics of the draws (stiffness and magnetisation
//! scaled together change no equilibrium); the command's outputs as one set; bad input
//! exits 2 naming it.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

mod common;

use magplan::check::{CheckSettings, Draw, Made, PlanRun, check};
use magplan::phantom::{Phantom, PhantomOverrides};
use magplan::plan::export::{PhantomInfo, to_plan_file};
use magplan::plan::{NoProgress, PlanSettings, Strategy, plan};
use magplan::report::PlanFile;
use magplan::rig::Rig;
use magplan::robust::Uncertainty;
use magplan::rod::Robot;

/// A short S-shaped 6 mm lumen, planned quickly once for every test here.
fn planned() -> &'static (tempfile::TempDir, PathBuf) {
    static PLAN: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    PLAN.get_or_init(|| plan_s_bend(common::quick_plan_settings(Strategy::Pm2)))
}

/// The S-bend planned with `settings`, written to a plan.json in a new directory.
fn plan_s_bend(settings: PlanSettings) -> (tempfile::TempDir, PathBuf) {
    {
        let dir = tempfile::tempdir().unwrap();
        let image = common::s_bend_phantom(dir.path());
        let phantom = Phantom::load(&image, &PhantomOverrides::default()).unwrap();
        let (robot, rig) = (Robot::default(), Rig::default());
        let made = plan(&phantom, &robot, &rig, &settings, &NoProgress).unwrap();
        let info = PhantomInfo::of(&phantom, &image.display().to_string());
        let path = dir.path().join("plan.json");
        to_plan_file(&made, &info, &robot, &rig, &settings)
            .write(&path)
            .unwrap();
        (dir, path)
    }
}

fn run_of(path: &Path) -> (PlanFile, PlanRun) {
    let file = PlanFile::read(path).unwrap();
    let run = PlanRun::new(&file, path, None, None).unwrap();
    (file, run)
}

#[test]
fn with_no_uncertainty_every_draw_is_the_plan_itself() {
    let (file, run) = run_of(&planned().1);
    assert!(file.steps.len() >= 2, "the test needs a move");
    reproduces_the_plan(&file, &run);
}

/// A continuous plan's links are run as the file says they are made (while the robot
/// advances, or with the insertion held at either end), so the nominal run gives its
/// samples and links too.
#[test]
fn a_continuous_plan_run_with_no_uncertainty_is_the_plan_itself() {
    let settings = common::quick_continuous_settings(Strategy::Pm2);
    let (_dir, path) = plan_s_bend(settings);
    let (file, run) = run_of(&path);
    let held: Vec<Made> = run
        .steps
        .iter()
        .map(|s| s.made)
        .filter(|m| *m != Made::Advancing)
        .collect();
    assert!(
        !held.is_empty(),
        "the test needs a link made with the insertion held"
    );
    assert!(held.iter().all(|m| *m != Made::Move));
    reproduces_the_plan(&file, &run);
}

/// The nominal run of `run` (plan `file`, read back) gives the plan's own figures.
fn reproduces_the_plan(file: &PlanFile, run: &PlanRun) {
    let runs = check(
        run,
        &Uncertainty::none(),
        &CheckSettings { draws: 2, seed: 3 },
        &|| {},
    );
    for d in &runs.draws {
        assert_eq!(d, &runs.nominal);
    }
    // The nominal run, made from plan.json alone, gives the plan's own figures.
    for (got, step) in runs.nominal.steps.iter().zip(&file.steps) {
        let want = step.min_wall_distance_mm;
        assert!(
            (got * 1e3 - want).abs() <= 0.05,
            "step {}: {} vs {want}",
            step.index,
            got * 1e3
        );
        assert!(want.is_finite());
    }
    let moves: Vec<f64> = file
        .steps
        .iter()
        .filter_map(|s| s.transition.as_ref().map(|t| t.min_wall_distance_mm))
        .collect();
    assert_eq!(moves.len(), runs.nominal.moves.len());
    for (got, want) in runs.nominal.moves.iter().zip(&moves) {
        assert!(
            (got * 1e3 - want).abs() <= 0.05,
            "move: {} vs {want}",
            got * 1e3
        );
    }
    assert_eq!(runs.nominal.unsound, 0);
}

/// The physics a draw must keep: scaling the tip's stiffness and magnetisation together
/// changes no equilibrium (the rod's energy is EI/2·∫θ'² − A·M·∫m̂·B: only their ratio
/// enters), while either alone does.
#[test]
fn draws_keep_the_physics_of_the_rod() {
    let (_, run) = run_of(&planned().1);
    let set = Uncertainty::none();
    let (arms, placements) = (run.rig.arms.len(), run.placements());
    let nominal = run.run(&Draw::nominal(&set, arms, placements));
    let both = run.run(&Draw {
        stiffness_factor: 1.12,
        magnetization_factor: 1.12,
        ..Draw::nominal(&set, arms, placements)
    });
    for (a, b) in nominal.steps.iter().zip(&both.steps) {
        assert!((a - b).abs() < 2e-6, "{a} vs {b}");
    }
    // A softer tip alone does change the run: the comparison above is not vacuous.
    let softer = run.run(&Draw {
        stiffness_factor: 0.85,
        ..Draw::nominal(&set, arms, placements)
    });
    let moved = nominal
        .steps
        .iter()
        .zip(&softer.steps)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        moved > 0.05e-3,
        "a 15% softer tip moved no step ({moved} m)"
    );
}

fn magplan(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_magplan"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn the_command_writes_check_json_and_png_as_a_set_and_prints_a_table() {
    let plan = &planned().1;
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("verdict");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let o = magplan(&[
        "check",
        plan.to_str().unwrap(),
        "--draws",
        "3",
        "--out",
        out.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        stdout.contains("touching") && stdout.contains("step 1"),
        "{stdout}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("check.json")).unwrap()).unwrap();
    assert_eq!(v["format"], "magplan.check/1");
    assert_eq!(v["draws"], 3);
    let file = PlanFile::read(plan).unwrap();
    assert_eq!(v["steps"].as_array().unwrap().len(), file.steps.len());
    assert_eq!(v["moves"].as_array().unwrap().len(), file.steps.len() - 1);
    for (s, step) in v["steps"].as_array().unwrap().iter().zip(&file.steps) {
        // The per-depth bound, as plan.json has it at the step's samples.
        let bound = step
            .samples
            .iter()
            .filter_map(|x| x.best_possible_min_wall_distance_mm)
            .reduce(f64::min);
        assert_eq!(s["bound_min_wall_distance_mm"].as_f64(), bound, "{s}");
        let d = &s["min_wall_distance_mm"];
        let (min, p5, median) = (
            d["min"].as_f64().unwrap(),
            d["p5"].as_f64().unwrap(),
            d["median"].as_f64().unwrap(),
        );
        assert!(min <= p5 && p5 <= median, "{s}");
        let share = s["touching_share"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&share));
    }
    assert!(
        file.steps.iter().any(|st| st
            .samples
            .iter()
            .any(|x| x.best_possible_min_wall_distance_mm.is_some())),
        "the plan has a bound to compare with"
    );
    assert!(v["moves"][0].get("bound_min_wall_distance_mm").is_none());
    assert!(image::open(out.join("check.png")).is_ok());
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    assert_eq!(std::fs::read_dir(root.path()).unwrap().count(), 1);
}

#[test]
fn bad_input_exits_2_naming_it_and_writes_nothing() {
    let plan = planned().1.to_str().unwrap().to_string();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let other = write("other.json", r#"{"format": "magplan.check/1"}"#);
    let retagged = write(
        "retagged.json",
        &std::fs::read_to_string(&plan)
            .unwrap()
            .replacen("magplan.plan/1", "magplan.plan/9", 1),
    );
    let negative = write("neg.json", r#"{"magnet_position_mm": -0.2}"#);
    let nan = write("nan.json", r#"{"em_field_mT": NaN}"#);
    let unknown = write("unknown.json", r#"{"stifness_rel": 0.03}"#);
    let o = out.to_str().unwrap();
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (vec![&other], vec!["other.json"]),
        (
            vec![&retagged],
            vec!["retagged.json", "format", "magplan.plan/9"],
        ),
        (vec!["/nonexistent/plan.json"], vec!["plan.json"]),
        (
            vec![&plan, "--uncertainty", &negative],
            vec!["neg.json", "magnet_position_mm"],
        ),
        (vec![&plan, "--uncertainty", &nan], vec!["nan.json"]),
        (
            vec![&plan, "--uncertainty", &unknown],
            vec!["unknown.json", "stifness_rel"],
        ),
        (vec![&plan, "--draws", "0"], vec!["--draws"]),
    ];
    for (args, needles) in cases {
        let mut a = vec!["check"];
        a.extend(&args);
        a.extend(["--out", o]);
        let r = magplan(&a);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
        for n in needles {
            assert!(err.contains(n), "{args:?}: `{n}` not in {err}");
        }
        assert!(!out.exists(), "{args:?} left an output");
    }
}

#[test]
fn a_plan_of_the_built_in_phantom_is_checked_from_any_directory() {
    // plan.json as `magplan plan` with no image writes it: the built-in's name, scale,
    // entry, target and path length; no such file where it is checked.
    let builtin = magplan::phantom::builtin::load(&PhantomOverrides::default()).unwrap();
    let mut file = PlanFile::read(&planned().1).unwrap();
    let c = builtin.centerline();
    let mm = |p: nalgebra::Point2<f64>| [p.x * 1e3, p.y * 1e3];
    file.phantom = magplan::report::PlanPhantom {
        image: magplan::phantom::builtin::NAME.to_string(),
        mm_per_px: builtin.mm_per_px(),
        entry_mm: mm(c.point_at(0.0)),
        target_mm: mm(c.point_at(c.length())),
        path_length_mm: c.length() * 1e3,
    };
    let elsewhere = tempfile::tempdir().unwrap();
    let path = elsewhere.path().join("plan.json");
    let run = PlanRun::new(&file, &path, None, None).unwrap();
    assert_eq!(
        run.phantom.centerline().points(),
        builtin.centerline().points()
    );
    // Another phantom of that name (a longer path): not taken for the built-in.
    file.phantom.path_length_mm += 5.0;
    let err = PlanRun::new(&file, &path, None, None).err().unwrap();
    assert!(err.to_string().contains("serpentine.png"), "{err}");
}
