//! Fast distance to the walls: every pixel of the lumen (and a band around it) stores its
//! nearest wall segment, and a query takes the exact distance to the segments stored at
//! the four surrounding pixels and their neighbours along the wall. Where those include
//! the true nearest segment (everywhere but at sharp wall corners) the answer is the
//! exact polyline distance, ridges included.
//!
//! The nearest segments come from a vector-propagation distance transform (Danielsson
//! 1980) with exact segment distances: seeds at the cells the wall crosses, raster
//! sweeps over the band only. A Felzenszwalb-Huttenlocher transform of the whole padded
//! raster gives the same seeds but costs about 30 ms on a 1200 x 1200 phantom, most of
//! the extraction budget, for pixels far from the lumen that the planner never asks
//! about; queries there fall back to the exact BVH query.

use super::raster::Grid;
use super::walls::WallSegments;

/// Nearest-wall field in working pixel coordinates.
pub(crate) struct NearestWall {
    width: usize,
    height: usize,
    nearest: Vec<u32>,
}

const NONE: u32 = u32::MAX;

/// Squared distance from `p` to segment `s`.
#[inline]
pub(crate) fn seg_dist2(p: [f64; 2], s: &[f64; 4]) -> f64 {
    let (dx, dy) = (s[2] - s[0], s[3] - s[1]);
    let (px, py) = (p[0] - s[0], p[1] - s[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        ((px * dx + py * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (ex, ey) = (px - t * dx, py - t * dy);
    ex * ex + ey * ey
}

impl NearestWall {
    /// Builds the field for `walls` on the pixels where `band` holds (the lumen and a
    /// few pixels around it); other pixels have no entry and queries there fall back to
    /// the caller's exact query.
    pub fn new(walls: &WallSegments, band: &Grid<u8>) -> NearestWall {
        let (w, h) = (walls.width, walls.height);
        // Band pixels as runs per row.
        let runs: Vec<Vec<(usize, usize)>> = (0..h)
            .map(|y| {
                let row = &band.data[y * w..(y + 1) * w];
                let mut out = Vec::new();
                let mut x = 0;
                while x < w {
                    if row[x] != 0 {
                        let x0 = x;
                        while x < w && row[x] != 0 {
                            x += 1;
                        }
                        out.push((x0, x));
                    } else {
                        x += 1;
                    }
                }
                out
            })
            .collect();
        // Seeds: band pixels at a corner of a cell that holds wall segments.
        let mut nearest = vec![NONE; w * h];
        for (y, row) in runs.iter().enumerate() {
            for &(x0, x1) in row {
                for x in x0..x1 {
                    let cells = [
                        (x.wrapping_sub(1), y.wrapping_sub(1)),
                        (x, y.wrapping_sub(1)),
                        (x.wrapping_sub(1), y),
                        (x, y),
                    ];
                    let cands = cells
                        .into_iter()
                        .filter(|&(cx, cy)| cx < w && cy < h)
                        .flat_map(|(cx, cy)| {
                            walls.cell_start[cy * w + cx]..walls.cell_start[cy * w + cx + 1]
                        });
                    nearest[y * w + x] = best_of(walls, [x as f64, y as f64], cands);
                }
            }
        }
        let mut field = NearestWall {
            width: w,
            height: h,
            nearest,
        };
        // Two forward/backward rounds carry the seeds' segments across the lumen.
        field.propagate(walls, &runs);
        field.propagate(walls, &runs);
        field
    }

    /// Two raster sweeps over the band that offer each pixel its neighbours' segments
    /// (and their wall neighbours), fixing pixels the seed grid put on the wrong side of
    /// a ridge.
    fn propagate(&mut self, walls: &WallSegments, runs: &[Vec<(usize, usize)>]) {
        let (w, h) = (self.width as isize, self.height as isize);
        let fwd: [(isize, isize); 4] = [(-1, 0), (-1, -1), (0, -1), (1, -1)];
        for pass in 0..2 {
            let sign = if pass == 0 { 1 } else { -1 };
            for yi in 0..h {
                let y = if pass == 0 { yi } else { h - 1 - yi };
                let row = &runs[y as usize];
                for k in 0..row.len() {
                    let (x0, x1) = if pass == 0 {
                        row[k]
                    } else {
                        row[row.len() - 1 - k]
                    };
                    for xi in x0..x1 {
                        let x = if pass == 0 { xi } else { x0 + x1 - 1 - xi } as isize;
                        let i = (y * w + x) as usize;
                        let p = [x as f64, y as f64];
                        let mut best = self.nearest[i];
                        let mut bd = if best == NONE {
                            f64::INFINITY
                        } else {
                            seg_dist2(p, &walls.segs[best as usize])
                        };
                        for &(dx, dy) in &fwd {
                            let (nx, ny) = (x + sign * dx, y + sign * dy);
                            if nx < 0 || ny < 0 || nx >= w || ny >= h {
                                continue;
                            }
                            let s = self.nearest[(ny * w + nx) as usize];
                            if s == best || s == NONE {
                                continue;
                            }
                            for c in with_links(walls, s) {
                                let dd = seg_dist2(p, &walls.segs[c as usize]);
                                if dd < bd {
                                    bd = dd;
                                    best = c;
                                }
                            }
                        }
                        self.nearest[i] = best;
                    }
                }
            }
        }
    }

    /// Unsigned distance (pixels) from `p` (working pixel coordinates) to the walls, or
    /// `None` outside the band the field covers.
    #[inline]
    pub fn distance_px(&self, walls: &WallSegments, p: [f64; 2]) -> Option<f64> {
        if !(p[0] >= 0.0 && p[1] >= 0.0) {
            return None;
        }
        let (x0, y0) = (p[0] as usize, p[1] as usize);
        if x0 + 1 >= self.width || y0 + 1 >= self.height {
            return None;
        }
        let mut bd = f64::INFINITY;
        let i = y0 * self.width + x0;
        let mut last = NONE;
        for j in [i, i + 1, i + self.width, i + self.width + 1] {
            let s = self.nearest[j];
            if s == NONE {
                return None;
            }
            if s == last {
                continue;
            }
            last = s;
            for c in with_links(walls, s) {
                bd = bd.min(seg_dist2(p, &walls.segs[c as usize]));
            }
        }
        Some(bd.sqrt())
    }
}

/// A segment and its neighbours along the wall.
#[inline]
fn with_links(walls: &WallSegments, s: u32) -> impl Iterator<Item = u32> + '_ {
    let l = if s == NONE {
        [NONE; 2]
    } else {
        walls.links[s as usize]
    };
    [s, l[0], l[1]].into_iter().filter(|&c| c != NONE)
}

fn best_of(walls: &WallSegments, p: [f64; 2], candidates: impl Iterator<Item = u32>) -> u32 {
    let mut best = NONE;
    let mut bd = f64::INFINITY;
    for s in candidates {
        let dd = seg_dist2(p, &walls.segs[s as usize]);
        if dd < bd {
            bd = dd;
            best = s;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
}
