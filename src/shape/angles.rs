//! Tip angle and tip deformation angle (TDA, seed 000 eq. 17; SPEC §4).

use nalgebra::Point2;

use super::ShapeError;
use super::polyline::Polyline;

/// Tangent angle at the tip in the base frame (x along the base tangent), rad.
///
/// The angle is unwrapped: it is the base-frame angle of the first segment plus every
/// turning angle along the centerline, so a tip that curls past the base's backward
/// direction reads more than π (as the elastica's θ(L) does). The tangent at the tip is the
/// last segment's direction extrapolated linearly by half of its length using the last
/// turning angle; this is exact for a sampled circular arc and second-order accurate on any
/// smooth curve (a chord's direction is the tangent at its midpoint).
///
/// ```
/// use magplan::shape::tip_angle_rad;
/// use nalgebra::Point2;
/// let quarter_circle: Vec<_> = (0..=8)
///     .map(|i| {
///         let t = std::f64::consts::FRAC_PI_2 * i as f64 / 8.0;
///         Point2::new(0.01 * t.sin(), 0.01 * (1.0 - t.cos()))
///     })
///     .collect();
/// let tip = tip_angle_rad(&quarter_circle, 0.0).unwrap();
/// assert!((tip - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
/// ```
pub fn tip_angle_rad(centerline: &[Point2<f64>], base_heading_rad: f64) -> Result<f64, ShapeError> {
    Ok(tip_angle(&Polyline::new(centerline, base_heading_rad)?))
}

pub(crate) fn tip_angle(line: &Polyline) -> f64 {
    let n_seg = line.segments.len();
    let first = line.base_frame_angle(&line.segments[0]);
    let last = (1..n_seg).fold(first, |theta, i| theta + line.turning(i));
    if n_seg < 2 {
        return last;
    }
    let (h_prev, h_last) = (line.lengths[n_seg - 2], line.lengths[n_seg - 1]);
    // Chord directions are the tangents at chord midpoints; extend the line through the
    // last two of them from the last midpoint to the tip.
    last + line.turning(n_seg - 1) * h_last / (h_prev + h_last)
}

/// Tip deformation angle (SPEC §4, seed eq. 17), rad in (−π, π]: the base-frame angle of
/// the chord from the point at half the free length (by arc length, interpolated along
/// the segment it falls in) to the tip.
///
/// For a circular arc of curvature κ and length L the chord from s = L/2 to s = L makes
/// the angle 3κL/4 (wrapped to (−π, π]).
///
/// ```
/// use magplan::shape::tda_rad;
/// use nalgebra::Point2;
/// // An L-shaped centerline: 10 mm along x, then 10 mm along y. Half length is the corner.
/// let l_shape = [Point2::new(0.0, 0.0), Point2::new(0.01, 0.0), Point2::new(0.01, 0.01)];
/// let tda = tda_rad(&l_shape, 0.0).unwrap();
/// assert!((tda - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
/// ```
pub fn tda_rad(centerline: &[Point2<f64>], base_heading_rad: f64) -> Result<f64, ShapeError> {
    Ok(tda(&Polyline::new(centerline, base_heading_rad)?))
}

pub(crate) fn tda(line: &Polyline) -> f64 {
    let half = 0.5 * line.length;
    let mut s = 0.0;
    let tip = line.points[line.points.len() - 1];
    let mut mid = tip;
    for (i, (seg, &h)) in line.segments.iter().zip(&line.lengths).enumerate() {
        if s + h >= half {
            let t = ((half - s) / h).clamp(0.0, 1.0);
            mid = line.points[i] + seg * t;
            break;
        }
        s += h;
    }
    line.base_frame_angle(&(tip - mid))
}
