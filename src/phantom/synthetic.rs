//! Analytic phantoms: tubes of known centerline and half-width, rendered with
//! anti-aliased walls, and a "camera photo of a print" look. The shipped phantoms
//! (`examples/make_phantoms.rs`) and the accuracy tests share this geometry, so the
//! tests know the true centerline of every image they feed the extractor.
//!
//! ```
//! use magplan::phantom::synthetic::{Piece, SyntheticPhantom, Tube};
//! let tube = Tube::from_pieces([-10.0, 0.0], 0.0, &[Piece::Straight(20.0)], 3.0);
//! let img = SyntheticPhantom { width_px: 200, height_px: 100, mm_per_px: 0.1,
//!     tubes: vec![tube], lumen_bright: true }.render();
//! assert_eq!(img.get_pixel(100, 50)[0], 255);
//! ```

use image::GrayImage;

/// One piece of a centerline built by turtle steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Piece {
    /// Go straight on, millimetres.
    Straight(f64),
    /// Turn along a circular arc: radius (mm) and turn angle (degrees, counter-clockwise
    /// positive).
    Arc {
        /// Radius of the arc, mm.
        radius_mm: f64,
        /// Turn, degrees; positive turns left (counter-clockwise).
        turn_deg: f64,
    },
}

/// Sampling step of analytic centerlines, mm (fine enough that the chord error of a
/// 10 mm bend is below 1e-5 mm).
pub const STEP_MM: f64 = 0.02;

/// A tube: its centerline (phantom frame, mm, densely sampled) and half-width per sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Tube {
    /// Centerline samples, mm, at most [`STEP_MM`] apart.
    pub centerline_mm: Vec<[f64; 2]>,
    /// Half-width at each sample, mm.
    pub half_width_mm: Vec<f64>,
}

/// Closest point of a tube's centerline to a query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nearest {
    /// Distance from the query to the centerline, mm.
    pub distance_mm: f64,
    /// Arc length of the closest point from the tube's start, mm.
    pub s_mm: f64,
    /// Half-width at the closest point, mm.
    pub half_width_mm: f64,
}

impl Tube {
    /// A tube along a parametric curve `curve(t)`, `t ∈ [0, 1]`, with constant half-width.
    pub fn from_curve(curve: impl Fn(f64) -> [f64; 2], half_width_mm: f64) -> Tube {
        // Sample finely enough in t, then the polyline is the curve.
        let mut pts = vec![curve(0.0)];
        let n = 20_000;
        for i in 1..=n {
            let p = curve(i as f64 / n as f64);
            let last = *pts.last().unwrap();
            if dist(p, last) >= STEP_MM || i == n {
                pts.push(p);
            }
        }
        let hw = vec![half_width_mm; pts.len()];
        Tube {
            centerline_mm: pts,
            half_width_mm: hw,
        }
    }

    /// A tube built from turtle pieces starting at `start_mm` with heading `heading_deg`.
    pub fn from_pieces(
        start_mm: [f64; 2],
        heading_deg: f64,
        pieces: &[Piece],
        half_width_mm: f64,
    ) -> Tube {
        let mut p = start_mm;
        let mut h = heading_deg.to_radians();
        let mut pts = vec![p];
        for piece in pieces {
            match *piece {
                Piece::Straight(len) => {
                    let n = (len / STEP_MM).ceil().max(1.0) as usize;
                    let (x0, y0) = (p[0], p[1]);
                    for i in 1..=n {
                        let d = len * i as f64 / n as f64;
                        p = [x0 + d * h.cos(), y0 + d * h.sin()];
                        pts.push(p);
                    }
                }
                Piece::Arc {
                    radius_mm,
                    turn_deg,
                } => {
                    let turn = turn_deg.to_radians();
                    let side = turn.signum();
                    // Centre of curvature, to the left for a left turn.
                    let c = [
                        p[0] - side * radius_mm * h.sin(),
                        p[1] + side * radius_mm * h.cos(),
                    ];
                    let a0 = (p[1] - c[1]).atan2(p[0] - c[0]);
                    let n = (radius_mm * turn.abs() / STEP_MM).ceil().max(1.0) as usize;
                    for i in 1..=n {
                        let a = a0 + turn * i as f64 / n as f64;
                        p = [c[0] + radius_mm * a.cos(), c[1] + radius_mm * a.sin()];
                        pts.push(p);
                    }
                    h += turn;
                }
            }
        }
        let hw = vec![half_width_mm; pts.len()];
        Tube {
            centerline_mm: pts,
            half_width_mm: hw,
        }
    }

    /// Replaces the half-width by `w(s_mm)` along the arc length.
    pub fn with_half_width(mut self, w: impl Fn(f64) -> f64) -> Tube {
        let mut s = 0.0;
        for i in 0..self.centerline_mm.len() {
            if i > 0 {
                s += dist(self.centerline_mm[i], self.centerline_mm[i - 1]);
            }
            self.half_width_mm[i] = w(s);
        }
        self
    }

    /// Arc length, mm.
    pub fn length_mm(&self) -> f64 {
        self.centerline_mm
            .windows(2)
            .map(|w| dist(w[0], w[1]))
            .sum()
    }

    /// Arc length inside the axis-aligned box `|x| ≤ half_w`, `|y| ≤ half_h` (mm).
    pub fn length_inside_mm(&self, half_w: f64, half_h: f64) -> f64 {
        let inside = |p: [f64; 2]| p[0].abs() <= half_w && p[1].abs() <= half_h;
        let mut total = 0.0;
        for w in self.centerline_mm.windows(2) {
            // Split each (short) step finely so the border cut is exact to ~1e-6 mm.
            let (a, b) = (w[0], w[1]);
            match (inside(a), inside(b)) {
                (true, true) => total += dist(a, b),
                (false, false) => {}
                _ => {
                    let n = 1000;
                    for i in 0..n {
                        let t0 = i as f64 / n as f64;
                        let t1 = (i + 1) as f64 / n as f64;
                        let pa = lerp2(a, b, t0);
                        let pb = lerp2(a, b, t1);
                        if inside(lerp2(pa, pb, 0.5)) {
                            total += dist(pa, pb);
                        }
                    }
                }
            }
        }
        total
    }

    /// The closest centerline point to `p_mm` (brute force; for tests and rendering).
    pub fn nearest(&self, p_mm: [f64; 2]) -> Nearest {
        let mut best = Nearest {
            distance_mm: f64::INFINITY,
            s_mm: 0.0,
            half_width_mm: 0.0,
        };
        let mut s = 0.0;
        for i in 0..self.centerline_mm.len().saturating_sub(1) {
            let (a, b) = (self.centerline_mm[i], self.centerline_mm[i + 1]);
            let len = dist(a, b);
            let t = segment_param(p_mm, a, b);
            let d = dist(p_mm, lerp2(a, b, t));
            if d < best.distance_mm {
                best = Nearest {
                    distance_mm: d,
                    s_mm: s + t * len,
                    half_width_mm: self.half_width_mm[i] * (1.0 - t)
                        + self.half_width_mm[i + 1] * t,
                };
            }
            s += len;
        }
        best
    }
}

/// An image of tubes (the lumen) on a plain background.
#[derive(Debug, Clone, PartialEq)]
pub struct SyntheticPhantom {
    /// Image width, pixels.
    pub width_px: u32,
    /// Image height, pixels.
    pub height_px: u32,
    /// Scale, mm per pixel.
    pub mm_per_px: f64,
    /// The lumen is the union of these tubes.
    pub tubes: Vec<Tube>,
    /// Lumen white on black (`true`) or black on white.
    pub lumen_bright: bool,
}

impl SyntheticPhantom {
    /// Fraction of each pixel covered by the lumen (row-major), with a one-pixel linear
    /// ramp across each wall so the wall sits at coverage 0.5 to sub-pixel accuracy.
    pub fn coverage(&self) -> Vec<f32> {
        let (w, h) = (self.width_px as usize, self.height_px as usize);
        let s = self.mm_per_px;
        // Signed distance to the lumen wall, mm (negative inside), within a band.
        let mut sd = vec![f64::INFINITY; w * h];
        for tube in &self.tubes {
            for i in 0..tube.centerline_mm.len().saturating_sub(1) {
                let (a, b) = (tube.centerline_mm[i], tube.centerline_mm[i + 1]);
                let (wa, wb) = (tube.half_width_mm[i], tube.half_width_mm[i + 1]);
                let reach = wa.max(wb) + 2.0 * s;
                let to_col = |x: f64| x / s - 0.5 + w as f64 / 2.0;
                let to_row = |y: f64| h as f64 / 2.0 - y / s - 0.5;
                let c0 = to_col(a[0].min(b[0]) - reach).floor().max(0.0) as usize;
                let c1 = (to_col(a[0].max(b[0]) + reach).ceil().max(0.0) as usize)
                    .min(w.saturating_sub(1));
                let r0 = to_row(a[1].max(b[1]) + reach).floor().max(0.0) as usize;
                let r1 = (to_row(a[1].min(b[1]) - reach).ceil().max(0.0) as usize)
                    .min(h.saturating_sub(1));
                for row in r0..=r1 {
                    let y = (h as f64 / 2.0 - row as f64 - 0.5) * s;
                    for col in c0..=c1 {
                        let x = (col as f64 + 0.5 - w as f64 / 2.0) * s;
                        let t = segment_param([x, y], a, b);
                        let d = dist([x, y], lerp2(a, b, t)) - (wa * (1.0 - t) + wb * t);
                        let cell = &mut sd[row * w + col];
                        if d < *cell {
                            *cell = d;
                        }
                    }
                }
            }
        }
        sd.iter()
            .map(|&d| (0.5 - d / s).clamp(0.0, 1.0) as f32)
            .collect()
    }

    /// Renders the phantom as an 8-bit grey image.
    pub fn render(&self) -> GrayImage {
        let cov = self.coverage();
        let px = cov
            .iter()
            .map(|&c| {
                let v = if self.lumen_bright { c } else { 1.0 - c };
                (v * 255.0).round() as u8
            })
            .collect();
        GrayImage::from_raw(self.width_px, self.height_px, px).expect("buffer size matches")
    }
}

/// How a phone photo of a printed phantom differs from the clean mask.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhotoLook {
    /// Grey level of the ink (0-255).
    pub ink: f64,
    /// Grey level of the paper (0-255).
    pub paper: f64,
    /// Relative brightness drop from the best-lit corner to the worst-lit one (0-1).
    pub lighting_falloff: f64,
    /// Gaussian blur of the lens, pixels.
    pub blur_px: f64,
    /// Standard deviation of the sensor noise, grey levels.
    pub noise_sigma: f64,
    /// Seed of the noise.
    pub seed: u64,
}

impl Default for PhotoLook {
    fn default() -> Self {
        PhotoLook {
            ink: 45.0,
            paper: 215.0,
            lighting_falloff: 0.45,
            blur_px: 1.2,
            noise_sigma: 8.0,
            seed: 1,
        }
    }
}

/// Turns a clean mask (lumen white) into a photo of a print: the lumen printed in ink on
/// paper, lit unevenly, blurred and noisy. Polarity follows `lumen_dark_ink`.
pub fn photo_of_print(mask: &GrayImage, look: &PhotoLook, lumen_dark_ink: bool) -> GrayImage {
    let (w, h) = mask.dimensions();
    let g = crate::phantom::raster::Grid {
        width: w as usize,
        height: h as usize,
        data: mask
            .pixels()
            .map(|p| {
                let c = p[0] as f32 / 255.0;
                if lumen_dark_ink { c } else { 1.0 - c }
            })
            .collect::<Vec<f32>>(),
    };
    let g = g.gaussian_blur(look.blur_px);
    let mut rng = SplitMix(look.seed);
    let mut out = GrayImage::new(w, h);
    for (i, p) in out.pixels_mut().enumerate() {
        let (x, y) = (
            (i % w as usize) as f64 / w as f64,
            (i / w as usize) as f64 / h as f64,
        );
        // A lamp above the top-left corner: linear plus radial falloff.
        let r2 = (x * x + y * y) / 2.0;
        let light = 1.0 - look.lighting_falloff * (0.6 * r2 + 0.4 * (x + y) / 2.0);
        let ink_cover = g.data[i] as f64;
        let reflect = look.paper + (look.ink - look.paper) * ink_cover;
        let v = reflect * light + look.noise_sigma * rng.gaussian();
        p[0] = v.round().clamp(0.0, 255.0) as u8;
    }
    out
}

/// SplitMix64 with a Box-Muller normal: a small, reproducible noise source (the
/// generator must write byte-identical phantoms on every machine).
#[derive(Debug, Clone)]
pub struct SplitMix(pub u64);

impl SplitMix {
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1).
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// Standard normal.
    pub fn gaussian(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn lerp2(a: [f64; 2], b: [f64; 2], t: f64) -> [f64; 2] {
    [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t]
}

fn segment_param(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    if l2 == 0.0 {
        0.0
    } else {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arc_piece_has_the_analytic_length_and_end() {
        let t = Tube::from_pieces(
            [0.0, 0.0],
            0.0,
            &[Piece::Arc {
                radius_mm: 15.0,
                turn_deg: 90.0,
            }],
            3.0,
        );
        assert!((t.length_mm() - 15.0 * std::f64::consts::FRAC_PI_2).abs() < 1e-4);
        let end = *t.centerline_mm.last().unwrap();
        assert!((end[0] - 15.0).abs() < 1e-9 && (end[1] - 15.0).abs() < 1e-9);
    }

    #[test]
    fn rendered_lumen_has_the_analytic_width() {
        // A horizontal tube of half-width 1.23 mm: the coverage summed across it is its
        // width, 2.46 mm (the one-pixel ramp conserves area).
        let t = Tube::from_pieces([-5.0, 0.0], 0.0, &[Piece::Straight(10.0)], 1.23);
        let ph = SyntheticPhantom {
            width_px: 100,
            height_px: 60,
            mm_per_px: 0.1,
            tubes: vec![t],
            lumen_bright: true,
        };
        let cov = ph.coverage();
        let width: f64 = (0..60).map(|r| cov[r * 100 + 50] as f64 * 0.1).sum();
        assert!((width - 2.46).abs() < 1e-6, "{width}");
    }
}

/// The phantoms shipped in `phantoms/` (written by `examples/make_phantoms.rs`). Tests
/// load the files and compare with these analytic geometries.
pub mod shipped {
    use super::{Piece, SyntheticPhantom, Tube};

    /// Lumen half-width of the seed's phantom: a 6 mm lumen.
    pub const SEED_HALF_WIDTH_MM: f64 = 3.0;

    /// The serpentine centerline: straight in from the left border, four 15 mm bends
    /// (±50°, ∓100°, ±100°, ∓50°), straight out through the right border; 120 mm across,
    /// about 140 mm long. Runs `overshoot_mm` beyond both borders.
    pub fn serpentine_tube(overshoot_mm: f64) -> Tube {
        let r = 15.0;
        let (th, b) = (50.0, 10.0);
        let bends = |a: f64| {
            vec![
                Piece::Straight(a),
                Piece::Arc {
                    radius_mm: r,
                    turn_deg: -th,
                },
                Piece::Straight(b),
                Piece::Arc {
                    radius_mm: r,
                    turn_deg: 2.0 * th,
                },
                Piece::Straight(b),
                Piece::Arc {
                    radius_mm: r,
                    turn_deg: -2.0 * th,
                },
                Piece::Straight(b),
                Piece::Arc {
                    radius_mm: r,
                    turn_deg: th,
                },
                Piece::Straight(a),
            ]
        };
        // Choose the lead-in so the bends span exactly 120 mm, centred vertically.
        let probe = Tube::from_pieces([0.0, 0.0], 0.0, &bends(0.0), 1.0);
        let end = *probe.centerline_mm.last().unwrap();
        let a = (120.0 - end[0]) / 2.0 + overshoot_mm;
        Tube::from_pieces(
            [-60.0 - overshoot_mm, -end[1] / 2.0],
            0.0,
            &bends(a),
            SEED_HALF_WIDTH_MM,
        )
    }

    /// The default phantom: the serpentine in a 120 mm × 120 mm, 0.1 mm/px image.
    pub fn serpentine() -> SyntheticPhantom {
        SyntheticPhantom {
            width_px: 1200,
            height_px: 1200,
            mm_per_px: 0.1,
            tubes: vec![serpentine_tube(3.0)],
            lumen_bright: true,
        }
    }

    /// Junction of the bifurcation phantom, mm.
    pub const BIFURCATION_JUNCTION_MM: [f64; 2] = [-25.0, 5.0];

    /// A trunk from the left border that splits: the wide, long branch runs on to the
    /// right border (the default target, farthest along the lumen); the narrower one turns
    /// down to the bottom border, where the sidecar puts the target.
    pub fn bifurcation() -> SyntheticPhantom {
        let j = BIFURCATION_JUNCTION_MM;
        let trunk = Tube::from_pieces([-63.0, j[1]], 0.0, &[Piece::Straight(j[0] + 63.0)], 3.0);
        let main = Tube::from_pieces(
            j,
            0.0,
            &[
                Piece::Arc {
                    radius_mm: 40.0,
                    turn_deg: 20.0,
                },
                Piece::Arc {
                    radius_mm: 40.0,
                    turn_deg: -20.0,
                },
                Piece::Straight(60.0),
            ],
            3.0,
        );
        let side = Tube::from_pieces(
            j,
            -40.0,
            &[
                Piece::Straight(8.0),
                Piece::Arc {
                    radius_mm: 15.0,
                    turn_deg: -50.0,
                },
                Piece::Straight(40.0),
            ],
            2.5,
        );
        SyntheticPhantom {
            width_px: 1200,
            height_px: 800,
            mm_per_px: 0.1,
            tubes: vec![trunk, main, side],
            lumen_bright: true,
        }
    }

    /// A sine-shaped lumen whose half-width narrows from 3 mm to 1.2 mm.
    pub fn narrowing_tube() -> Tube {
        let (x0, x1) = (-63.0, 63.0);
        let t = Tube::from_curve(
            |t| {
                let x = x0 + (x1 - x0) * t;
                [x, 10.0 * (2.0 * std::f64::consts::PI * x / 50.0).sin()]
            },
            3.0,
        );
        let len = t.length_mm();
        t.with_half_width(|s| 3.0 - 1.8 * (s / len))
    }

    /// The tortuous, narrowing phantom (120 mm × 80 mm, 0.1 mm/px, dark lumen on white).
    pub fn narrowing() -> SyntheticPhantom {
        SyntheticPhantom {
            width_px: 1200,
            height_px: 800,
            mm_per_px: 0.1,
            tubes: vec![narrowing_tube()],
            lumen_bright: false,
        }
    }

    /// The short tortuous segment: straight in from the left border, three 6 mm bends
    /// (−120°, +240°, −120°), straight out through the right border; a 5 mm lumen. About
    /// 50 mm of it lies within 14 mm of the image centre, so the default robot's whole
    /// 25 mm free part fits inside the default electromagnet's 15 mm sphere (less its
    /// 1 mm margin) over some 25 mm of insertion.
    pub fn tortuous_tube() -> Tube {
        let r = 6.0;
        Tube::from_pieces(
            [-23.0, 9.0],
            0.0,
            &[
                Piece::Straight(13.0),
                Piece::Arc {
                    radius_mm: r,
                    turn_deg: -120.0,
                },
                Piece::Arc {
                    radius_mm: r,
                    turn_deg: 240.0,
                },
                Piece::Arc {
                    radius_mm: r,
                    turn_deg: -120.0,
                },
                Piece::Straight(13.0),
            ],
            2.5,
        )
    }

    /// The tortuous segment in a 40 mm × 30 mm, 0.1 mm/px image (`tortuous.png`).
    pub fn tortuous() -> SyntheticPhantom {
        SyntheticPhantom {
            width_px: 400,
            height_px: 300,
            mm_per_px: 0.1,
            tubes: vec![tortuous_tube()],
            lumen_bright: true,
        }
    }

    /// The print photographed for `photo.jpg`: the serpentine at 0.125 mm/px (960 px).
    pub fn photo_print() -> SyntheticPhantom {
        SyntheticPhantom {
            width_px: 960,
            height_px: 960,
            mm_per_px: 0.125,
            tubes: vec![serpentine_tube(3.0)],
            lumen_bright: true,
        }
    }
}
