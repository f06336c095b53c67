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
    /// Builds the field for `walls`; pixels where `exact_band` holds get the exact
    /// nearest segment (the lumen and a few pixels around it).
    pub fn new(walls: &WallSegments, exact_band: &Grid<u8>) -> NearestWall {
        let (w, h) = (walls.width, walls.height);
        let has = |c: usize| walls.cell_start[c] < walls.cell_start[c + 1];
        // Column pass: nearest seed row per column, as squared distance.
        let mut near_row = vec![u32::MAX; w * h];
        for y in 0..h {
            for x in 0..w {
                let c = y * w + x;
                near_row[c] = if has(c) {
                    y as u32
                } else if y > 0 {
                    near_row[c - w]
                } else {
                    u32::MAX
                };
            }
        }
        for y in (0..h.saturating_sub(1)).rev() {
            for x in 0..w {
                let c = y * w + x;
                let below = near_row[c + w];
                if below != u32::MAX {
                    let cur = near_row[c];
                    if cur == u32::MAX
                        || (below as i64 - y as i64).abs() < (cur as i64 - y as i64).abs()
                    {
                        near_row[c] = below;
                    }
                }
            }
        }
        // Row pass: lower envelope of parabolas gives the nearest seed column.
        let mut nearest = vec![NONE; w * h];
        let (mut f, mut d, mut arg) = (vec![0.0; w], vec![0.0; w], vec![0usize; w]);
        let (mut v, mut z) = (vec![0usize; w], vec![0.0; w + 1]);
        for y in 0..h {
            for x in 0..w {
                let r = near_row[y * w + x];
                f[x] = if r == u32::MAX {
                    f64::INFINITY
                } else {
                    (r as f64 - y as f64).powi(2)
                };
            }
            fh_1d(&f, &mut d, &mut arg, &mut v, &mut z);
            for x in 0..w {
                if d[x].is_finite() {
                    let sx = arg[x];
                    let sy = near_row[y * w + sx] as usize;
                    let cell = sy * w + sx;
                    let p = [x as f64, y as f64];
                    // Best segment of the seed cell's 3x3 neighbourhood in the band, its
                    // first segment elsewhere.
                    nearest[y * w + x] = if exact_band.data[y * w + x] != 0 {
                        best_around(walls, p, sx, sy)
                    } else {
                        walls.cell_start[cell]
                    };
                }
            }
        }
        let mut field = NearestWall {
            width: w,
            height: h,
            nearest,
        };
        field.propagate(walls, exact_band);
        field
    }

    /// Two raster sweeps that offer each band pixel its neighbours' segments (and their
    /// wall neighbours), fixing pixels the seed grid assigned to the wrong side of a ridge.
    fn propagate(&mut self, walls: &WallSegments, band: &Grid<u8>) {
        let (w, h) = (self.width, self.height);
        let fwd: [(isize, isize); 4] = [(-1, 0), (-1, -1), (0, -1), (1, -1)];
        for pass in 0..2 {
            let ys: Vec<usize> = if pass == 0 {
                (0..h).collect()
            } else {
                (0..h).rev().collect()
            };
            for &y in &ys {
                let xs: Vec<usize> = if pass == 0 {
                    (0..w).collect()
                } else {
                    (0..w).rev().collect()
                };
                for &x in &xs {
                    let i = y * w + x;
                    if band.data[i] == 0 {
                        continue;
                    }
                    let p = [x as f64, y as f64];
                    let mut best = self.nearest[i];
                    let mut bd = if best == NONE {
                        f64::INFINITY
                    } else {
                        seg_dist2(p, &walls.segs[best as usize])
                    };
                    for &(dx, dy) in &fwd {
                        let (dx, dy) = if pass == 0 { (dx, dy) } else { (-dx, -dy) };
                        let (nx, ny) = (x as isize + dx, y as isize + dy);
                        if nx < 0 || ny < 0 || nx >= w as isize || ny >= h as isize {
                            continue;
                        }
                        let s = self.nearest[ny as usize * w + nx as usize];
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

    /// Unsigned distance (pixels) from `p` (working pixel coordinates) to the walls.
    #[inline]
    pub fn distance_px(&self, walls: &WallSegments, p: [f64; 2]) -> f64 {
        let x0 = (p[0].floor().max(0.0) as usize).min(self.width - 2);
        let y0 = (p[1].floor().max(0.0) as usize).min(self.height - 2);
        let mut bd = f64::INFINITY;
        for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            let s = self.nearest[(y0 + dy) * self.width + x0 + dx];
            for c in with_links(walls, s) {
                bd = bd.min(seg_dist2(p, &walls.segs[c as usize]));
            }
        }
        bd.sqrt()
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

fn best_around(walls: &WallSegments, p: [f64; 2], sx: usize, sy: usize) -> u32 {
    let (w, h) = (walls.width, walls.height);
    let mut best = NONE;
    let mut bd = f64::INFINITY;
    for cy in sy.saturating_sub(1)..(sy + 2).min(h) {
        for cx in sx.saturating_sub(1)..(sx + 2).min(w) {
            let c = cy * w + cx;
            for s in walls.cell_start[c]..walls.cell_start[c + 1] {
                let dd = seg_dist2(p, &walls.segs[s as usize]);
                if dd < bd {
                    bd = dd;
                    best = s;
                }
            }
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
