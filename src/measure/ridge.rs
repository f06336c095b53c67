//! Sub-pixel centerline of the dark body: the pixel path is smoothed and resampled, then
//! each point is moved along its normal to the midpoint of the cross-section's two
//! half-maximum crossings (the ridge of the body's contrast), and the ends are placed where
//! the axial contrast profile falls to half the ridge's.

use super::contrast::{FloatImage, sample};

/// Settings of the ridge refinement (pixels).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RidgeSettings {
    pub spacing_px: f64,
    pub body_width_px: f64,
    pub iterations: usize,
}

/// The refined centerline in pixel coordinates, introducer end first.
#[derive(Debug, Clone)]
pub(crate) struct Ridge {
    pub points: Vec<[f64; 2]>,
    /// Median full width at half maximum of the cross-sections, pixels.
    pub width_px: f64,
    /// Median contrast on the ridge.
    pub level: f64,
    /// Median blur of the body's edges (Gaussian σ), pixels.
    pub sigma_px: f64,
}

type P = [f64; 2];

fn sub(a: P, b: P) -> P {
    [a[0] - b[0], a[1] - b[1]]
}
fn add(a: P, b: P, t: f64) -> P {
    [a[0] + b[0] * t, a[1] + b[1] * t]
}
fn norm(a: P) -> f64 {
    a[0].hypot(a[1])
}
fn unit(a: P) -> P {
    let n = norm(a);
    if n > 0.0 {
        [a[0] / n, a[1] / n]
    } else {
        [1.0, 0.0]
    }
}

/// Points every `spacing` along a polyline, both ends kept.
pub(crate) fn resample(points: &[P], spacing: f64) -> Vec<P> {
    let mut s = vec![0.0];
    for w in points.windows(2) {
        s.push(s.last().unwrap() + norm(sub(w[1], w[0])));
    }
    let total = *s.last().unwrap();
    if total <= 0.0 {
        return vec![points[0]];
    }
    let n = (total / spacing).ceil().max(1.0) as usize;
    let mut out = Vec::with_capacity(n + 1);
    let mut seg = 0;
    for k in 0..=n {
        let t = total * k as f64 / n as f64;
        while seg + 2 < s.len() && s[seg + 1] < t {
            seg += 1;
        }
        let h = s[seg + 1] - s[seg];
        let f = if h > 0.0 {
            ((t - s[seg]) / h).clamp(0.0, 1.0)
        } else {
            0.0
        };
        out.push(add(points[seg], sub(points[seg + 1], points[seg]), f));
    }
    out
}

/// Moving average over ±`half` points, the window shrinking symmetrically at the ends
/// (so the end points stay where they are).
fn smooth(points: &[P], half: usize) -> Vec<P> {
    let n = points.len();
    (0..n)
        .map(|i| {
            let k = half.min(i).min(n - 1 - i);
            let sum = points[i - k..=i + k]
                .iter()
                .fold([0.0, 0.0], |a, p| [a[0] + p[0], a[1] + p[1]]);
            let m = (2 * k + 1) as f64;
            [sum[0] / m, sum[1] / m]
        })
        .collect()
}

fn tangents(points: &[P]) -> Vec<P> {
    let n = points.len();
    (0..n)
        .map(|i| unit(sub(points[(i + 1).min(n - 1)], points[i.saturating_sub(1)])))
        .collect()
}

/// Contrast along `origin + t·dir` for t in `ts`, averaged over three lines offset by
/// −1, 0, +1 pixels across `dir` (`across` scales the offset).
fn profile(k: &FloatImage, origin: P, dir: P, ts: &[f64], across: f64) -> Vec<f64> {
    let perp = [-dir[1], dir[0]];
    ts.iter()
        .map(|&t| {
            let c = add(origin, dir, t);
            (-1..=1)
                .map(|j| {
                    let q = add(c, perp, f64::from(j) * across);
                    sample(k, q[0], q[1])
                })
                .sum::<f64>()
                / 3.0
        })
        .collect()
}

/// Where the profile, walking from index `from` in steps of `step` (±1), first drops
/// below `half` (linear interpolation between samples), and the profile's slope there.
fn crossing(ts: &[f64], v: &[f64], from: usize, step: isize, half: f64) -> Option<(f64, f64)> {
    let mut i = from as isize;
    loop {
        let j = i + step;
        if j < 0 || j as usize >= v.len() {
            return None;
        }
        let (a, b) = (v[i as usize], v[j as usize]);
        if b < half {
            let f = (a - half) / (a - b);
            let dt = ts[j as usize] - ts[i as usize];
            return Some((ts[i as usize] + f * dt, ((a - b) / dt).abs()));
        }
        i = j;
    }
}

/// One cross-section of the body.
#[derive(Debug, Clone, Copy)]
struct Section {
    /// Offset of the midpoint of the half-maximum crossings along the normal, pixels.
    offset: f64,
    /// Distance between the crossings, pixels.
    width: f64,
    /// Peak contrast.
    peak: f64,
    /// Blur of the edges, pixels: an edge of height A blurred by a Gaussian of σ has the
    /// slope A/(σ√(2π)) at its half level.
    sigma: f64,
}

/// The cross-section at `p` along `normal`, or `None` if it has no two crossings.
fn cross_section(k: &FloatImage, p: P, normal: P, reach: f64) -> Option<Section> {
    let n = (2.0 * reach / 0.25).round() as usize;
    let ts: Vec<f64> = (0..=n).map(|i| -reach + 0.25 * i as f64).collect();
    let v = profile(k, p, normal, &ts, 1.0);
    // The peak nearest the current point: the largest value within half the reach.
    let (imax, &vmax) = v
        .iter()
        .enumerate()
        .filter(|(i, _)| ts[*i].abs() <= 0.5 * reach)
        .max_by(|a, b| a.1.total_cmp(b.1))?;
    let half = 0.5 * vmax;
    let (left, sl) = crossing(&ts, &v, imax, -1, half)?;
    let (right, sr) = crossing(&ts, &v, imax, 1, half)?;
    Some(Section {
        offset: 0.5 * (left + right),
        width: right - left,
        peak: vmax,
        sigma: vmax / (0.5 * (sl + sr) * (std::f64::consts::TAU).sqrt()),
    })
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[v.len() / 2])
}

/// Refines a pixel path (introducer end first) into the sub-pixel ridge.
pub(crate) fn refine(k: &FloatImage, path: &[P], s: &RidgeSettings) -> Ridge {
    let h = s.spacing_px;
    let reach = 1.5 * s.body_width_px;
    let fine = resample(path, 1.0);
    let mut pts = resample(&smooth(&fine, s.body_width_px.round() as usize), h);
    let mut sections = Vec::new();
    for _ in 0..s.iterations {
        sections.clear();
        let t = tangents(&pts);
        let moved: Vec<P> = pts
            .iter()
            .zip(&t)
            .map(|(&p, &tan)| {
                let normal = [-tan[1], tan[0]];
                match cross_section(k, p, normal, reach) {
                    Some(sec) => {
                        sections.push(sec);
                        add(p, normal, sec.offset)
                    }
                    None => p,
                }
            })
            .collect();
        pts = resample(&smooth(&moved, 1), h);
    }
    let of = |f: fn(&Section) -> f64| median(sections.iter().map(f).collect());
    let mut ridge = Ridge {
        points: pts,
        width_px: of(|c| c.width).unwrap_or(s.body_width_px),
        level: of(|c| c.peak).unwrap_or(0.0),
        sigma_px: of(|c| c.sigma).unwrap_or(0.0),
    };
    place_end(k, &mut ridge, h, true);
    ridge.points.reverse();
    place_end(k, &mut ridge, h, false);
    ridge.points.reverse();
    ridge
}

/// Replaces the last body width of the ridge by a straight run along the tangent to where
/// the axial profile drops to half the ridge level. At the tip (`tip`), the body's
/// rounded end is taken off: the centerline ends one half-width r short of the extremity.
/// Blur pulls the half level of a rounded end of radius r in by σ²/(2r) (the curvature
/// term of a blurred disk's edge), which is added back.
fn place_end(k: &FloatImage, ridge: &mut Ridge, h: f64, tip: bool) {
    let pts = &mut ridge.points;
    let back = (ridge.width_px / h).ceil() as usize + 1;
    if pts.len() < back + 3 {
        return;
    }
    let anchor = pts.len() - 1 - back;
    let dir = unit(sub(pts[anchor + 1], pts[anchor - 1]));
    let reach = norm(sub(pts[pts.len() - 1], pts[anchor])) + 2.0 * ridge.width_px;
    let n = (reach / 0.25).ceil() as usize;
    let ts: Vec<f64> = (0..=n).map(|i| 0.25 * i as f64).collect();
    let v = profile(k, pts[anchor], dir, &ts, 0.5);
    let Some((t_end, _)) = crossing(&ts, &v, 0, 1, 0.5 * ridge.level) else {
        return;
    };
    let t_end = if tip {
        let r = 0.5 * ridge.width_px;
        (t_end - r + ridge.sigma_px.powi(2) / (2.0 * r)).max(h)
    } else {
        t_end
    };
    let end = add(pts[anchor], dir, t_end);
    pts.truncate(anchor + 1);
    let steps = (t_end / h).ceil().max(1.0) as usize;
    for i in 1..=steps {
        pts.push(add(
            pts[anchor],
            sub(end, pts[anchor]),
            i as f64 / steps as f64,
        ));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resample_keeps_ends_and_spacing() {
        let r = resample(&[[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]], 0.5);
        assert_eq!(r.len(), 15);
        assert_eq!(r[0], [0.0, 0.0]);
        assert!(norm(sub(r[14], [3.0, 4.0])) < 1e-12);
        assert!(
            r.windows(2)
                .all(|w| (norm(sub(w[1], w[0])) - 0.5).abs() < 1e-9)
        );
    }

    #[test]
    fn cross_section_finds_an_off_centre_bar() {
        // A smooth bar (super-Gaussian, FWHM 2·2.5·ln2^¼ = 4.56 px) centred at row 20.3,
        // seen from row 18 with normal +row.
        let k = FloatImage::from_fn(40, 40, |_, r| {
            let d = (f64::from(r) - 20.3) / 2.5;
            image::Luma([(0.8 * (-d.powi(4)).exp()) as f32])
        });
        let sec = cross_section(&k, [20.0, 18.0], [0.0, 1.0], 9.0).unwrap();
        assert!((sec.offset - 2.3).abs() < 0.05, "{sec:?}");
        assert!((sec.width - 4.564).abs() < 0.1, "{sec:?}");
        assert!((sec.peak - 0.8).abs() < 0.02, "{sec:?}");
    }
}
