//! The centerline: arc length, points, half-width and heading from entry to target,
//! and its sub-pixel refinement onto the medial ridge.

use nalgebra::{Point2, Vector2};

use super::distance::NearestWall;
use super::raster::Grid;
use super::walls::WallSegments;

/// A lumen centerline from entry to target in the phantom frame (SI metres), sampled by
/// arc length.
///
/// ```
/// use magplan::phantom::Centerline;
/// use nalgebra::Point2;
/// let c = Centerline::from_points(
///     vec![Point2::new(0.0, 0.0), Point2::new(1e-3, 0.0), Point2::new(2e-3, 0.0)],
///     vec![3e-3; 3],
/// );
/// assert_eq!(c.length(), 2e-3);
/// assert_eq!(c.point_at(0.5e-3), Point2::new(0.5e-3, 0.0));
/// assert_eq!(c.heading_at(1e-3), 0.0);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Centerline {
    s: Vec<f64>,
    points: Vec<Point2<f64>>,
    half_width: Vec<f64>,
    tangents: Vec<Vector2<f64>>,
}

impl Centerline {
    /// A centerline through `points` (m) with the lumen half-width (m) at each. Arc length
    /// and tangents (central differences) are computed here. Needs at least two points.
    pub fn from_points(points: Vec<Point2<f64>>, half_width: Vec<f64>) -> Centerline {
        assert!(points.len() >= 2 && points.len() == half_width.len());
        let mut s = Vec::with_capacity(points.len());
        s.push(0.0);
        for w in points.windows(2) {
            s.push(s.last().unwrap() + (w[1] - w[0]).norm());
        }
        let n = points.len();
        let tangents = (0..n)
            .map(|i| {
                let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
                (points[b] - points[a]).normalize()
            })
            .collect();
        Centerline {
            s,
            points,
            half_width,
            tangents,
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Always false: a centerline has at least two samples.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Arc length of each sample from the entry, m.
    pub fn s(&self) -> &[f64] {
        &self.s
    }

    /// Samples, phantom frame, m.
    pub fn points(&self) -> &[Point2<f64>] {
        &self.points
    }

    /// Lumen half-width (distance to the nearest wall) at each sample, m.
    pub fn half_width(&self) -> &[f64] {
        &self.half_width
    }

    /// Unit tangents (toward the target) at each sample.
    pub fn tangents(&self) -> &[Vector2<f64>] {
        &self.tangents
    }

    /// Heading of each sample, rad counter-clockwise from +x.
    pub fn headings(&self) -> Vec<f64> {
        self.tangents.iter().map(|t| t.y.atan2(t.x)).collect()
    }

    /// Total arc length, m.
    pub fn length(&self) -> f64 {
        *self.s.last().unwrap()
    }

    /// The segment holding arc length `s` (clamped) and the fraction along it.
    fn locate(&self, s: f64) -> (usize, f64) {
        let s = s.clamp(0.0, self.length());
        let i = match self.s.binary_search_by(|v| v.total_cmp(&s)) {
            Ok(i) => i.min(self.s.len() - 2),
            Err(i) => i.saturating_sub(1).min(self.s.len() - 2),
        };
        let ds = self.s[i + 1] - self.s[i];
        (i, if ds > 0.0 { (s - self.s[i]) / ds } else { 0.0 })
    }

    /// Point at arc length `s` (m, clamped to the centerline), linear between samples.
    pub fn point_at(&self, s: f64) -> Point2<f64> {
        let (i, t) = self.locate(s);
        self.points[i] + (self.points[i + 1] - self.points[i]) * t
    }

    /// Unit tangent at arc length `s`, interpolated between samples.
    pub fn tangent_at(&self, s: f64) -> Vector2<f64> {
        let (i, t) = self.locate(s);
        (self.tangents[i] * (1.0 - t) + self.tangents[i + 1] * t).normalize()
    }

    /// Heading at arc length `s`, rad counter-clockwise from +x.
    pub fn heading_at(&self, s: f64) -> f64 {
        let t = self.tangent_at(s);
        t.y.atan2(t.x)
    }

    /// Half-width at arc length `s`, m.
    pub fn half_width_at(&self, s: f64) -> f64 {
        let (i, t) = self.locate(s);
        self.half_width[i] * (1.0 - t) + self.half_width[i + 1] * t
    }

    /// Arc length of the point of the centerline closest to `p`, and the distance (m).
    pub fn project(&self, p: &Point2<f64>) -> (f64, f64) {
        self.project_onto(p, 0, self.points.len() - 2)
    }

    /// [`Centerline::project`] onto the stretch between arc lengths `s_lo` and `s_hi` (m)
    /// only: where the path passes close to itself, the stretch a point belongs to.
    pub fn project_within(&self, p: &Point2<f64>, s_lo: f64, s_hi: f64) -> (f64, f64) {
        self.project_onto_stretch(p, self.stretch(s_lo, s_hi))
    }

    /// The segments (first and last index) between arc lengths `s_lo` and `s_hi` (m), for
    /// projecting many points onto one stretch ([`Centerline::project_onto_stretch`]).
    pub fn stretch(&self, s_lo: f64, s_hi: f64) -> (usize, usize) {
        let (lo, _) = self.locate(s_lo);
        let (hi, _) = self.locate(s_hi);
        (lo, hi.max(lo))
    }

    /// [`Centerline::project_within`] onto a stretch from [`Centerline::stretch`].
    pub fn project_onto_stretch(&self, p: &Point2<f64>, (lo, hi): (usize, usize)) -> (f64, f64) {
        // The nearest of every STRIDE-th point, then the segments around it: the stretch
        // is short enough (tens of mm) not to come back within a stride of itself.
        const STRIDE: usize = 8;
        let near = (lo..=hi)
            .step_by(STRIDE)
            .min_by(|&a, &b| {
                (self.points[a] - p)
                    .norm_squared()
                    .total_cmp(&(self.points[b] - p).norm_squared())
            })
            .unwrap_or(lo);
        self.project_onto(
            p,
            near.saturating_sub(STRIDE).max(lo),
            (near + STRIDE).min(hi),
        )
    }

    /// The closest point to `p` on segments `lo..=hi`: its arc length and distance, m.
    fn project_onto(&self, p: &Point2<f64>, lo: usize, hi: usize) -> (f64, f64) {
        let mut best = (self.s[lo], f64::INFINITY);
        for i in lo..=hi {
            let (a, b) = (self.points[i], self.points[i + 1]);
            let ab = b - a;
            let t = if ab.norm_squared() > 0.0 {
                ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let d = (p - (a + ab * t)).norm();
            if d < best.1 {
                best = (self.s[i] + t * (self.s[i + 1] - self.s[i]), d);
            }
        }
        best
    }
}

/// Settings of the sub-pixel refinement.
#[derive(Debug, Clone, PartialEq)]
pub struct RefineSettings {
    /// Passes of ridge search + smoothing.
    pub iterations: usize,
    /// Working spacing of the points during refinement, pixels.
    pub work_spacing_px: f64,
    /// How far along the normal the ridge is searched, pixels.
    pub search_px: f64,
    /// After the smoothing, points farther than this from the ridge (along their normal,
    /// pixels) are moved to this distance from it; nearer ones stay where the smoothing put
    /// them. The ridge search's own scatter on a smooth ridge is below it (at most 0.025 px
    /// on the shipped clean phantoms), so only corners the smoothing cut off the ridge
    /// move: in wide bulges, up to 1.3 px.
    pub ridge_tolerance_px: f64,
}

impl Default for RefineSettings {
    fn default() -> Self {
        RefineSettings {
            iterations: 2,
            work_spacing_px: 1.5,
            search_px: 3.0,
            ridge_tolerance_px: 0.05,
        }
    }
}

/// Signed distance to the walls in working pixels (positive inside the lumen).
pub(crate) struct Ridge<'a> {
    pub walls: &'a WallSegments,
    pub nearest: &'a NearestWall,
    pub field: &'a Grid<f32>,
}

impl Ridge<'_> {
    #[inline]
    pub fn signed(&self, p: [f64; 2]) -> f64 {
        // Outside the field's band means well outside the lumen.
        let Some(d) = self.nearest.distance_px(self.walls, p) else {
            return -1e3;
        };
        if self.field.bilinear(p[0], p[1]) >= 0.5 {
            d
        } else {
            -d
        }
    }
}

/// Arc-length positions of a polyline.
pub(crate) fn arc_lengths(p: &[[f64; 2]]) -> Vec<f64> {
    let mut s = vec![0.0];
    for w in p.windows(2) {
        s.push(s.last().unwrap() + (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]));
    }
    s
}

/// Resamples the part `[s0, s1]` of a polyline at (at most) `step` spacing, uniformly.
pub(crate) fn resample(p: &[[f64; 2]], s0: f64, s1: f64, step: f64) -> Vec<[f64; 2]> {
    let s = arc_lengths(p);
    let n = (((s1 - s0) / step).ceil() as usize).max(1);
    let mut out = Vec::with_capacity(n + 1);
    let mut j = 0;
    for k in 0..=n {
        let t = s0 + (s1 - s0) * k as f64 / n as f64;
        while j + 2 < s.len() && s[j + 1] < t {
            j += 1;
        }
        let ds = s[j + 1] - s[j];
        let f = if ds > 0.0 {
            ((t - s[j]) / ds).clamp(0.0, 1.0)
        } else {
            0.0
        };
        out.push([
            p[j][0] + f * (p[j + 1][0] - p[j][0]),
            p[j][1] + f * (p[j + 1][1] - p[j][1]),
        ]);
    }
    out
}

/// Savitzky-Golay quadratic smoothing, window 9: keeps arcs (no corner cutting to second
/// order) while averaging the jitter of the ridge search.
fn smooth_sg(p: &[[f64; 2]]) -> Vec<[f64; 2]> {
    const W: [f64; 9] = [-21.0, 14.0, 39.0, 54.0, 59.0, 54.0, 39.0, 14.0, -21.0];
    let n = p.len();
    if n < 9 {
        return p.to_vec();
    }
    (0..n)
        .map(|i| {
            if i < 4 || i + 4 >= n {
                return p[i];
            }
            let mut acc = [0.0; 2];
            for (k, wk) in W.iter().enumerate() {
                acc[0] += wk * p[i + k - 4][0];
                acc[1] += wk * p[i + k - 4][1];
            }
            [acc[0] / 231.0, acc[1] / 231.0]
        })
        .collect()
}

/// Maximises `f` on `[a, b]` by golden-section search.
fn golden_max(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64, iters: usize) -> f64 {
    let r = 0.618_033_988_749_895;
    let (mut c, mut d) = (b - r * (b - a), a + r * (b - a));
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..iters {
        if fc > fd {
            b = d;
            d = c;
            fd = fc;
            c = b - r * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + r * (b - a);
            fd = f(d);
        }
    }
    0.5 * (a + b)
}

/// Each point of `p` (working pixels) moved along its normal (from the chord to the points
/// `k` either side) to where the distance to the walls is largest within
/// `settings.search_px`.
fn onto_ridge(p: &[[f64; 2]], ridge: &Ridge, settings: &RefineSettings) -> Vec<[f64; 2]> {
    let n = p.len();
    let k = 3;
    (0..n)
        .map(|i| {
            let (a, b) = (p[i.saturating_sub(k)], p[(i + k).min(n - 1)]);
            let (tx, ty) = (b[0] - a[0], b[1] - a[1]);
            let tl = tx.hypot(ty);
            if tl == 0.0 {
                return p[i];
            }
            let nrm = [-ty / tl, tx / tl];
            let at = |t: f64| [p[i][0] + t * nrm[0], p[i][1] + t * nrm[1]];
            // 30 golden-section steps narrow the ±3 px bracket to 1e-5 px
            // (0.618^30 · 6 px), far below the ridge's own sub-pixel accuracy.
            let t = golden_max(
                |t| ridge.signed(at(t)),
                -settings.search_px,
                settings.search_px,
                30,
            );
            at(t)
        })
        .collect()
}

/// Moves a coarse skeleton path (working pixels) onto the medial ridge: along each
/// point's normal, to where the distance to the walls is largest; then smooths and
/// resamples. Repeated `settings.iterations` times, then once more without smoothing: where
/// the ridge turns sharply (a wide bulge, where it bends round the widening), smoothing
/// cuts the corner off the ridge, and the last search puts the points back within
/// `settings.ridge_tolerance_px` of it.
pub(crate) fn refine(
    coarse: &[[f64; 2]],
    ridge: &Ridge,
    settings: &RefineSettings,
) -> Vec<[f64; 2]> {
    // Pre-smooth the pixel staircase.
    let mut p: Vec<[f64; 2]> = (0..coarse.len())
        .map(|i| {
            let (a, b) = (i.saturating_sub(2), (i + 2).min(coarse.len() - 1));
            let n = (b - a + 1) as f64;
            let s = coarse[a..=b]
                .iter()
                .fold([0.0, 0.0], |acc, q| [acc[0] + q[0], acc[1] + q[1]]);
            [s[0] / n, s[1] / n]
        })
        .collect();
    let len = *arc_lengths(&p).last().unwrap();
    p = resample(&p, 0.0, len, settings.work_spacing_px);
    for _ in 0..settings.iterations {
        p = smooth_sg(&onto_ridge(&p, ridge, settings));
        let len = *arc_lengths(&p).last().unwrap();
        p = resample(&p, 0.0, len, settings.work_spacing_px);
    }
    if settings.iterations > 0 {
        let tol = settings.ridge_tolerance_px;
        p = p
            .iter()
            .zip(onto_ridge(&p, ridge, settings))
            .map(|(a, b)| {
                let off = (b[0] - a[0]).hypot(b[1] - a[1]);
                if off <= tol {
                    return *a;
                }
                let f = 1.0 - tol / off;
                [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])]
            })
            .collect();
    }
    p
}

/// Arc length of the point of polyline `p` closest to `q`.
pub(crate) fn project_px(p: &[[f64; 2]], q: [f64; 2]) -> f64 {
    let s = arc_lengths(p);
    let mut best = (0.0, f64::INFINITY);
    for i in 0..p.len() - 1 {
        let seg = [p[i][0], p[i][1], p[i + 1][0], p[i + 1][1]];
        let d = super::distance::seg_dist2(q, &seg);
        if d < best.1 {
            let (dx, dy) = (seg[2] - seg[0], seg[3] - seg[1]);
            let l2 = dx * dx + dy * dy;
            let t = if l2 > 0.0 {
                (((q[0] - seg[0]) * dx + (q[1] - seg[1]) * dy) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            best = (s[i] + t * (s[i + 1] - s[i]), d);
        }
    }
    best.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projecting_onto_a_stretch_matches_the_exhaustive_projection_there() {
        // An S of two 15 mm arcs sampled every 0.1 mm; points within 6 mm of it.
        let n = 940;
        let pts: Vec<Point2<f64>> = (0..n)
            .map(|i| {
                let s = i as f64 * 1e-4;
                let r = 0.015;
                if s < 0.047 {
                    let a = s / r;
                    Point2::new(r * a.sin(), r * (1.0 - a.cos()))
                } else {
                    let a = 0.047 / r - (s - 0.047) / r;
                    let c = Point2::new(
                        2.0 * r * (0.047f64 / r).sin(),
                        2.0 * r * (1.0 - (0.047f64 / r).cos()),
                    );
                    Point2::new(c.x - r * a.sin(), c.y - r * (1.0 - a.cos()) + 0.0)
                }
            })
            .collect();
        let c = Centerline::from_points(pts.clone(), vec![3e-3; n]);
        let mut k = 0u64;
        for i in (0..n).step_by(37) {
            for j in 0..7 {
                k += 1;
                let off = ((k * 7919) % 1000) as f64 / 1000.0 * 12e-3 - 6e-3;
                let t = c.tangent_at(c.s()[i]);
                let p = pts[i] + nalgebra::Vector2::new(-t.y, t.x) * off + t * (j as f64 * 1e-4);
                let (lo, hi) = (c.s()[i] - 0.01, c.s()[i] + 0.02);
                // The slow reference: every segment of the stretch.
                let (a, _) = c.locate(lo);
                let (b, _) = c.locate(hi);
                let want = c.project_onto(&p, a, b);
                let got = c.project_within(&p, lo, hi);
                assert!((got.1 - want.1).abs() < 1e-12, "{got:?} {want:?}");
            }
        }
    }

    #[test]
    fn golden_section_finds_the_kink_of_a_tent() {
        let t = golden_max(|x| 2.0 - (x - 0.37).abs(), -3.0, 3.0, 60);
        assert!((t - 0.37).abs() < 1e-9);
    }

    #[test]
    fn savitzky_golay_keeps_a_parabola() {
        let p: Vec<[f64; 2]> = (0..20)
            .map(|i| [i as f64, 0.1 * (i as f64).powi(2)])
            .collect();
        let q = smooth_sg(&p);
        for (a, b) in p.iter().zip(&q) {
            assert!((a[1] - b[1]).abs() < 1e-9);
        }
    }

    #[test]
    fn interpolation_helpers_follow_an_arc() {
        let r = 0.015;
        let n = 200;
        let pts: Vec<Point2<f64>> = (0..=n)
            .map(|i| {
                let a = std::f64::consts::FRAC_PI_2 * i as f64 / n as f64;
                Point2::new(r * a.sin(), r * (1.0 - a.cos()))
            })
            .collect();
        let c = Centerline::from_points(pts, vec![3e-3; n + 1]);
        let quarter = r * std::f64::consts::FRAC_PI_2;
        assert!((c.length() - quarter).abs() < 1e-5 * quarter);
        let mid = c.point_at(quarter / 2.0);
        let a = std::f64::consts::FRAC_PI_4;
        assert!((mid - Point2::new(r * a.sin(), r * (1.0 - a.cos()))).norm() < 1e-7);
        assert!((c.heading_at(quarter / 2.0) - a).abs() < 1e-4);
        let (s, d) = c.project(&Point2::new(0.0, 0.0));
        assert!(s.abs() < 1e-12 && d < 1e-12);
    }
}
