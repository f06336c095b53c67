//! `magplan bench` on a small suite: two tiny synthetic phantoms and a broken image.
//! The broken one is reported and the others planned; bench.json is the same on a second
//! run apart from its timing fields; bench.md has a row per phantom × strategy × mode;
//! continuous rows sit beside step rows.

use std::path::{Path, PathBuf};
use std::process::Command;

use magplan::phantom::synthetic::{Piece, SyntheticPhantom, Tube};
use magplan::report::bench::BenchReport;

/// A 6 mm lumen in a 50 × 30 mm image at 0.1 mm/px (sidecar gives the scale).
fn write_phantom(dir: &Path, name: &str, turn_deg: f64) {
    let tube = Tube::from_pieces(
        [-27.0, -3.0],
        0.0,
        &[
            Piece::Straight(16.0),
            Piece::Arc {
                radius_mm: 25.0,
                turn_deg,
            },
            Piece::Straight(40.0),
        ],
        3.0,
    );
    let img = SyntheticPhantom {
        width_px: 500,
        height_px: 300,
        mm_per_px: 0.1,
        tubes: vec![tube],
        lumen_bright: true,
    }
    .render();
    img.save(dir.join(format!("{name}.png"))).unwrap();
    std::fs::write(dir.join(format!("{name}.json")), r#"{"mm_per_px": 0.1}"#).unwrap();
}

fn suite() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    write_phantom(dir.path(), "bend", 20.0);
    write_phantom(dir.path(), "straight", 0.0);
    std::fs::write(dir.path().join("broken.png"), b"this is not a PNG").unwrap();
    dir
}

fn bench(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_magplan"))
        .arg("bench")
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// bench.json with the timing fields removed.
fn without_timings(path: &Path) -> serde_json::Value {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    v.as_object_mut().unwrap().remove("wall_time_s").unwrap();
    for r in v["results"].as_array_mut().unwrap() {
        r.as_object_mut()
            .unwrap()
            .remove("planning_time_s")
            .unwrap();
    }
    v
}

#[test]
fn a_small_suite_is_planned_reported_and_deterministic() {
    let dir = suite();
    let d = dir.path().to_str().unwrap();
    let outs: Vec<PathBuf> = ["run1", "run2"].map(|n| dir.path().join(n)).into();
    for out in &outs {
        let (code, stdout, stderr) = bench(&[
            d,
            "--strategies",
            "em,pm1",
            "--max-steps",
            "2",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{stderr}");
        assert!(stdout.contains("| bend | em | step |"), "{stdout}");
    }
    let report: BenchReport =
        serde_json::from_str(&std::fs::read_to_string(outs[0].join("bench.json")).unwrap())
            .unwrap();
    assert_eq!(report.format, "magplan.bench/1");
    let names: Vec<(&str, &str)> = report
        .results
        .iter()
        .map(|r| (r.phantom.as_str(), r.strategy.as_str()))
        .collect();
    assert_eq!(
        names,
        [
            ("bend", "em"),
            ("bend", "pm1"),
            ("broken", "em"),
            ("broken", "pm1"),
            ("straight", "em"),
            ("straight", "pm1"),
        ]
    );
    for r in &report.results {
        if r.phantom == "broken" {
            let e = r.error.as_deref().unwrap_or_default();
            assert!(e.contains("broken.png"), "{e}");
            assert_eq!(r.steps, None);
            continue;
        }
        assert_eq!(r.error, None, "{}/{}", r.phantom, r.strategy);
        let steps = r.steps.unwrap();
        assert!((1..=2).contains(&steps), "{steps}");
        assert_eq!(r.per_step.len(), steps);
        let mean = r.mean_min_wall_distance_mm.unwrap();
        let ideal = r.ideal_mean_min_wall_distance_mm.unwrap();
        // A centred robot in a 6 mm lumen is 3 mm from the wall; no plan beats the ideal.
        assert!(ideal > 2.5 && ideal <= 3.0 + 1e-6, "{ideal}");
        assert!(mean <= ideal + 1e-9, "{mean} > {ideal}");
        assert!((r.share_of_ideal.unwrap() - mean / ideal).abs() < 1e-12);
        let worst = r.worst_min_wall_distance_mm.unwrap();
        let per_step_min = r
            .per_step
            .iter()
            .map(|s| s.min_wall_distance_mm)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(worst, per_step_min);
        assert!(r.solver_failures.unwrap() <= r.samples.unwrap());
        assert!(r.touching_clear_alone.unwrap() <= r.touching_samples.unwrap());
        assert!(r.touching_samples.unwrap() <= r.samples.unwrap());
        // One move between each two steps; it snaps through when it jumps over 1 mm.
        let (moves, snaps) = (r.moves.unwrap(), r.snap_throughs.unwrap());
        let jump = r.largest_jump_mm.unwrap();
        assert_eq!(moves, steps - 1);
        assert!(snaps <= moves && jump >= 0.0);
        assert_eq!(
            snaps > 0,
            jump > 1.0,
            "{snaps} snap-throughs, largest jump {jump} mm"
        );
        assert!(r.planning_time_s.unwrap() > 0.0);
    }
    assert_eq!(
        without_timings(&outs[0].join("bench.json")),
        without_timings(&outs[1].join("bench.json"))
    );

    let md = std::fs::read_to_string(outs[0].join("bench.md")).unwrap();
    for (phantom, strategy) in &names {
        let rows = md
            .lines()
            .filter(|l| l.starts_with(&format!("| {phantom} | {strategy} | step |")))
            .count();
        assert_eq!(rows, 1, "{phantom}/{strategy} in\n{md}");
    }
    assert_eq!(md.lines().count(), 2 + names.len());
    let png = image::open(outs[0].join("bench.png")).unwrap();
    assert_eq!(png.height() % 3, 0, "a panel per phantom");
}

#[test]
fn continuous_rows_sit_beside_step_rows_with_samples_as_steps_and_links_as_moves() {
    let dir = tempfile::tempdir().unwrap();
    write_phantom(dir.path(), "bend", 20.0);
    let out = dir.path().join("out");
    let (code, stdout, stderr) = bench(&[
        dir.path().to_str().unwrap(),
        "--strategies",
        "pm1",
        "--modes",
        "step,continuous",
        "--max-steps",
        "2",
        "--check-draws",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("| bend | pm1 | step |"), "{stdout}");
    assert!(stdout.contains("| bend | pm1 | continuous |"), "{stdout}");
    assert!(
        stdout.contains("1 phantoms x 1 strategies x 2 modes"),
        "{stdout}"
    );
    let report: BenchReport =
        serde_json::from_str(&std::fs::read_to_string(out.join("bench.json")).unwrap()).unwrap();
    assert_eq!(report.modes, ["step", "continuous"]);
    let modes: Vec<&str> = report.results.iter().map(|r| r.mode.as_str()).collect();
    assert_eq!(modes, ["step", "continuous"]);
    let (step, cont) = (&report.results[0], &report.results[1]);
    assert_eq!(cont.error, None);
    assert!(step.steps.unwrap() <= 2);
    // A step per sample, at most 1 mm apart, and a link between each two.
    let n = cont.steps.unwrap();
    assert!(n > 10, "{n} samples");
    assert_eq!(cont.samples, Some(n));
    assert_eq!(cont.moves, Some(n - 1));
    assert!(
        cont.per_step
            .iter()
            .all(|s| s.insertion_mm[0] == s.insertion_mm[1])
    );
    assert!(
        cont.per_step
            .windows(2)
            .all(|w| w[1].insertion_mm[0] - w[0].insertion_mm[0] <= 1.0 + 1e-9)
    );
    let run_min = cont.run_min_wall_distance_mm.unwrap();
    assert!(run_min <= cont.worst_min_wall_distance_mm.unwrap() + 1e-9);
    assert!(cont.moves_touching.unwrap() < n);
    let (snaps, jump) = (cont.snap_throughs.unwrap(), cont.largest_jump_mm.unwrap());
    assert_eq!(
        snaps > 0,
        jump > 1.0,
        "{snaps} snap-throughs, largest jump {jump} mm"
    );
    // Both are checked, the continuous plan's links as it makes them.
    assert!(step.check.is_some());
    assert!(cont.check.is_some());
    let md = std::fs::read_to_string(out.join("bench.md")).unwrap();
    assert_eq!(md.lines().count(), 2 + 2, "{md}");
}

#[test]
fn bad_input_exits_2_with_a_message_naming_it() {
    let dir = suite();
    let empty = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let missing = dir.path().join("missing");
    let cases: Vec<(Vec<&str>, String)> = vec![
        (vec![missing.to_str().unwrap()], "missing".into()),
        (
            vec![empty.path().to_str().unwrap()],
            empty.path().display().to_string(),
        ),
        (
            vec![dir.path().to_str().unwrap(), "--strategies", "em,pm3"],
            "pm3".into(),
        ),
        (
            vec![dir.path().to_str().unwrap(), "--strategies", "em,,pm1"],
            "empty strategy".into(),
        ),
        (
            vec![dir.path().to_str().unwrap(), "--max-steps", "0"],
            "--max-steps".into(),
        ),
        (
            vec![dir.path().to_str().unwrap(), "--beam", "0"],
            "--beam".into(),
        ),
        (
            vec![dir.path().to_str().unwrap(), "--modes", "step,cont"],
            "cont".into(),
        ),
        (
            vec![dir.path().to_str().unwrap(), "--modes", "step,"],
            "empty mode".into(),
        ),
    ];
    for (mut args, names) in cases {
        args.extend(["--out", out.to_str().unwrap()]);
        let (code, _, err) = bench(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(&names), "{args:?}: {err}");
        assert!(!out.join("bench.json").exists());
    }
}
