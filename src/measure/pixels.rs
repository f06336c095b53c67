//! The pixel grid of a phantom image and its mapping to the phantom frame (SPEC §2).

use nalgebra::Point2;

/// A `width` × `height` pixel grid at `mm_per_px`: pixel (col, row), row 0 at the top,
/// has its centre at x = (col + 0.5 − W/2)·mm_per_px, y = (H/2 − row − 0.5)·mm_per_px.
///
/// Continuous pixel coordinates put pixel (col, row)'s centre at (col, row).
///
/// ```
/// use magplan::measure::PixelFrame;
/// let f = PixelFrame { width: 200, height: 100, mm_per_px: 0.1 };
/// let p = f.to_m(0.0, 0.0);
/// assert!((p.x + 9.95e-3).abs() < 1e-15 && (p.y - 4.95e-3).abs() < 1e-15);
/// let q = f.to_px(&p);
/// assert!(q[0].abs() < 1e-9 && q[1].abs() < 1e-9);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelFrame {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Scale, mm per pixel.
    pub mm_per_px: f64,
}

impl PixelFrame {
    /// The default scale of SPEC §3: the image is 120 mm wide.
    pub fn default_scale(width: u32, height: u32) -> PixelFrame {
        PixelFrame {
            width,
            height,
            mm_per_px: 120.0 / f64::from(width.max(1)),
        }
    }

    /// Metres per pixel.
    pub fn m_per_px(&self) -> f64 {
        self.mm_per_px * 1e-3
    }

    /// Phantom-frame point (m) of continuous pixel coordinates (col, row).
    pub fn to_m(&self, col: f64, row: f64) -> Point2<f64> {
        let s = self.m_per_px();
        Point2::new(
            (col + 0.5 - 0.5 * f64::from(self.width)) * s,
            (0.5 * f64::from(self.height) - row - 0.5) * s,
        )
    }

    /// Continuous pixel coordinates [col, row] of a phantom-frame point (m).
    pub fn to_px(&self, p: &Point2<f64>) -> [f64; 2] {
        let s = self.m_per_px();
        [
            p.x / s + 0.5 * f64::from(self.width) - 0.5,
            0.5 * f64::from(self.height) - 0.5 - p.y / s,
        ]
    }

    /// Distance (pixels) from continuous coordinates to the nearest image edge; negative
    /// outside the image.
    pub fn border_distance_px(&self, q: [f64; 2]) -> f64 {
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        (q[0] + 0.5)
            .min(w - 0.5 - q[0])
            .min(q[1] + 0.5)
            .min(h - 0.5 - q[1])
    }
}

/// Bilinear interpolation of `g(col, row)` on a `w` × `h` grid at continuous coordinates,
/// clamped to the grid.
pub(crate) fn bilinear(w: u32, h: u32, u: f64, v: f64, g: impl Fn(u32, u32) -> f64) -> f64 {
    let (w, h) = (i64::from(w), i64::from(h));
    let u = u.clamp(0.0, (w - 1) as f64);
    let v = v.clamp(0.0, (h - 1) as f64);
    let (c0, r0) = (u.floor() as i64, v.floor() as i64);
    let (c1, r1) = ((c0 + 1).min(w - 1), (r0 + 1).min(h - 1));
    let (fu, fv) = (u - c0 as f64, v - r0 as f64);
    let at = |c: i64, r: i64| g(c as u32, r as u32);
    let top = at(c0, r0) * (1.0 - fu) + at(c1, r0) * fu;
    let bot = at(c0, r1) * (1.0 - fu) + at(c1, r1) * fu;
    top * (1.0 - fv) + bot * fv
}
