//! The shipped phantoms in `phantoms/` against the analytic geometry that made them, and
//! the fast wall distance against the exact polyline distance.

use std::path::Path;

use magplan::phantom::synthetic::{Tube, shipped};
use magplan::phantom::{Phantom, PhantomOverrides};
use nalgebra::Point2;
use parry2d_f64::math::Vector as PVec;
use parry2d_f64::query::PointQuery;

fn load(name: &str) -> Phantom {
    Phantom::load(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("phantoms")
            .join(name),
        &PhantomOverrides::default(),
    )
    .unwrap()
}

/// Mean and max offset (mm) from `tube`, away from the last 3 mm at the border.
fn offsets(ph: &Phantom, tube: &Tube) -> (f64, f64, f64) {
    let (w, h) = ph.size_m();
    let (mut sum, mut n, mut max, mut max_w) = (0.0, 0, 0.0f64, 0.0f64);
    for (p, hw) in ph
        .centerline()
        .points()
        .iter()
        .zip(ph.centerline().half_width())
    {
        if p.x.abs() > w / 2.0 - 3e-3 || p.y.abs() > h / 2.0 - 3e-3 {
            continue;
        }
        let near = tube.nearest([p.x * 1e3, p.y * 1e3]);
        sum += near.distance_mm;
        n += 1;
        max = max.max(near.distance_mm);
        max_w = max_w.max((hw * 1e3 - near.half_width_mm).abs());
    }
    eprintln!(
        "{}: offset mean {:.4} mm, max {max:.4} mm, half-width {max_w:.4} mm",
        ph.name(),
        sum / n as f64
    );
    (sum / n as f64, max, max_w)
}

#[test]
fn default_serpentine_matches_its_geometry() {
    let ph = load("serpentine.png");
    let tube = shipped::serpentine_tube(3.0);
    assert_eq!(ph.size_px(), (1200, 1200));
    assert_eq!(ph.mm_per_px(), 0.1);
    let (mean, max, w) = offsets(&ph, &tube);
    assert!(
        mean <= 0.02 && max <= 0.1 && w <= 0.03,
        "mean {mean} max {max} half-width {w}"
    );
    let true_len = tube.length_inside_mm(59.95, 60.0);
    let len = ph.centerline().length() * 1e3;
    assert!(
        (len - true_len).abs() / true_len < 0.005,
        "{len} vs {true_len}"
    );
    assert!((135.0..145.0).contains(&len), "seed-like length, got {len}");
    // Entry and target from the sidecar, on the left and right borders.
    assert!(
        (ph.entry().x * 1e3 + 59.95).abs() < 0.05 && (ph.target().x * 1e3 - 59.95).abs() < 0.05
    );
    // Border openings are not walls: the middle of the entry opening is a half-width from
    // every wall polyline.
    let mid = PVec::new(-60e-3, ph.entry().y);
    let d = ph
        .walls()
        .iter()
        .map(|l| l.distance_to_local_point(mid, false))
        .fold(f64::INFINITY, f64::min);
    assert!((d - 3e-3).abs() < 0.1e-3, "opening is {d} m from a wall");
}

#[test]
fn fast_wall_distance_equals_the_exact_one() {
    let ph = load("serpentine.png");
    let c = ph.centerline();
    let mut rng = magplan::phantom::synthetic::SplitMix(2);
    let (mut max_in, mut max_out, mut n) = (0.0f64, 0.0f64, 0);
    for _ in 0..20_000 {
        let s = rng.uniform() * c.length();
        let t = c.tangent_at(s);
        let off = (2.0 * rng.uniform() - 1.0) * 4.5e-3;
        let p = c.point_at(s) + nalgebra::Vector2::new(-t.y, t.x) * off;
        let (fast, exact) = (ph.wall_distance(&p), ph.wall_distance_exact(&p));
        assert_eq!(fast.signum(), exact.signum(), "sign at {p:?}");
        // The nearest wall point is the one the distance is measured to.
        let q = ph.nearest_wall_point(&p);
        assert!(
            ((p - q).norm() - fast.abs()).abs() < 1e-12,
            "nearest point at {p:?}"
        );
        assert!(
            ph.wall_distance_exact(&q).abs() < 1e-9,
            "{q:?} is not on a wall"
        );
        if exact > 0.0 {
            max_in = max_in.max((fast - exact).abs());
            n += 1;
        } else {
            max_out = max_out.max((fast - exact).abs());
        }
    }
    assert!(n > 10_000);
    // Within 0.5 µm (0.005 px) of the exact distance inside the lumen (ridges included)
    // and just outside it.
    eprintln!("fast - exact: inside {max_in:e} m, outside {max_out:e} m");
    assert!(max_in < 0.5e-6, "inside: {max_in} m");
    assert!(max_out < 0.5e-6, "outside: {max_out} m");
    // The centerline's half-width is the wall distance there.
    let mid = c.len() / 2;
    assert!((ph.wall_distance(&c.points()[mid]) - c.half_width()[mid]).abs() < 1e-9);
    assert!(ph.wall_distance(&Point2::new(0.0, 55e-3)) < 0.0);
}

#[test]
fn bifurcation_sidecar_names_the_side_branch() {
    let ph = load("bifurcation.png");
    assert!(ph.target().y < -39e-3, "target {:?}", ph.target());
    let side = &shipped::bifurcation().tubes[2];
    let end = ph.centerline().points().last().unwrap();
    assert!(side.nearest([end.x * 1e3, end.y * 1e3]).distance_mm < 0.1);
}

#[test]
fn narrowing_lumen_narrows() {
    let ph = load("narrowing.png");
    assert!(!ph.lumen_is_bright());
    let tube = shipped::narrowing_tube();
    let (mean, max, w) = offsets(&ph, &tube);
    assert!(
        mean <= 0.02 && max <= 0.1 && w <= 0.03,
        "mean {mean} max {max} half-width {w}"
    );
    let hw = ph.centerline().half_width();
    assert!(
        hw[0] > 2.8e-3 && *hw.last().unwrap() < 1.4e-3,
        "{} .. {}",
        hw[0],
        hw.last().unwrap()
    );
}

#[test]
fn camera_photo_finds_the_printed_serpentine() {
    let ph = load("photo.jpg");
    assert_eq!(ph.mm_per_px(), 0.125);
    let (mean, max, w) = offsets(&ph, &shipped::photo_print().tubes[0]);
    assert!(
        mean <= 0.03 && max <= 0.15 && w <= 0.06,
        "mean {mean} max {max} half-width {w}"
    );
    assert!(ph.skeleton().free_ends.is_empty() && ph.skeleton().junctions.is_empty());
}

#[test]
fn tortuous_segment_matches_its_geometry_and_fits_the_electromagnet_sphere() {
    let ph = load("tortuous.png");
    let tube = shipped::tortuous_tube();
    assert_eq!(ph.size_px(), (400, 300));
    let (mean, max, w) = offsets(&ph, &tube);
    assert!(
        mean <= 0.02 && max <= 0.1 && w <= 0.03,
        "mean {mean} max {max} half-width {w}"
    );
    let true_len = tube.length_inside_mm(19.95, 15.0);
    let len = ph.centerline().length() * 1e3;
    assert!(
        (len - true_len).abs() / true_len < 0.005,
        "{len} vs {true_len}"
    );
    assert!(ph.skeleton().free_ends.is_empty() && ph.skeleton().junctions.is_empty());
    // The longest stretch of the extracted centerline within the default electromagnet's
    // sphere less the planner's 1 mm margin holds the 25 mm free part with room to move.
    let rig = magplan::rig::Rig::default();
    let (centre, r) = (
        rig.electromagnet.center(),
        rig.electromagnet.radius() - 1e-3,
    );
    let inside = |p: &Point2<f64>| (nalgebra::Point3::new(p.x, p.y, 0.0) - centre).norm() <= r;
    let c = ph.centerline();
    let (mut run, mut best) = (0.0f64, 0.0f64);
    for i in 1..c.len() {
        if inside(&c.points()[i]) && inside(&c.points()[i - 1]) {
            run += c.s()[i] - c.s()[i - 1];
            best = best.max(run);
        } else {
            run = 0.0;
        }
    }
    assert!(best > 45e-3, "{best} m inside the sphere");
}
