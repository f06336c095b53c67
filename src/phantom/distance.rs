//! Fast distance to the walls: every pixel of the lumen (and a band around it) stores its
//! nearest wall segment, and a query takes the exact distance to the segments stored at
//! the four surrounding pixels and their neighbours along the wall. Where those include
//! the true nearest segment (everywhere but at sharp wall corners and within a few
//! pixels of the centre of a round feature, where it can be up to 0.1 px long) the
//! answer is the exact polyline distance, ridges included.
//!
//! The nearest segments come from a vector-propagation distance transform (Danielsson
//! 1980) with exact segment distances: seeds at the cells the wall crosses, raster
//! sweeps over the band only. A Felzenszwalb-Huttenlocher transform of the whole padded
//! raster gives the same seeds but costs about 30 ms on a 1200 x 1200 phantom, most of
//! the extraction budget, for pixels far from the lumen that the planner never asks
//! about; queries there fall back to the exact BVH query.

use super::raster::Grid;
use super::segment::row_runs;
use super::walls::WallSegments;

/// Nearest-wall field in working pixel coordinates.
pub(crate) struct NearestWall {
    width: usize,
    height: usize,
    nearest: Vec<u32>,
    /// The wall segments in the form the distance needs.
    geom: Vec<Seg>,
}

/// A wall segment as start point, direction and inverse squared length, so that its
/// distance costs no division (the field and the queries evaluate millions).
#[derive(Debug, Clone, Copy)]
struct Seg {
    a: [f64; 2],
    d: [f64; 2],
    inv_l2: f64,
}

impl Seg {
    fn new(s: &[f64; 4]) -> Seg {
        let d = [s[2] - s[0], s[3] - s[1]];
        let l2 = d[0] * d[0] + d[1] * d[1];
        Seg {
            a: [s[0], s[1]],
            d,
            inv_l2: if l2 > 0.0 { 1.0 / l2 } else { 0.0 },
        }
    }

    /// Squared distance from `p` (as [`seg_dist2`], to rounding).
    #[inline]
    fn dist2(&self, p: [f64; 2]) -> f64 {
        let q = self.closest(p);
        let (ex, ey) = (p[0] - q[0], p[1] - q[1]);
        ex * ex + ey * ey
    }

    /// The segment's point nearest to `p`.
    #[inline]
    fn closest(&self, p: [f64; 2]) -> [f64; 2] {
        let (px, py) = (p[0] - self.a[0], p[1] - self.a[1]);
        let t = ((px * self.d[0] + py * self.d[1]) * self.inv_l2).clamp(0.0, 1.0);
        [self.a[0] + t * self.d[0], self.a[1] + t * self.d[1]]
    }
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
        let runs: Vec<Vec<(usize, usize)>> = band
            .data
            .chunks_exact(w)
            .map(|row| row_runs(row, 1).collect())
            .collect();
        // Seeds: band pixels at a corner of a cell that holds wall segments take the
        // nearest of those segments. Segments come in raster order of their cells, so
        // ties go to the first, as a scan over each pixel's four cells would give.
        let geom: Vec<Seg> = walls.segs.iter().map(Seg::new).collect();
        let mut nearest = vec![NONE; w * h];
        for (k, (seg, &c)) in geom.iter().zip(&walls.cell).enumerate() {
            let (cx, cy) = (c as usize % w, c as usize / w);
            for (x, y) in [(cx, cy), (cx + 1, cy), (cx, cy + 1), (cx + 1, cy + 1)] {
                if x >= w || y >= h || band.data[y * w + x] == 0 {
                    continue;
                }
                let i = y * w + x;
                let p = [x as f64, y as f64];
                if nearest[i] == NONE || seg.dist2(p) < geom[nearest[i] as usize].dist2(p) {
                    nearest[i] = k as u32;
                }
            }
        }
        let mut field = NearestWall {
            width: w,
            height: h,
            nearest,
            geom,
        };
        // One forward/backward round carries the seeds' segments across the lumen. Every
        // adopted segment is walked along the wall to its nearest, and queries walk again
        // from what they find, so a second round or a final descent pass changed nothing
        // measurable (fast - exact stays 0.1 µm on the serpentine) and are left out.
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
                            self.geom[best as usize].dist2(p)
                        };
                        let mut last = NONE;
                        for &(dx, dy) in &fwd {
                            let (nx, ny) = (x + sign * dx, y + sign * dy);
                            if nx < 0 || ny < 0 || nx >= w || ny >= h {
                                continue;
                            }
                            let s = self.nearest[(ny * w + nx) as usize];
                            // Neighbours mostly share a segment: offer each one once.
                            if s == best || s == NONE || s == last {
                                continue;
                            }
                            last = s;
                            // The neighbour's segment; if it wins, walk on along the wall.
                            let dd = self.geom[s as usize].dist2(p);
                            if dd < bd {
                                (best, bd) = walk_to_nearest(&self.geom, walls, p, s, dd);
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
        self.nearest_segment(walls, p).map(|(_, d2)| d2.sqrt())
    }

    /// The wall point nearest to `p` (working pixel coordinates), or `None` outside the
    /// band the field covers.
    #[inline]
    pub fn nearest_point_px(&self, walls: &WallSegments, p: [f64; 2]) -> Option<[f64; 2]> {
        self.nearest_segment(walls, p)
            .map(|(s, _)| self.geom[s as usize].closest(p))
    }

    /// The nearest wall segment to `p` and its squared distance (pixels²).
    #[inline]
    fn nearest_segment(&self, walls: &WallSegments, p: [f64; 2]) -> Option<(u32, f64)> {
        if !(p[0] >= 0.0 && p[1] >= 0.0) {
            return None;
        }
        let (x0, y0) = (p[0] as usize, p[1] as usize);
        if x0 + 1 >= self.width || y0 + 1 >= self.height {
            return None;
        }
        let mut bd = f64::INFINITY;
        let mut best = NONE;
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
                let dd = self.geom[c as usize].dist2(p);
                if dd < bd {
                    bd = dd;
                    best = c;
                }
            }
        }
        // Walk on along the wall while it gets nearer (inside tight curves the nearest
        // segment of `p` can be a few steps from its neighbours' ones).
        Some(walk_to_nearest(&self.geom, walls, p, best, bd))
    }
}

/// From segment `best` (squared distance `bd` to `p`), steps along the wall while the
/// next segment is nearer; returns the segment reached and its squared distance.
#[inline]
fn walk_to_nearest(
    geom: &[Seg],
    walls: &WallSegments,
    p: [f64; 2],
    mut best: u32,
    mut bd: f64,
) -> (u32, f64) {
    for _ in 0..64 {
        let mut moved = false;
        for c in walls.links[best as usize] {
            if c != NONE {
                let dd = geom[c as usize].dist2(p);
                if dd < bd {
                    bd = dd;
                    best = c;
                    moved = true;
                }
            }
        }
        if !moved {
            break;
        }
    }
    (best, bd)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phantom::walls::marching_squares;

    #[test]
    fn nearest_segment_field_matches_brute_force_in_the_band() {
        // Two discs whose walls make ridges in every direction.
        let (w, h) = (70usize, 50usize);
        let mut g = Grid::new(w, h, 0f32);
        for y in 0..h {
            for x in 0..w {
                let d1 = (x as f64 - 22.0).hypot(y as f64 - 24.3) - 14.2;
                let d2 = (x as f64 - 47.5).hypot(y as f64 - 26.0) - 11.7;
                g.data[y * w + x] = (0.5 - d1.min(d2) / 2.0).clamp(0.0, 1.0) as f32;
            }
        }
        let walls = marching_squares(&g);
        let band = Grid {
            width: w,
            height: h,
            data: vec![1u8; w * h],
        };
        let field = NearestWall::new(&walls, &band);
        let mut rng = crate::phantom::synthetic::SplitMix(4);
        let mut worst = 0.0f64;
        for _ in 0..5000 {
            let p = [2.0 + 65.0 * rng.uniform(), 2.0 + 45.0 * rng.uniform()];
            let brute = walls
                .segs
                .iter()
                .map(|s| seg_dist2(p, s))
                .fold(f64::INFINITY, f64::min)
                .sqrt();
            let fast = field.distance_px(&walls, p).unwrap();
            // Never shorter than the truth; longer by at most 0.1 px, and that only near a
            // disc's centre, where the whole wall is nearly equally near.
            assert!(
                fast >= brute - 1e-12 && fast - brute < 0.1,
                "at {p:?}: {fast} vs {brute}"
            );
            if (p[0] - 22.0).hypot(p[1] - 24.3) > 6.0 && (p[0] - 47.5).hypot(p[1] - 26.0) > 6.0 {
                worst = worst.max(fast - brute);
            }
        }
        // Beyond 6 px of the centres: to rounding, or a hair more where the chords of the
        // marching-squares wall make the distance along it not quite unimodal.
        assert!(worst < 1e-3, "away from the disc centres: {worst} px");
    }
}
