//! `magplan plan` on bad input: exit status 2, a message naming the input, no plan.json.

use std::process::Command;

fn run(args: &[&str], out: &std::path::Path) -> (i32, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_magplan"))
        .arg("plan")
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn bad_input_exits_2_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let missing = dir.path().join("missing.png");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec![missing.display().to_string()], "missing.png"),
        (vec!["--max-steps".into(), "0".into()], "--max-steps"),
        (vec!["--beam".into(), "0".into()], "--beam"),
        (vec!["--step-mean".into(), "plain".into()], "per-step"),
        (vec!["--strategy".into(), "pm3".into()], "pm3"),
        (vec!["--entry".into(), "1,2,3".into()], "X,Y"),
        (vec!["--mm-per-px".into(), "-1".into()], "--mm-per-px"),
        // A target the robot cannot reach: outside the default phantom's lumen.
        (vec!["--target".into(), "0,40".into()], "target (--target)"),
        // A continuous plan has no steps to count or beam-search.
        (
            vec!["--continuous".into(), "--max-steps".into(), "3".into()],
            "'--continuous' cannot be used with '--max-steps",
        ),
        (
            vec!["--continuous".into(), "--beam".into(), "2".into()],
            "'--continuous' cannot be used with '--beam",
        ),
    ];
    for (args, names) in cases {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, err) = run(&a, &out);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(names), "{args:?}: {err}");
        assert!(!out.join("plan.json").exists());
    }
}

#[test]
fn a_rig_file_with_a_bad_value_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let rig = dir.path().join("rig.json");
    std::fs::write(&rig, r#"{"arms": [], "electromagnet": {"max_field_mT": -3, "center_mm": [0,0,0], "radius_mm": 15}}"#).unwrap();
    let out = dir.path().join("out");
    let (code, err) = run(&["--rig", rig.to_str().unwrap()], &out);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("rig.json") && err.contains("max_field_mT"),
        "{err}"
    );
    assert!(!out.join("plan.json").exists());
}

#[test]
fn a_bad_objective_or_uncertainty_file_is_named_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let set = dir.path().join("uncertainty.json");
    let (code, err) = run(&["--objective", "worst"], &out);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("nominal or robust"), "{err}");
    for (text, key) in [
        (r#"{"stiffness_rel": -0.1}"#, "stiffness_rel"),
        (r#"{"stiffness": 0.1}"#, "stiffness"),
    ] {
        std::fs::write(&set, text).unwrap();
        let (code, err) = run(&["--uncertainty", set.to_str().unwrap()], &out);
        assert_eq!(code, 2, "{text}: {err}");
        assert!(
            err.contains("uncertainty.json") && err.contains(key),
            "{text}: {err}"
        );
        assert!(!out.exists(), "{text}: an output directory was made");
    }
}

#[test]
fn keep_out_values_that_are_not_lengths_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    // The default rig with one key replaced by raw JSON text.
    let default = serde_json::to_string(&magplan::rig::Rig::default()).unwrap();
    let with = |key: &str, raw: &str| {
        let mut v: serde_json::Value = serde_json::from_str(&default).unwrap();
        v[key] = serde_json::Value::from(0.0);
        let text = serde_json::to_string(&v).unwrap();
        text.replace(&format!("\"{key}\":0.0"), &format!("\"{key}\":{raw}"))
    };
    for (body, key) in [
        (with("wall_thickness_mm", "-1.5"), "wall_thickness_mm"),
        (with("phantom_top_mm", "-2"), "phantom_top_mm"),
        (with("wall_thickness_mm", "\"NaN\""), "wall_thickness_mm"),
        (with("phantom_top_mm", "1e999"), "phantom_top_mm"),
    ] {
        assert!(!body.contains(":0.0") || body.contains(key), "{body}");
        let rig = dir.path().join("rig.json");
        std::fs::write(&rig, &body).unwrap();
        let (code, err) = run(&["--rig", rig.to_str().unwrap()], &out);
        assert_eq!(code, 2, "{body}: {err}");
        assert!(
            err.contains("rig.json") && err.contains(key),
            "{body}: {err}"
        );
        assert!(!out.exists(), "{body}: wrote {}", out.display());
    }
}

/// With no image, `magplan plan` plans the phantom built into the binary, from a directory
/// where no phantoms/ lies, and says so.
#[test]
fn with_no_image_the_built_in_phantom_is_planned_from_anywhere() {
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_magplan"))
        .current_dir(dir.path())
        .args([
            "plan",
            "--max-steps",
            "2",
            "--strategy",
            "pm1",
            "--out",
            "here",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(err.contains("built-in default phantom"), "{err}");
    let plan = std::fs::read_to_string(dir.path().join("here/plan.json")).unwrap();
    assert!(plan.contains("serpentine.png"), "{plan}");
}
