//! The centerline through wide, aneurysm-like bulges lies on the medial ridge: at every
//! point, its distance to the walls is within 0.03 mm (a third of a pixel) of the largest
//! wall distance across the lumen along its normal. The walls and the ridge are found here
//! independently of the extractor: wall points where the rendered lumen's coverage crosses
//! one half between neighbouring pixel centres, and the ridge by brute force (every wall
//! point, every offset along the normal).

use magplan::phantom::synthetic::{Piece, SyntheticPhantom, Tube};
use magplan::phantom::{Phantom, PhantomOverrides, PhantomSettings, PhantomSpec};
use nalgebra::{Point2, Vector2};

/// How far the centerline's wall distance may fall short of the ridge's, m: a third of a
/// pixel. The extractor's walls are those of the image after its segmentation's smoothing,
/// which rounds the sharp corners where a sac meets its tube by about 0.02 mm.
const TOLERANCE_M: f64 = 0.03e-3;

/// Wall points of the rendered phantom (m, phantom frame): where the coverage crosses 0.5
/// between horizontally or vertically adjacent pixel centres, linearly interpolated.
fn wall_points(ph: &SyntheticPhantom) -> Vec<Point2<f64>> {
    let (w, h, s) = (
        ph.width_px as usize,
        ph.height_px as usize,
        ph.mm_per_px * 1e-3,
    );
    let cov = ph.coverage();
    let centre = |col: f64, row: f64| {
        Point2::new(
            (col + 0.5 - w as f64 / 2.0) * s,
            (h as f64 / 2.0 - row - 0.5) * s,
        )
    };
    let mut out = Vec::new();
    for row in 0..h {
        for col in 0..w {
            let a = cov[row * w + col] as f64;
            for (dc, dr) in [(1, 0), (0, 1)] {
                let (c2, r2) = (col + dc, row + dr);
                if c2 >= w || r2 >= h {
                    continue;
                }
                let b = cov[r2 * w + c2] as f64;
                if (a >= 0.5) != (b >= 0.5) {
                    let f = (a - 0.5) / (a - b);
                    out.push(centre(
                        col as f64 + f * dc as f64,
                        row as f64 + f * dr as f64,
                    ));
                }
            }
        }
    }
    out
}

fn distance(walls: &[Point2<f64>], p: &Point2<f64>) -> f64 {
    walls
        .iter()
        .map(|q| (q - p).norm_squared())
        .fold(f64::INFINITY, f64::min)
        .sqrt()
}

/// The largest wall distance along the line through `p` with direction `n`, over offsets
/// up to `reach` either side: every 0.05 mm, then every 1 µm around the best.
fn ridge_distance(walls: &[Point2<f64>], p: &Point2<f64>, n: &Vector2<f64>, reach: f64) -> f64 {
    let best_on = |lo: f64, hi: f64, step: f64| {
        let k = ((hi - lo) / step).ceil() as usize;
        (0..=k)
            .map(|i| lo + (hi - lo) * i as f64 / k as f64)
            .map(|t| (t, distance(walls, &(p + n * t))))
            .fold(
                (0.0, f64::NEG_INFINITY),
                |a, b| if b.1 > a.1 { b } else { a },
            )
    };
    let (t, _) = best_on(-reach, reach, 0.05e-3);
    best_on(t - 0.05e-3, t + 0.05e-3, 1e-6).1
}

/// The worst shortfall of the centerline's wall distance from the ridge's (m), and where
/// (mm), away from the last 3 mm at the image border.
fn worst_shortfall(ph: &SyntheticPhantom) -> (f64, [f64; 2]) {
    let spec = PhantomSpec::from_overrides(
        "bulge",
        &PhantomOverrides {
            mm_per_px: Some(ph.mm_per_px),
            ..Default::default()
        },
        "test",
    );
    let out = Phantom::from_image(ph.render(), &spec, &PhantomSettings::default()).unwrap();
    let walls = wall_points(ph);
    let (hw, hh) = (
        (ph.width_px as f64 * ph.mm_per_px / 2.0 - 3.0) * 1e-3,
        (ph.height_px as f64 * ph.mm_per_px / 2.0 - 3.0) * 1e-3,
    );
    let c = out.centerline();
    let mut worst = (f64::NEG_INFINITY, [0.0; 2]);
    for (p, t) in c.points().iter().zip(c.tangents()) {
        if p.x.abs() > hw || p.y.abs() > hh {
            continue;
        }
        let d = distance(&walls, p);
        let ridge = ridge_distance(&walls, p, &Vector2::new(-t.y, t.x), 0.8 * d);
        if ridge - d > worst.0 {
            worst = (ridge - d, [p.x * 1e3, p.y * 1e3]);
        }
    }
    worst
}

/// A 3 mm tube widening smoothly to `peak_mm` around arc length `at_mm`.
fn fusiform(tube: Tube, at_mm: f64, peak_mm: f64) -> Tube {
    tube.with_half_width(move |s| 3.0 + (peak_mm - 3.0) * (-((s - at_mm) / 6.0).powi(2)).exp())
}

#[test]
fn a_fusiform_bulge_on_a_bend_keeps_the_centerline_on_the_ridge() {
    let bend = Tube::from_pieces(
        [-40.0, -20.0],
        0.0,
        &[
            Piece::Straight(25.0),
            Piece::Arc {
                radius_mm: 25.0,
                turn_deg: 90.0,
            },
            Piece::Straight(30.0),
        ],
        3.0,
    );
    let middle = bend.length_mm() / 2.0;
    let ph = SyntheticPhantom {
        width_px: 700,
        height_px: 600,
        mm_per_px: 0.1,
        tubes: vec![fusiform(bend, middle, 8.0)],
        lumen_bright: true,
    };
    let (short, at) = worst_shortfall(&ph);
    eprintln!(
        "fusiform bulge: worst shortfall {:.4} mm at {at:?}",
        short * 1e3
    );
    assert!(
        short <= TOLERANCE_M,
        "{} mm short of the ridge at {at:?}",
        short * 1e3
    );
}

#[test]
fn a_saccular_bulge_beside_a_straight_tube_keeps_the_centerline_on_the_ridge() {
    // A 6 mm-radius sac whose centre is 2 mm off the tube's axis: half-width up to 8 mm.
    let tube = Tube::from_pieces([-40.0, 0.0], 0.0, &[Piece::Straight(80.0)], 3.0);
    let sac = Tube::from_pieces([0.0, 2.0], 0.0, &[Piece::Straight(0.02)], 6.0);
    let ph = SyntheticPhantom {
        width_px: 700,
        height_px: 300,
        mm_per_px: 0.1,
        tubes: vec![tube, sac],
        lumen_bright: true,
    };
    let (short, at) = worst_shortfall(&ph);
    eprintln!(
        "saccular bulge: worst shortfall {:.4} mm at {at:?}",
        short * 1e3
    );
    assert!(
        short <= TOLERANCE_M,
        "{} mm short of the ridge at {at:?}",
        short * 1e3
    );
}
