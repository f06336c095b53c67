//! A picture of what the extractor saw: lumen tinted, walls, skeleton and chosen
//! centerline drawn over the image.

use image::{Rgb, RgbImage};
use imageproc::drawing::draw_line_segment_mut;

use super::Phantom;

/// Draws the overlay at the image's resolution.
pub(super) fn draw(ph: &Phantom) -> RgbImage {
    let f = &ph.frame;
    let (w, h) = (f.width as u32, f.height as u32);
    let p = f.pad;
    let mut img = RgbImage::from_fn(w, h, |x, y| {
        let g = ph.gray.get_pixel(x, y)[0] as f32 * 0.7;
        if ph.mask.at(x as usize + p, y as usize + p) != 0 {
            Rgb([
                g as u8,
                (g + 60.0).min(255.0) as u8,
                (g + 60.0).min(255.0) as u8,
            ])
        } else {
            Rgb([g as u8, g as u8, g as u8])
        }
    });
    let to_img = |q: &nalgebra::Point2<f64>| {
        let a = f.to_px(q);
        ((a[0] - p as f64) as f32, (a[1] - p as f64) as f32)
    };
    for wall in ph.walls() {
        for s in wall.segments() {
            let a = to_img(&nalgebra::Point2::new(s.a.x, s.a.y));
            let b = to_img(&nalgebra::Point2::new(s.b.x, s.b.y));
            draw_line_segment_mut(&mut img, a, b, Rgb([255, 60, 40]));
        }
    }
    for q in &ph.skeleton {
        let (x, y) = (q[0] as i64 - p as i64, q[1] as i64 - p as i64);
        if x >= 0 && y >= 0 && (x as u32) < w && (y as u32) < h {
            img.put_pixel(x as u32, y as u32, Rgb([255, 220, 0]));
        }
    }
    for s in ph.path_px.windows(2) {
        let a = ((s[0][0] - p as f64) as f32, (s[0][1] - p as f64) as f32);
        let b = ((s[1][0] - p as f64) as f32, (s[1][1] - p as f64) as f32);
        draw_line_segment_mut(&mut img, a, b, Rgb([0, 200, 80]));
    }
    let pts = ph.centerline.points();
    for s in pts.windows(2) {
        draw_line_segment_mut(&mut img, to_img(&s[0]), to_img(&s[1]), Rgb([40, 120, 255]));
    }
    img
}
