//! How close a shape's class (SPEC §5) is to the next class: the smallest relative change
//! of the free part's curvature that changes it.
//!
//! The class depends on the curvature marks (|κ| against 20 m⁻¹) and on the run lengths
//! those marks give. Bending the same centerline `f` times as much (every turning angle
//! times `f`, segment lengths kept) marks it as the threshold 20/f m⁻¹ would, so the
//! smallest |f − 1| that changes the class says how borderline the classification is: a
//! curved run at 21 m⁻¹ reads L at 5 % less curvature.

use nalgebra::{Point2, Vector2};

use crate::shape::{ShapeClass, ShapeError, shape_class};

/// Relative curvature changes searched, both ways: up to ×2 and ÷2.
const MAX_LOG_SCALE: f64 = std::f64::consts::LN_2;

/// Steps of the coarse scan over ln f on each side.
const SCAN_STEPS: usize = 140;

/// Bisection steps refining the first change found.
const REFINE_STEPS: usize = 30;

/// The margin of a classification.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClassMargin {
    /// Smallest relative curvature change that changes the class (0.05 = 5 % more or less
    /// bending), or `None` if no change up to ×2 or ÷2 does.
    pub relative_curvature: Option<f64>,
    /// The class it changes to there.
    pub nearest: Option<ShapeClass>,
    /// Whether that change is more bending (true) or less (false).
    pub more_bending: Option<bool>,
}

/// The centerline bent `scale` times as much: turning angles times `scale`, segment
/// lengths and the first segment's direction kept.
fn bent(points: &[Point2<f64>], scale: f64) -> Vec<Point2<f64>> {
    let mut out = Vec::with_capacity(points.len());
    out.push(points[0]);
    let dir = |w: &[Point2<f64>]| {
        let d = w[1] - w[0];
        d.y.atan2(d.x)
    };
    let mut prev = dir(&points[..2]);
    let mut heading = prev;
    for w in points.windows(2) {
        let a = dir(w);
        let turn = (a - prev).sin().atan2((a - prev).cos());
        heading += scale * turn;
        prev = a;
        let last = *out.last().expect("one point is in");
        out.push(last + Vector2::new(heading.cos(), heading.sin()) * (w[1] - w[0]).norm());
    }
    out
}

/// The class margin of a free-part centerline (base first) whose class is `class` (as
/// [`shape_class`] gives it with `base_heading_rad`).
///
/// ```
/// use magplan::measure::class_margin;
/// use magplan::shape::{ShapeClass, shape_class};
/// use nalgebra::Point2;
/// // 25 mm bending at 22 m⁻¹ all along: class C, 10 % from the 20 m⁻¹ threshold.
/// let p: Vec<_> = (0..=50)
///     .map(|i| {
///         let t = 22.0 * 0.5e-3 * i as f64;
///         Point2::new(t.sin() / 22.0, (1.0 - t.cos()) / 22.0)
///     })
///     .collect();
/// assert_eq!(shape_class(&p, 0.0).unwrap(), ShapeClass::Curved);
/// let m = class_margin(&p, 0.0, ShapeClass::Curved).unwrap();
/// assert!((m.relative_curvature.unwrap() - (1.0 - 20.0 / 22.0)).abs() < 1e-3);
/// assert_eq!((m.nearest, m.more_bending), (Some(ShapeClass::Straight), Some(false)));
/// ```
pub fn class_margin(
    centerline: &[Point2<f64>],
    base_heading_rad: f64,
    class: ShapeClass,
) -> Result<ClassMargin, ShapeError> {
    let class_at = |ln_f: f64| -> Result<ShapeClass, ShapeError> {
        shape_class(&bent(centerline, ln_f.exp()), base_heading_rad)
    };
    // (ln f where the class first differs, the class there) on each side.
    let mut best: Option<(f64, ShapeClass)> = None;
    for sign in [1.0, -1.0] {
        let mut inside = 0.0;
        for k in 1..=SCAN_STEPS {
            let x = sign * MAX_LOG_SCALE * k as f64 / SCAN_STEPS as f64;
            if best.is_some_and(|(b, _)| b.abs() <= x.abs()) {
                break;
            }
            let c = class_at(x)?;
            if c == class {
                inside = x;
                continue;
            }
            let (mut lo, mut hi, mut at) = (inside, x, c);
            for _ in 0..REFINE_STEPS {
                let mid = 0.5 * (lo + hi);
                let cm = class_at(mid)?;
                if cm == class {
                    lo = mid;
                } else {
                    (hi, at) = (mid, cm);
                }
            }
            best = Some((hi, at));
            break;
        }
    }
    Ok(match best {
        Some((x, c)) => ClassMargin {
            relative_curvature: Some((x.exp() - 1.0).abs()),
            nearest: Some(c),
            more_bending: Some(x > 0.0),
        },
        None => ClassMargin {
            relative_curvature: None,
            nearest: None,
            more_bending: None,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bending_keeps_lengths_and_scales_the_turning() {
        let p: Vec<Point2<f64>> = (0..=20)
            .map(|i| {
                let t = 0.05 * i as f64;
                Point2::new(t.sin(), 1.0 - t.cos())
            })
            .collect();
        let q = bent(&p, 2.0);
        for (a, b) in p.windows(2).zip(q.windows(2)) {
            assert!(((a[1] - a[0]).norm() - (b[1] - b[0]).norm()).abs() < 1e-12);
        }
        // The tip's direction turned twice as far (0.95 rad of turning → 1.9 rad).
        let d = q[20] - q[19];
        let d0 = p[1] - p[0];
        let turned = d.y.atan2(d.x) - d0.y.atan2(d0.x);
        assert!((turned - 2.0 * 0.05 * 19.0).abs() < 1e-9, "{turned}");
    }

    #[test]
    fn a_straight_then_curved_shape_flips_where_its_bend_crosses_the_threshold() {
        // 10 mm straight, 15 mm at 30 m⁻¹: L C; at ÷1.5 the bend reads L (class L).
        let mut p: Vec<Point2<f64>> = (0..=20)
            .map(|i| Point2::new(0.5e-3 * i as f64, 0.0))
            .collect();
        for i in 1..=30 {
            let t = 30.0 * 0.5e-3 * i as f64;
            p.push(Point2::new(10e-3 + t.sin() / 30.0, (1.0 - t.cos()) / 30.0));
        }
        let c = shape_class(&p, 0.0).unwrap();
        assert_eq!(c, ShapeClass::StraightCurved);
        let m = class_margin(&p, 0.0, c).unwrap();
        let want = 1.0 - 20.0 / 30.0;
        assert!(
            (m.relative_curvature.unwrap() - want).abs() < 2e-3,
            "{m:?} vs {want}"
        );
        assert_eq!(m.nearest, Some(ShapeClass::Straight));
    }
}
