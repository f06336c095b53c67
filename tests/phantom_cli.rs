//! `magplan centerline`: the CSV contract (SPEC §7) and every bad input → exit 2 with a
//! message naming the input, what is wrong and the fix.

use std::path::{Path, PathBuf};
use std::process::Command;

use magplan::phantom::synthetic::{Piece, SyntheticPhantom, Tube};

fn magplan(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_magplan"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A 60 mm × 40 mm, 0.2 mm/px phantom: a bend from the left to the right border.
fn small_phantom(dir: &Path, name: &str) -> PathBuf {
    let t = Tube::from_pieces(
        [-33.0, -5.0],
        0.0,
        &[
            Piece::Straight(15.0),
            Piece::Arc {
                radius_mm: 15.0,
                turn_deg: 40.0,
            },
            Piece::Arc {
                radius_mm: 15.0,
                turn_deg: -40.0,
            },
            Piece::Straight(30.0),
        ],
        3.0,
    );
    let ph = SyntheticPhantom {
        width_px: 300,
        height_px: 200,
        mm_per_px: 0.2,
        tubes: vec![t],
        lumen_bright: true,
    };
    let path = dir.join(name);
    ph.render().save(&path).unwrap();
    std::fs::write(path.with_extension("json"), "{ \"mm_per_px\": 0.2 }").unwrap();
    path
}

fn assert_bad(args: &[&str], must_contain: &[&str]) {
    let (code, stdout, stderr) = magplan(args);
    assert_eq!(code, 2, "args {args:?}: stderr {stderr}");
    assert!(stdout.is_empty(), "no partial output on stdout: {stdout}");
    for m in must_contain {
        assert!(stderr.contains(m), "args {args:?}: {m:?} not in {stderr:?}");
    }
}

#[test]
fn writes_the_centerline_csv_entry_to_target() {
    let dir = tempfile::tempdir().unwrap();
    let img = small_phantom(dir.path(), "bend.png");
    let out = dir.path().join("c.csv");
    let pic = dir.path().join("c.png");
    let (code, _, stderr) = magplan(&[
        "centerline",
        img.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--picture",
        pic.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("s_mm,x_mm,y_mm,half_width_mm"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert!(rows.len() > 100);
    // Entry on the left border, target on the right (default openings).
    assert!(rows[0][1] < -29.0 && rows.last().unwrap()[1] > 29.0);
    for w in rows.windows(2) {
        let step = (w[1][1] - w[0][1]).hypot(w[1][2] - w[0][2]);
        assert!(step <= 0.5 && w[1][0] > w[0][0]);
        assert!((w[1][0] - w[0][0] - step).abs() < 1e-9);
    }
    for r in &rows {
        assert!((r[3] - 3.0).abs() < 0.1, "half-width {r:?}");
    }
    // Full precision: s values are not rounded to a few digits.
    assert!(
        text.lines()
            .nth(2)
            .unwrap()
            .split(',')
            .next()
            .unwrap()
            .len()
            > 6
    );
    let picture = image::open(&pic).unwrap();
    assert_eq!((picture.width(), picture.height()), (300, 200));
    // Standard output when --out is omitted, identical to the file.
    let (code, stdout, _) = magplan(&["centerline", img.to_str().unwrap()]);
    assert_eq!(code, 0);
    assert_eq!(stdout, text);
}

/// A PNG whose header claims `w × h` pixels (no real pixel data).
fn png_claiming(w: u32, h: u32) -> Vec<u8> {
    fn crc32(data: &[u8]) -> u32 {
        let mut c = 0xFFFF_FFFFu32;
        for &b in data {
            c ^= b as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
        }
        !c
    }
    let chunk = |kind: &[u8], data: &[u8]| {
        let mut v = (data.len() as u32).to_be_bytes().to_vec();
        let mut body = kind.to_vec();
        body.extend_from_slice(data);
        v.extend_from_slice(&body);
        v.extend_from_slice(&crc32(&body).to_be_bytes());
        v
    };
    let mut ihdr = w.to_be_bytes().to_vec();
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[8, 0, 0, 0, 0]); // 8-bit grey
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend(chunk(b"IHDR", &ihdr));
    png.extend(chunk(
        b"IDAT",
        &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01],
    ));
    png.extend(chunk(b"IEND", &[]));
    png
}

#[test]
fn huge_claimed_dimensions_are_refused_before_decoding() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("huge.png");
    std::fs::write(&p, png_claiming(40_000, 40_000)).unwrap();
    assert_bad(
        &["centerline", p.to_str().unwrap()],
        &["huge.png", "40000x40000", "downscale"],
    );
}

#[test]
fn a_file_that_is_not_an_image_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("notes.png");
    std::fs::write(&p, "these are not pixels\n").unwrap();
    assert_bad(
        &["centerline", p.to_str().unwrap()],
        &[
            "notes.png",
            "not a readable PNG or JPEG",
            "give a PNG or JPEG",
        ],
    );
    assert_bad(
        &[
            "centerline",
            dir.path().join("missing.png").to_str().unwrap(),
        ],
        &["missing.png", "check the path"],
    );
}

#[test]
fn bad_sidecar_json_names_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let img = small_phantom(dir.path(), "p.png");
    std::fs::write(
        dir.path().join("p.json"),
        "{\n  \"mm_per_px\": 0.2,\n  \"entry_mm\": [1, 2, 3]\n}\n",
    )
    .unwrap();
    assert_bad(
        &["centerline", img.to_str().unwrap()],
        &["p.json", "line 3", "entry_mm"],
    );
    std::fs::write(dir.path().join("p.json"), "{ \"mm_per_pixel\": 0.2 }").unwrap();
    assert_bad(
        &["centerline", img.to_str().unwrap()],
        &["p.json", "mm_per_pixel"],
    );
    std::fs::write(dir.path().join("p.json"), "{ \"mm_per_px\": -0.2 }").unwrap();
    assert_bad(
        &["centerline", img.to_str().unwrap()],
        &["p.json key \"mm_per_px\"", "positive"],
    );
}

#[test]
fn scale_must_be_positive() {
    let dir = tempfile::tempdir().unwrap();
    let img = small_phantom(dir.path(), "p.png");
    for s in ["0", "-0.1"] {
        assert_bad(
            &["centerline", img.to_str().unwrap(), "--mm-per-px", s],
            &[
                "--mm-per-px",
                "must be a positive number",
                "millimetres per pixel",
            ],
        );
    }
}

#[test]
fn entry_and_target_must_lie_in_the_lumen() {
    let dir = tempfile::tempdir().unwrap();
    let img = small_phantom(dir.path(), "p.png");
    let img = img.to_str().unwrap();
    assert_bad(
        &["centerline", img, "--entry", "0,18"],
        &[
            "entry (--entry)",
            "not inside the lumen",
            "nearest lumen point",
            "move the point",
        ],
    );
    assert_bad(
        &["centerline", img, "--target", "20,-18"],
        &["target (--target)", "not inside the lumen"],
    );
    assert_bad(
        &["centerline", img, "--entry", "100,0"],
        &["entry (--entry)", "outside the image"],
    );
    assert_bad(&["centerline", img, "--entry", "1,2,3"], &["X,Y"]);
}

#[test]
fn an_image_without_lumen_opening_or_path_says_so() {
    let dir = tempfile::tempdir().unwrap();
    // Uniform grey: no lumen.
    let p = dir.path().join("blank.png");
    image::GrayImage::from_pixel(100, 80, image::Luma([128]))
        .save(&p)
        .unwrap();
    assert_bad(
        &["centerline", p.to_str().unwrap()],
        &["blank.png", "no lumen found", "nearly uniform"],
    );

    // A closed vessel inside the image: no opening for the default entry.
    let t = Tube::from_pieces([-8.0, 0.0], 0.0, &[Piece::Straight(16.0)], 2.0);
    let ph = SyntheticPhantom {
        width_px: 150,
        height_px: 100,
        mm_per_px: 0.2,
        tubes: vec![t],
        lumen_bright: true,
    };
    let p = dir.path().join("closed.png");
    ph.render().save(&p).unwrap();
    assert_bad(
        &["centerline", p.to_str().unwrap(), "--mm-per-px", "0.2"],
        &["closed.png", "does not reach the image border", "--entry"],
    );
    // ... and with an entry given, no opening for the default target.
    assert_bad(
        &[
            "centerline",
            p.to_str().unwrap(),
            "--mm-per-px",
            "0.2",
            "--entry",
            "-6,0",
        ],
        &["closed.png", "no default target", "--target"],
    );

    // Two vessels: entry in one, target in the other.
    let a = Tube::from_pieces([-16.0, 5.0], 0.0, &[Piece::Straight(32.0)], 2.0);
    let b = Tube::from_pieces([-16.0, -5.0], 0.0, &[Piece::Straight(32.0)], 2.0);
    let ph = SyntheticPhantom {
        width_px: 150,
        height_px: 100,
        mm_per_px: 0.2,
        tubes: vec![a, b],
        lumen_bright: true,
    };
    let p = dir.path().join("two.png");
    ph.render().save(&p).unwrap();
    assert_bad(
        &[
            "centerline",
            p.to_str().unwrap(),
            "--mm-per-px",
            "0.2",
            "--entry",
            "-14,5",
            "--target",
            "14,-5",
        ],
        &["two.png", "no path along the lumen", "not connected"],
    );
}
