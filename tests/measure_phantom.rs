//! The robot of a known shape drawn into the shipped serpentine phantom (1200 × 1200 px,
//! 0.1 mm/px, the seed's 6 mm lumen), photographed with uneven light, blur and noise, and
//! measured against the loaded `Phantom` as vessel. The truth is the analytic serpentine
//! the shipped image was rendered from.

mod measure_support;

use magplan::measure::{Base, MeasureInput, MeasureSettings, PixelFrame, measure};
use magplan::phantom::synthetic::shipped;
use magplan::shape::ShapeClass;
use measure_support::*;

#[test]
fn robot_overshooting_the_first_bend_of_the_serpentine() {
    let c = serpentine_case();
    let (scene, mask, phantom, tube) = (&c.scene, &c.mask, &c.phantom, &c.tube);
    let (base, heading, free) = (c.base, c.heading, &c.free);
    let look = Look::default();
    let frame = scene.render_over(mask, &look, true);
    let background = scene.render_over(mask, &look, false);
    let px = PixelFrame {
        width: mask.width(),
        height: mask.height(),
        mm_per_px: phantom.mm_per_px(),
    };
    let input = MeasureInput {
        background: Some(&background),
        vessel: Some(phantom),
        base: Some(Base {
            point: base,
            heading_rad: Some(heading),
        }),
        ..MeasureInput::new(&frame, px)
    };
    let m = measure(&input, &MeasureSettings::default()).unwrap();

    // Centerline of the free part within 0.1 mm both ways, tip included.
    let worst = m
        .free
        .centerline
        .iter()
        .map(|p| dist_to(free, p))
        .fold(0.0, f64::max);
    let back = (0..=100)
        .map(|i| dist_to(&m.free.centerline, &point_at(free, FREE * i as f64 / 100.0)))
        .fold(0.0, f64::max);
    let tip = (m.tip() - free.last().unwrap()).norm();
    assert!(
        worst < 0.1 * MM && back < 0.1 * MM && tip < 0.1 * MM,
        "{worst} {back} {tip}"
    );
    // TDA and class.
    let truth_tda = tda(free, heading);
    let d_tda = (m.free.descriptors.tda_rad - truth_tda).to_degrees();
    assert!(d_tda.abs() < 1.0, "TDA off by {d_tda}°");
    assert_eq!(
        m.free.descriptors.class,
        ShapeClass::StraightCurvedStraight,
        "{}",
        m.free.descriptors.pattern()
    );
    // Minimum wall distance: the analytic lumen (3 mm minus the distance to its centerline).
    let truth_wall = (0..=500)
        .map(|i| {
            let p = point_at(free, FREE * i as f64 / 500.0);
            (shipped::SEED_HALF_WIDTH_MM - tube.nearest([p.x / MM, p.y / MM]).distance_mm) * MM
        })
        .fold(shipped::SEED_HALF_WIDTH_MM * MM, f64::min);
    assert!(
        truth_wall > 0.3 * MM && truth_wall < 2.5 * MM,
        "scene: {truth_wall}"
    );
    let wall = m.wall.unwrap().free_min_distance;
    assert!(
        (wall - truth_wall).abs() < 0.05 * MM,
        "wall {} mm vs {} mm",
        wall / MM,
        truth_wall / MM
    );
    eprintln!(
        "serpentine: free {:.4}/{:.4}/{:.4} mm, dTDA {d_tda:.3}°, wall {:.4} vs {:.4} mm",
        worst / MM,
        back / MM,
        tip / MM,
        wall / MM,
        truth_wall / MM
    );
}
