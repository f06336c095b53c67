//! `magplan shape` end to end (SPEC §7): output keys and values against independent
//! references, the seed models, and bad input (exit 2, clear message, nothing on stdout).

use std::process::Output;

use magplan::rod::{Robot, seed::closed_form_tip_angle};

const UNIFORM_Y: &str = r#"{"magnets": [], "em_field_mT": [0.0, 10.0, 0.0]}"#;
const MAGNET: &str = r#"{"magnets": [{"arm": "arm1", "center_mm": [12.0, 28.0, 0.0],
    "direction": [0.0, -1.0, 0.0], "diameter_mm": 3.5, "length_mm": 7.0, "remanence_T": 1.42}],
    "em_field_mT": [0.0, 5.0, 0.0]}"#;

mod common;
use common::{Dir, json, shape};

#[test]
fn uniform_field_tip_angle_matches_eq16_and_output_has_every_key() {
    let dir = Dir::new();
    let sources = dir.file("s.json", UNIFORM_Y);
    let s = sources.to_str().unwrap();
    let v = json(&shape(&[
        "--sources",
        s,
        "--base",
        "-10,5,0",
        "--free-length",
        "25",
    ]));
    for key in [
        "centerline_mm",
        "tip_angle_deg",
        "tda_deg",
        "shape_class",
        "energy_J",
        "converged",
        "stable",
        "iterations",
    ] {
        assert!(v.get(key).is_some(), "missing {key}: {v}");
    }
    assert_eq!(v["converged"], true);
    assert_eq!(v["stable"], true);
    // q = M A B L² / EI of the default tip in 10 mT, field at 90° to the base tangent.
    let tip = Robot::default().sections[1];
    let q = tip.moment_per_length_am() * 0.01 * 0.025f64.powi(2) / tip.bending_stiffness_nm2();
    let reference = closed_form_tip_angle(q, std::f64::consts::FRAC_PI_2).to_degrees();
    let got = v["tip_angle_deg"].as_f64().unwrap();
    assert!(
        (got - reference).abs() < 0.05,
        "{got} vs eq. 16 {reference}"
    );
    let pts = v["centerline_mm"].as_array().unwrap();
    assert_eq!(pts[0], serde_json::json!([-10.0, 5.0]));
    for w in pts.windows(2) {
        let d = |i: usize| w[1][i].as_f64().unwrap() - w[0][i].as_f64().unwrap();
        assert!(
            d(0).hypot(d(1)) <= 1.0 + 1e-12,
            "points more than 1 mm apart"
        );
    }
    assert!(v["shape_class"].as_u64().unwrap() >= 1);

    let closed = json(&shape(&[
        "--sources",
        s,
        "--base",
        "-10,5,0",
        "--free-length",
        "25",
        "--model",
        "seed-closed-form",
    ]));
    let seed = closed["tip_angle_deg"].as_f64().unwrap();
    assert!(
        (seed - reference).abs() < 0.05,
        "seed closed form {seed} vs {reference}"
    );
    assert!(closed["energy_J"].is_null() && closed["stable"].is_null());
}

#[test]
fn a_magnet_and_a_longer_free_part_with_the_stiff_body_solve() {
    let dir = Dir::new();
    let sources = dir.file("s.json", MAGNET);
    let s = sources.to_str().unwrap();
    let v = json(&shape(&[
        "--sources",
        s,
        "--base",
        "0,0,0",
        "--free-length",
        "30",
    ]));
    assert_eq!(v["converged"], true);
    assert_eq!(v["stable"], true);
    let sup = json(&shape(&[
        "--sources",
        s,
        "--base",
        "0,0,0",
        "--free-length",
        "30",
        "--model",
        "seed-superposition",
    ]));
    assert_eq!(sup["converged"], true);
    assert!(sup["tip_angle_deg"].as_f64().unwrap().is_finite());
}

fn assert_bad(out: &Output, needles: &[&str]) {
    assert_eq!(
        out.status.code(),
        Some(2),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.stdout.is_empty());
    let err = String::from_utf8_lossy(&out.stderr);
    for n in needles {
        assert!(err.contains(n), "`{n}` not in: {err}");
    }
}

#[test]
fn bad_input_exits_2_with_a_message_naming_it() {
    let dir = Dir::new();
    let sources = dir.file("s.json", MAGNET);
    let s = sources.to_str().unwrap();
    let run = |base: &str, len: &str, extra: &[&str]| {
        let mut a = vec!["--sources", s, "--base", base, "--free-length", len];
        a.extend_from_slice(extra);
        shape(&a)
    };
    assert_bad(&run("0,0,0", "200", &[]), &["free length", "125", "mm"]);
    assert_bad(&run("0,0,0", "-5", &[]), &["--free-length", "positive"]);
    assert_bad(&run("0,0,0", "abc", &[]), &["--free-length"]);
    assert_bad(&run("1,2", "25", &[]), &["--base", "X,Y,HEADING_DEG"]);
    assert_bad(&run("a,b,c", "25", &[]), &["--base"]);
    assert_bad(&run("1,2,nan", "25", &[]), &["--base"]);
    assert_bad(&run("12,28,0", "25", &[]), &["inside magnets[0]"]);

    let bad_robot = dir.file(
        "r.json",
        r#"{"sections": [{"length_mm": 10, "diameter_mm": 0.6, "youngs_modulus_kPa": -3,
            "magnetization_kA_per_m": 10}]}"#,
    );
    let r = bad_robot.to_str().unwrap();
    assert_bad(
        &run("0,0,0", "5", &["--robot", r]),
        &["r.json", "section 1", "youngs_modulus_kPa"],
    );
    let broken = dir.file("b.json", r#"{"sections": [{"length_mm": 10,"#);
    let b = broken.to_str().unwrap();
    assert_bad(&run("0,0,0", "5", &["--robot", b]), &["b.json", "line"]);
    assert_bad(
        &run("0,0,0", "5", &["--robot", "/nonexistent/robot.json"]),
        &["robot"],
    );
    let out = shape(&[
        "--sources",
        "/nonexistent/s.json",
        "--base",
        "0,0,0",
        "--free-length",
        "5",
    ]);
    assert_bad(&out, &["s.json"]);
}
