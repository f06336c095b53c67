//! How far a measured centerline is from a predicted one.

use nalgebra::Point2;

/// Nearest point of a polyline to `p`: (arc length there, distance, the point).
pub fn project(polyline: &[Point2<f64>], p: &Point2<f64>) -> (f64, f64, Point2<f64>) {
    project_where(polyline, p, |_| true)
}

/// Segments within this angle of the heading count as running along it (cos 60°).
const ALONG_COS: f64 = 0.5;

/// Nearest point of a polyline to `p` on a segment that runs along `heading_rad` (within
/// 60°), as [`project`] gives it; the plain nearest point if no segment does. A base given
/// with its heading is where the free part leaves along that heading, not where another
/// part of the robot (the tip curling back, the body behind) passes close by.
///
/// ```
/// use magplan::measure::{project, project_along};
/// use nalgebra::Point2;
/// // Out along y = 0, back along y = 1 mm: near (5, 0.6) mm, heading +x is the way out.
/// let p = |x: f64, y: f64| Point2::new(x * 1e-3, y * 1e-3);
/// let line = [p(0.0, 0.0), p(10.0, 0.0), p(10.0, 1.0), p(0.0, 1.0)];
/// let q = p(5.0, 0.6);
/// assert!((project(&line, &q).2.y - 1e-3).abs() < 1e-12);
/// let (s, d, at) = project_along(&line, &q, 0.0);
/// assert!(at.y.abs() < 1e-12 && (s - 5e-3).abs() < 1e-12 && (d - 0.6e-3).abs() < 1e-12);
/// ```
pub fn project_along(
    polyline: &[Point2<f64>],
    p: &Point2<f64>,
    heading_rad: f64,
) -> (f64, f64, Point2<f64>) {
    let t = nalgebra::Vector2::new(heading_rad.cos(), heading_rad.sin());
    let along = project_where(polyline, p, |d| d.dot(&t) >= ALONG_COS * d.norm());
    if along.1.is_finite() {
        along
    } else {
        project(polyline, p)
    }
}

/// Nearest point on the segments whose direction passes `keep` (distance ∞ if none does).
fn project_where(
    polyline: &[Point2<f64>],
    p: &Point2<f64>,
    keep: impl Fn(&nalgebra::Vector2<f64>) -> bool,
) -> (f64, f64, Point2<f64>) {
    let mut best = (0.0, f64::INFINITY, polyline[0]);
    let mut s = 0.0;
    if polyline.len() == 1 {
        return (0.0, (p - polyline[0]).norm(), polyline[0]);
    }
    for w in polyline.windows(2) {
        let d = w[1] - w[0];
        if !keep(&d) {
            s += d.norm();
            continue;
        }
        let len2 = d.norm_squared();
        let t = if len2 > 0.0 {
            ((p - w[0]).dot(&d) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let q = w[0] + d * t;
        let dist = (p - q).norm();
        if dist < best.1 {
            best = (s + t * len2.sqrt(), dist, q);
        }
        s += len2.sqrt();
    }
    best
}

/// Deviation of a measured centerline from a predicted one (both base first, m).
#[derive(Debug, Clone, PartialEq)]
pub struct Deviation {
    /// Largest distance of a predicted point from the measured centerline, m.
    pub max: f64,
    /// Root-mean-square of those distances, m.
    pub rms: f64,
    /// Distance between the two tips, m.
    pub tip: f64,
}

impl Deviation {
    /// Compares `measured` with `predicted` point by point of the prediction.
    ///
    /// ```
    /// use magplan::measure::Deviation;
    /// use nalgebra::Point2;
    /// let m = [Point2::new(0.0, 0.0), Point2::new(10.0, 0.0)];
    /// let p = [Point2::new(0.0, 1.0), Point2::new(10.0, 1.0)];
    /// let d = Deviation::between(&m, &p);
    /// assert_eq!((d.max, d.rms, d.tip), (1.0, 1.0, 1.0));
    /// ```
    pub fn between(measured: &[Point2<f64>], predicted: &[Point2<f64>]) -> Deviation {
        let d: Vec<f64> = predicted.iter().map(|p| project(measured, p).1).collect();
        let n = d.len().max(1) as f64;
        Deviation {
            max: d.iter().copied().fold(0.0, f64::max),
            rms: (d.iter().map(|v| v * v).sum::<f64>() / n).sqrt(),
            tip: match (measured.last(), predicted.last()) {
                (Some(a), Some(b)) => (a - b).norm(),
                _ => f64::NAN,
            },
        }
    }
}
