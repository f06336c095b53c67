//! `magplan follow` on the command line: a frame of a perturbed robot after step 1 gives
//! DIR/history.json, DIR/plan.json (the steps after 1, indices kept, the refit in
//! `summary.follow`) and DIR/program.csv; every bad input exits 2 and leaves DIR as it was.

#[path = "follow_support/mod.rs"]
mod follow_support;
#[path = "measure_support/mod.rs"]
mod measure_support;

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use follow_support::{World, photograph_state};
use magplan::check::PlanRun;
use magplan::plan::Strategy;
use magplan::rod::Robot;

fn follow(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_magplan"))
        .arg("follow")
        .args(args)
        .output()
        .unwrap()
}

/// Every file of `dir` and its bytes.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            let bytes = std::fs::read(&p).unwrap();
            (p, bytes)
        })
        .collect()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn follow_writes_the_replanned_steps_and_refuses_bad_input_leaving_dir_unchanged() {
    let dir = common::Dir::new();
    let robot = Robot::default();
    let settings = common::quick_plan_settings(Strategy::Pm2);
    let (image, file) = common::plan_s_bend(&dir.path(""), &settings);
    let plan_path = dir.path("plan.json");
    assert!(
        file.steps.len() >= 3,
        "the quick plan has {} steps",
        file.steps.len()
    );

    // The robot after step 1 in a world 12 % stiffer, 10 % weaker, 0.03 mT background.
    let run = PlanRun::new(&file, &plan_path, None, None).unwrap();
    let world = World::new(&robot, 1.12, 0.90, [0.03, -0.02]);
    let states = world.first_step(&run, &run.steps[0]);
    let mask = image::open(&image).unwrap().into_luma8();
    let (frame, background) = photograph_state(&run.phantom, &mask, states.last().unwrap(), 5);
    let (frame_path, bg_path) = (dir.path("f1.png"), dir.path("bg.png"));
    frame.save(&frame_path).unwrap();
    background.save(&bg_path).unwrap();
    let out = dir.path("run");
    let (p, f, b, o) = (
        plan_path.to_str().unwrap(),
        frame_path.to_str().unwrap(),
        bg_path.to_str().unwrap(),
        out.to_str().unwrap(),
    );
    let t = std::time::Instant::now();
    let ok = follow(&[p, "--frame", f, "--step", "1", "--phantom", b, "--out", o]);
    eprintln!("follow: {:.1} s", t.elapsed().as_secs_f64());
    assert!(ok.status.success(), "{}", stderr(&ok));
    let line = String::from_utf8_lossy(&ok.stdout);
    eprintln!("{line}");
    assert_eq!(line.lines().count(), 1, "one console line: {line}");
    assert!(
        line.contains("stiffness") && line.contains("predicted"),
        "{line}"
    );

    let replanned: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("plan.json")).unwrap()).unwrap();
    assert_eq!(replanned["format"], "magplan.plan/1");
    let indices: Vec<u64> = replanned["steps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["index"].as_u64().unwrap())
        .collect();
    let expected: Vec<u64> = (2..=file.steps.len() as u64).collect();
    assert_eq!(indices, expected, "the steps after 1, indices kept");
    let summary = &replanned["summary"]["follow"];
    assert_eq!(summary["after_step"], 1);
    assert_eq!(summary["frames"], 1);
    assert_eq!(summary["prior_kept"].as_array().unwrap().len(), 4);
    let history: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("history.json")).unwrap()).unwrap();
    assert_eq!(history["format"], "magplan.history/1");
    assert_eq!(history["frames"].as_array().unwrap().len(), 1);
    let program = std::fs::read_to_string(out.join("program.csv")).unwrap();
    assert!(program.starts_with("seq,insertion_mm"), "{program}");
    // The re-planned plan reads back as a plan (check and follow read it).
    magplan::report::PlanFile::read(&out.join("plan.json")).unwrap();

    let before = snapshot(&out);
    let refused = |args: &[&str], names: &str| {
        let o = follow(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(names), "{args:?}: {}", stderr(&o));
        assert_eq!(snapshot(&out), before, "{args:?} changed DIR");
    };
    // A frame of another size than the plan's phantom.
    let small = image::imageops::crop_imm(&frame, 0, 0, 400, 300).to_image();
    let small_path = dir.path("small.png");
    small.save(&small_path).unwrap();
    let s = small_path.to_str().unwrap();
    refused(
        &[p, "--frame", s, "--step", "2", "--phantom", b, "--out", o],
        "small.png",
    );
    // A frame without a robot in it.
    refused(
        &[p, "--frame", b, "--step", "2", "--phantom", b, "--out", o],
        "bg.png",
    );
    // A step the plan does not have (DIR/plan.json holds steps 2..).
    refused(
        &[p, "--frame", f, "--step", "1", "--phantom", b, "--out", o],
        "step 1",
    );
    refused(
        &[p, "--frame", f, "--step", "99", "--phantom", b, "--out", o],
        "step 99",
    );
    // A history from another plan: the same plan with its first step's field changed.
    let mut other = file.clone();
    other.steps[0].em_field_mt[0] += 0.5;
    let other_path = dir.path("other.json");
    other.write(&other_path).unwrap();
    let q = other_path.to_str().unwrap();
    refused(
        &[q, "--frame", f, "--step", "2", "--phantom", b, "--out", o],
        "history",
    );
}
