//! Skeleton of the lumen: Guo-Hall thinning with lookup tables over a border list, spur
//! pruning by significance relative to the local radius, and the path between two
//! skeleton pixels.
//!
//! Written here rather than taken from the `skeletonize` crate: that crate scans the
//! whole image on every iteration through `GenericImage` calls (O(iterations × W × H)),
//! never thins pixels on the image edge, and pulls in a second major version of `image`.
//! Thinning only the current border with a 256-entry table is linear in the lumen area.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};

use super::raster::Grid;
use super::segment::{NEIGHBOURS8, row_runs};

/// Bit `k` of the neighbour code is neighbour `k` in [`NEIGHBOURS8`] order, in image
/// rows-down coordinates: E, SE, S, SW, W, NW, N, NE.
#[inline]
fn code(m: &[u8], w: usize, i: usize) -> u8 {
    let n = |o: isize| (m[(i as isize + o) as usize] != 0) as u8;
    let w = w as isize;
    n(1) | n(w + 1) << 1
        | n(w) << 2
        | n(w - 1) << 3
        | n(-1) << 4
        | n(-w - 1) << 5
        | n(-w) << 6
        | n(-w + 1) << 7
}

/// Guo-Hall deletion tables for the two sub-iterations (Guo & Hall 1989, algorithm A1).
fn guo_hall_tables() -> [[bool; 256]; 2] {
    let mut t = [[false; 256]; 2];
    for c in 0..256usize {
        let b = |k: usize| (c >> k) & 1 == 1;
        // Guo-Hall names: p2 = N, p3 = NE, p4 = E, p5 = SE, p6 = S, p7 = SW, p8 = W, p9 = NW.
        let (p2, p3, p4, p5, p6, p7, p8, p9) = (b(6), b(7), b(0), b(1), b(2), b(3), b(4), b(5));
        let cc = (!p2 && (p3 || p4)) as u8
            + (!p4 && (p5 || p6)) as u8
            + (!p6 && (p7 || p8)) as u8
            + (!p8 && (p9 || p2)) as u8;
        let n1 = (p9 || p2) as u8 + (p3 || p4) as u8 + (p5 || p6) as u8 + (p7 || p8) as u8;
        let n2 = (p2 || p3) as u8 + (p4 || p5) as u8 + (p6 || p7) as u8 + (p8 || p9) as u8;
        let n = n1.min(n2);
        for (it, table) in t.iter_mut().enumerate() {
            let m = if it == 0 {
                (p6 || p7 || !p9) && p8
            } else {
                (p2 || p3 || !p5) && p4
            };
            table[c] = cc == 1 && (2..=3).contains(&n) && !m;
        }
    }
    t
}

/// Thins a binary mask (nonzero = foreground) to an 8-connected one-pixel skeleton. The
/// outermost ring of the raster is treated as background.
///
/// ```ignore
/// let skel = thin(&mask);
/// ```
pub(crate) fn thin(mask: &Grid<u8>) -> Grid<u8> {
    let (w, h) = (mask.width, mask.height);
    let mut m = mask
        .data
        .iter()
        .map(|&v| (v != 0) as u8)
        .collect::<Vec<u8>>();
    for x in 0..w {
        m[x] = 0;
        m[(h - 1) * w + x] = 0;
    }
    for y in 0..h {
        m[y * w] = 0;
        m[y * w + w - 1] = 0;
    }
    let tables = guo_hall_tables();
    // A foreground pixel on the border list is marked QUEUED (value 1 | QUEUED) in `m`
    // itself rather than in a second raster; neighbour codes only ask `!= 0`.
    const QUEUED: u8 = 2;
    let mut border: Vec<usize> = Vec::new();
    for y in 1..h.saturating_sub(1) {
        for (x0, x1) in row_runs(&m[y * w..(y + 1) * w], 1) {
            for i in y * w + x0..y * w + x1 {
                if code(&m, w, i) != 0xFF {
                    border.push(i);
                }
            }
        }
    }
    border.iter().for_each(|&i| m[i] |= QUEUED);
    let offs: Vec<isize> = NEIGHBOURS8
        .iter()
        .map(|&(dx, dy)| dy * w as isize + dx)
        .collect();
    let mut delete = Vec::new();
    loop {
        let mut changed = false;
        for table in &tables {
            delete.clear();
            delete.extend(
                border
                    .iter()
                    .copied()
                    .filter(|&i| m[i] != 0 && table[code(&m, w, i) as usize]),
            );
            if delete.is_empty() {
                continue;
            }
            changed = true;
            for &i in &delete {
                m[i] = 0;
            }
            border.retain(|&i| m[i] != 0);
            for &i in &delete {
                for &o in &offs {
                    let j = (i as isize + o) as usize;
                    if m[j] == 1 {
                        m[j] |= QUEUED;
                        border.push(j);
                    }
                }
            }
        }
        if !changed {
            break;
        }
    }
    // Every pixel still marked is on the border list: clear the marks.
    border.iter().for_each(|&i| m[i] &= 1);
    // Drop staircase corners: a pixel whose only two neighbours are 4-adjacent to each
    // other carries no connectivity and would make false junctions.
    for i in border {
        if m[i] == 0 {
            continue;
        }
        let c = code(&m, w, i);
        if c.count_ones() == 2
            && [0b0100_0001u8, 0b0000_0101, 0b0001_0100, 0b0101_0000].contains(&c)
        {
            m[i] = 0;
        }
    }
    Grid {
        width: w,
        height: h,
        data: m,
    }
}

/// Indices of the nonzero bytes of `data`, in order. Skips eight zero bytes at a time:
/// a skeleton is a few thousand pixels of a raster of millions.
pub(crate) fn nonzero_indices(data: &[u8]) -> Vec<usize> {
    let mut out = Vec::new();
    let mut words = data.chunks_exact(8);
    for (k, word) in (&mut words).enumerate() {
        if u64::from_ne_bytes(word.try_into().unwrap()) != 0 {
            out.extend((0..8).filter(|&j| word[j] != 0).map(|j| 8 * k + j));
        }
    }
    let base = data.len() - words.remainder().len();
    out.extend(
        (0..words.remainder().len())
            .filter(|&j| words.remainder()[j] != 0)
            .map(|j| base + j),
    );
    out
}

/// Neighbours of a skeleton pixel.
fn neighbours(s: &Grid<u8>, i: usize) -> impl Iterator<Item = usize> + '_ {
    let w = s.width as isize;
    NEIGHBOURS8.iter().filter_map(move |&(dx, dy)| {
        let j = i as isize + dy * w + dx;
        (j >= 0 && (j as usize) < s.data.len() && s.data[j as usize] != 0).then_some(j as usize)
    })
}

fn step_len(w: usize, a: usize, b: usize) -> f64 {
    if a % w != b % w && a / w != b / w {
        std::f64::consts::SQRT_2
    } else {
        1.0
    }
}

/// Removes spurs: branches from a free end to a junction whose length plus the radius
/// at their end is at most `factor` times the radius at the junction (a wall bump makes
/// a branch that reaches from the ridge to the wall: length + end radius ≈ junction
/// radius). Ends for which `protected` holds (border openings) are kept. Returns the
/// number of pixels removed.
pub(crate) fn prune_spurs(
    skel: &mut Grid<u8>,
    radius: impl Fn(usize) -> f64,
    protected: impl Fn(usize) -> bool,
    factor: f64,
) -> usize {
    let w = skel.width;
    let mut removed = 0;
    let mut on = nonzero_indices(&skel.data);
    for _round in 0..20 {
        on.retain(|&i| skel.data[i] != 0);
        let ends: Vec<usize> = on
            .iter()
            .copied()
            .filter(|&i| neighbours(skel, i).count() == 1 && !protected(i))
            .collect();
        let mut cut = Vec::new();
        for e in ends {
            if skel.data[e] == 0 {
                continue;
            }
            let mut path = vec![e];
            let mut len = 0.0;
            let junction = loop {
                let cur = *path.last().unwrap();
                let tail = &path[path.len().saturating_sub(4)..];
                let next: Vec<usize> = neighbours(skel, cur)
                    .filter(|j| !tail.contains(j))
                    .collect();
                match next.len() {
                    0 => break None, // an isolated branch: both ends free
                    1 => {
                        // A neighbour that touches the pixel before `cur` too belongs to a junction.
                        len += step_len(w, cur, next[0]);
                        path.push(next[0]);
                        if neighbours(skel, next[0]).count() > 2 {
                            break Some(path.pop().unwrap());
                        }
                    }
                    _ => break Some(path.pop().unwrap()),
                }
                if len > 1e4 {
                    break None;
                }
            };
            if let Some(j) = junction {
                if len + radius(e) <= factor * radius(j) {
                    cut.extend(path);
                }
            } else if path.len() < 3 {
                cut.extend(path);
            }
        }
        if cut.is_empty() {
            break;
        }
        for i in cut {
            if skel.data[i] != 0 {
                skel.data[i] = 0;
                removed += 1;
            }
        }
    }
    removed
}

/// Shortest 8-connected path along the skeleton from `from` to every pixel reachable:
/// distances (pixels) and predecessors.
pub(crate) struct Geodesic {
    pub dist: HashMap<usize, f64>,
    prev: HashMap<usize, usize>,
}

impl Geodesic {
    pub fn from(skel: &Grid<u8>, from: usize) -> Geodesic {
        let mut dist = HashMap::new();
        let mut prev = HashMap::new();
        let mut heap = BinaryHeap::new();
        dist.insert(from, 0.0);
        heap.push(Reverse((0u64, from)));
        while let Some(Reverse((d_bits, i))) = heap.pop() {
            let d = f64::from_bits(d_bits);
            if d > dist[&i] {
                continue;
            }
            for j in neighbours(skel, i) {
                let nd = d + step_len(skel.width, i, j);
                if dist.get(&j).is_none_or(|&old| nd < old) {
                    dist.insert(j, nd);
                    prev.insert(j, i);
                    // Non-negative f64 order equals the order of their bits.
                    heap.push(Reverse((nd.to_bits(), j)));
                }
            }
        }
        Geodesic { dist, prev }
    }

    /// The pixels from the source to `to`, or `None` when unreachable.
    pub fn path_to(&self, to: usize) -> Option<Vec<usize>> {
        self.dist.get(&to)?;
        let mut p = vec![to];
        while let Some(&q) = self.prev.get(p.last().unwrap()) {
            p.push(q);
        }
        p.reverse();
        Some(p)
    }
}

/// Continues a path beyond its last pixel along the skeleton for up to `steps` pixels,
/// away from the path (used to run the path out through a border opening).
pub(crate) fn extend_path(skel: &Grid<u8>, path: &mut Vec<usize>, steps: usize) {
    let mut seen: std::collections::HashSet<usize> = path.iter().copied().collect();
    for _ in 0..steps {
        let cur = *path.last().unwrap();
        let Some(next) = neighbours(skel, cur).find(|j| !seen.contains(j)) else {
            break;
        };
        // Do not step sideways into pixels adjacent to the previous one (a junction).
        seen.extend(neighbours(skel, cur));
        path.push(next);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect_mask(w: usize, h: usize, x0: usize, x1: usize, y0: usize, y1: usize) -> Grid<u8> {
        let mut m = Grid::new(w, h, 0u8);
        for y in y0..y1 {
            for x in x0..x1 {
                m.set(x, y, 1);
            }
        }
        m
    }

    /// Slow reference: Guo-Hall by full scans with conditions written out.
    fn thin_reference(mask: &Grid<u8>) -> Grid<u8> {
        let t = guo_hall_tables();
        let mut m = mask.clone();
        let (w, h) = (m.width, m.height);
        loop {
            let mut changed = false;
            for table in &t {
                let del: Vec<usize> = (0..w * h)
                    .filter(|&i| {
                        let (x, y) = (i % w, i / w);
                        x > 0
                            && y > 0
                            && x < w - 1
                            && y < h - 1
                            && m.data[i] != 0
                            && table[code(&m.data, w, i) as usize]
                    })
                    .collect();
                changed |= !del.is_empty();
                del.iter().for_each(|&i| m.data[i] = 0);
            }
            if !changed {
                return m;
            }
        }
    }

    #[test]
    fn border_list_thinning_equals_full_scan_thinning() {
        use crate::phantom::synthetic::SplitMix;
        let mut rng = SplitMix(7);
        for _ in 0..20 {
            let mut m = Grid::new(40, 30, 0u8);
            for _ in 0..6 {
                let (x, y) = (
                    2 + rng.next_u64() as usize % 30,
                    2 + rng.next_u64() as usize % 20,
                );
                let (a, b) = (
                    1 + rng.next_u64() as usize % 8,
                    1 + rng.next_u64() as usize % 8,
                );
                for yy in y..(y + b).min(29) {
                    for xx in x..(x + a).min(39) {
                        m.set(xx, yy, 1);
                    }
                }
            }
            let fast = thin(&m);
            let mut slow = thin_reference(&m);
            // Apply the same staircase clean-up to the reference before comparing.
            for i in 0..slow.data.len() {
                let (x, y) = (i % 40, i / 40);
                if slow.data[i] != 0 && x > 0 && y > 0 && x < 39 && y < 29 {
                    let c = code(&slow.data, 40, i);
                    if c.count_ones() == 2
                        && [0b0100_0001u8, 0b0000_0101, 0b0001_0100, 0b0101_0000].contains(&c)
                    {
                        slow.data[i] = 0;
                    }
                }
            }
            assert_eq!(fast.data, slow.data);
        }
    }

    #[test]
    fn nonzero_indices_equal_a_plain_scan() {
        let mut rng = crate::phantom::synthetic::SplitMix(11);
        for n in [0usize, 5, 8, 61, 300] {
            let d: Vec<u8> = (0..n).map(|_| (rng.uniform() < 0.1) as u8 * 3).collect();
            let plain: Vec<usize> = (0..n).filter(|&i| d[i] != 0).collect();
            assert_eq!(nonzero_indices(&d), plain);
        }
    }

    #[test]
    fn a_bar_thins_to_its_midline() {
        let m = rect_mask(60, 21, 5, 55, 5, 16);
        let s = thin(&m);
        let on: Vec<usize> = (0..s.data.len()).filter(|&i| s.data[i] != 0).collect();
        assert!(on.len() > 30);
        for &i in &on {
            let (x, y) = (i % 60, i / 60);
            if (12..48).contains(&x) {
                assert_eq!(y, 10, "skeleton pixel off the midline at x = {x}");
            }
        }
    }

    #[test]
    fn short_spurs_go_long_branches_stay() {
        // A horizontal line with a 3-pixel spur and a 30-pixel branch, radius 10 everywhere.
        let mut s = Grid::new(80, 60, 0u8);
        for x in 5..75 {
            s.set(x, 20, 1);
        }
        for y in 21..24 {
            s.set(20, y, 1);
        }
        for y in 21..51 {
            s.set(50, y, 1);
        }
        let w = s.width;
        let protected = |i: usize| i % w == 5 || i % w == 74;
        prune_spurs(&mut s, |_| 10.0, protected, 1.5);
        assert_eq!(s.at(20, 22), 0);
        assert_eq!(s.at(50, 45), 1);
        assert_eq!(s.at(5, 20), 1);
    }
}
