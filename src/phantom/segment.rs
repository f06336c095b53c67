//! Lumen segmentation: grey image → lumen-ness field whose 0.5 level is the wall.
//!
//! Works for clean masks of either polarity and for camera photos of a print: a local
//! threshold and contrast (Otsu per block, interpolated) corrects uneven lighting, a
//! light Gaussian removes noise, and the lumen is the connected component holding the
//! entry, with small holes filled and every other speck dropped.

use super::raster::Grid;

/// Settings of the segmentation. Lengths in pixels unless named otherwise.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentationSettings {
    /// Side of the blocks in which the local threshold is estimated, pixels. Larger than
    /// the lumen is wide, smaller than the scale of the lighting changes.
    pub block_px: usize,
    /// Standard deviation of the Gaussian smoothing applied before thresholding, pixels.
    pub smoothing_px: f64,
    /// Lumen/background contrast below which the image has no lumen (fraction of the
    /// 0-255 range).
    pub min_contrast: f64,
    /// Holes in the lumen smaller than this are filled, mm²; larger ones are islands
    /// (walls).
    pub max_hole_mm2: f64,
}

impl Default for SegmentationSettings {
    fn default() -> Self {
        SegmentationSettings {
            block_px: 96,
            smoothing_px: 1.0,
            min_contrast: 0.08,
            max_hole_mm2: 4.0,
        }
    }
}

/// Why segmentation found no lumen.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum SegmentFailure {
    /// The image is (nearly) uniform.
    NoContrast { contrast: f64 },
}

/// The lumen-ness field (0 background, 1 lumen, 0.5 at the wall) before choosing the
/// component, on the unpadded image, and whether the lumen is the bright class. It is
/// computed a row at a time where it is used ([`Field::row`]), not stored as a raster.
pub(crate) struct Field<'a> {
    pub lumen_bright: bool,
    pub width: usize,
    pub height: usize,
    px: &'a [u8],
    /// +1 when the lumen is bright, -1 when dark.
    sign: f32,
    block_px: usize,
    /// Threshold and contrast per block row, interpolated along x (one value per column).
    thr_x: Vec<Vec<f32>>,
    con_x: Vec<Vec<f32>>,
}

/// Interpolation between block centres for pixel `p` of `nb` blocks of `bs` pixels:
/// the two blocks and the weight of the second; linear, extrapolated linearly beyond
/// the outer centres.
fn block_pos(p: usize, nb: usize, bs: usize) -> (usize, usize, f64) {
    if nb == 1 {
        return (0, 0, 0.0);
    }
    let u = (p as f64 + 0.5) / bs as f64 - 0.5;
    let i0 = (u.floor().max(0.0) as usize).min(nb - 2);
    (i0, i0 + 1, u - i0 as f64)
}

impl Field<'_> {
    /// Row `y` of the field into `out` (`width` values).
    pub fn row(&self, y: usize, out: &mut [f32]) {
        let w = self.width;
        let (y0, y1, fy) = block_pos(y, self.thr_x.len(), self.block_px);
        let fy = fy as f32;
        let row = &self.px[y * w..(y + 1) * w];
        // Zipped slices (no indexing) so the loop vectorises.
        let thr = self.thr_x[y0].iter().zip(&self.thr_x[y1]);
        let con = self.con_x[y0].iter().zip(&self.con_x[y1]);
        for (((o, &v), (&t0, &t1)), (&c0, &c1)) in out.iter_mut().zip(row).zip(thr).zip(con) {
            let t = t0 * (1.0 - fy) + t1 * fy;
            let c = c0 * (1.0 - fy) + c1 * fy;
            *o = (0.5 + self.sign * (v as f32 - t) / c).clamp(0.0, 1.0);
        }
    }

    /// The field at pixel `(x, y)` (the same value [`Field::row`] gives).
    pub fn at(&self, x: usize, y: usize) -> f32 {
        let (y0, y1, fy) = block_pos(y, self.thr_x.len(), self.block_px);
        let fy = fy as f32;
        let t = self.thr_x[y0][x] * (1.0 - fy) + self.thr_x[y1][x] * fy;
        let c = self.con_x[y0][x] * (1.0 - fy) + self.con_x[y1][x] * fy;
        let v = self.px[y * self.width + x];
        (0.5 + self.sign * (v as f32 - t) / c).clamp(0.0, 1.0)
    }
}

/// Otsu threshold of a 256-bin histogram: (threshold bin, mean below, mean above,
/// count below, count above). Means in bin units.
fn otsu(hist: &[u32; 256]) -> (usize, f64, f64, f64, f64) {
    let total: f64 = hist.iter().map(|&c| c as f64).sum();
    let sum: f64 = hist
        .iter()
        .enumerate()
        .map(|(i, &c)| i as f64 * c as f64)
        .sum();
    let (mut w0, mut s0) = (0.0, 0.0);
    let mut best = (0usize, -1.0f64);
    for (t, &c) in hist.iter().enumerate() {
        w0 += c as f64;
        s0 += t as f64 * c as f64;
        let w1 = total - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let m0 = s0 / w0;
        let m1 = (sum - s0) / w1;
        let between = w0 * w1 * (m0 - m1) * (m0 - m1);
        if between > best.1 {
            best = (t, between);
        }
    }
    if best.1 < 0.0 {
        // A single grey level: no split.
        let m = if total > 0.0 { sum / total } else { 0.0 };
        return (m as usize, m, m, total, 0.0);
    }
    let t = best.0;
    let (mut w0, mut s0) = (0.0, 0.0);
    for (i, &c) in hist.iter().enumerate().take(t + 1) {
        w0 += c as f64;
        s0 += i as f64 * c as f64;
    }
    let w1 = total - w0;
    let m0 = if w0 > 0.0 { s0 / w0 } else { t as f64 };
    let m1 = if w1 > 0.0 { (sum - s0) / w1 } else { t as f64 };
    (t, m0, m1, w0, w1)
}

/// 256-bin histogram of the pixels of `rows`. Counted into four interleaved
/// sub-histograms: a clean mask's long runs of one grey level would otherwise make every
/// increment wait for the previous one on the same counter.
fn histogram<'a>(rows: impl Iterator<Item = &'a [u8]>) -> [u32; 256] {
    let mut sub = [[0u32; 256]; 4];
    for row in rows {
        let mut quads = row.chunks_exact(4);
        for q in &mut quads {
            for (s, &v) in sub.iter_mut().zip(q) {
                s[v as usize] += 1;
            }
        }
        for &v in quads.remainder() {
            sub[0][v as usize] += 1;
        }
    }
    let mut hist = [0u32; 256];
    for s in &sub {
        hist.iter_mut().zip(s).for_each(|(a, b)| *a += b);
    }
    hist
}

/// Computes the lumen-ness field. The lumen is the minority class (bright or dark) of
/// the image, as a vessel is in a phantom.
pub(crate) fn lumen_field<'a>(
    gray: &'a image::GrayImage,
    settings: &SegmentationSettings,
) -> Result<Field<'a>, SegmentFailure> {
    let (w, h) = (gray.width() as usize, gray.height() as usize);
    let px = gray.as_raw();
    // Block histograms first; the image's histogram is their sum.
    let bs = settings.block_px.max(8);
    let (bw, bh) = (w.div_ceil(bs), h.div_ceil(bs));
    let mut blocks = vec![[0u32; 256]; bw * bh];
    for by in 0..bh {
        for bx in 0..bw {
            let rows = (by * bs..((by + 1) * bs).min(h))
                .map(|y| &px[y * w + bx * bs..y * w + ((bx + 1) * bs).min(w)]);
            blocks[by * bw + bx] = histogram(rows);
        }
    }
    let mut hist = [0u32; 256];
    for hb in &blocks {
        hist.iter_mut().zip(hb).for_each(|(a, b)| *a += b);
    }
    let (_, m0, m1, n0, n1) = otsu(&hist);
    let contrast = (m1 - m0) / 255.0;
    if contrast < settings.min_contrast {
        return Err(SegmentFailure::NoContrast { contrast });
    }
    let lumen_bright = n1 < n0;

    // Local threshold and contrast per block; blocks without both classes borrow from
    // their neighbours.
    let mut thr = vec![f64::NAN; bw * bh];
    let mut con = vec![f64::NAN; bw * bh];
    for by in 0..bh {
        for bx in 0..bw {
            let (_, b0, b1, c0, c1) = otsu(&blocks[by * bw + bx]);
            let n = c0 + c1;
            if b1 - b0 >= 0.5 * (m1 - m0) && c0 >= 0.01 * n && c1 >= 0.01 * n {
                thr[by * bw + bx] = 0.5 * (b0 + b1);
                con[by * bw + bx] = b1 - b0;
            }
        }
    }
    if thr.iter().all(|v| v.is_nan()) {
        thr.fill(0.5 * (m0 + m1));
        con.fill(m1 - m0);
    }
    fill_missing(&mut thr, &mut con, bw, bh);

    // Interpolate along x once per block row; rows interpolate between block rows.
    let xs: Vec<_> = (0..w).map(|x| block_pos(x, bw, bs)).collect();
    let along_x = |a: &[f64]| -> Vec<Vec<f32>> {
        (0..bh)
            .map(|by| {
                xs.iter()
                    .map(|&(x0, x1, fx)| {
                        (a[by * bw + x0] * (1.0 - fx) + a[by * bw + x1] * fx) as f32
                    })
                    .collect()
            })
            .collect()
    };
    Ok(Field {
        lumen_bright,
        width: w,
        height: h,
        px,
        sign: if lumen_bright { 1.0 } else { -1.0 },
        block_px: bs,
        thr_x: along_x(&thr),
        con_x: along_x(&con),
    })
}

/// Fills NaN blocks with the mean of their valid 8-neighbours, repeatedly.
fn fill_missing(thr: &mut [f64], con: &mut [f64], bw: usize, bh: usize) {
    while thr.iter().any(|v| v.is_nan()) {
        let (t0, c0) = (thr.to_vec(), con.to_vec());
        for y in 0..bh {
            for x in 0..bw {
                if !t0[y * bw + x].is_nan() {
                    continue;
                }
                let (mut st, mut sc, mut n) = (0.0, 0.0, 0.0);
                for yy in y.saturating_sub(1)..(y + 2).min(bh) {
                    for xx in x.saturating_sub(1)..(x + 2).min(bw) {
                        let v = t0[yy * bw + xx];
                        if !v.is_nan() {
                            st += v;
                            sc += c0[yy * bw + xx];
                            n += 1.0;
                        }
                    }
                }
                if n > 0.0 {
                    thr[y * bw + x] = st / n;
                    con[y * bw + x] = sc / n;
                }
            }
        }
    }
}

/// The runs `[x0, x1)` of bytes equal to `value` in a raster row, in order. Scans with
/// `position`, which the compiler turns into a fast byte search, so mostly-background
/// rows cost little.
pub(crate) fn row_runs(row: &[u8], value: u8) -> impl Iterator<Item = (usize, usize)> + '_ {
    let mut x = 0;
    std::iter::from_fn(move || {
        let x0 = x + row[x..].iter().position(|&v| v == value)?;
        let x1 = x0
            + row[x0..]
                .iter()
                .position(|&v| v != value)
                .unwrap_or(row.len() - x0);
        x = x1;
        Some((x0, x1))
    })
}

/// Connected components of a binary raster as labelled row runs (no per-pixel label
/// image: the lumen is a small part of the raster, so runs are far fewer than pixels).
pub(crate) struct Components {
    width: usize,
    height: usize,
    /// Runs `(x0, x1)` half-open, row by row.
    runs: Vec<(u32, u32)>,
    /// `row_start[y]..row_start[y + 1]` are the runs of row `y`.
    row_start: Vec<usize>,
    /// Label of each run (1..).
    run_label: Vec<u32>,
    /// Area of each component by label (index 0 unused, 0).
    pub areas: Vec<usize>,
}

impl Components {
    /// Label of pixel `(x, y)` (0 when it is not of the labelled value).
    pub fn label_at(&self, x: usize, y: usize) -> u32 {
        let r = &self.runs[self.row_start[y]..self.row_start[y + 1]];
        let k = r.partition_point(|&(_, x1)| x1 as usize <= x);
        match r.get(k) {
            Some(&(x0, _)) if x0 as usize <= x => self.run_label[self.row_start[y] + k],
            _ => 0,
        }
    }

    /// Label of the pixel with raster index `i`.
    pub fn label_of(&self, i: usize) -> u32 {
        self.label_at(i % self.width, i / self.width)
    }

    /// All runs as `(y, x0, x1, label)`.
    pub fn runs(&self) -> impl Iterator<Item = (usize, usize, usize, u32)> + '_ {
        (0..self.height).flat_map(move |y| {
            (self.row_start[y]..self.row_start[y + 1]).map(move |k| {
                let (x0, x1) = self.runs[k];
                (y, x0 as usize, x1 as usize, self.run_label[k])
            })
        })
    }

    /// Runs of component `l` as `(y, x0, x1)`.
    pub fn runs_of(&self, l: u32) -> impl Iterator<Item = (usize, usize, usize)> + '_ {
        self.runs()
            .filter(move |r| r.3 == l)
            .map(|(y, x0, x1, _)| (y, x0, x1))
    }

    /// A mask that is 1 on component `l`.
    pub fn mask_of(&self, l: u32) -> Grid<u8> {
        let mut m = Grid::new(self.width, self.height, 0u8);
        for (y, x0, x1) in self.runs_of(l) {
            m.data[y * self.width + x0..y * self.width + x1].fill(1);
        }
        m
    }
}

/// Labels 4-connected (`eight == false`) or 8-connected regions of pixels equal to
/// `value`. Run-based union-find: work is proportional to the number of runs, not pixels.
pub(crate) fn label(mask: &Grid<u8>, value: u8, eight: bool) -> Components {
    let w = mask.width;
    let rows = |y: usize, runs: &mut Vec<(u32, u32)>| {
        let row = &mask.data[y * w..(y + 1) * w];
        runs.extend(row_runs(row, value).map(|(a, b)| (a as u32, b as u32)));
    };
    label_rows(w, mask.height, rows, eight)
}

/// The runs `[x0, x1)` of a field row where it exceeds 0.5 (the lumen), in order.
pub(crate) fn lumen_runs(row: &[f32]) -> impl Iterator<Item = (usize, usize)> + '_ {
    let mut x = 0;
    std::iter::from_fn(move || {
        let x0 = x + row[x..].iter().position(|&v| v > 0.5)?;
        let x1 = x0
            + row[x0..]
                .iter()
                .position(|&v| v <= 0.5)
                .unwrap_or(row.len() - x0);
        x = x1;
        Some((x0, x1))
    })
}

/// [`label`] of a `w × h` raster given as row runs: `rows(y, runs)` appends the runs of
/// row `y` in order.
pub(crate) fn label_rows(
    w: usize,
    h: usize,
    mut rows: impl FnMut(usize, &mut Vec<(u32, u32)>),
    eight: bool,
) -> Components {
    // Runs per row: (x0, x1) half-open, and the index of each row's first run.
    let mut runs: Vec<(u32, u32)> = Vec::new();
    let mut row_start = Vec::with_capacity(h + 1);
    for y in 0..h {
        row_start.push(runs.len());
        rows(y, &mut runs);
    }
    row_start.push(runs.len());
    let mut parent: Vec<u32> = (0..runs.len() as u32).collect();
    fn find(p: &mut [u32], mut a: u32) -> u32 {
        while p[a as usize] != a {
            p[a as usize] = p[p[a as usize] as usize];
            a = p[a as usize];
        }
        a
    }
    let slack = eight as u32;
    for y in 1..h {
        let (prev, cur) = (
            row_start[y - 1]..row_start[y],
            row_start[y]..row_start[y + 1],
        );
        let mut j = prev.start;
        for r in cur {
            let (x0, x1) = runs[r];
            while j < prev.end && runs[j].1 + slack <= x0 {
                j += 1;
            }
            let mut k = j;
            while k < prev.end && runs[k].0 < x1 + slack {
                let (a, b) = (find(&mut parent, r as u32), find(&mut parent, k as u32));
                if a != b {
                    parent[a.max(b) as usize] = a.min(b);
                }
                k += 1;
            }
        }
    }
    // Labels numbered in raster order of the components' first runs.
    let mut id = vec![0u32; runs.len()];
    let mut areas = vec![0usize];
    let mut run_label = Vec::with_capacity(runs.len());
    for (k, &(x0, x1)) in runs.iter().enumerate() {
        let root = find(&mut parent, k as u32) as usize;
        if id[root] == 0 {
            id[root] = areas.len() as u32;
            areas.push(0);
        }
        let l = id[root];
        areas[l as usize] += (x1 - x0) as usize;
        run_label.push(l);
    }
    Components {
        width: w,
        height: h,
        runs,
        row_start,
        run_label,
        areas,
    }
}

/// The eight neighbour offsets.
pub(crate) const NEIGHBOURS8: [(isize, isize); 8] = [
    (1, 0),
    (1, 1),
    (0, 1),
    (-1, 1),
    (-1, 0),
    (-1, -1),
    (0, -1),
    (1, -1),
];

/// Fills holes (background regions that do not reach the raster edge) smaller than
/// `max_hole_px` pixels; returns the filled runs as `(y, x0, x1)`.
pub(crate) fn fill_small_holes(
    mask: &mut Grid<u8>,
    max_hole_px: usize,
) -> Vec<(usize, usize, usize)> {
    let holes = label(mask, 0, true);
    let (w, h) = (mask.width, mask.height);
    let mut filled = Vec::new();
    if holes.areas.iter().skip(1).all(|&a| a > max_hole_px) {
        return filled;
    }
    let mut touches = vec![false; holes.areas.len()];
    for (y, row) in holes.row_start.windows(2).enumerate() {
        for k in row[0]..row[1] {
            let (x0, x1) = holes.runs[k];
            if y == 0 || y == h - 1 || x0 == 0 || x1 as usize == w {
                touches[holes.run_label[k] as usize] = true;
            }
        }
    }
    for (y, row) in holes.row_start.windows(2).enumerate() {
        for k in row[0]..row[1] {
            let l = holes.run_label[k] as usize;
            if !touches[l] && holes.areas[l] <= max_hole_px {
                let (x0, x1) = (holes.runs[k].0 as usize, holes.runs[k].1 as usize);
                mask.data[y * w + x0..y * w + x1].fill(1);
                filled.push((y, x0, x1));
            }
        }
    }
    filled
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn otsu_splits_two_levels_in_the_middle() {
        let mut h = [0u32; 256];
        h[40] = 900;
        h[200] = 100;
        let (t, m0, m1, n0, n1) = otsu(&h);
        assert!((40..200).contains(&t));
        assert_eq!((m0, m1, n0, n1), (40.0, 200.0, 900.0, 100.0));
    }

    #[test]
    fn small_holes_are_filled_large_ones_kept() {
        let mut m = Grid::new(40, 20, 1u8);
        m.set(5, 5, 0); // 1-pixel hole
        for y in 5..15 {
            for x in 20..30 {
                m.set(x, y, 0); // 100-pixel island
            }
        }
        fill_small_holes(&mut m, 10);
        assert_eq!(m.at(5, 5), 1);
        assert_eq!(m.at(25, 10), 0);
    }

    #[test]
    fn uneven_lighting_keeps_the_wall_at_half_level() {
        // A bright band on a background whose brightness ramps 60 → 140 across the image;
        // band level = background + 80. The wall (half-way level) must stay at the band edge.
        let (w, h) = (256usize, 128usize);
        let img = image::GrayImage::from_fn(w as u32, h as u32, |x, y| {
            let bg = 60.0 + 80.0 * x as f64 / w as f64;
            let inside = (50..70).contains(&y);
            image::Luma([(bg + if inside { 80.0 } else { 0.0 }) as u8])
        });
        let field = lumen_field(
            &img,
            &SegmentationSettings {
                block_px: 64,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(field.lumen_bright);
        for x in [10, 128, 250] {
            assert!(field.at(x, 60) > 0.97 && field.at(x, 40) < 0.03 && field.at(x, 80) < 0.03);
        }
    }
}
