//! A picture of the measurement: the registered frame with the measured centerline
//! (green), its polynomial fit on the free part (yellow), the predicted shape (magenta),
//! the base (cyan), the tip (green) and the point nearest the wall (red). The prediction
//! is drawn wide underneath, so it shows as a magenta halo where it agrees.

use image::{GrayImage, Rgb, RgbImage};
use imageproc::drawing::{draw_antialiased_line_segment_mut, draw_hollow_circle_mut};
use imageproc::pixelops::interpolate;
use nalgebra::Point2;

use super::{Measurement, PixelFrame};

/// Colours of the picture.
pub const MEASURED: Rgb<u8> = Rgb([40, 220, 60]);
/// Polynomial fit.
pub const FITTED: Rgb<u8> = Rgb([250, 210, 30]);
/// Predicted shape.
pub const PREDICTED: Rgb<u8> = Rgb([230, 40, 220]);
/// Base marker.
pub const BASE: Rgb<u8> = Rgb([40, 200, 240]);
/// Nearest-wall marker.
pub const WALL: Rgb<u8> = Rgb([240, 40, 40]);

/// Draws a polyline `width` pixels wide (parallel anti-aliased lines).
fn polyline(img: &mut RgbImage, px: &PixelFrame, pts: &[Point2<f64>], colour: Rgb<u8>, width: i32) {
    let q: Vec<(i32, i32)> = pts
        .iter()
        .map(|p| {
            let [c, r] = px.to_px(p);
            (c.round() as i32, r.round() as i32)
        })
        .collect();
    let half = width / 2;
    for d in -half..=half {
        for w in q.windows(2) {
            // Offset across the segment's dominant direction.
            let (dx, dy) = (w[1].0 - w[0].0, w[1].1 - w[0].1);
            let (ox, oy) = if dx.abs() >= dy.abs() { (0, d) } else { (d, 0) };
            let a = (w[0].0 + ox, w[0].1 + oy);
            let b = (w[1].0 + ox, w[1].1 + oy);
            draw_antialiased_line_segment_mut(img, a, b, colour, interpolate);
        }
    }
}

fn marker(img: &mut RgbImage, px: &PixelFrame, p: &Point2<f64>, radius: i32, colour: Rgb<u8>) {
    let [c, r] = px.to_px(p);
    draw_hollow_circle_mut(img, (c.round() as i32, r.round() as i32), radius, colour);
}

/// Draws `m` (and `predicted`, a centerline in m) over `frame`.
pub fn picture(
    frame: &GrayImage,
    px: &PixelFrame,
    m: &Measurement,
    predicted: Option<&[Point2<f64>]>,
) -> RgbImage {
    let mut img = RgbImage::from_fn(frame.width(), frame.height(), |c, r| {
        let v = frame.get_pixel(c, r)[0];
        Rgb([v, v, v])
    });
    let radius = ((1e-3 / px.m_per_px()).round() as i32).max(3);
    if let Some(p) = predicted {
        // Wide, under the others: a magenta halo where the prediction is right.
        polyline(&mut img, px, p, PREDICTED, 2 * radius / 3 + 1);
    }
    polyline(&mut img, px, &m.robot.centerline, MEASURED, 1);
    polyline(&mut img, px, &m.free.fitted, FITTED, 1);
    marker(&mut img, px, &m.free.base, radius, BASE);
    marker(&mut img, px, &m.tip(), radius, MEASURED);
    if let Some(w) = &m.wall {
        marker(&mut img, px, &w.at, radius, WALL);
    }
    img
}
