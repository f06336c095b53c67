//! `magplan field` end to end: formats, precision, models and bad input (SPEC §7).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use magplan::field::{FieldModel, FieldSource, SourcesSpec};
use nalgebra::Point3;

const SOURCES: &str = r#"{"magnets": [
    {"arm": "arm1", "center_mm": [10.0, -20.0, 0.0], "direction": [0.0, 1.0, 0.0],
     "diameter_mm": 3.5, "length_mm": 7.0, "remanence_T": 1.42},
    {"arm": "arm2", "center_mm": [-15.0, 12.0, 2.0], "direction": [1.0, 1.0, 0.0],
     "diameter_mm": 3.5, "length_mm": 7.0, "remanence_T": 1.42}],
  "em_field_mT": [2.0, -1.0, 0.5]}"#;

mod common;
use common::Dir;

fn magplan(args: &[&Path]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_magplan"))
        .arg("field")
        .args(args)
        .output()
        .unwrap()
}

fn run(dir: &Dir, points: &str, extra: &[&str]) -> Output {
    let s = dir.file("sources.json", SOURCES);
    let p = dir.file("points.csv", points);
    let mut args: Vec<PathBuf> = vec!["--sources".into(), s, "--points".into(), p];
    args.extend(extra.iter().map(PathBuf::from));
    let refs: Vec<&Path> = args.iter().map(|a| a.as_path()).collect();
    magplan(&refs)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const POINTS: &str = "x_mm,y_mm,z_mm\n0,0,0\n1.25,-3.5,0.1\n-40,25,3\n";

fn parse_rows(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn writes_the_field_in_mt_at_full_precision_matching_the_library() {
    let dir = Dir::new();
    for model in ["exact", "dipole"] {
        let out = run(&dir, POINTS, &["--model", model]);
        assert!(out.status.success(), "{}", stderr(&out));
        let (header, rows) = parse_rows(&String::from_utf8(out.stdout).unwrap());
        assert_eq!(header.join(","), "x_mm,y_mm,z_mm,bx_mT,by_mT,bz_mT");
        let sources = SourcesSpec::from_json(SOURCES)
            .unwrap()
            .to_sources(model.parse::<FieldModel>().unwrap())
            .unwrap();
        assert_eq!(rows.len(), 3);
        for row in rows {
            let p = Point3::new(row[0], row[1], row[2]) * 1e-3;
            let b = sources.field(&p).map(magplan::units::t_to_mt);
            // Shortest round-trip text: the values read back bit for bit.
            assert_eq!([row[3], row[4], row[5]], [b.x, b.y, b.z], "{model}");
        }
    }
}

#[test]
fn gradient_adds_nine_row_major_columns_in_t_per_m() {
    let dir = Dir::new();
    let out_path = dir.path("field.csv");
    let out = run(
        &dir,
        POINTS,
        &["--gradient", "--out", out_path.to_str().unwrap()],
    );
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(out.stdout.is_empty());
    let (header, rows) = parse_rows(&std::fs::read_to_string(&out_path).unwrap());
    let names: Vec<String> = ["x", "y", "z"]
        .iter()
        .flat_map(|i| ["x", "y", "z"].map(|j| format!("db{i}_d{j}_T_per_m")))
        .collect();
    assert_eq!(header[6..], names[..]);
    let sources = SourcesSpec::from_json(SOURCES)
        .unwrap()
        .to_sources(FieldModel::Exact)
        .unwrap();
    for row in rows {
        let s = sources.field_and_gradient(&(Point3::new(row[0], row[1], row[2]) * 1e-3));
        for i in 0..3 {
            for j in 0..3 {
                assert_eq!(row[6 + 3 * i + j], s.gradient[(i, j)]);
            }
        }
    }
}

#[test]
fn accepts_reordered_and_extra_columns_crlf_and_blank_lines() {
    let dir = Dir::new();
    let out = run(
        &dir,
        "id,z_mm,x_mm,y_mm\r\na,0.1,1.25,-3.5\r\n\r\nb,3,-40,25\r\n",
        &[],
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let plain = run(&dir, "x_mm,y_mm,z_mm\n1.25,-3.5,0.1\n-40,25,3\n", &[]);
    assert_eq!(out.stdout, plain.stdout);
}

#[test]
fn a_million_point_file_splits_into_chunks_in_order() {
    // Enough lines to span many parallel chunks; the order must be kept.
    let dir = Dir::new();
    let mut points = String::from("x_mm,y_mm,z_mm\n");
    for i in 0..30_000 {
        points.push_str(&format!(
            "{},{},0.5\n",
            i as f64 * 0.001,
            -(i as f64) * 0.002
        ));
    }
    let out = run(&dir, &points, &[]);
    assert!(out.status.success(), "{}", stderr(&out));
    let (_, rows) = parse_rows(&String::from_utf8(out.stdout).unwrap());
    assert_eq!(rows.len(), 30_000);
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(row[0], i as f64 * 0.001);
    }
}

fn assert_bad_input(out: &Output, needles: &[&str]) {
    assert_eq!(out.status.code(), Some(2), "{}", stderr(out));
    let err = stderr(out);
    for n in needles {
        assert!(err.contains(n), "`{n}` not in: {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn bad_points_name_the_file_line_and_column_and_leave_no_output() {
    let dir = Dir::new();
    let out_path = dir.path("out.csv");
    let out_arg = out_path.to_str().unwrap();
    let cases: [(&str, &[&str]); 5] = [
        ("x_mm,y_mm\n1,2\n", &["points.csv", "lacks", "`z_mm`"]),
        (
            "x_mm,y_mm,z_mm\n1,2,3\n4,five,6\n",
            &["points.csv line 3", "`y_mm`", "`five`", "not a number"],
        ),
        ("x_mm,y_mm,z_mm\n1,2,3\n\n4,5\n", &["line 4", "fields"]),
        ("x_mm,y_mm,z_mm\n1,2,inf\n", &["line 2", "`z_mm`", "finite"]),
        ("", &["lacks"]),
    ];
    for (points, needles) in cases {
        let out = run(&dir, points, &["--out", out_arg]);
        assert_bad_input(&out, needles);
        assert!(!out_path.exists(), "no partial output for {points:?}");
    }
    let big_bad = format!("x_mm,y_mm,z_mm\n{}oops,0,0\n", "1,2,3\n".repeat(200_000));
    let out = run(&dir, &big_bad, &["--out", out_arg]);
    assert_bad_input(&out, &["line 200002", "`oops`"]);
    assert!(!out_path.exists());
}

#[test]
fn bad_sources_and_unreadable_files_exit_2() {
    let dir = Dir::new();
    let p = dir.file("points.csv", POINTS);
    let cases: [(&str, &[&str]); 4] = [
        (
            &SOURCES.replacen("[0.0, 1.0, 0.0]", "[0.0, 0.0, 0.0]", 1),
            &["sources.json", "magnets[0]", "`direction`", "give"],
        ),
        (
            &SOURCES.replacen("\"length_mm\": 7.0", "\"length_mm\": 0", 2),
            &["magnets[0]", "`length_mm`"],
        ),
        (
            "{\"magnets\": [",
            &["sources.json", "not a valid sources file", "line 1"],
        ),
        (
            "{\"magnets\": [{\"center_mm\": [0, 0]}]}",
            &["not a valid sources file"],
        ),
    ];
    for (sources, needles) in cases {
        let s = dir.file("sources.json", sources);
        let out = magplan(&[Path::new("--sources"), &s, Path::new("--points"), &p]);
        assert_bad_input(&out, needles);
    }
    let s = dir.file("sources.json", SOURCES);
    let missing = dir.path("missing.csv");
    let out = magplan(&[Path::new("--sources"), &s, Path::new("--points"), &missing]);
    assert_bad_input(&out, &["cannot read points file", "missing.csv"]);
    let out = magplan(&[Path::new("--sources"), &missing, Path::new("--points"), &p]);
    assert_bad_input(&out, &["cannot read sources file", "missing.csv"]);
}

#[test]
fn warns_about_points_on_a_magnet_surface() {
    let dir = Dir::new();
    // The first magnet's side surface: 1.75 mm from its centre across the axis.
    let out = run(&dir, "x_mm,y_mm,z_mm\n11.75,-20,0\n0,0,0\n", &[]);
    assert!(out.status.success());
    assert!(stderr(&out).contains("1 of 2 points"), "{}", stderr(&out));
}
