//! The robot's pixels: threshold the contrast inside the lumen, keep the largest
//! component, and find the pixel path between its two geodesic extremes.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use image::{GrayImage, Luma};
use imageproc::region_labelling::{Connectivity, connected_components};

use super::MeasureError;
use super::contrast::FloatImage;

/// The robot's component and the pixel path along it.
#[derive(Debug, Clone)]
pub(crate) struct BodyPixels {
    /// Pixel path (continuous coordinates) from the introducer end to the tip.
    pub path: Vec<[f64; 2]>,
    /// Pixels in the component.
    pub area_px: usize,
    /// Threshold used.
    pub threshold: f64,
}

/// Geodesic distances (integer costs 5 and 7 ≈ 1 and √2, i.e. chamfer 5-7) from `start`
/// over `on` pixels; returns distances and parents.
fn geodesic(on: &[bool], w: usize, h: usize, start: usize) -> (Vec<u32>, Vec<usize>) {
    let mut dist = vec![u32::MAX; on.len()];
    let mut parent = vec![usize::MAX; on.len()];
    let mut heap = BinaryHeap::new();
    dist[start] = 0;
    heap.push(Reverse((0u32, start)));
    while let Some(Reverse((d, i))) = heap.pop() {
        if d > dist[i] {
            continue;
        }
        let (x, y) = ((i % w) as isize, (i / w) as isize);
        for (dx, dy, c) in [
            (1, 0, 5),
            (-1, 0, 5),
            (0, 1, 5),
            (0, -1, 5),
            (1, 1, 7),
            (1, -1, 7),
            (-1, 1, 7),
            (-1, -1, 7),
        ] {
            let (nx, ny) = (x + dx, y + dy);
            if nx < 0 || ny < 0 || nx >= w as isize || ny >= h as isize {
                continue;
            }
            let j = ny as usize * w + nx as usize;
            if on[j] && d + c < dist[j] {
                dist[j] = d + c;
                parent[j] = i;
                heap.push(Reverse((d + c, j)));
            }
        }
    }
    (dist, parent)
}

fn farthest(dist: &[u32]) -> usize {
    (0..dist.len())
        .filter(|&i| dist[i] != u32::MAX)
        .max_by_key(|&i| (dist[i], Reverse(i)))
        .expect("the start pixel is reachable")
}

/// What tells the introducer's end of the traced body from its tip (pixel coordinates).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Introducer {
    /// The lumen's entry, where the introducer pushes the robot in.
    pub entry: Option<[f64; 2]>,
    /// The clamp the free part leaves, and the unit direction it leaves in (pixel axes,
    /// rows down), if known.
    pub base: Option<([f64; 2], Option<[f64; 2]>)>,
}

/// An end of the pixel path closer than this to the picture's edge runs off it, pixels.
const AT_BORDER_PX: f64 = 1.5;

/// A base farther than this from the pixel path says nothing about its direction, pixels.
const BASE_NEAR_PX: f64 = 30.0;

/// Path points on each side of the base's projection over which its direction is taken.
const TANGENT_HALF_SPAN: usize = 6;

/// Whether the last point of `path` is the introducer's end (the first being the tip).
///
/// In order: the one end that runs off the picture's edge (the robot enters the lumen
/// there); the end the free part leaves the base away from (the path's direction at the
/// base against the base heading); the end nearer the lumen's entry; the end nearer the
/// picture's edge. Never the end nearest the base: once the body behind the base is
/// longer than the free part, that end is the tip.
fn last_is_introducer(path: &[[f64; 2]], w: usize, h: usize, clues: &Introducer) -> bool {
    let (first, last) = (path[0], path[path.len() - 1]);
    let (bf, bl) = (border(first, w, h), border(last, w, h));
    if (bl <= AT_BORDER_PX) != (bf <= AT_BORDER_PX) {
        return bl <= AT_BORDER_PX;
    }
    if let Some((point, Some(dir))) = clues.base {
        let i = (0..path.len())
            .min_by(|&i, &j| d2(path[i], point).total_cmp(&d2(path[j], point)))
            .expect("the path is not empty");
        let (lo, hi) = (
            i.saturating_sub(TANGENT_HALF_SPAN),
            (i + TANGENT_HALF_SPAN).min(path.len() - 1),
        );
        let t = [path[hi][0] - path[lo][0], path[hi][1] - path[lo][1]];
        let along = (t[0] * dir[0] + t[1] * dir[1]) / t[0].hypot(t[1]).max(1e-12);
        if d2(path[i], point) <= BASE_NEAR_PX * BASE_NEAR_PX && along.abs() > 0.5 {
            // The path runs first → last; the free part leaves the base along `dir`, so
            // the path along `dir` runs toward the tip: the last point is the tip.
            return along < 0.0;
        }
    }
    match clues.entry {
        Some(q) => d2(last, q) <= d2(first, q),
        None => bl <= bf,
    }
}

/// Segments the robot and traces it. `lumen` (pixel index → inside?) limits the search
/// and is asked only about pixels dark enough to matter; `introducer` tells which end of
/// the body is the introducer's (see [`last_is_introducer`]).
pub(crate) fn trace(
    contrast: &FloatImage,
    lumen: Option<&dyn Fn(usize) -> bool>,
    min_contrast: f64,
    threshold_fraction: f64,
    introducer: &Introducer,
) -> Result<BodyPixels, MeasureError> {
    let (w, h) = (contrast.width() as usize, contrast.height() as usize);
    let raw = contrast.as_raw();
    let inside = |i: usize| lumen.is_none_or(|m| m(i));
    let mut peak = 0.0f32;
    for (i, &v) in raw.iter().enumerate() {
        if v > peak && inside(i) {
            peak = v;
        }
    }
    let peak = f64::from(peak);
    if peak < min_contrast {
        return Err(MeasureError::NoRobot {
            peak_contrast: peak,
            min_contrast,
        });
    }
    let threshold = (threshold_fraction * peak).max(0.5 * min_contrast);
    let binary = GrayImage::from_fn(w as u32, h as u32, |c, r| {
        let i = r as usize * w + c as usize;
        Luma([if inside(i) && f64::from(raw[i]) > threshold {
            255
        } else {
            0
        }])
    });
    let labels = connected_components(&binary, Connectivity::Eight, Luma([0u8]));
    let mut counts: Vec<usize> = Vec::new();
    for l in labels.as_raw() {
        let l = *l as usize;
        if l > 0 {
            if counts.len() <= l {
                counts.resize(l + 1, 0);
            }
            counts[l] += 1;
        }
    }
    let (best, area_px) = counts
        .iter()
        .enumerate()
        .max_by_key(|(_, n)| **n)
        .map(|(l, n)| (l as u32, *n))
        .filter(|(_, n)| *n > 0)
        .ok_or(MeasureError::NoRobot {
            peak_contrast: peak,
            min_contrast,
        })?;
    let on: Vec<bool> = labels.as_raw().iter().map(|l| *l == best).collect();
    let seed = on.iter().position(|b| *b).expect("component is not empty");
    let a = farthest(&geodesic(&on, w, h, seed).0);
    let (dist, parent) = geodesic(&on, w, h, a);
    let b = farthest(&dist);
    let mut idx = vec![b];
    while *idx.last().unwrap() != a {
        idx.push(parent[*idx.last().unwrap()]);
    }
    let mut path: Vec<[f64; 2]> = idx
        .iter()
        .map(|i| [(i % w) as f64, (i / w) as f64])
        .collect();
    // `path` runs b → a; the introducer's end goes first.
    if last_is_introducer(&path, w, h, introducer) {
        path.reverse();
    }
    Ok(BodyPixels {
        path,
        area_px,
        threshold,
    })
}

fn d2(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
}

fn border(p: [f64; 2], w: usize, h: usize) -> f64 {
    p[0].min(p[1])
        .min(w as f64 - 1.0 - p[0])
        .min(h as f64 - 1.0 - p[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_l_shaped_bar_is_traced_end_to_end_from_the_border_end() {
        let k = FloatImage::from_fn(60, 40, |c, r| {
            let on = ((10..14).contains(&r) && c < 40)
                || ((36..40).contains(&c) && (10..35).contains(&r));
            Luma([if on { 0.8 } else { 0.0 }])
        });
        let body = trace(&k, None, 0.1, 0.4, &Introducer::default()).unwrap();
        let (first, last) = (body.path[0], *body.path.last().unwrap());
        assert_eq!(first[0], 0.0);
        assert!(
            last[1] >= 33.0 && (36.0..40.0).contains(&last[0]),
            "{last:?}"
        );
        assert_eq!(body.area_px, 40 * 4 + 4 * 21);
    }

    #[test]
    fn a_frame_without_a_dark_body_is_no_robot() {
        let k = FloatImage::from_fn(30, 30, |_, _| Luma([0.01]));
        assert!(matches!(
            trace(&k, None, 0.1, 0.4, &Introducer::default()),
            Err(MeasureError::NoRobot { .. })
        ));
    }
}
