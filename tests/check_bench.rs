//! `magplan bench` checks each plan under draws from the uncertainty set: bench.json's
//! rows carry the check's summary and the table gains the robust columns; the draws are
//! seeded, so a second bench gives the same figures.

use std::path::Path;
use std::process::Command;

use magplan::phantom::synthetic::{Piece, SyntheticPhantom, Tube};
use magplan::report::bench::BenchReport;

fn write_phantom(dir: &Path) {
    let tube = Tube::from_pieces(
        [-27.0, -3.0],
        0.0,
        &[
            Piece::Straight(16.0),
            Piece::Arc {
                radius_mm: 25.0,
                turn_deg: 20.0,
            },
            Piece::Straight(40.0),
        ],
        3.0,
    );
    SyntheticPhantom {
        width_px: 500,
        height_px: 300,
        mm_per_px: 0.1,
        tubes: vec![tube],
        lumen_bright: true,
    }
    .render()
    .save(dir.join("bend.png"))
    .unwrap();
    std::fs::write(dir.join("bend.json"), r#"{"mm_per_px": 0.1}"#).unwrap();
}

#[test]
fn bench_rows_carry_the_checks_touching_share_and_robust_clearance() {
    let dir = tempfile::tempdir().unwrap();
    write_phantom(dir.path());
    let set = dir.path().join("u.json");
    std::fs::write(&set, r#"{"stiffness_rel": 0.05}"#).unwrap();
    let run = |out: &str| {
        let out = dir.path().join(out);
        let o = Command::new(env!("CARGO_BIN_EXE_magplan"))
            .args([
                "bench",
                dir.path().to_str().unwrap(),
                "--strategies",
                "em",
                "--max-steps",
                "2",
                "--check-draws",
                "4",
                "--uncertainty",
                set.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
        let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = std::fs::read_to_string(out.join("bench.json")).unwrap();
        let report: BenchReport = serde_json::from_str(&text).unwrap();
        (stdout, stderr, report)
    };
    let (stdout, stderr, report) = run("a");
    assert!(stdout.contains("draws touching"), "{stdout}\n{stderr}");
    let row = &report.results[0];
    let c = row.check.as_ref().expect("the plan was checked");
    assert!((0.0..=1.0).contains(&c.touching_share));
    assert!(c.steps_touching_share <= c.touching_share);
    assert!(c.worst_min_wall_distance_mm <= c.robust_worst_min_wall_distance_mm);
    assert!(c.robust_mean_min_wall_distance_mm <= c.median_mean_min_wall_distance_mm + 1e-12);
    // The check's nominal run is the plan: the same mean as the row's.
    let mean = row.mean_min_wall_distance_mm.unwrap();
    assert!(
        (c.nominal_mean_min_wall_distance_mm - mean).abs() < 0.05,
        "{} vs {mean}",
        c.nominal_mean_min_wall_distance_mm
    );
    let (_, _, again) = run("b");
    assert_eq!(again.results[0].check, row.check);
}
