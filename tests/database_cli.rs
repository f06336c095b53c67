//! `magplan db ...` and `magplan calibrate` end to end.

use std::process::Command;

fn magplan(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_magplan"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn build_info_phase_import_and_calibrate() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("pm1.db");
    let db_s = db.to_str().unwrap();
    let out = magplan(&[
        "db",
        "build",
        "--strategy",
        "pm1",
        "--grid",
        "10",
        "--out",
        db_s,
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    let out = magplan(&["db", "info", db_s]);
    assert!(out.status.success());
    let info: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let families = info["families"].as_array().unwrap();
    assert_eq!(families.len(), 2);
    assert_eq!(families[0]["family"], "one-magnet-pull");
    assert!(families[0]["rejected"]["gap"].as_u64().unwrap() > 0);
    assert!(!families[0]["per_class"].as_array().unwrap().is_empty());

    let png = dir.path().join("phase.png");
    let out = magplan(&["db", "phase", db_s, "--out", png.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(&png).unwrap();
    assert!(img.width() > 100 && img.height() > 100);

    let csv = dir.path().join("rig.csv");
    std::fs::write(
        &csv,
        "family,m1_x_mm,m1_y_mm,m1_direction_deg,em_bx_mT,em_by_mT,tda_deg,shape_class\n\
         em-only,,,,0,2,40.0,2\nem-only,,,,0,4,55.0,2\nem-only,,,,1,4,50.0,2\n\
         one-magnet-pull,25,-40,-90,0,0,-30.0,4\n",
    )
    .unwrap();
    let merged = dir.path().join("merged.db");
    let out = magplan(&[
        "db",
        "import",
        csv.to_str().unwrap(),
        "--db",
        db_s,
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = magplan(&["db", "info", merged.to_str().unwrap()]);
    let info: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let em = info["families"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["family"] == "em-only")
        .unwrap();
    assert_eq!(em["measured"], 3);

    let robot = dir.path().join("robot.json");
    let out = magplan(&[
        "calibrate",
        csv.to_str().unwrap(),
        "--fit",
        "stiffness",
        "--out",
        robot.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(
        report["rmse_after_deg"].as_f64().unwrap() < report["rmse_before_deg"].as_f64().unwrap()
    );
    assert!(
        std::fs::read_to_string(&robot)
            .unwrap()
            .contains("sections")
    );
}

#[test]
fn bad_input_exits_2_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let not_db = dir.path().join("not.db");
    std::fs::write(&not_db, "hello").unwrap();
    let out = magplan(&["db", "info", not_db.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a magplan shape database"));

    let missing = dir.path().join("missing.db");
    let out = magplan(&["db", "info", missing.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));

    let target = dir.path().join("x.db");
    let out = magplan(&[
        "db",
        "build",
        "--grid",
        "0",
        "--out",
        target.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("grid_mm"));
    assert!(!target.exists());

    let csv = dir.path().join("bad.csv");
    std::fs::write(
        &csv,
        "family,em_bx_mT,em_by_mT,tda_deg,shape_class\nem-only,1,oops,3,1\n",
    )
    .unwrap();
    let out = magplan(&["calibrate", csv.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("line 2, column `em_by_mT`"), "{err}");
}
