//! The known background field of `uncertainty.json` (SPEC §8) in `magplan shape`: a
//! uniform background bends the robot as the elastica says (seed eq. 16), and it is the
//! same as adding that field to the electromagnet's; a bad uncertainty file is bad input.

use magplan::rod::{Robot, seed::closed_form_tip_angle};

mod common;
use common::{Dir, json, shape};

const MAGNET: &str = r#"{"magnets": [{"arm": "arm1", "center_mm": [12.0, 28.0, 0.0],
    "direction": [0.0, -1.0, 0.0], "diameter_mm": 3.5, "length_mm": 7.0, "remanence_T": 1.42}],
    "em_field_mT": [0.0, 5.0, 0.0]}"#;

fn points(v: &serde_json::Value) -> Vec<[f64; 2]> {
    v["centerline_mm"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
        .collect()
}

#[test]
fn a_background_alone_bends_the_tip_as_eq16_says() {
    let dir = Dir::new();
    let none = dir.file("none.json", r#"{"magnets": [], "em_field_mT": [0, 0, 0]}"#);
    let set = dir.file("u.json", r#"{"background_field_mT": [0.0, 4.0, 0.0]}"#);
    let run = |extra: &[&str]| {
        let mut a = vec![
            "--sources",
            none.to_str().unwrap(),
            "--base",
            "3,-2,0",
            "--free-length",
            "25",
        ];
        a.extend_from_slice(extra);
        json(&shape(&a))
    };
    let plain = run(&[]);
    assert!(plain["tip_angle_deg"].as_f64().unwrap().abs() < 1e-9);
    let bent = run(&["--uncertainty", set.to_str().unwrap()]);
    // q = M A B L² / EI of the default tip in 4 mT at 90° to the base tangent.
    let tip = Robot::default().sections[1];
    let q = tip.moment_per_length_am() * 0.004 * 0.025f64.powi(2) / tip.bending_stiffness_nm2();
    let reference = closed_form_tip_angle(q, std::f64::consts::FRAC_PI_2).to_degrees();
    let got = bent["tip_angle_deg"].as_f64().unwrap();
    assert!(reference > 10.0, "the test field bends too little");
    assert!(
        (got - reference).abs() < 0.05,
        "{got} vs eq. 16 {reference}"
    );
}

#[test]
fn a_background_is_the_same_field_added_to_the_electromagnet() {
    let dir = Dir::new();
    let with_em = dir.file("em.json", MAGNET);
    let shifted = dir.file(
        "shifted.json",
        &MAGNET.replace("[0.0, 5.0, 0.0]", "[1.5, 3.0, 0.0]"),
    );
    let set = dir.file("u.json", r#"{"background_field_mT": [1.5, -2.0, 0.0]}"#);
    let run = |sources: &std::path::Path, extra: &[&str]| {
        let mut a = vec![
            "--sources",
            sources.to_str().unwrap(),
            "--base",
            "0,0,0",
            "--free-length",
            "30",
        ];
        a.extend_from_slice(extra);
        json(&shape(&a))
    };
    let background = run(&with_em, &["--uncertainty", set.to_str().unwrap()]);
    let em = run(&shifted, &[]);
    let plain = run(&with_em, &[]);
    assert_eq!(background["converged"], true);
    let (a, b, c) = (points(&background), points(&em), points(&plain));
    assert_eq!(a.len(), b.len());
    let gap = |x: &[[f64; 2]], y: &[[f64; 2]]| {
        x.iter()
            .zip(y)
            .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
            .fold(0.0, f64::max)
    };
    assert!(gap(&a, &b) < 1e-6, "background vs EM: {} mm", gap(&a, &b));
    // And the background does move the robot (the comparison is not vacuous).
    assert!(
        gap(&a, &c) > 1.0,
        "the background moved the tip {} mm",
        gap(&a, &c)
    );
}

#[test]
fn a_bad_uncertainty_file_is_bad_input_naming_the_key() {
    let dir = Dir::new();
    let sources = dir.file("s.json", MAGNET);
    for (text, needle) in [
        // A value of the wrong type: serde names its line and column.
        (r#"{"background_field_mT": [0, "x", 0]}"#, "column 31"),
        (r#"{"stiffness_rel": -0.2}"#, "stiffness_rel"),
        (r#"{"backgroud_field_mT": [0, 0, 0]}"#, "backgroud_field_mT"),
    ] {
        let set = dir.file("bad.json", text);
        let out = shape(&[
            "--sources",
            sources.to_str().unwrap(),
            "--base",
            "0,0,0",
            "--free-length",
            "25",
            "--uncertainty",
            set.to_str().unwrap(),
        ]);
        assert_eq!(out.status.code(), Some(2), "{text}");
        assert!(out.stdout.is_empty());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(needle) && err.contains("bad.json"),
            "{text}: {err}"
        );
    }
}
