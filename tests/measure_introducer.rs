//! Which end of the robot is the introducer's (SPEC §10): the end where it enters the
//! lumen, never "the end nearest the base". Frames of curved robots whose body behind the
//! base is longer than the free part, so that the tip is the end nearest the base: running
//! off the picture's edge or not, with and without a vessel (and its entry), with a
//! registration, and in the shipped serpentine at the insertions a rig run spends most
//! frames at.

mod measure_support;

use image::GrayImage;
use magplan::measure::{
    Base, FnVessel, MeasureInput, MeasureSettings, Measurement, PixelFrame, Vessel, measure,
};
use magplan::shape::ShapeClass;
use measure_support::*;
use nalgebra::Point2;

const W: u32 = 400;
const H: u32 = 240;

/// The box the U-turn robot lies in (m): x ∈ [−30, 19] mm, y ∈ [−11, 11.5] mm.
fn box_distance(p: &Point2<f64>) -> f64 {
    (p.x + 30.0 * MM)
        .min(19.0 * MM - p.x)
        .min(p.y + 11.0 * MM)
        .min(11.5 * MM - p.y)
}

/// The box with its entry where the robot comes in.
struct BoxWithEntry(Point2<f64>);

impl Vessel for BoxWithEntry {
    fn wall_distance(&self, p: &Point2<f64>) -> f64 {
        box_distance(p)
    }
    fn entry(&self) -> Option<Point2<f64>> {
        Some(self.0)
    }
}

/// A wall distance (m) at a point (m).
type WallFn<'a> = dyn Fn(&Point2<f64>) -> f64 + 'a;

struct UTurn {
    scene: Scene,
    base: Point2<f64>,
    heading: f64,
    free: Vec<Point2<f64>>,
    /// Where the robot's visible body starts.
    start: Point2<f64>,
}

/// A robot that comes in along y = −8 mm from `start_x`, turns back through a half circle
/// of 5 mm radius to the base at (12, 2) mm heading −x, and bends its 25 mm free part up at
/// 25 /m (class C). The body behind the base (≥ 45 mm) is longer than the free part, and
/// the tip (≈ 25 mm from the base) is nearer the base than the introducer's end (≈ 33 mm).
fn u_turn(start_x: f64) -> UTurn {
    let start = Point2::new(start_x, -8.0 * MM);
    let mut robot = vec![start];
    let half_turn = integrate(
        Point2::new(12.0 * MM, -8.0 * MM),
        0.0,
        std::f64::consts::PI * 5.0 * MM,
        |_| 200.0,
    );
    robot.extend_from_slice(&half_turn);
    let base = *half_turn.last().unwrap();
    let heading = std::f64::consts::PI;
    let free = integrate(base, heading, FREE, |_| -25.0);
    robot.extend_from_slice(&free[1..]);
    UTurn {
        scene: Scene {
            width: W,
            height: H,
            mm_per_px: 0.1,
            tube: Tube {
                pieces: vec![],
                half_width: 0.0,
            },
            robot,
            radius: 0.3 * MM,
        },
        base,
        heading,
        free,
        start,
    }
}

impl UTurn {
    /// Measures `frame` with the U-turn's base (and `heading`, if given) in `vessel`.
    fn measure(
        &self,
        frame: &GrayImage,
        background: Option<&GrayImage>,
        vessel: &dyn Vessel,
        heading: Option<f64>,
    ) -> Measurement {
        let input = MeasureInput {
            background,
            vessel: Some(vessel),
            base: Some(Base {
                point: self.base,
                heading_rad: heading,
            }),
            ..MeasureInput::new(frame, pixels())
        };
        measure(&input, &MeasureSettings::default()).unwrap()
    }

    /// The measured free part is the U-turn's (class C, walls of the box).
    fn check(&self, m: &Measurement, what: &str) {
        check_free(
            m,
            &self.free,
            self.heading,
            ShapeClass::Curved,
            Some(&box_distance),
            what,
        );
    }

    /// Frame and phantom image: the box bright, outside it dark.
    fn render(&self, look: &Look) -> (GrayImage, GrayImage) {
        let s = self.scene.mm_per_px;
        let mask = GrayImage::from_fn(W, H, |c, r| {
            let d = box_distance(&self.scene.to_m(f64::from(c), f64::from(r)));
            image::Luma([((0.5 + d / (s * MM)).clamp(0.0, 1.0) * 255.0).round() as u8])
        });
        (
            self.scene.render_over(&mask, look, true),
            self.scene.render_over(&mask, look, false),
        )
    }
}

fn pixels() -> PixelFrame {
    PixelFrame {
        width: W,
        height: H,
        mm_per_px: 0.1,
    }
}

/// The free part measured matches the truth: shape within 0.1 mm both ways and at the
/// tip, TDA within 1°, `class`, and (with a vessel) the free part's wall distance within
/// 0.05 mm of the truth's.
fn check_free(
    m: &Measurement,
    free: &[Point2<f64>],
    heading: f64,
    class: ShapeClass,
    wall: Option<&WallFn<'_>>,
    what: &str,
) {
    let worst = m
        .free
        .centerline
        .iter()
        .map(|p| dist_to(free, p))
        .fold(0.0, f64::max);
    let back = (0..=100)
        .map(|i| {
            dist_to(
                &m.free.centerline,
                &point_at(free, length(free) * i as f64 / 100.0),
            )
        })
        .fold(0.0, f64::max);
    let tip = (m.tip() - free.last().unwrap()).norm();
    assert!(
        worst < 0.1 * MM && back < 0.1 * MM && tip < 0.1 * MM,
        "{what}: free part {:.3}/{:.3} mm from the truth, tip {:.3} mm off (free length {:.2} mm)",
        worst / MM,
        back / MM,
        tip / MM,
        m.free.descriptors.free_length / MM
    );
    let d_tda = (m.free.descriptors.tda_rad - tda(free, heading)).to_degrees();
    assert!(d_tda.abs() < 1.0, "{what}: TDA off by {d_tda}°");
    assert_eq!(
        m.free.descriptors.class,
        class,
        "{what}: {}",
        m.free.descriptors.pattern()
    );
    if let Some(wall) = wall {
        let truth = (0..=1000)
            .map(|i| wall(&point_at(free, length(free) * i as f64 / 1000.0)))
            .fold(f64::INFINITY, f64::min);
        let got = m.wall.unwrap().free_min_distance;
        assert!(
            (got - truth).abs() < 0.05 * MM,
            "{what}: free wall distance {:.4} mm vs {:.4} mm",
            got / MM,
            truth / MM
        );
    }
    eprintln!(
        "{what}: {:.4}/{:.4}/{:.4} mm, dTDA {d_tda:.3}°",
        worst / MM,
        back / MM,
        tip / MM
    );
}

#[test]
fn the_tip_nearest_the_base_is_not_taken_for_the_introducer() {
    let c = u_turn(-22.0 * MM);
    let truth_start = (c.base - c.free.last().unwrap()).norm();
    assert!(
        truth_start < (c.base - Point2::new(-20.0 * MM, -8.0 * MM)).norm(),
        "the scene must have its tip nearer the base than the introducer's end"
    );
    let (frame, phantom) = c.render(&Look::default());
    let vessel = FnVessel(box_distance);
    for (background, bg) in [(Some(&phantom), "phantom background"), (None, "estimated")] {
        for heading in [Some(c.heading), None] {
            let what = format!("U-turn off the edge, {bg}, heading {heading:?}");
            let m = c.measure(&frame, background, &vessel, heading);
            assert!(m.robot.starts_at_border, "{what}");
            assert!(
                m.robot.centerline[0].x < -19.9 * MM,
                "{what}: starts at {:?}",
                m.robot.centerline[0]
            );
            c.check(&m, &what);
        }
    }
}

#[test]
fn inside_the_picture_the_base_heading_or_the_entry_tells_the_ends_apart() {
    // The introducer's end is inside the picture: no edge to go by.
    let c = u_turn(-16.0 * MM);
    let (frame, phantom) = c.render(&Look::default());
    let plain = FnVessel(box_distance);
    let with_entry = BoxWithEntry(c.start);
    let cases: [(&dyn Vessel, Option<f64>, &str); 3] = [
        (&plain, Some(c.heading), "base heading, no entry"),
        (&with_entry, None, "entry, no heading"),
        (&with_entry, Some(c.heading), "entry and heading"),
    ];
    for (vessel, heading, what) in cases {
        let m = c.measure(&frame, Some(&phantom), vessel, heading);
        assert!(!m.robot.starts_at_border, "{what}");
        // The body's rounded end, half its width behind the start of the centerline
        // (the robot comes in along +x), is where the traced line starts.
        let end = c.start - nalgebra::Vector2::new(c.scene.radius, 0.0);
        assert!(
            (m.robot.centerline[0] - end).norm() < 0.1 * MM,
            "{what}: starts at {:?}, the body's end is at {end:?}",
            m.robot.centerline[0]
        );
        c.check(&m, what);
    }
}

#[test]
fn a_registered_frame_of_the_u_turn() {
    let c = u_turn(-22.0 * MM);
    let (scene, phantom) = c.render(&Look::default());
    let registered = through_tilted_camera(&scene);
    let m = c.measure(
        &registered,
        Some(&phantom),
        &FnVessel(box_distance),
        Some(c.heading),
    );
    c.check(&m, "registered U-turn");
}

/// The serpentine at bases 45-90 mm along the lumen (insertions ≈ 70-115 mm): the body
/// behind the base runs back to the image's left edge and is longer than the free part.
#[test]
fn long_bodies_in_the_shipped_serpentine_with_and_without_the_phantom() {
    let look = Look::default();
    for s_base_mm in [45.0, 70.0, 90.0] {
        let c = serpentine_case_at(Some(s_base_mm * MM), 1.1);
        let behind = length(&c.scene.robot) - length(&c.free);
        assert!(behind > 1.5 * FREE, "{behind}");
        let frame = c.scene.render_over(&c.mask, &look, true);
        let background = c.scene.render_over(&c.mask, &look, false);
        let px = PixelFrame {
            width: c.mask.width(),
            height: c.mask.height(),
            mm_per_px: c.phantom.mm_per_px(),
        };
        let base = Some(Base {
            point: c.base,
            heading_rad: Some(c.heading),
        });
        let truth_class = magplan::shape::shape_class(&c.free, c.heading).unwrap();
        let with_phantom = MeasureInput {
            background: Some(&background),
            vessel: Some(&c.phantom),
            base,
            ..MeasureInput::new(&frame, px)
        };
        let without = MeasureInput {
            base,
            ..MeasureInput::new(&frame, px)
        };
        let phantom_wall = |p: &Point2<f64>| c.phantom.wall_distance(p);
        for (input, wall, what) in [
            (with_phantom, Some(&phantom_wall as &WallFn<'_>), "phantom"),
            (without, None, "no phantom"),
        ] {
            let m = measure(&input, &MeasureSettings::default()).unwrap();
            let what = format!("serpentine base at {s_base_mm} mm, {what}");
            assert!(m.robot.starts_at_border, "{what}");
            check_free(&m, &c.free, c.heading, truth_class, wall, &what);
        }
    }
}
