//! Helpers on the lumen mask of the working raster (1 = lumen): clearing, growing, and
//! the distance from a point to a pixel of it.

use super::raster::Grid;
use super::segment;

/// Squared distance, pixels², from `p` to the pixel at row-major index `i` of a raster
/// `w` pixels wide.
pub(super) fn d2(p: [f64; 2], i: usize, w: usize) -> f64 {
    let (x, y) = ((i % w) as f64, (i / w) as f64);
    (x - p[0]).powi(2) + (y - p[1]).powi(2)
}

/// Sets every pixel outside `xs.0..xs.1` × `ys.0..ys.1` to 0, a row slice at a time.
pub(super) fn clear_outside(g: &mut Grid<u8>, xs: (usize, usize), ys: (usize, usize)) {
    let w = g.width;
    for (y, row) in g.data.chunks_exact_mut(w).enumerate() {
        if y < ys.0 || y >= ys.1 {
            row.fill(0);
        } else {
            row[..xs.0.min(w)].fill(0);
            row[xs.1.min(w)..].fill(0);
        }
    }
}

/// The mask grown by `r` pixels (square): each lumen run, widened by `r`, is written
/// into the `2r + 1` rows around it (the same as growing every pixel, but run by run).
pub(super) fn dilate(mask: &Grid<u8>, r: usize) -> Grid<u8> {
    let (w, h) = (mask.width, mask.height);
    let mut out = Grid::new(w, h, 0u8);
    for (y, row) in mask.data.chunks_exact(w).enumerate() {
        for (x0, x1) in segment::row_runs(row, 1) {
            let (a, b) = (x0.saturating_sub(r), (x1 + r).min(w));
            for yy in y.saturating_sub(r)..(y + r + 1).min(h) {
                out.data[yy * w + a..yy * w + b].fill(1);
            }
        }
    }
    out
}
