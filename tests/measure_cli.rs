//! `magplan measure` end to end: rendered frame and phantom image on disk, a plan step to
//! compare with, registration by the frame's sidecar, and bad input (exit 2).

mod measure_support;

use std::path::Path;
use std::process::{Command, Output};

use measure_support::*;
use nalgebra::Point2;
use serde_json::{Value, json};

/// The S-shaped robot of `measure_frames` in a wide straight channel.
fn scene() -> (Scene, Vec<Point2<f64>>, Point2<f64>) {
    let base = Point2::new(-12.0 * MM, 0.0);
    let free = integrate(base, 0.0, FREE, |s| {
        80.0 * (std::f64::consts::TAU * s / FREE).sin()
    });
    let mut robot = vec![Point2::new(-22.0 * MM, 0.0)];
    robot.extend_from_slice(&free);
    let tube = Tube {
        pieces: vec![Piece::Line(
            Point2::new(-30.0 * MM, 3.6 * MM),
            Point2::new(30.0 * MM, 3.6 * MM),
        )],
        half_width: 5.2 * MM,
    };
    let scene = Scene {
        width: 400,
        height: 240,
        mm_per_px: 0.1,
        tube,
        robot,
        radius: 0.3 * MM,
    };
    (scene, free, base)
}

fn mm(p: &Point2<f64>) -> [f64; 2] {
    [p.x / MM, p.y / MM]
}

/// Writes frame.png, phantom.png (+ phantom.json) and plan.json into `dir`.
fn write_inputs(dir: &Path) -> (Vec<Point2<f64>>, f64) {
    let (scene, free, _) = scene();
    let look = Look::default();
    scene
        .render(&look, true)
        .save(dir.join("frame.png"))
        .unwrap();
    scene
        .render(&look, false)
        .save(dir.join("phantom.png"))
        .unwrap();
    std::fs::write(dir.join("phantom.json"), r#"{"mm_per_px": 0.1}"#).unwrap();
    let every_mm = |line: &[Point2<f64>]| -> Vec<[f64; 2]> {
        let n = (length(line) / MM).ceil() as usize;
        (0..=n)
            .map(|i| mm(&point_at(line, length(line) * i as f64 / n as f64)))
            .collect()
    };
    let truth_tda = tda(&free, 0.0).to_degrees();
    // Two samples: a shorter, straighter one and the true shape.
    let short = integrate(Point2::new(-15.0 * MM, 0.0), 0.0, 20.0 * MM, |_| 10.0);
    let sample = |line: &[Point2<f64>], ins: f64, class: u8| {
        json!({"insertion_mm": ins, "base_mm": mm(&line[0]), "base_heading_deg": 0.0,
               "free_length_mm": length(line) / MM, "centerline_mm": every_mm(line),
               "tip_angle_deg": 0.0, "tda_deg": truth_tda, "shape_class": class,
               "min_wall_distance_mm": 1.0, "converged": true, "stable": true})
    };
    let plan = json!({
        "format": "magplan.plan/1",
        "phantom": {"image": "phantom.png", "mm_per_px": 0.1, "entry_mm": [-20.0, 0.0],
                    "target_mm": [20.0, 3.6], "path_length_mm": 40.0},
        "strategy": "hybrid",
        "steps": [{"index": 3, "insertion_mm": [20.0, 25.0],
                   "samples": [sample(&short, 20.0, 2), sample(&free, 25.0, 6)],
                   "min_wall_distance_mm": 1.0}],
    });
    std::fs::write(
        dir.join("plan.json"),
        serde_json::to_string_pretty(&plan).unwrap(),
    )
    .unwrap();
    (free, truth_tda)
}

/// The frame against step 3 of the plan.
const STEP_3: [&str; 5] = ["frame.png", "--plan", "plan.json", "--step", "3"];

fn magplan(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_magplan"))
        .arg("measure")
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn measures_a_frame_against_its_plan_step() {
    let dir = tempfile::tempdir().unwrap();
    let (free, truth_tda) = write_inputs(dir.path());
    let with = |more: &[&str]| magplan(&[&STEP_3[..], more].concat(), dir.path());
    let o = with(&["--out", "m.json", "--picture", "m.png"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("m.json")).unwrap()).unwrap();
    assert_eq!(r["format"], "magplan.measure/1");
    assert_eq!(
        r["phantom"], "phantom.png",
        "the plan's phantom is found beside the plan"
    );
    assert_eq!(r["base_heading_source"], "plan");
    assert_eq!(r["shape_class"], 6, "{}", r["shape_pattern"]);
    let tda = r["tda_deg"].as_f64().unwrap();
    assert!((tda - truth_tda).abs() < 1.0, "{tda} vs {truth_tda}");
    assert_eq!(r["polynomial"]["degree"], 10);
    // Through the phantom module's own walls, from its segmentation of phantom.png.
    let (scene, ..) = scene();
    let straight = scene.tube.wall_distance(&Point2::new(-15.0 * MM, 0.0));
    let truth_wall = free
        .iter()
        .map(|p| scene.tube.wall_distance(p))
        .fold(straight, f64::min);
    let wall = r["min_wall_distance_mm"].as_f64().unwrap();
    assert!(
        (wall - truth_wall / MM).abs() < 0.05,
        "{wall} vs {}",
        truth_wall / MM
    );
    let p = &r["predicted"];
    assert_eq!(p["step"], 3);
    assert_eq!(
        p["insertion_mm"], 25.0,
        "the sample matching the frame is chosen"
    );
    assert_eq!(p["class_matches"], true);
    assert!(p["deviation_max_mm"].as_f64().unwrap() < 0.1, "{p}");
    assert!(p["tda_difference_deg"].as_f64().unwrap().abs() < 1.0);
    let pic = image::open(dir.path().join("m.png")).unwrap();
    assert_eq!((pic.width(), pic.height()), (400, 240));
    // --insertion picks the other sample, whose shape deviates by millimetres.
    let o = with(&["--insertion", "20"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(r["predicted"]["insertion_mm"], 20.0);
    assert!(r["predicted"]["deviation_max_mm"].as_f64().unwrap() > 1.0);
}

#[test]
fn a_homography_in_the_sidecar_registers_the_frame() {
    let dir = tempfile::tempdir().unwrap();
    let (_, truth_tda) = write_inputs(dir.path());
    // The camera frame is the phantom view shifted by (+30, +12) pixels in a larger image.
    let f = image::open(dir.path().join("frame.png"))
        .unwrap()
        .into_luma8();
    let big = image::GrayImage::from_fn(440, 260, |c, r| {
        let (u, v) = (c as i64 - 30, r as i64 - 12);
        if (0..400).contains(&u) && (0..240).contains(&v) {
            *f.get_pixel(u as u32, v as u32)
        } else {
            image::Luma([0])
        }
    });
    big.save(dir.path().join("cam.png")).unwrap();
    std::fs::write(
        dir.path().join("cam.json"),
        r#"{"homography": [[1,0,30],[0,1,12],[0,0,1]]}"#,
    )
    .unwrap();
    let o = magplan(
        &["cam.png", "--phantom", "phantom.png", "--base", "-12,0,0"],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let r: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(r["registration"], "homography");
    assert_eq!(r["base_heading_source"], "given");
    assert!((r["tda_deg"].as_f64().unwrap() - truth_tda).abs() < 1.0);
    assert_eq!(r["shape_class"], 6);
}

#[test]
fn bad_input_exits_2_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    write_inputs(dir.path());
    let cases: &[(&[&str], &str)] = &[
        (&["missing.png"], "missing.png"),
        (
            &["phantom.png", "--phantom", "phantom.png"],
            "no robot found",
        ),
        (
            &["frame.png", "--plan", "plan.json", "--step", "9"],
            "no step 9",
        ),
        (
            &["frame.png", "--plan", "phantom.json", "--step", "1"],
            "not a valid magplan.plan/1",
        ),
        (
            &["frame.png", "--base", "1,2,3,4"],
            "X,Y or X,Y,HEADING_DEG",
        ),
        (&["frame.png", "--plan", "plan.json"], "--step"),
        (
            &["frame.png", "--mm-per-px", "0"],
            "mm_per_px must be a positive number",
        ),
    ];
    for (args, needle) in cases {
        let o = magplan(args, dir.path());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
    }
    // A frame of another size without registration, and a sidecar with an unknown key.
    image::GrayImage::new(100, 80)
        .save(dir.path().join("small.png"))
        .unwrap();
    let o = magplan(&["small.png", "--phantom", "phantom.png"], dir.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("register it"), "{}", stderr(&o));
    std::fs::write(dir.path().join("small.json"), r#"{"corner_px": []}"#).unwrap();
    let o = magplan(&["small.png", "--phantom", "phantom.png"], dir.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("small.json"), "{}", stderr(&o));
    assert!(!dir.path().join("m.json").exists());
}

/// frames.csv listing frame.png and a second exposure (another noise draw) in frames/,
/// both the robot at 25 mm of step 3; `extra` lines are appended.
fn write_run(dir: &Path, extra: &str) {
    let (scene, ..) = scene();
    std::fs::create_dir_all(dir.join("frames")).unwrap();
    let look = Look {
        seed: 11,
        ..Look::default()
    };
    scene
        .render(&look, true)
        .save(dir.join("frames/b.png"))
        .unwrap();
    std::fs::write(
        dir.join("frames.csv"),
        format!("frame,step,insertion_mm\nframe.png,3,25\nframes/b.png,3,25\n{extra}"),
    )
    .unwrap();
}

const RUN: [&str; 6] = ["--run", "frames.csv", "--plan", "plan.json", "--out", "out"];

#[test]
fn a_whole_run_is_measured_into_run_csv_and_run_png() {
    let dir = tempfile::tempdir().unwrap();
    let (free, truth_tda) = write_inputs(dir.path());
    write_run(dir.path(), "");
    std::fs::create_dir(dir.path().join("out")).unwrap();
    std::fs::write(dir.path().join("out/notes.txt"), "mine").unwrap();
    let o = magplan(&RUN, dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(dir.path().join("out/run.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2, "{csv}");
    let col = |row: &[&str], name: &str| -> f64 {
        let i = header.iter().position(|h| *h == name).unwrap();
        row[i]
            .parse()
            .unwrap_or_else(|_| panic!("{name}: {:?}", row[i]))
    };
    let (scene, ..) = scene();
    let truth_wall = free
        .iter()
        .map(|p| scene.tube.wall_distance(p))
        .fold(f64::INFINITY, f64::min)
        / MM;
    for (row, name) in rows.iter().zip(["frame.png", "frames/b.png"]) {
        assert_eq!(row[0], name);
        assert_eq!(col(row, "step"), 3.0);
        assert!((col(row, "tda_deg") - truth_tda).abs() < 1.0, "{row:?}");
        assert_eq!(col(row, "shape_class"), 6.0);
        assert_eq!(col(row, "planned_shape_class"), 6.0);
        assert!(col(row, "shape_class_margin") > 0.0);
        let wall = col(row, "free_min_wall_distance_mm");
        assert!((wall - truth_wall).abs() < 0.05, "{wall} vs {truth_wall}");
        assert!(col(row, "robot_min_wall_distance_mm") <= wall + 1e-12);
        assert_eq!(col(row, "planned_min_wall_distance_mm"), 1.0);
        assert!(col(row, "deviation_max_mm") < 0.1, "{row:?}");
    }
    let png = image::open(dir.path().join("out/run.png")).unwrap();
    assert_eq!((png.width(), png.height()), (900, 520));
    assert_eq!(
        std::fs::read_to_string(dir.path().join("out/notes.txt")).unwrap(),
        "mine"
    );
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("2 frames") && out.contains("class as planned in 2"),
        "{out}"
    );
}

#[test]
fn a_bad_run_exits_2_naming_the_frame_and_leaves_the_directory() {
    let dir = tempfile::tempdir().unwrap();
    write_inputs(dir.path());
    write_run(dir.path(), "");
    assert!(magplan(&RUN, dir.path()).status.success());
    let before = std::fs::read(dir.path().join("out/run.csv")).unwrap();
    image::GrayImage::new(100, 80)
        .save(dir.path().join("small.png"))
        .unwrap();
    let cases = [
        ("gone.png,3,25\n", "gone.png"),
        ("frame.png,9,25\n", "no step 9"),
        ("small.png,3,25\n", "100x80"),
        ("frame.png,3,x\n", "insertion_mm"),
    ];
    for (extra, needle) in cases {
        write_run(dir.path(), extra);
        let o = magplan(&RUN, dir.path());
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{extra}: {e}");
        assert!(e.contains(needle) && e.contains("line 4"), "{extra}: {e}");
        assert_eq!(
            std::fs::read(dir.path().join("out/run.csv")).unwrap(),
            before,
            "{extra}"
        );
    }
    let o = magplan(&["--run", "frames.csv", "--plan", "plan.json"], dir.path());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--out"), "{}", stderr(&o));
}
