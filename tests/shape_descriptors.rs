//! Shape descriptors against shapes whose tip angle, TDA and class are known by
//! construction: exact samples of piecewise-circular curves (straight pieces, arcs) at
//! several resolutions, base headings and offsets, and a parabola with closed-form
//! tangent and arc length.

use std::f64::consts::{FRAC_PI_2, PI};

use magplan::shape::{ShapeClass, describe, shape_class, tda_rad, tip_angle_rad};
use nalgebra::{Point2, Vector2};
use proptest::prelude::*;

const MM: f64 = 1e-3;

/// A piece of a piecewise-circular curve: arc length (m) and signed curvature (1/m).
#[derive(Debug, Clone, Copy)]
struct Piece {
    length: f64,
    kappa: f64,
}

fn piece(length_mm: f64, kappa_per_mm: f64) -> Piece {
    Piece {
        length: length_mm * MM,
        kappa: kappa_per_mm / MM,
    }
}

/// Exact points of the curve made of `pieces`, starting at `origin` with heading
/// `heading`, at arc lengths 0, h, 2h, ... and the end (the last segment may be shorter).
fn sample(pieces: &[Piece], h: f64, origin: Point2<f64>, heading: f64) -> Vec<Point2<f64>> {
    let total: f64 = pieces.iter().map(|p| p.length).sum();
    let n = (total / h).ceil() as usize;
    let mut stations: Vec<f64> = (0..n).map(|k| k as f64 * h).collect();
    if total - stations[n - 1] < 1e-9 * h {
        stations.pop();
    }
    stations.push(total);
    stations
        .iter()
        .map(|&s| point_at(pieces, s, origin, heading))
        .collect()
}

fn point_at(pieces: &[Piece], s: f64, origin: Point2<f64>, heading: f64) -> Point2<f64> {
    let (mut p, mut theta, mut s0) = (origin, heading, 0.0);
    for (i, pc) in pieces.iter().enumerate() {
        let last = i == pieces.len() - 1;
        let t = if last {
            s - s0
        } else {
            (s - s0).min(pc.length)
        };
        let step = |t: f64| {
            if pc.kappa == 0.0 {
                Vector2::new(theta.cos(), theta.sin()) * t
            } else {
                let th = theta + pc.kappa * t;
                Vector2::new(th.sin() - theta.sin(), theta.cos() - th.cos()) / pc.kappa
            }
        };
        if s - s0 <= pc.length || last {
            return p + step(t);
        }
        p += step(pc.length);
        theta += pc.kappa * pc.length;
        s0 += pc.length;
    }
    p
}

/// Rotates by `angle` about the origin then moves by `shift`.
fn rigid(points: &[Point2<f64>], angle: f64, shift: Vector2<f64>) -> Vec<Point2<f64>> {
    let (s, c) = angle.sin_cos();
    points
        .iter()
        .map(|p| Point2::new(c * p.x - s * p.y, s * p.x + c * p.y) + shift)
        .collect()
}

fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(2.0 * PI);
    if w > PI { w - 2.0 * PI } else { w }
}

/// Resolutions (mm) and base poses every by-construction shape is checked at.
const RESOLUTIONS_MM: [f64; 5] = [1.0, 0.5, 0.37, 0.25, 0.1];
const HEADINGS: [f64; 4] = [0.0, 0.7, -2.3, PI];

fn assert_class(pieces: &[Piece], expected: ShapeClass) {
    for &h in &RESOLUTIONS_MM {
        for &heading in &HEADINGS {
            let origin = Point2::new(0.03 * heading.cos(), -0.02 + 0.01 * heading);
            let points = sample(pieces, h * MM, origin, heading);
            let d = describe(&points, heading).unwrap();
            assert_eq!(
                d.class,
                expected,
                "h = {h} mm, heading = {heading}: runs {:?} (pattern {})",
                d.runs(),
                d.pattern()
            );
            let covered: f64 = d.runs().iter().map(|r| r.length).sum();
            assert!((covered - d.free_length).abs() < 1e-12);
        }
    }
}

// Curvatures well clear of the 0.02 mm⁻¹ threshold: 0.08 and 0.13 mm⁻¹.
const K: f64 = 0.08;
const K2: f64 = 0.13;

#[test]
fn class_1_straight() {
    assert_class(&[piece(25.0, 0.0)], ShapeClass::Straight);
    // Gently curved below the threshold is still linear.
    assert_class(&[piece(25.0, 0.015)], ShapeClass::Straight);
}

#[test]
fn class_2_curved() {
    assert_class(&[piece(25.0, K)], ShapeClass::Curved);
    assert_class(&[piece(25.0, -K2)], ShapeClass::Curved);
}

#[test]
fn class_3_straight_then_curved() {
    assert_class(
        &[piece(10.0, 0.0), piece(15.0, K)],
        ShapeClass::StraightCurved,
    );
    assert_class(
        &[piece(15.0, 0.0), piece(10.0, -K)],
        ShapeClass::StraightCurved,
    );
}

#[test]
fn class_4_curved_then_straight() {
    assert_class(
        &[piece(12.0, -K2), piece(13.0, 0.0)],
        ShapeClass::CurvedStraight,
    );
}

#[test]
fn class_5_straight_curved_straight() {
    let p = [piece(8.0, 0.0), piece(9.0, K), piece(8.0, 0.0)];
    assert_class(&p, ShapeClass::StraightCurvedStraight);
}

#[test]
fn class_6_curved_counter_curved() {
    assert_class(
        &[piece(12.0, K), piece(13.0, -K2)],
        ShapeClass::CurvedCounterCurved,
    );
    assert_class(
        &[piece(12.0, -K), piece(13.0, K)],
        ShapeClass::CurvedCounterCurved,
    );
}

#[test]
fn class_7_straight_curved_counter_curved() {
    let p = [piece(8.0, 0.0), piece(8.0, -K), piece(9.0, K)];
    assert_class(&p, ShapeClass::StraightCurvedCounterCurved);
}

#[test]
fn class_8_curved_counter_curved_straight() {
    let p = [piece(8.0, K2), piece(9.0, -K), piece(8.0, 0.0)];
    assert_class(&p, ShapeClass::CurvedCounterCurvedStraight);
}

#[test]
fn class_9_curved_straight_curved_either_sign() {
    let same = [piece(8.0, K), piece(9.0, 0.0), piece(8.0, K)];
    assert_class(&same, ShapeClass::CurvedStraightCurved);
    let opposite = [piece(8.0, K), piece(9.0, 0.0), piece(8.0, -K2)];
    assert_class(&opposite, ShapeClass::CurvedStraightCurved);
}

#[test]
fn class_10_other_patterns() {
    let lclc = [
        piece(6.0, 0.0),
        piece(6.0, K),
        piece(6.0, 0.0),
        piece(7.0, -K),
    ];
    assert_class(&lclc, ShapeClass::Other);
    let ccc = [piece(8.0, K), piece(8.0, -K), piece(9.0, K)];
    assert_class(&ccc, ShapeClass::Other);
    let lcc_l = [
        piece(6.0, 0.0),
        piece(6.0, K),
        piece(6.0, -K),
        piece(7.0, 0.0),
    ];
    assert_class(&lcc_l, ShapeClass::Other);
}

#[test]
fn short_runs_merge_into_their_longer_neighbour() {
    // A 2 mm (8%) bump in a straight robot disappears.
    let bump = [piece(10.0, 0.0), piece(2.0, K), piece(13.0, 0.0)];
    assert_class(&bump, ShapeClass::Straight);
    // A 3 mm counter-bend at the tip (12%) has one neighbour: the curve.
    let hook = [piece(22.0, K), piece(3.0, -K)];
    assert_class(&hook, ShapeClass::Curved);
    // A 3 mm straight between two opposite curves goes to the longer one: C C'.
    let kink = [piece(12.0, K), piece(3.0, 0.0), piece(10.0, -K)];
    assert_class(&kink, ShapeClass::CurvedCounterCurved);
    // Runs of 20% are kept: L C L C L is "other".
    let five = [
        piece(5.0, 0.0),
        piece(5.0, K),
        piece(5.0, 0.0),
        piece(5.0, K),
        piece(5.0, 0.0),
    ];
    assert_class(&five, ShapeClass::Other);
}

/// A polyline of `turns.len() + 1` segments of length `h` (m) turning by `turns[i]` (rad) at
/// interior point i + 1: marks chosen point by point.
fn turtle(h: f64, turns: &[f64]) -> Vec<Point2<f64>> {
    let mut points = vec![Point2::origin(), Point2::new(h, 0.0)];
    let mut theta = 0.0;
    for &t in turns {
        theta += t;
        let last = points[points.len() - 1];
        points.push(last + Vector2::new(theta.cos(), theta.sin()) * h);
    }
    points
}

#[test]
fn equally_long_neighbours_take_the_short_run_on_the_base_side() {
    // 25 segments of 1 mm; interior points 1-11 straight, 12-13 turning left, 14-24
    // turning right. Runs: L 11.5 mm (point 1 owns the first half segment), C+ 2 mm,
    // C- 11.5 mm (point 24 owns the last half segment). C+ joins the base-side L.
    let mut turns = vec![0.0; 11];
    turns.extend([0.05; 2]);
    turns.extend([-0.05; 11]);
    let points = turtle(MM, &turns);
    let d = describe(&points, 0.0).unwrap();
    assert_eq!(d.class, ShapeClass::StraightCurved);
    let lengths: Vec<f64> = d.runs().iter().map(|r| r.length / MM).collect();
    assert_eq!(d.runs().len(), 2, "runs {lengths:?}");
    assert!((lengths[0] - 13.5).abs() < 1e-9, "runs {lengths:?}");
    assert!((d.runs()[1].start / MM - 13.5).abs() < 1e-9);
    // Points 1-10 straight (10.5 mm), 11-12 left (2 mm), 13-24 right (12.5 mm): now the
    // tip-side neighbour is longer and takes the short run.
    let mut turns = vec![0.0; 10];
    turns.extend([0.05; 2]);
    turns.extend([-0.05; 12]);
    let d = describe(&turtle(MM, &turns), 0.0).unwrap();
    let lengths: Vec<f64> = d.runs().iter().map(|r| r.length / MM).collect();
    assert_eq!(d.class, ShapeClass::StraightCurved);
    assert!(
        (lengths[0] - 10.5).abs() < 1e-9 && (lengths[1] - 14.5).abs() < 1e-9,
        "{lengths:?}"
    );
}

#[test]
fn base_most_of_equally_short_runs_merges_first_and_end_runs_have_one_neighbour() {
    // Runs C+ 5.5 | L 3 | C- 3 | L 13.5 mm (points own 1 mm; the end points add half a
    // segment each). L 3 and C- 3 tie as shortest: the base-most, L 3, joins its longer
    // neighbour C+ (8.5 mm); then C- 3 joins the longer L: C+ 8.5 | L 16.5, class 4.
    // (Merging C- first would give C+ 5.5 | L 19.5.)
    let mut turns = vec![0.05; 5];
    turns.extend([0.0; 3]);
    turns.extend([-0.05; 3]);
    turns.extend([0.0; 13]);
    let d = describe(&turtle(MM, &turns), 0.0).unwrap();
    let lengths: Vec<f64> = d.runs().iter().map(|r| r.length / MM).collect();
    assert_eq!(d.class, ShapeClass::CurvedStraight);
    assert!(
        (lengths[0] - 8.5).abs() < 1e-9 && (lengths[1] - 16.5).abs() < 1e-9,
        "{lengths:?}"
    );
    // A short run at the tip has one neighbour: C+ 22.5 | C- 2.5 is class 2.
    let mut turns = vec![0.05; 22];
    turns.extend([-0.05; 2]);
    let d = describe(&turtle(MM, &turns), 0.0).unwrap();
    assert_eq!((d.class, d.runs().len()), (ShapeClass::Curved, 1));
}

#[test]
fn curvature_threshold_is_two_hundredths_per_mm() {
    // The discrete curvature of a sampled circle is κ(1 + (κh)²/24): at h = 1 mm that is
    // 1.7e-5 relative, well inside a 0.5% band around the threshold.
    for h in [1.0, 0.25] {
        let below = sample(&[piece(25.0, 0.0199)], h * MM, Point2::origin(), 0.0);
        let above = sample(&[piece(25.0, -0.0201)], h * MM, Point2::origin(), 0.0);
        assert_eq!(shape_class(&below, 0.0).unwrap(), ShapeClass::Straight);
        assert_eq!(shape_class(&above, 0.0).unwrap(), ShapeClass::Curved);
    }
}

#[test]
fn arc_tip_angle_and_tda_are_exact_on_even_samples() {
    // Arc x = sin(κs)/κ, y = (1 − cos κs)/κ: the tangent at L is κL, and the chord from
    // L/2 to L is 2 sin(κL/4)/κ · (cos 3κL/4, sin 3κL/4), so TDA = 3κL/4 for 0 < κL < 4π.
    let length = 25.0 * MM;
    for kl in [0.3, 1.0, 2.5, 4.5, -3.0, 6.0] {
        let kappa = kl / length;
        for n in [10, 50, 250] {
            let h = length / n as f64;
            for &heading in &HEADINGS {
                let pts = sample(
                    &[Piece { length, kappa }],
                    h,
                    Point2::new(0.01, 0.02),
                    heading,
                );
                let tip = tip_angle_rad(&pts, heading).unwrap();
                let tda = tda_rad(&pts, heading).unwrap();
                assert!((tip - kl).abs() < 1e-9, "κL {kl}, n {n}: tip {tip}");
                assert!(
                    (tda - wrap(0.75 * kl)).abs() < 1e-9,
                    "κL {kl}, n {n}: tda {tda}"
                );
            }
        }
    }
}

#[test]
fn arc_tda_converges_at_second_order_when_half_length_is_inside_a_segment() {
    // With an odd number of segments the half-length point is interpolated on a chord;
    // the error must fall as h².
    let (length, kl) = (25.0 * MM, 2.0);
    let kappa = kl / length;
    let err = |n: usize| {
        let pts = sample(
            &[Piece { length, kappa }],
            length / n as f64,
            Point2::origin(),
            0.0,
        );
        (tda_rad(&pts, 0.0).unwrap() - 0.75 * kl).abs()
    };
    let errors: Vec<f64> = [11, 21, 41, 81].map(err).to_vec();
    for w in errors.windows(2) {
        let ratio = w[0] / w[1];
        assert!((3.2..4.8).contains(&ratio), "errors {errors:?}");
    }
    assert!(errors[3] < 1e-4);
}

/// Arc length of y = c x² from 0 to x (closed form).
fn parabola_arc(c: f64, x: f64) -> f64 {
    let u = 2.0 * c * x;
    (u * (1.0 + u * u).sqrt() + u.asinh()) / (4.0 * c)
}

#[test]
fn parabola_descriptors_converge_at_second_order() {
    // y = c x² sampled at uniform x (non-uniform arc steps). Tangent at X: atan(2cX).
    // TDA: chord from the point where the arc length is half the total (found by
    // bisection on the closed-form arc length) to the tip.
    let (c, x_end): (f64, f64) = (40.0, 0.02);
    let tip_exact = (2.0 * c * x_end).atan();
    let half = 0.5 * parabola_arc(c, x_end);
    let (mut lo, mut hi) = (0.0, x_end);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if parabola_arc(c, mid) < half {
            lo = mid
        } else {
            hi = mid
        }
    }
    let xm = 0.5 * (lo + hi);
    let tda_exact = (c * x_end * x_end - c * xm * xm).atan2(x_end - xm);
    let errs = |n: usize| {
        let pts: Vec<_> = (0..=n)
            .map(|i| {
                let x = x_end * i as f64 / n as f64;
                Point2::new(x, c * x * x)
            })
            .collect();
        let d = describe(&pts, 0.0).unwrap();
        (
            (d.tip_angle_rad - tip_exact).abs(),
            (d.tda_rad - tda_exact).abs(),
        )
    };
    let e: Vec<(f64, f64)> = [25, 50, 100, 200].map(errs).to_vec();
    for w in e.windows(2) {
        let tip_ratio = w[0].0 / w[1].0;
        assert!((3.0..5.0).contains(&tip_ratio), "tip errors {e:?}");
    }
    // The TDA error's constant oscillates with where the half-length point falls inside
    // its segment: check the order over the whole 8x range and a uniform h² bound.
    let order = (e[0].1 / e[3].1).ln() / 8f64.ln();
    assert!(
        (1.7..2.3).contains(&order),
        "tda errors {e:?}, order {order}"
    );
    for (n, err) in [25.0, 50.0, 100.0, 200.0].iter().zip(&e) {
        assert!(err.1 * n * n < 0.5, "tda errors {e:?}");
    }
    assert!(e[3].0 < 1e-4 && e[3].1 < 1e-4, "{e:?}");
}

#[test]
fn tip_angle_is_unwrapped_past_a_half_turn() {
    // 1.2 turns of a circle: the tip tangent has turned 2.4π.
    let length = 25.0 * MM;
    let kappa = 2.4 * PI / length;
    let pts = sample(
        &[Piece { length, kappa }],
        0.1 * MM,
        Point2::origin(),
        FRAC_PI_2,
    );
    let tip = tip_angle_rad(&pts, FRAC_PI_2).unwrap();
    assert!((tip - 2.4 * PI).abs() < 1e-9);
}

/// Random piecewise-circular shapes: 1-4 pieces, each at least 20% of the free length,
/// straight or curved with |κ| in [0.045, 0.15] mm⁻¹.
fn shapes() -> impl Strategy<Value = Vec<Piece>> {
    let one = (
        1.0..1.3f64,
        prop_oneof![Just(0.0), 0.045..0.15f64, -0.15..-0.045f64],
    );
    (prop::collection::vec(one, 1..=4), 10.0..40.0f64).prop_map(|(pieces, length_mm)| {
        let total: f64 = pieces.iter().map(|p| p.0).sum();
        pieces
            .iter()
            .map(|&(w, k)| piece(length_mm * w / total, k))
            .collect()
    })
}

/// SPEC §5's table applied to the construction itself (pieces joined by mark), written
/// independently of the library's classifier.
fn constructed_class(pieces: &[Piece]) -> u8 {
    let mut marks: Vec<i8> = pieces
        .iter()
        .map(|p| (p.kappa > 0.0) as i8 - (p.kappa < 0.0) as i8)
        .collect();
    marks.dedup();
    let first = marks.iter().copied().find(|&m| m != 0).unwrap_or(0);
    let text: Vec<&str> = marks
        .iter()
        .map(|&m| {
            if m == 0 {
                "L"
            } else if m == first {
                "C"
            } else {
                "C'"
            }
        })
        .collect();
    match text.join(" ").as_str() {
        "L" => 1,
        "C" => 2,
        "L C" => 3,
        "C L" => 4,
        "L C L" => 5,
        "C C'" => 6,
        "L C C'" => 7,
        "C C' L" => 8,
        "C L C" | "C L C'" => 9,
        _ => 10,
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn class_matches_construction_at_every_fine_resolution(
        pieces in shapes(),
        fraction in 0.003..0.02f64,
    ) {
        let total: f64 = pieces.iter().map(|p| p.length).sum();
        let pts = sample(&pieces, fraction * total, Point2::origin(), 0.0);
        let fine = sample(&pieces, fraction * total / 3.0, Point2::origin(), 0.0);
        let expected = constructed_class(&pieces);
        prop_assert_eq!(shape_class(&pts, 0.0).unwrap().number(), expected);
        prop_assert_eq!(shape_class(&fine, 0.0).unwrap().number(), expected);
    }

    #[test]
    fn rigid_motions_leave_descriptors_unchanged(
        pieces in shapes(),
        h_mm in 0.1..1.0f64,
        angle in -PI..PI,
        dx in -0.1..0.1f64,
        dy in -0.1..0.1f64,
    ) {
        let pts = sample(&pieces, h_mm * MM, Point2::origin(), 0.0);
        let moved = rigid(&pts, angle, Vector2::new(dx, dy));
        let a = describe(&pts, 0.0).unwrap();
        let b = describe(&moved, angle).unwrap();
        prop_assert_eq!(a.class, b.class);
        prop_assert!((a.tip_angle_rad - b.tip_angle_rad).abs() < 1e-9);
        // TDA may sit at ±π, where wrapping flips its sign: compare on the circle.
        prop_assert!(wrap(a.tda_rad - b.tda_rad).abs() < 1e-9);
        prop_assert!((a.free_length - b.free_length).abs() < 1e-12);
    }

    #[test]
    fn mirroring_negates_angles_and_keeps_the_class(
        pieces in shapes(),
        h_mm in 0.1..1.0f64,
        heading in -PI..PI,
    ) {
        // Reflect about the base line (through the base along the base tangent).
        let pts = sample(&pieces, h_mm * MM, Point2::origin(), heading);
        let (s, c) = (2.0 * heading).sin_cos();
        let mirrored: Vec<_> = pts.iter().map(|p| Point2::new(c * p.x + s * p.y, s * p.x - c * p.y)).collect();
        let a = describe(&pts, heading).unwrap();
        let b = describe(&mirrored, heading).unwrap();
        prop_assert_eq!(a.class, b.class);
        prop_assert!((a.tip_angle_rad + b.tip_angle_rad).abs() < 1e-9);
        prop_assert!(wrap(a.tda_rad + b.tda_rad).abs() < 1e-9);
    }
}
