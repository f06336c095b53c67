//! `magplan::measure` on rendered frames of known shapes (see `measure_support`): the
//! centerline within 0.1 mm, TDA within 1°, the class exactly, the minimum wall distance
//! within 0.05 mm; with the phantom image as background and with the estimated one; with
//! the plan's base and from the visible introducer end; after registration.

mod measure_support;

use image::GrayImage;
use magplan::measure::{
    Base, FnVessel, MeasureError, MeasureInput, MeasureSettings, Measurement, PixelFrame, measure,
};
use magplan::shape::ShapeClass;
use measure_support::*;
use nalgebra::Point2;

const W: u32 = 400;
const H: u32 = 240;
const BASE_X: f64 = -12.0 * MM;

struct Case {
    scene: Scene,
    base: Point2<f64>,
    free: Vec<Point2<f64>>,
    /// The robot clipped to the image (x ≥ −20 mm).
    visible: Vec<Point2<f64>>,
}

fn case(y0: f64, tube: Tube, kappa: impl Fn(f64) -> f64) -> Case {
    let base = Point2::new(BASE_X, y0);
    let free = integrate(base, 0.0, FREE, kappa);
    let mut robot = vec![Point2::new(-22.0 * MM, y0)];
    robot.extend_from_slice(&free);
    let mut visible = vec![Point2::new(-20.0 * MM, y0)];
    visible.extend_from_slice(&free);
    Case {
        scene: Scene {
            width: W,
            height: H,
            mm_per_px: 0.1,
            tube,
            robot,
            radius: 0.3 * MM,
        },
        base,
        free,
        visible,
    }
}

fn channel(y_center: f64, half_width: f64) -> Tube {
    Tube {
        pieces: vec![Piece::Line(
            Point2::new(-30.0 * MM, y_center),
            Point2::new(30.0 * MM, y_center),
        )],
        half_width,
    }
}

/// A 6 mm vessel: straight to the base, then an arc of curvature 30 /m (as 0.25 mm lines).
fn bent_vessel() -> Tube {
    let arc = integrate(Point2::new(BASE_X, 0.0), 0.0, 35.0 * MM, |_| 30.0);
    let mut pieces = vec![Piece::Line(
        Point2::new(-30.0 * MM, 0.0),
        Point2::new(BASE_X, 0.0),
    )];
    let step = arc.len() / 140;
    let knots: Vec<_> = arc.iter().step_by(step).copied().collect();
    pieces.extend(knots.windows(2).map(|w| Piece::Line(w[0], w[1])));
    Tube {
        pieces,
        half_width: 3.0 * MM,
    }
}

/// Class 2 (C): an arc of 36 /m in the bent vessel, drifting to its inner wall.
fn arc_case() -> Case {
    case(0.0, bent_vessel(), |_| 36.0)
}

/// Class 6 (C C'): κ = 80 sin(2πs/L) /m, in a wide straight channel.
fn s_case() -> Case {
    case(0.0, channel(3.6 * MM, 5.2 * MM), |s| {
        80.0 * (std::f64::consts::TAU * s / FREE).sin()
    })
}

/// Class 3 (L C): straight for 10 mm, a 3 mm ramp to 60 /m, then constant.
fn l_c_case() -> Case {
    case(0.0, channel(2.5 * MM, 5.0 * MM), |s| {
        60.0 * ((s - 10.0 * MM) / (3.0 * MM)).clamp(0.0, 1.0)
    })
}

fn pixels() -> PixelFrame {
    PixelFrame {
        width: W,
        height: H,
        mm_per_px: 0.1,
    }
}

struct Run {
    m: Measurement,
}

fn run(c: &Case, frame: &GrayImage, background: Option<&GrayImage>, with_base: bool) -> Run {
    let tube = c.scene.tube.clone();
    let vessel = FnVessel(move |p: &Point2<f64>| tube.wall_distance(p));
    let input = MeasureInput {
        background,
        vessel: Some(&vessel),
        base: with_base.then_some(Base {
            point: c.base,
            heading_rad: Some(0.0),
        }),
        ..MeasureInput::new(frame, pixels())
    };
    Run {
        m: measure(&input, &MeasureSettings::default()).unwrap(),
    }
}

/// Centerline both ways within `tol`, tip within `tol`.
fn assert_centerline(measured: &[Point2<f64>], truth: &[Point2<f64>], tol: f64, what: &str) {
    let worst_m = measured
        .iter()
        .map(|p| dist_to(truth, p))
        .fold(0.0, f64::max);
    let truth_pts: Vec<_> = (0..=100)
        .map(|i| point_at(truth, length(truth) * i as f64 / 100.0))
        .collect();
    let worst_t = truth_pts
        .iter()
        .map(|p| dist_to(measured, p))
        .fold(0.0, f64::max);
    let tip = (measured.last().unwrap() - truth.last().unwrap()).norm();
    eprintln!(
        "{what}: m→t {:.4} t→m {:.4} tip {:.4} mm",
        worst_m / MM,
        worst_t / MM,
        tip / MM
    );
    assert!(
        worst_m < tol && worst_t < tol && tip < tol,
        "{what}: measured→truth {:.4} mm, truth→measured {:.4} mm, tip {:.4} mm",
        worst_m / MM,
        worst_t / MM,
        tip / MM
    );
}

fn true_min_wall(c: &Case) -> f64 {
    let n = (length(&c.visible) / (0.01 * MM)) as usize;
    (0..=n)
        .map(|i| {
            c.scene.tube.wall_distance(&point_at(
                &c.visible,
                length(&c.visible) * i as f64 / n as f64,
            ))
        })
        .fold(f64::INFINITY, f64::min)
}

fn check(c: &Case, r: &Run, classes: [ShapeClass; 2], with_base: bool, what: &str) {
    let m = &r.m;
    assert_centerline(&m.robot.centerline, &c.visible, 0.1 * MM, what);
    let (truth_free, truth_class) = if with_base {
        (&c.free, classes[0])
    } else {
        (&c.visible, classes[1])
    };
    assert_centerline(&m.free.centerline, truth_free, 0.1 * MM, what);
    let tda = tda(truth_free, 0.0);
    let d = m.free.descriptors.tda_rad - tda;
    assert!(
        d.abs().to_degrees() < 1.0,
        "{what}: TDA {:.3}° vs {:.3}°",
        m.free.descriptors.tda_rad.to_degrees(),
        tda.to_degrees()
    );
    assert_eq!(
        m.free.descriptors.class,
        truth_class,
        "{what}: pattern {}",
        m.free.descriptors.pattern()
    );
    let wall = m.wall.unwrap().min_distance;
    let truth = true_min_wall(c);
    assert!(
        truth > 0.3 * MM && truth < 2.9 * MM,
        "{what}: scene has no near-wall point ({truth})"
    );
    eprintln!(
        "{what}: dTDA {:.3}° wall {:.4} vs {:.4} width {:.3} {}",
        d.to_degrees(),
        wall / MM,
        truth / MM,
        m.robot.body_width / MM,
        m.free.descriptors.pattern()
    );
    assert!(
        (wall - truth).abs() < 0.05 * MM,
        "{what}: wall {:.4} mm vs {:.4} mm",
        wall / MM,
        truth / MM
    );
    assert!(
        (m.robot.body_width - 0.6 * MM).abs() < 0.1 * MM,
        "{what}: width {}",
        m.robot.body_width / MM
    );
}

/// `classes`: of the free part, and of the whole visible body.
fn all_variants(c: &Case, classes: [ShapeClass; 2], name: &str) {
    let look = Look::default();
    let frame = c.scene.render(&look, true);
    let phantom = c.scene.render(&look, false);
    for (bg, bg_name) in [
        (Some(&phantom), "phantom background"),
        (None, "estimated background"),
    ] {
        for with_base in [true, false] {
            let what = format!(
                "{name}, {bg_name}, base {}",
                if with_base { "given" } else { "visible" }
            );
            let r = run(c, &frame, bg, with_base);
            check(c, &r, classes, with_base, &what);
        }
    }
}

#[test]
fn arc_in_a_bent_vessel() {
    all_variants(
        &arc_case(),
        [ShapeClass::Curved, ShapeClass::StraightCurved],
        "arc",
    );
}

#[test]
fn s_shape_in_a_wide_channel() {
    all_variants(
        &s_case(),
        [
            ShapeClass::CurvedCounterCurved,
            ShapeClass::StraightCurvedCounterCurved,
        ],
        "S",
    );
}

#[test]
fn straight_then_curved() {
    all_variants(
        &l_c_case(),
        [ShapeClass::StraightCurved, ShapeClass::StraightCurved],
        "L C",
    );
}

/// The camera sees the phantom through a projective map; four marked corners register it.
#[test]
fn registered_by_four_corners() {
    let c = arc_case();
    let look = Look::default();
    let scene = c.scene.render(&look, true);
    let phantom = c.scene.render(&look, false);
    let registered = through_tilted_camera(&scene);
    let r = run(&c, &registered, Some(&phantom), true);
    check(
        &c,
        &r,
        [ShapeClass::Curved, ShapeClass::StraightCurved],
        true,
        "registered arc",
    );
}

#[test]
fn a_frame_without_the_robot_is_no_robot() {
    let c = s_case();
    let phantom = c.scene.render(&Look::default(), false);
    let tube = c.scene.tube.clone();
    let vessel = FnVessel(move |p: &Point2<f64>| tube.wall_distance(p));
    for bg in [Some(&phantom), None] {
        let input = MeasureInput {
            background: bg,
            vessel: Some(&vessel),
            ..MeasureInput::new(&phantom, pixels())
        };
        let err = measure(&input, &MeasureSettings::default()).unwrap_err();
        assert!(matches!(err, MeasureError::NoRobot { .. }), "{err}");
    }
}

/// The frame is exposed 15 % darker than the phantom image it is compared with.
#[test]
fn frame_exposed_darker_than_the_phantom_image() {
    let c = arc_case();
    let phantom = c.scene.render(&Look::default(), false);
    let dim = Look {
        lumen: 0.85 * 215.0,
        wall: 0.85 * 70.0,
        robot: 0.85 * 30.0,
        ..Look::default()
    };
    let frame = c.scene.render(&dim, true);
    let r = run(&c, &frame, Some(&phantom), true);
    check(
        &c,
        &r,
        [ShapeClass::Curved, ShapeClass::StraightCurved],
        true,
        "dim arc",
    );
}

/// Heavier blur, noise and a darker corner still meet the tolerances.
#[test]
fn s_shape_under_a_poor_camera() {
    let c = s_case();
    let look = Look {
        blur_px: 1.8,
        noise: 6.0,
        light_drop: 0.6,
        seed: 11,
        ..Look::default()
    };
    let frame = c.scene.render(&look, true);
    let phantom = c.scene.render(&look, false);
    for bg in [Some(&phantom), None] {
        let r = run(&c, &frame, bg, true);
        check(
            &c,
            &r,
            [
                ShapeClass::CurvedCounterCurved,
                ShapeClass::StraightCurvedCounterCurved,
            ],
            true,
            "poor S",
        );
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(24))]

    /// A straight robot at any angle and sub-pixel offset (so any slant of the pixel grid)
    /// is recovered within 0.05 mm along its length and 0.1 mm at the tip.
    #[test]
    fn straight_robot_at_any_angle(y0 in -1.0f64..1.0, angle in -0.5f64..0.5, len in 6.0f64..10.0, seed in 0u64..1000) {
        let start = Point2::new(-9.0 * MM, y0 * MM);
        let dir = nalgebra::Vector2::new(angle.cos(), angle.sin());
        let tip = Point2::new(-8.0 * MM, y0 * MM) + dir * (len * MM);
        let scene = Scene {
            width: 160,
            height: 140,
            mm_per_px: 0.1,
            tube: channel(0.0, 30.0 * MM),
            robot: vec![start, tip],
            radius: 0.3 * MM,
        };
        let frame = scene.render(&Look { seed, ..Look::default() }, true);
        let px = PixelFrame { width: 160, height: 140, mm_per_px: 0.1 };
        let m = measure(&MeasureInput::new(&frame, px), &MeasureSettings::default()).unwrap();
        let truth = [start, tip];
        let worst = m.robot.centerline.iter().map(|p| dist_to(&truth, p)).fold(0.0, f64::max);
        proptest::prop_assert!(worst < 0.05 * MM, "off the line by {} mm", worst / MM);
        let tip_err = (m.tip() - tip).norm();
        proptest::prop_assert!(tip_err < 0.1 * MM, "tip off by {} mm", tip_err / MM);
        let d_tda = (m.free.descriptors.tda_rad - 0.0).abs().to_degrees();
        proptest::prop_assert!(d_tda < 1.0, "TDA {d_tda}° on a straight robot");
        proptest::prop_assert_eq!(m.free.descriptors.class, ShapeClass::Straight);
    }
}
