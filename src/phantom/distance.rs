//! Fast distance to the walls: every pixel stores its nearest wall segment (found with a
//! Felzenszwalb-Huttenlocher feature transform over the cells that hold wall segments,
//! then polished exactly near the lumen), and a query takes the exact distance to the
//! segments stored at the four surrounding pixels and their neighbours along the wall.
//! Where those include the true nearest segment (everywhere but at sharp wall corners)
//! the answer is the exact polyline distance, ridges included.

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

/// 1-D squared distance transform of `f` (Felzenszwalb & Huttenlocher 2012), also
/// returning for each position the index of the minimising site. `f[i] = INF` marks
/// no site.
fn fh_1d(f: &[f64], d: &mut [f64], arg: &mut [usize], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    let mut k = 0usize;
    let mut first = None;
    for (q, &fq) in f.iter().enumerate() {
        if fq.is_finite() {
            first = Some(q);
            break;
        }
    }
    let Some(q0) = first else {
        d.fill(f64::INFINITY);
        return;
    };
    v[0] = q0;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    for q in q0 + 1..n {
        if !f[q].is_finite() {
            continue;
        }
        loop {
            let p = v[k];
            let s =
                ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q as f64 - p as f64));
            if s <= z[k] && k > 0 {
                k -= 1;
                continue;
            }
            if s <= z[k] {
                // k == 0 and the new site dominates from -inf.
                v[0] = q;
                z[1] = f64::INFINITY;
                break;
            }
            k += 1;
            v[k] = q;
            z[k] = s;
            z[k + 1] = f64::INFINITY;
            break;
        }
    }
    k = 0;
    for q in 0..n {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        d[q] = (q as f64 - p as f64).powi(2) + f[p];
        arg[q] = p;
    }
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
        let has = |c: usize| walls.cell_start[c] < walls.cell_start[c + 1];
        // Column pass: nearest seed row in each column (down, then up).
        let mut near_row = vec![u32::MAX; w * h];
        for y in 0..h {
            let (above, here) = near_row.split_at_mut(y * w);
            let here = &mut here[..w];
            for x in 0..w {
                here[x] = if has(y * w + x) {
                    y as u32
                } else if y > 0 {
                    above[(y - 1) * w + x]
                } else {
                    u32::MAX
                };
            }
        }
        for y in (0..h.saturating_sub(1)).rev() {
            let (here, below) = near_row.split_at_mut((y + 1) * w);
            let here = &mut here[y * w..];
            for x in 0..w {
                let b = below[x];
                let c = here[x];
                if b != u32::MAX
                    && (c == u32::MAX || (b as i64 - y as i64).abs() < (y as i64 - c as i64).abs())
                {
                    here[x] = b;
                }
            }
        }
        // Row pass (Felzenszwalb-Huttenlocher): nearest seed column, for band pixels.
        let mut nearest = vec![NONE; w * h];
        let (mut f, mut d, mut arg) = (vec![0.0; w], vec![0.0; w], vec![0usize; w]);
        let (mut v, mut z) = (vec![0usize; w], vec![0.0; w + 1]);
        for y in 0..h {
            if runs[y].is_empty() {
                continue;
            }
            for x in 0..w {
                let r = near_row[y * w + x];
                f[x] = if r == u32::MAX {
                    f64::INFINITY
                } else {
                    (r as f64 - y as f64).powi(2)
                };
            }
            fh_1d(&f, &mut d, &mut arg, &mut v, &mut z);
            for &(x0, x1) in &runs[y] {
                for x in x0..x1 {
                    if d[x].is_finite() {
                        let sx = arg[x];
                        let cell = near_row[y * w + sx] as usize * w + sx;
                        let first = walls.cell_start[cell];
                        let cands =
                            with_links(walls, first).chain(first..walls.cell_start[cell + 1]);
                        nearest[y * w + x] = best_of(walls, [x as f64, y as f64], cands);
                    }
                }
            }
        }
        let mut field = NearestWall {
            width: w,
            height: h,
            nearest,
        };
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

    #[test]
    fn fh_matches_brute_force_1d() {
        let f = [
            f64::INFINITY,
            4.0,
            f64::INFINITY,
            f64::INFINITY,
            0.0,
            9.0,
            f64::INFINITY,
            1.0,
        ];
        let n = f.len();
        let (mut d, mut arg, mut v, mut z) =
            (vec![0.0; n], vec![0; n], vec![0; n], vec![0.0; n + 1]);
        fh_1d(&f, &mut d, &mut arg, &mut v, &mut z);
        for q in 0..n {
            let brute = (0..n)
                .map(|p| (q as f64 - p as f64).powi(2) + f[p])
                .fold(f64::INFINITY, f64::min);
            assert_eq!(d[q], brute, "at {q}");
        }
    }
}
