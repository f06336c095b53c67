//! Walls: the sub-pixel 0.5 level of the lumen-ness field by marching squares, chained
//! into polylines, and clipped to the image so that border openings are not walls.

use super::raster::Grid;

/// Wall segments from marching squares, in working pixel coordinates, stored in cell
/// raster order with a per-cell index (for the distance field), and linked into chains.
pub(crate) struct WallSegments {
    /// Segment end points `[ax, ay, bx, by]`.
    pub segs: Vec<[f64; 4]>,
    /// The cell of each segment (cells are indexed by their top-left sample, `width`
    /// per row); segments are in raster order of their cells.
    pub cell: Vec<u32>,
    /// Previous and next segment along the wall (`u32::MAX` at an open end).
    pub links: Vec<[u32; 2]>,
    pub width: usize,
    pub height: usize,
}

/// Marching squares on `g - 0.5`; saddles are resolved by the cell-centre average.
pub(crate) fn marching_squares(g: &Grid<f32>) -> WallSegments {
    let (w, h) = (g.width, g.height);
    let mut segs = Vec::new();
    let mut keys: Vec<[u64; 2]> = Vec::new();
    let mut cell = Vec::new();
    let d = &g.data;
    // Fast path: the cases of a whole row of cells are built from the inside flags of
    // its two sample rows in one vectorisable pass; only cells that the wall crosses
    // (case neither 0 nor 15, a few percent) are then visited one by one.
    let flags = |y: usize, out: &mut Vec<u8>| {
        out.clear();
        out.extend(d[y * w..(y + 1) * w].iter().map(|&a| (a > 0.5) as u8));
    };
    let (mut top, mut bottom, mut cases) = (Vec::new(), Vec::new(), vec![0u8; w]);
    flags(0, &mut top);
    for y in 0..h {
        if y + 1 >= h {
            continue;
        }
        flags(y + 1, &mut bottom);
        for (x, c) in cases[..w - 1].iter_mut().enumerate() {
            *c = top[x] | top[x + 1] << 1 | bottom[x + 1] << 2 | bottom[x] << 3;
        }
        cases[w - 1] = 0;
        let mut x = 0;
        while x < w {
            let next = cases[x..]
                .iter()
                .position(|&c| c != 0 && c != 15)
                .map_or(w, |k| x + k);
            if next == w {
                break;
            }
            x = next;
            let c = y * w + x;
            let case = cases[x];
            let v = [d[c], d[c + 1], d[c + w + 1], d[c + w]]; // tl, tr, br, bl
            // Edges: 0 top (tl-tr), 1 right (tr-br), 2 bottom (bl-br), 3 left (tl-bl).
            let cross = |e: usize| -> ([f64; 2], u64) {
                let (a, b, pa, pb, key) = match e {
                    0 => (v[0], v[1], [x, y], [x + 1, y], 2 * c as u64),
                    1 => (
                        v[1],
                        v[2],
                        [x + 1, y],
                        [x + 1, y + 1],
                        2 * (c + 1) as u64 + 1,
                    ),
                    2 => (v[3], v[2], [x, y + 1], [x + 1, y + 1], 2 * (c + w) as u64),
                    _ => (v[0], v[3], [x, y], [x, y + 1], 2 * c as u64 + 1),
                };
                let t = ((0.5 - a) / (b - a)) as f64;
                let p = [
                    pa[0] as f64 + t * (pb[0] - pa[0]) as f64,
                    pa[1] as f64 + t * (pb[1] - pa[1]) as f64,
                ];
                (p, key)
            };
            let pairs: &[(usize, usize)] = match case {
                1 | 14 => &[(3, 0)],
                2 | 13 => &[(0, 1)],
                3 | 12 => &[(3, 1)],
                4 | 11 => &[(1, 2)],
                6 | 9 => &[(0, 2)],
                7 | 8 => &[(3, 2)],
                5 | 10 => {
                    let centre = (v[0] + v[1] + v[2] + v[3]) / 4.0 > 0.5;
                    // case 5: tl & br inside. Centre inside joins them: cut off tr and bl.
                    if (case == 5) == centre {
                        &[(0, 1), (2, 3)]
                    } else {
                        &[(3, 0), (1, 2)]
                    }
                }
                _ => unreachable!(),
            };
            for &(e0, e1) in pairs {
                let (p, k0) = cross(e0);
                let (q, k1) = cross(e1);
                segs.push([p[0], p[1], q[0], q[1]]);
                keys.push([k0, k1]);
                cell.push(c as u32);
            }
            x += 1;
        }
        std::mem::swap(&mut top, &mut bottom);
    }
    // Link segments sharing an edge crossing.
    let mut by_key: std::collections::HashMap<u64, [u32; 2]> =
        std::collections::HashMap::with_capacity(segs.len() * 2);
    for (i, k) in keys.iter().enumerate() {
        for &key in k {
            let e = by_key.entry(key).or_insert([u32::MAX; 2]);
            if e[0] == u32::MAX {
                e[0] = i as u32
            } else {
                e[1] = i as u32
            }
        }
    }
    let links = keys
        .iter()
        .enumerate()
        .map(|(i, k)| {
            k.map(|key| {
                let e = by_key[&key];
                if e[0] == i as u32 { e[1] } else { e[0] }
            })
        })
        .collect();
    WallSegments {
        segs,
        cell,
        links,
        width: w,
        height: h,
    }
}

impl WallSegments {
    /// The segments chained into polylines (open or closed), as point lists.
    pub fn polylines(&self) -> Vec<Vec<[f64; 2]>> {
        let n = self.segs.len();
        let mut used = vec![false; n];
        let mut out = Vec::new();
        // Start open chains at their ends first, then the closed loops.
        let starts: Vec<usize> = (0..n)
            .filter(|&i| self.links[i].contains(&u32::MAX))
            .chain(0..n)
            .collect();
        for s in starts {
            if used[s] {
                continue;
            }
            // Orient the first segment so we walk away from its open end (if any).
            let seg = self.segs[s];
            let (mut a, mut b) = ([seg[0], seg[1]], [seg[2], seg[3]]);
            let mut next_link = 1;
            if self.links[s][1] == u32::MAX && self.links[s][0] != u32::MAX {
                std::mem::swap(&mut a, &mut b);
                next_link = 0;
            }
            let mut pts = vec![a, b];
            used[s] = true;
            let mut cur = s;
            loop {
                let nx = self.links[cur][next_link];
                if nx == u32::MAX || used[nx as usize] {
                    if nx != u32::MAX && nx as usize == s {
                        pts.push(pts[0]); // closed
                    }
                    break;
                }
                let nx = nx as usize;
                used[nx] = true;
                let sg = self.segs[nx];
                let last = *pts.last().unwrap();
                let (p, q) = ([sg[0], sg[1]], [sg[2], sg[3]]);
                // Continue from the end that meets the chain.
                let far = if sq(p, last) <= sq(q, last) { q } else { p };
                next_link = if self.links[nx][0] as usize == cur {
                    1
                } else {
                    0
                };
                pts.push(far);
                cur = nx;
            }
            out.push(pts);
        }
        out
    }
}

fn sq(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
}

/// Clips polylines to the rectangle `[x0, x1] × [y0, y1]`, splitting where they leave it.
pub(crate) fn clip_polylines(
    lines: &[Vec<[f64; 2]>],
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
) -> Vec<Vec<[f64; 2]>> {
    let inside = |p: [f64; 2]| p[0] >= x0 && p[0] <= x1 && p[1] >= y0 && p[1] <= y1;
    let mut out = Vec::new();
    for line in lines {
        let mut cur: Vec<[f64; 2]> = Vec::new();
        for w in line.windows(2) {
            let (a, b) = (w[0], w[1]);
            // Liang-Barsky parameters of the part of ab inside the box.
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let (mut t0, mut t1) = (0.0f64, 1.0f64);
            let mut ok = true;
            for (p, q) in [
                (-dx, a[0] - x0),
                (dx, x1 - a[0]),
                (-dy, a[1] - y0),
                (dy, y1 - a[1]),
            ] {
                if p == 0.0 {
                    if q < 0.0 {
                        ok = false;
                    }
                } else {
                    let r = q / p;
                    if p < 0.0 {
                        t0 = t0.max(r)
                    } else {
                        t1 = t1.min(r)
                    }
                }
            }
            if !ok || t0 > t1 {
                if cur.len() >= 2 {
                    out.push(std::mem::take(&mut cur));
                }
                cur.clear();
                continue;
            }
            let pa = [a[0] + t0 * dx, a[1] + t0 * dy];
            let pb = [a[0] + t1 * dx, a[1] + t1 * dy];
            if cur.is_empty() {
                cur.push(pa);
            }
            cur.push(pb);
            if t1 < 1.0 || !inside(b) {
                if cur.len() >= 2 {
                    out.push(std::mem::take(&mut cur));
                }
                cur.clear();
            }
        }
        if cur.len() >= 2 {
            out.push(cur);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_disc_gives_one_closed_wall_at_its_radius() {
        let (w, h, r) = (40usize, 40usize, 12.3);
        let mut g = Grid::new(w, h, 0f32);
        for y in 0..h {
            for x in 0..w {
                let d = ((x as f64 - 20.0).hypot(y as f64 - 19.5)) - r;
                g.set(x, y, (0.5 - d / 2.0).clamp(0.0, 1.0) as f32); // 2-pixel blurred edge
            }
        }
        let ws = marching_squares(&g);
        let lines = ws.polylines();
        assert_eq!(lines.len(), 1);
        let l = &lines[0];
        assert_eq!(l.first(), l.last());
        for p in l {
            let d = (p[0] - 20.0).hypot(p[1] - 19.5);
            assert!((d - r).abs() < 0.03, "{d}");
        }
    }

    #[test]
    fn clipping_splits_a_line_that_leaves_the_box() {
        let line = vec![
            [-5.0, 1.0],
            [5.0, 1.0],
            [5.0, 20.0],
            [5.0, 30.0],
            [-5.0, 30.0],
        ];
        let out = clip_polylines(&[line], 0.0, 10.0, 0.0, 25.0);
        assert_eq!(
            out,
            vec![vec![[0.0, 1.0], [5.0, 1.0], [5.0, 20.0], [5.0, 25.0]]]
        );
    }
}
