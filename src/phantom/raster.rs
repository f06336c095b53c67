//! A plain row-major raster and the pixel/phantom-frame mapping (SPEC §2).

use nalgebra::Point2;

/// A row-major `width × height` raster.
#[derive(Debug, Clone)]
pub(crate) struct Grid<T> {
    pub width: usize,
    pub height: usize,
    pub data: Vec<T>,
}

impl<T: Copy> Grid<T> {
    pub fn new(width: usize, height: usize, value: T) -> Self {
        Grid {
            width,
            height,
            data: vec![value; width * height],
        }
    }

    #[inline]
    pub fn at(&self, x: usize, y: usize) -> T {
        self.data[y * self.width + x]
    }

    #[cfg(test)]
    pub fn set(&mut self, x: usize, y: usize, v: T) {
        self.data[y * self.width + x] = v;
    }

    /// A copy padded by `pad` pixels on every side, replicating the edge pixels, so a
    /// lumen that leaves the image continues straight on beyond the border.
    pub fn padded_replicate(&self, pad: usize) -> Grid<T> {
        let (w, h) = (self.width + 2 * pad, self.height + 2 * pad);
        let mut data = Vec::with_capacity(w * h);
        for y in 0..h {
            let sy = y.saturating_sub(pad).min(self.height - 1);
            let row = &self.data[sy * self.width..(sy + 1) * self.width];
            data.extend(std::iter::repeat_n(row[0], pad));
            data.extend_from_slice(row);
            data.extend(std::iter::repeat_n(row[self.width - 1], pad));
        }
        Grid {
            width: w,
            height: h,
            data,
        }
    }
}

impl Grid<f32> {
    /// Bilinear sample at a real position (pixel centres at integers), clamped to the grid.
    #[inline]
    pub fn bilinear(&self, x: f64, y: f64) -> f64 {
        let xm = (self.width - 1) as f64;
        let ym = (self.height - 1) as f64;
        let x = x.clamp(0.0, xm);
        let y = y.clamp(0.0, ym);
        let x0 = (x.floor() as usize).min(self.width.saturating_sub(2));
        let y0 = (y.floor() as usize).min(self.height.saturating_sub(2));
        let fx = x - x0 as f64;
        let fy = y - y0 as f64;
        let i = y0 * self.width + x0;
        let (a, b) = (self.data[i] as f64, self.data[i + 1] as f64);
        let (c, d) = (
            self.data[i + self.width] as f64,
            self.data[i + self.width + 1] as f64,
        );
        (a * (1.0 - fx) + b * fx) * (1.0 - fy) + (c * (1.0 - fx) + d * fx) * fy
    }

    /// Separable Gaussian blur with standard deviation `sigma` pixels (edges clamped).
    pub fn gaussian_blur(&self, sigma: f64) -> Grid<f32> {
        self.padded_gaussian_blur(0, sigma)
    }

    /// [`Grid::padded_replicate`] by `pad` followed by [`Grid::gaussian_blur`], in one
    /// go and to the same values: the horizontal pass runs on the image rows only (the
    /// padding rows are copies of the edge rows) and the vertical pass reads them back.
    pub fn padded_gaussian_blur(&self, pad: usize, sigma: f64) -> Grid<f32> {
        let w = self.width;
        let rows = |y: usize, out: &mut [f32]| out.copy_from_slice(&self.data[y * w..(y + 1) * w]);
        padded_gaussian_blur_rows(w, self.height, rows, pad, sigma)
    }
}

/// [`Grid::padded_gaussian_blur`] of a `w × h` raster given a row at a time by `rows(y,
/// out)`, so a raster computed on the fly need never be stored whole.
pub(crate) fn padded_gaussian_blur_rows(
    w: usize,
    h: usize,
    mut rows: impl FnMut(usize, &mut [f32]),
    pad: usize,
    sigma: f64,
) -> Grid<f32> {
    if sigma <= 0.0 {
        let mut g = Grid::new(w, h, 0f32);
        for (y, row) in g.data.chunks_exact_mut(w).enumerate() {
            rows(y, row);
        }
        return g.padded_replicate(pad);
    }
    let r = (2.0 * sigma).ceil() as usize; // truncated at 2σ and renormalised
    let mut k: Vec<f32> = (0..=2 * r)
        .map(|i| {
            let d = i as f64 - r as f64;
            (-0.5 * d * d / (sigma * sigma)).exp() as f32
        })
        .collect();
    let sum: f32 = k.iter().sum();
    k.iter_mut().for_each(|v| *v /= sum);
    let (pw, ph) = (w + 2 * pad, h + 2 * pad);
    // Fast path for the mostly-empty rasters of clean masks: the work is done in
    // chunks of CHUNK columns, and a chunk whose inputs are all zero is skipped (its
    // output is exactly zero, and the zeroed output pages are never touched).
    const CHUNK: usize = 64;
    let nch = pw.div_ceil(CHUNK);
    let chunks = move |c: usize| c * CHUNK..((c + 1) * CHUNK).min(pw);
    // Horizontal pass of image row `y` into `out` (`pw` wide), tap by tap so the
    // inner loop runs along contiguous memory and vectorises; `live[c]` tells
    // whether chunk `c` may be nonzero.
    let e = pad + r;
    let mut line = vec![0f32; w + 2 * e];
    let mut horizontal = |y: usize, out: &mut [f32], live: &mut [bool]| {
        rows(y, &mut line[e..e + w]);
        let (first, last) = (line[e], line[e + w - 1]);
        line[..e].fill(first);
        line[e + w..].fill(last);
        for (c, l) in live.iter_mut().enumerate() {
            let xs = chunks(c);
            let o = &mut out[xs.clone()];
            o.fill(0.0);
            *l = line[xs.start..xs.end + 2 * r].iter().any(|&v| v != 0.0);
            if !*l {
                continue;
            }
            for (j, &kj) in k.iter().enumerate() {
                for (o, &v) in o.iter_mut().zip(&line[xs.start + j..xs.end + j]) {
                    *o += kj * v;
                }
            }
        }
    };
    // Vertical pass, row by row; padded row `py` reads image row `py - pad`, clamped.
    // The horizontally blurred rows live in a ring of 2r + 1 rows (slot = row mod
    // 2r + 1), each computed once, instead of a whole intermediate raster.
    let n = 2 * r + 1;
    let mut ring = vec![0f32; n * pw];
    let mut ring_live = vec![false; n * nch];
    let mut held = vec![usize::MAX; n];
    let mut out = vec![0f32; pw * ph];
    let src_row = |py: usize, j: usize| {
        (py + j)
            .saturating_sub(r)
            .min(ph - 1)
            .saturating_sub(pad)
            .min(h - 1)
    };
    for py in 0..ph {
        for j in 0..n {
            let sy = src_row(py, j);
            let slot = sy % n;
            if held[slot] != sy {
                horizontal(
                    sy,
                    &mut ring[slot * pw..(slot + 1) * pw],
                    &mut ring_live[slot * nch..(slot + 1) * nch],
                );
                held[slot] = sy;
            }
        }
        let o = &mut out[py * pw..(py + 1) * pw];
        for c in 0..nch {
            if !(0..n).any(|j| ring_live[(src_row(py, j) % n) * nch + c]) {
                continue;
            }
            let xs = chunks(c);
            for (j, &kj) in k.iter().enumerate() {
                let slot = src_row(py, j) % n;
                let src = &ring[slot * pw + xs.start..slot * pw + xs.end];
                for (a, &b) in o[xs.clone()].iter_mut().zip(src) {
                    *a += kj * b;
                }
            }
        }
    }
    Grid {
        width: pw,
        height: ph,
        data: out,
    }
}

/// Maps pixel coordinates of the padded working raster to the phantom frame (SPEC §2).
///
/// Working coordinates `(a, b)` are pixel units with pixel centres at integers:
/// image pixel `(col, row)` sits at `(col + pad, row + pad)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Frame {
    pub width: usize,
    pub height: usize,
    pub mm_per_px: f64,
    pub pad: usize,
}

impl Frame {
    /// Metres per pixel.
    #[inline]
    pub fn m_per_px(self) -> f64 {
        self.mm_per_px * 1e-3
    }

    /// Working pixel coordinates to the phantom frame, metres.
    #[inline]
    pub fn to_m(self, a: f64, b: f64) -> Point2<f64> {
        let col = a - self.pad as f64;
        let row = b - self.pad as f64;
        Point2::new(
            (col + 0.5 - self.width as f64 / 2.0) * self.m_per_px(),
            (self.height as f64 / 2.0 - row - 0.5) * self.m_per_px(),
        )
    }

    /// Phantom frame (metres) to working pixel coordinates.
    #[inline]
    pub fn to_px(self, p: &Point2<f64>) -> [f64; 2] {
        let s = self.m_per_px();
        [
            p.x / s - 0.5 + self.width as f64 / 2.0 + self.pad as f64,
            self.height as f64 / 2.0 - p.y / s - 0.5 + self.pad as f64,
        ]
    }

    /// Whether working coordinates fall inside the image (not the padding).
    #[inline]
    pub fn inside_image(self, a: f64, b: f64) -> bool {
        let p = self.pad as f64;
        a >= p - 0.5
            && b >= p - 0.5
            && a <= p + self.width as f64 - 0.5
            && b <= p + self.height as f64 - 0.5
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_matches_spec_pixel_mapping() {
        let f = Frame {
            width: 1200,
            height: 800,
            mm_per_px: 0.1,
            pad: 7,
        };
        // SPEC §2: x = (col + 0.5 − W/2)·s, y = (H/2 − row − 0.5)·s.
        let p = f.to_m(7.0, 7.0);
        assert!((p.x - (-59.95e-3)).abs() < 1e-15);
        assert!((p.y - 39.95e-3).abs() < 1e-15);
        let back = f.to_px(&p);
        assert!((back[0] - 7.0).abs() < 1e-9 && (back[1] - 7.0).abs() < 1e-9);
    }

    #[test]
    fn padded_blur_equals_a_direct_convolution_of_the_padded_raster() {
        // Mostly zero with a few blobs, so both the skipped and the computed chunks count.
        let (w, h, pad, sigma) = (150usize, 40usize, 9usize, 1.0);
        let mut rng = crate::phantom::synthetic::SplitMix(3);
        let mut g = Grid::new(w, h, 0f32);
        for _ in 0..6 {
            let (cx, cy) = (rng.uniform() * w as f64, rng.uniform() * h as f64);
            for y in 0..h {
                for x in 0..w {
                    if (x as f64 - cx).hypot(y as f64 - cy) < 5.0 {
                        g.set(x, y, rng.uniform() as f32);
                    }
                }
            }
        }
        let fast = g.padded_gaussian_blur(pad, sigma);
        let p = g.padded_replicate(pad);
        let r = 2isize;
        let k: Vec<f64> = (-r..=r).map(|d| (-0.5 * (d * d) as f64).exp()).collect();
        let ks: f64 = k.iter().sum();
        let (pw, ph) = (p.width as isize, p.height as isize);
        for y in 0..ph {
            for x in 0..pw {
                let mut v = 0.0;
                for dy in -r..=r {
                    for dx in -r..=r {
                        let (sx, sy) = ((x + dx).clamp(0, pw - 1), (y + dy).clamp(0, ph - 1));
                        v += k[(dx + r) as usize]
                            * k[(dy + r) as usize]
                            * p.at(sx as usize, sy as usize) as f64;
                    }
                }
                let f = fast.at(x as usize, y as usize) as f64;
                assert!(
                    (f - v / (ks * ks)).abs() < 1e-6,
                    "at ({x}, {y}): {f} vs {v}"
                );
            }
        }
    }

    #[test]
    fn blur_preserves_a_constant_and_the_mean() {
        let mut g = Grid::new(20, 10, 0.25f32);
        assert!(
            g.gaussian_blur(1.3)
                .data
                .iter()
                .all(|v| (v - 0.25).abs() < 1e-6)
        );
        g.set(10, 5, 1.0);
        let b = g.gaussian_blur(1.0);
        let s0: f32 = g.data.iter().sum();
        let s1: f32 = b.data.iter().sum();
        assert!((s0 - s1).abs() < 1e-4);
    }
}
