//! Background correction: the robot's relative darkness against the lumen behind it.
//!
//! The contrast of a pixel is `(b − f) / b`, clamped to [0, 1], with `f` the smoothed
//! frame and `b` the background: the phantom image without the robot if one is given
//! (same camera and lighting, so walls and uneven light cancel), else a large-scale
//! estimate from the frame itself (a grey closing that removes dark structures narrower
//! than the robot plus its blur). A ratio rather than a difference, so a multiplicative
//! light fall-off across the phantom does not change the robot's contrast.

use image::{GrayImage, ImageBuffer, Luma};

/// A single-channel f32 image.
pub type FloatImage = ImageBuffer<Luma<f32>, Vec<f32>>;

/// What the robot is compared with.
#[derive(Debug, Clone, Copy)]
pub enum Background<'a> {
    /// The phantom image without the robot, on the same pixel grid as the frame.
    Image(&'a GrayImage),
    /// Estimate it from the frame by a grey closing of this radius (pixels).
    Closing {
        /// Half side of the square structuring element, pixels.
        radius_px: usize,
    },
}

fn to_float(img: &GrayImage) -> FloatImage {
    FloatImage::from_fn(img.width(), img.height(), |c, r| {
        Luma([f32::from(img.get_pixel(c, r)[0])])
    })
}

fn blur(img: &FloatImage, sigma: f64) -> FloatImage {
    if sigma > 0.0 {
        imageproc::filter::gaussian_blur_f32(img, sigma as f32)
    } else {
        img.clone()
    }
}

/// Running max (or min with `max = false`) over windows of 2r+1 samples, edges clamped.
///
/// Hand-written because imageproc's grey morphology costs O(k²) per pixel on u8; this is
/// the van Herk / Gil-Werman O(1)-per-sample recursion, applied separably.
fn running_extreme(line: &[f32], r: usize, max: bool, out: &mut [f32]) {
    let n = line.len();
    let k = 2 * r + 1;
    let pick = |a: f32, b: f32| if max { a.max(b) } else { a.min(b) };
    let padded: Vec<f32> = (0..n + 2 * r)
        .map(|i| line[i.saturating_sub(r).min(n - 1)])
        .collect();
    let m = padded.len();
    let (mut g, mut h) = (padded.clone(), padded.clone());
    for i in 1..m {
        if i % k != 0 {
            g[i] = pick(g[i - 1], padded[i]);
        }
    }
    for i in (0..m - 1).rev() {
        if (i + 1) % k != 0 {
            h[i] = pick(h[i + 1], padded[i]);
        }
    }
    for (i, o) in out.iter_mut().enumerate() {
        // Window [i, i + 2r] of the padded line.
        *o = pick(h[i], g[i + 2 * r]);
    }
}

fn separable_extreme(img: &FloatImage, r: usize, max: bool) -> FloatImage {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let mut tmp = vec![0.0f32; w * h];
    let src = img.as_raw();
    for row in 0..h {
        running_extreme(
            &src[row * w..(row + 1) * w],
            r,
            max,
            &mut tmp[row * w..(row + 1) * w],
        );
    }
    let mut out = vec![0.0f32; w * h];
    let (mut col_in, mut col_out) = (vec![0.0f32; h], vec![0.0f32; h]);
    for c in 0..w {
        for row in 0..h {
            col_in[row] = tmp[row * w + c];
        }
        running_extreme(&col_in, r, max, &mut col_out);
        for row in 0..h {
            out[row * w + c] = col_out[row];
        }
    }
    FloatImage::from_raw(w as u32, h as u32, out).expect("size matches")
}

/// Grey closing (max filter, then min filter) with a (2r+1)² square.
///
/// ```
/// use magplan::measure::contrast::{FloatImage, grey_closing};
/// // A dark 3-pixel line on a bright field disappears under a radius-3 closing.
/// let img = FloatImage::from_fn(20, 20, |c, _| image::Luma([if (8..11).contains(&c) { 10.0 } else { 200.0 }]));
/// let closed = grey_closing(&img, 3);
/// assert!(closed.pixels().all(|p| p[0] == 200.0));
/// ```
pub fn grey_closing(img: &FloatImage, radius_px: usize) -> FloatImage {
    separable_extreme(&separable_extreme(img, radius_px, true), radius_px, false)
}

/// The frame's exposure relative to the background: the median of f/b over every 7th
/// pixel of the brighter part of the background (the robot covers too few to move it).
fn exposure(f: &FloatImage, b: &FloatImage) -> f32 {
    let bright = 0.25 * b.as_raw().iter().copied().fold(0.0f32, f32::max);
    let mut ratios: Vec<f32> = f
        .as_raw()
        .iter()
        .zip(b.as_raw())
        .step_by(7)
        .filter(|(_, bv)| **bv > bright.max(1.0))
        .map(|(fv, bv)| fv / bv)
        .collect();
    if ratios.is_empty() {
        return 1.0;
    }
    let mid = ratios.len() / 2;
    *ratios.select_nth_unstable_by(mid, f32::total_cmp).1
}

/// The contrast image of `frame` against `background` after Gaussian smoothing with
/// `sigma_px` (pixels; 0 for none). A background image must match the frame's size; the
/// frame's overall exposure is matched to it first (a camera's auto-exposure or a lamp
/// that changed between the two pictures).
pub fn contrast(frame: &GrayImage, background: Background<'_>, sigma_px: f64) -> FloatImage {
    let f = blur(&to_float(frame), sigma_px);
    let b = match background {
        Background::Image(bg) => {
            let b = blur(&to_float(bg), sigma_px);
            let gain = exposure(&f, &b);
            FloatImage::from_fn(b.width(), b.height(), |c, r| {
                Luma([b.get_pixel(c, r)[0] * gain])
            })
        }
        Background::Closing { radius_px } => {
            blur(&grey_closing(&f, radius_px), 0.5 * radius_px as f64)
        }
    };
    let floor = 1.0f32;
    FloatImage::from_fn(f.width(), f.height(), |c, r| {
        let (fv, bv) = (f.get_pixel(c, r)[0], b.get_pixel(c, r)[0]);
        Luma([((bv - fv) / bv.max(floor)).clamp(0.0, 1.0)])
    })
}

/// Bilinear sample of a float image at continuous pixel coordinates; 0 outside.
pub(crate) fn sample(img: &FloatImage, u: f64, v: f64) -> f64 {
    let (w, h) = (f64::from(img.width()), f64::from(img.height()));
    if !(u >= 0.0 && v >= 0.0 && u <= w - 1.0 && v <= h - 1.0) {
        return 0.0;
    }
    super::pixels::bilinear(img.width(), img.height(), u, v, |c, r| {
        f64::from(img.get_pixel(c, r)[0])
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn slow_extreme(line: &[f32], r: usize, max: bool) -> Vec<f32> {
        let n = line.len() as isize;
        (0..n)
            .map(|i| {
                let vals =
                    (i - r as isize..=i + r as isize).map(|j| line[j.clamp(0, n - 1) as usize]);
                if max {
                    vals.fold(f32::MIN, f32::max)
                } else {
                    vals.fold(f32::MAX, f32::min)
                }
            })
            .collect()
    }

    proptest! {
        #[test]
        fn running_extreme_matches_the_plain_window(line in prop::collection::vec(-100.0f32..100.0, 1..60), r in 0usize..9, max: bool) {
            let mut out = vec![0.0; line.len()];
            running_extreme(&line, r, max, &mut out);
            prop_assert_eq!(out, slow_extreme(&line, r, max));
        }
    }

    #[test]
    fn contrast_cancels_a_light_gradient() {
        let light = |c: u32| 0.5 + 0.5 * f64::from(c) / 100.0;
        let bg = GrayImage::from_fn(100, 40, |c, _| Luma([(200.0 * light(c)) as u8]));
        let frame = GrayImage::from_fn(100, 40, |c, r| {
            let dark = if (18..24).contains(&r) { 0.25 } else { 1.0 };
            Luma([(200.0 * light(c) * dark) as u8])
        });
        for background in [Background::Image(&bg), Background::Closing { radius_px: 8 }] {
            let k = contrast(&frame, background, 0.0);
            for c in [10, 50, 90] {
                assert!(
                    (k.get_pixel(c, 20)[0] - 0.75).abs() < 0.02,
                    "{}",
                    k.get_pixel(c, 20)[0]
                );
                assert!(k.get_pixel(c, 5)[0] < 0.02);
            }
        }
    }
}
