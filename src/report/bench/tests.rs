//! Unit tests of the bench's table, file and picture.

use image::Rgb;

use super::picture::{LEFT, PANEL_HEIGHT, RIGHT, WIDTH, nice_tick};
use super::*;
use crate::report::pictures::PALETTE;

fn row(phantom: &str, strategy: &str, steps: &[(f64, f64, f64)]) -> BenchRow {
    BenchRow {
        phantom: phantom.into(),
        image: format!("{phantom}.png"),
        strategy: strategy.into(),
        mode: "step".into(),
        steps: Some(steps.len()),
        mean_min_wall_distance_mm: Some(2.0),
        worst_min_wall_distance_mm: Some(1.5),
        ideal_mean_min_wall_distance_mm: Some(2.5),
        share_of_ideal: Some(0.8),
        samples: Some(10),
        solver_failures: Some(1),
        transition_failures: Some(0),
        touching_samples: Some(3),
        touching_clear_alone: Some(1),
        touching_clear_from_robot: Some(0),
        max_wall_force_mn: Some(0.02),
        moves: Some(1),
        snap_throughs: Some(0),
        largest_jump_mm: Some(0.4),
        run_min_wall_distance_mm: Some(0.3),
        moves_touching: Some(1),
        keep_out_violations: Some(0),
        planning_time_s: Some(0.5),
        per_step: steps
            .iter()
            .map(|&(a, b, d)| BenchStep {
                insertion_mm: [a, b],
                min_wall_distance_mm: d,
                ideal_min_wall_distance_mm: 2.5,
            })
            .collect(),
        check: None,
        error: None,
    }
}

fn report() -> BenchReport {
    let broken = BenchRow::failed(
        "broken",
        "broken.png",
        &BenchJob {
            phantom: "broken".into(),
            strategy: Strategy::Em,
            mode: PlanMode::Step,
        },
        "not an image | bad".into(),
    );
    // A continuous row: a sample per millimetre, 1.0 mm from the wall.
    let samples: Vec<(f64, f64, f64)> = (2..=30).map(|d| (d as f64, d as f64, 1.0)).collect();
    let continuous = BenchRow {
        mode: "continuous".into(),
        ..row("a", "em", &samples)
    };
    BenchReport {
        format: BENCH_FORMAT.into(),
        strategies: vec!["em".into(), "pm1".into()],
        modes: vec!["step".into(), "continuous".into()],
        results: vec![
            row("a", "em", &[(2.0, 10.0, 2.0), (10.0, 30.0, 1.5)]),
            continuous,
            row("a", "pm1", &[(2.0, 30.0, 2.2)]),
            broken,
        ],
        wall_time_s: 1.0,
    }
}

#[test]
fn markdown_has_a_row_per_result_and_escapes_pipes() {
    let md = report().to_markdown();
    let lines: Vec<&str> = md.lines().collect();
    assert_eq!(lines.len(), 2 + 4);
    assert!(lines[2].starts_with(
        "| a | em | step | 2 | 2.000 | 1.500 | 2.500 | 80.0% | 1/10 | 3/10 (1, 0) | 0.020 | 0/1 (0.40) | 0.300 | 1/1 | 0 | 0.50 |"
    ));
    assert!(
        lines[3].starts_with("| a | em | continuous | 29 |"),
        "{}",
        lines[3]
    );
    assert!(lines[5].contains("not an image \\| bad"), "{}", lines[5]);
    // Every row has the header's number of cells.
    let cells = |l: &str| l.matches('|').count() - l.matches("\\|").count();
    assert!(lines.iter().skip(2).all(|l| cells(l) == cells(lines[0])));
}

#[test]
fn json_round_trips() {
    let r = report();
    let back: BenchReport = serde_json::from_str(&r.to_json()).unwrap();
    assert_eq!(back, r);
}

#[test]
fn json_from_before_modes_reads_as_step_rows() {
    let mut v: serde_json::Value = serde_json::from_str(&report().to_json()).unwrap();
    v.as_object_mut().unwrap().remove("modes").unwrap();
    for r in v["results"].as_array_mut().unwrap() {
        r.as_object_mut().unwrap().remove("mode").unwrap();
    }
    let back: BenchReport = serde_json::from_value(v).unwrap();
    assert_eq!(back.modes, ["step"]);
    assert!(back.results.iter().all(|r| r.mode == "step"));
}

#[test]
fn picture_draws_each_strategy_and_mode_in_its_colour_in_its_panel() {
    let r = report();
    let img = bench_picture(&r);
    assert_eq!(img.dimensions(), (WIDTH, 2 * PANEL_HEIGHT));
    let count = |colour: Rgb<u8>, rows: std::ops::Range<u32>| {
        rows.flat_map(|y| (0..WIDTH).map(move |x| (x, y)))
            .filter(|&(x, y)| img.get_pixel(x, y) == &colour)
            .count()
    };
    // Colours: strategy, then mode (em step, em continuous, pm1 step, pm1 continuous).
    let (em, em_cont, pm1) = (PALETTE[0], PALETTE[1], PALETTE[2]);
    // Panel a: every row; panel broken: only the legend's short stroke.
    assert!(count(em, 0..PANEL_HEIGHT) > 1000);
    assert!(count(em_cont, 0..PANEL_HEIGHT) > 500);
    assert!(count(pm1, 0..PANEL_HEIGHT) > 1000);
    assert!(count(em, PANEL_HEIGHT..2 * PANEL_HEIGHT) < 200);
    // At 5 mm of insertion: pm1's 2.2 mm step above em's 2.0 mm step, above em's 1.0 mm
    // continuous line.
    let col = (LEFT as f64 + (WIDTH as i32 - RIGHT - LEFT) as f64 * 5.0 / 30.0) as u32;
    let first = |c: Rgb<u8>| (0..PANEL_HEIGHT).find(|&y| img.get_pixel(col, y) == &c);
    assert!(first(pm1).unwrap() < first(em).unwrap());
    assert!(first(em).unwrap() < first(em_cont).unwrap());
}

#[test]
fn a_continuous_rows_ideal_is_drawn_along_its_samples() {
    let mut r = report();
    r.results.retain(|row| row.mode == "continuous");
    let img = bench_picture(&r);
    let grey = Rgb([130, 130, 130]);
    let dashes = (0..PANEL_HEIGHT)
        .flat_map(|y| (0..(WIDTH as i32 - RIGHT) as u32).map(move |x| (x, y)))
        .filter(|&(x, y)| img.get_pixel(x, y) == &grey)
        .count();
    // Dashes half of the 28 mm of samples, about 330 px.
    assert!(dashes > 200, "{dashes} grey pixels");
}

#[test]
fn ticks_are_round() {
    assert_eq!(nice_tick(120.0), 20.0);
    assert_eq!(nice_tick(30.0), 5.0);
    assert_eq!(nice_tick(6.0), 1.0);
}

#[test]
fn a_directory_without_images_is_named() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("notes.txt"), b"x").unwrap();
    let e = find_phantoms(dir.path()).unwrap_err().to_string();
    assert!(
        e.contains(&dir.path().display().to_string()) && e.contains("no phantom image"),
        "{e}"
    );
    let e = find_phantoms(&dir.path().join("missing"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing"), "{e}");
}
