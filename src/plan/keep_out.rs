//! Magnets only where a rig can hold them (SPEC §3): a magnet whose lowest point is below
//! the phantom's top keeps its whole body, its footprint in the plane, at least the
//! phantom's wall thickness outside the lumen.
//!
//! The footprint's signed distance from the lumen is found from the phantom's own signed
//! wall distance (positive inside the lumen), sampled along the footprint's edges: the wall
//! distance is 1-Lipschitz, so samples [`EDGE_SPACING`] apart find the edge's minimum to
//! within half that. Written here rather than with parry's shape queries because the lumen
//! is known to the planner only through that distance field ([`crate::rod::Walls`]), which
//! also carries the border openings' continuation that the wall polylines lack.

use nalgebra::Point2;

use super::condition::{Condition, PlacedMagnet};
use crate::rig::{Cylinder, Rig};
use crate::rod::Walls;

/// Spacing of the wall-distance samples along a footprint's edges, m.
pub const EDGE_SPACING: f64 = 0.05e-3;

/// Signed distance of a footprint (a convex polygon, corners in order, m) from the lumen,
/// m: positive, the gap from the footprint to the nearest wall with the footprint wholly
/// outside the lumen; negative, how deep the footprint reaches into the lumen.
///
/// The lumen is taken to be larger than the footprint (a vessel runs from its entry to its
/// target), so a footprint whose edges all lie outside it holds none of it.
///
/// ```
/// use magplan::plan::keep_out::footprint_clearance;
/// use magplan::rod::Walls;
/// use nalgebra::Point2;
/// // A lumen: the band |y| < 3 mm.
/// struct Band;
/// impl Walls for Band {
///     fn wall_distance(&self, p: &Point2<f64>) -> f64 {
///         3e-3 - p.y.abs()
///     }
/// }
/// let square = |y: f64| [
///     Point2::new(-1e-3, y), Point2::new(1e-3, y),
///     Point2::new(1e-3, y + 2e-3), Point2::new(-1e-3, y + 2e-3),
/// ];
/// assert!((footprint_clearance(&Band, &square(4.5e-3)) - 1.5e-3).abs() < 1e-12);
/// // Reaching 1 mm into the lumen from above.
/// assert!((footprint_clearance(&Band, &square(2e-3)) + 1e-3).abs() < 1e-12);
/// ```
pub fn footprint_clearance(lumen: &dyn Walls, corners: &[Point2<f64>]) -> f64 {
    let n = corners.len();
    let mut deepest = corners
        .iter()
        .map(|c| lumen.wall_distance(c))
        .fold(f64::NEG_INFINITY, f64::max);
    for k in 0..n {
        deepest = deepest.max(edge_deepest(
            lumen,
            corners[k],
            corners[(k + 1) % n],
            deepest,
        ));
    }
    if deepest <= 0.0 {
        return -deepest;
    }
    // The footprint reaches in: how deep, over its inside too (a grid as fine as the
    // edges' samples would cost 100 times more, and the depth only ranks violations).
    let interior = 8;
    for i in 1..interior {
        for j in 1..interior {
            let (u, v) = (i as f64 / interior as f64, j as f64 / interior as f64);
            let p = corners[0] + (corners[1] - corners[0]) * u + (corners[n - 1] - corners[0]) * v;
            deepest = deepest.max(lumen.wall_distance(&p));
        }
    }
    -deepest
}

/// The largest signed wall distance along the edge from `a` to `b` (at least `known`, a
/// value already found elsewhere), to within half [`EDGE_SPACING`]: the wall distance is
/// 1-Lipschitz, so from a point where it is `v` nothing within `known + ε − v` can beat
/// the best by more than ε, and the walk strides that far (at least [`EDGE_SPACING`]). A
/// footprint millimetres out of the lumen takes a few samples, not one per spacing.
fn edge_deepest(lumen: &dyn Walls, a: Point2<f64>, b: Point2<f64>, known: f64) -> f64 {
    let tolerance = 0.5 * EDGE_SPACING;
    let length = (b - a).norm();
    let mut best = known;
    let mut s = 0.0;
    while s < length {
        let v = lumen.wall_distance(&(a + (b - a) * (s / length)));
        best = best.max(v);
        s += (best + tolerance - v).max(EDGE_SPACING);
    }
    best
}

/// Signed distance of a magnet body's footprint from the lumen, m
/// ([`footprint_clearance`] of [`Cylinder::footprint`]).
///
/// The footprint is always walked, never bounded from its centre alone: beyond the image's
/// border the phantom's wall distance is the distance to the walls inside the image, signed
/// by the lumen's continuation, so a centre just outside the continued lumen can read tens
/// of millimetres clear while the footprint's edge lies in it.
pub fn magnet_clearance(lumen: &dyn Walls, body: &Cylinder) -> f64 {
    footprint_clearance(lumen, &body.footprint())
}

/// The SCP refinement carries the keep-out as a constraint where a condition's margin is
/// below half this, m.
pub const MARGIN_CAP: f64 = 2e-3;

/// The keep-out margin of a condition, m: the smallest footprint clearance from the lumen
/// less the rig's wall thickness over its magnets that must keep out (lowest point below
/// the phantom's top); negative where the rule is broken; +∞ with none.
pub fn lumen_margin(rig: &Rig, lumen: &dyn Walls, cond: &Condition) -> f64 {
    cond.magnets
        .iter()
        .map(|m| magnet_margin(rig, lumen, m))
        .fold(f64::INFINITY, f64::min)
}

/// The keep-out margin of one placed magnet, m: its footprint's clearance from the lumen
/// less the rig's wall thickness where its lowest point is below the phantom's top; +∞
/// where it is above.
pub fn magnet_margin(rig: &Rig, lumen: &dyn Walls, magnet: &PlacedMagnet) -> f64 {
    let body = magnet.body(&rig.arms[magnet.arm]);
    if rig.keeps_out_of_lumen(&body) {
        magnet_clearance(lumen, &body) - rig.wall_thickness()
    } else {
        f64::INFINITY
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    /// The band |y| < 3 mm.
    struct Band;
    impl Walls for Band {
        fn wall_distance(&self, p: &Point2<f64>) -> f64 {
            3e-3 - p.y.abs()
        }
    }

    fn magnet_at(y: f64, angle: f64, z: f64) -> Condition {
        Condition {
            magnets: vec![PlacedMagnet {
                arm: 0,
                center: Point3::new(0.0, y, z),
                angle,
            }],
            em: nalgebra::Vector2::zeros(),
        }
    }

    #[test]
    fn the_margin_is_the_footprint_gap_less_the_wall() {
        let rig = Rig::default();
        // Along x: the footprint's lower edge is 1.75 mm below the centre.
        let c = magnet_at(7e-3, 0.0, 0.0);
        let m = lumen_margin(&rig, &Band, &c);
        assert!((m - (7e-3 - 1.75e-3 - 3e-3 - 1.5e-3)).abs() < 1e-9, "{m}");
        // Turned across the band, the footprint reaches 3.5 mm below the centre.
        let c = magnet_at(7e-3, std::f64::consts::FRAC_PI_2, 0.0);
        let m = lumen_margin(&rig, &Band, &c);
        assert!((m - (7e-3 - 3.5e-3 - 3e-3 - 1.5e-3)).abs() < 1e-9, "{m}");
    }

    #[test]
    fn a_magnet_in_the_lumen_reports_its_depth() {
        let rig = Rig::default();
        // Centre 1 mm above the band's middle, along x: the body spans y from -0.75 to
        // 2.75 mm, so its deepest point is on the band's middle line, 3 mm inside.
        let m = lumen_margin(&rig, &Band, &magnet_at(1e-3, 0.0, 0.0));
        assert!((m + 3e-3 + 1.5e-3).abs() < 0.2e-3, "{m}");
    }

    #[test]
    fn a_magnet_above_the_phantom_is_free_to_pass() {
        let rig = Rig::default();
        // Lowest point 25 - 1.75 mm up: above the 10 mm top.
        let high = magnet_at(0.0, 0.0, 25e-3);
        assert_eq!(lumen_margin(&rig, &Band, &high), f64::INFINITY);
        // Lowest point 9.75 mm: below it.
        let low = magnet_at(0.0, 0.0, 11.5e-3);
        assert!(lumen_margin(&rig, &Band, &low) < 0.0);
    }

    #[test]
    fn far_magnets_get_their_exact_margin() {
        let rig = Rig::default();
        let far = magnet_at(40e-3, 0.3, 0.0);
        let m = lumen_margin(&rig, &Band, &far);
        // Turned 0.3 rad: the footprint's lowest corner is below the centre by half the
        // length times sin 0.3 plus half the diameter times cos 0.3.
        let low = 3.5e-3 * 0.3f64.sin() + 1.75e-3 * 0.3f64.cos();
        let exact = 40e-3 - low - 3e-3 - rig.wall_thickness();
        assert!((m - exact).abs() < 0.5 * EDGE_SPACING, "{m} {exact}");
    }

    /// A wavy channel: |y − 1 mm·sin(x / 2 mm)| < 3 mm (signed distance approximated by
    /// the vertical gap over the slope's secant, which is 1-Lipschitz).
    struct Wavy;
    impl Walls for Wavy {
        fn wall_distance(&self, p: &Point2<f64>) -> f64 {
            let (a, k) = (1e-3, 1.0 / 2e-3);
            let slope = a * k * (p.x * k).cos();
            (3e-3 - (p.y - a * (p.x * k).sin()).abs()) / (1.0 + slope * slope).sqrt()
        }
    }

    /// The strided walk along the edges against the slow reference it replaces: every
    /// edge sampled a hundredth of the spacing apart.
    #[test]
    fn the_strided_walk_matches_dense_sampling() {
        let dense = |corners: &[Point2<f64>]| {
            let n = corners.len();
            let mut deepest = f64::NEG_INFINITY;
            for k in 0..n {
                let (a, b) = (corners[k], corners[(k + 1) % n]);
                let steps = ((b - a).norm() / (0.01 * EDGE_SPACING)).ceil() as usize;
                for i in 0..=steps {
                    deepest =
                        deepest.max(Wavy.wall_distance(&(a + (b - a) * (i as f64 / steps as f64))));
                }
            }
            deepest
        };
        let rig = Rig::default();
        let mut checked = 0;
        for i in 0..40 {
            let x = -12e-3 + 0.6e-3 * i as f64;
            for (y, angle) in [
                (6.2e-3, 0.1 * i as f64),
                (-7.5e-3, -0.37 * i as f64),
                (9e-3, 1.0),
            ] {
                let c = magnet_at(y, angle, 0.0);
                let mut body = c.magnets[0].body(&rig.arms[0]);
                body.center.x = x;
                let corners = body.footprint();
                let reference = dense(&corners);
                if reference > 0.0 {
                    continue; // reaching in: the depth is the interior grid's
                }
                let got = footprint_clearance(&Wavy, &corners);
                assert!(
                    (got + reference).abs() <= 0.5 * EDGE_SPACING,
                    "x {x} y {y}: {got} against {}",
                    -reference
                );
                checked += 1;
            }
        }
        assert!(checked > 60, "{checked}");
    }
}
