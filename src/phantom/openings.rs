//! The openings of the lumen on the image border: where the vessel runs out of the
//! image, so where the default entry and target lie and the walls do not.

use super::raster::{Frame, Grid};
use super::segment;

/// Longest run of lumen (f > 0.5) along any side of the image, pixels.
pub(super) fn widest_border_run(f: &segment::Field) -> usize {
    let (w, h) = (f.width, f.height);
    let sides: [Vec<f32>; 4] = [
        (0..w).map(|x| f.at(x, 0)).collect(),
        (0..w).map(|x| f.at(x, h - 1)).collect(),
        (0..h).map(|y| f.at(0, y)).collect(),
        (0..h).map(|y| f.at(w - 1, y)).collect(),
    ];
    let mut best = 0;
    for s in &sides {
        let mut run = 0;
        for &v in s {
            run = if v > 0.5 { run + 1 } else { 0 };
            best = best.max(run);
        }
    }
    best
}

/// Midpoints of the runs of lumen along the image border, on the image's outer edge
/// (working pixel coordinates). Runs that turn a corner count once.
pub(super) fn border_openings(mask: &Grid<u8>, frame: &Frame) -> Vec<[f64; 2]> {
    let (w, h, p) = (frame.width, frame.height, frame.pad);
    // Perimeter clockwise from the top-left corner, with the outward edge point of each pixel.
    let mut ring: Vec<([usize; 2], [f64; 2])> = Vec::with_capacity(2 * (w + h));
    let e = 0.5;
    for x in 0..w {
        ring.push(([x, 0], [x as f64, -e]));
    }
    for y in 1..h {
        ring.push(([w - 1, y], [w as f64 - 1.0 + e, y as f64]));
    }
    for x in (0..w - 1).rev() {
        ring.push(([x, h - 1], [x as f64, h as f64 - 1.0 + e]));
    }
    for y in (1..h - 1).rev() {
        ring.push(([0, y], [-e, y as f64]));
    }
    let on: Vec<bool> = ring
        .iter()
        .map(|(q, _)| mask.at(q[0] + p, q[1] + p) != 0)
        .collect();
    let n = ring.len();
    let Some(start) = (0..n).find(|&i| !on[i]) else {
        return Vec::new(); // the lumen fills the border: no distinct openings
    };
    let mut out = Vec::new();
    let mut i = 0;
    while i < n {
        let k = (start + i) % n;
        if on[k] {
            let mut run = Vec::new();
            while i < n && on[(start + i) % n] {
                run.push((start + i) % n);
                i += 1;
            }
            let mid = ring[run[run.len() / 2]].1;
            // The midpoint between the run's two end points when it lies on one side.
            let (a, b) = (ring[run[0]].1, ring[*run.last().unwrap()].1);
            let pt = if a[0] == b[0] || a[1] == b[1] {
                [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0]
            } else {
                mid
            };
            out.push([pt[0] + p as f64, pt[1] + p as f64]);
        } else {
            i += 1;
        }
    }
    out
}

/// The pixels of the image's outermost ring, working pixel coordinates.
pub(super) fn image_border(frame: &Frame) -> impl Iterator<Item = (usize, usize)> {
    let (w, h, p) = (frame.width, frame.height, frame.pad);
    let rows = (p..p + w).flat_map(move |x| [(x, p), (x, p + h - 1)]);
    let cols = (p..p + h).flat_map(move |y| [(p, y), (p + w - 1, y)]);
    rows.chain(cols)
}
