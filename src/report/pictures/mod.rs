//! Plan pictures: the overview (phantom, predicted shapes, magnets, field arrows), the
//! clearance plot (minimum wall distance per step, as seed 000 Fig. 11) and one picture
//! per step. Everything is drawn in the phantom frame (mm) through a [`View`].
//!
//! Text uses DejaVu Sans Mono (Bitstream Vera licence, `assets/fonts/DejaVu-LICENSE.txt`),
//! embedded so pictures look the same on every machine.

use ab_glyph::{FontRef, PxScale};
use image::{GrayImage, Rgb, RgbImage};
use imageproc::drawing::{
    draw_filled_circle_mut, draw_filled_rect_mut, draw_line_segment_mut, draw_polygon_mut,
    draw_text_mut, text_size,
};
use imageproc::point::Point;
use imageproc::rect::Rect;

use super::plan_file::{PlanFile, PlanMagnet, PlanStep};

mod clearance;
mod overview;
mod step;

pub use clearance::clearance_picture;
pub use overview::overview_picture;
pub use step::step_picture;

static FONT_BYTES: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSansMono.ttf");

fn font() -> FontRef<'static> {
    FontRef::try_from_slice(FONT_BYTES).expect("the embedded font parses")
}

/// A colour per step, cycling (a qualitative palette, Tableau 10).
pub const PALETTE: [Rgb<u8>; 10] = [
    Rgb([31, 119, 180]),
    Rgb([255, 127, 14]),
    Rgb([44, 160, 44]),
    Rgb([214, 39, 40]),
    Rgb([148, 103, 189]),
    Rgb([140, 86, 75]),
    Rgb([227, 119, 194]),
    Rgb([127, 127, 127]),
    Rgb([188, 189, 34]),
    Rgb([23, 190, 207]),
];

const BLACK: Rgb<u8> = Rgb([0, 0, 0]);
const WHITE: Rgb<u8> = Rgb([255, 255, 255]);
/// The per-depth bound's colour on the clearance plot.
const BOUND_BLUE: Rgb<u8> = Rgb([31, 80, 200]);
/// The robust figures' colour on the clearance plot and the worst cases' shapes on the
/// step pictures.
const ROBUST_ORANGE: Rgb<u8> = Rgb([230, 120, 10]);
/// Shapes that rest on a wall.
const CONTACT: Rgb<u8> = Rgb([220, 20, 20]);

/// The map from the phantom frame (mm) to the picture's pixels: a window
/// `[x_min, x_max] × [y_min, y_max]` drawn at `mm_per_px`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// Left edge.
    pub x_min_mm: f64,
    /// Top edge.
    pub y_max_mm: f64,
    /// Picture width.
    pub width_px: u32,
    /// Picture height.
    pub height_px: u32,
    /// Scale.
    pub mm_per_px: f64,
}

impl View {
    /// A view of the rectangle `[x0, x1] × [y0, y1]` (mm) at `mm_per_px`.
    pub fn of_rect(x0: f64, x1: f64, y0: f64, y1: f64, mm_per_px: f64) -> Self {
        Self {
            x_min_mm: x0,
            y_max_mm: y1,
            width_px: ((x1 - x0) / mm_per_px).ceil().max(1.0) as u32,
            height_px: ((y1 - y0) / mm_per_px).ceil().max(1.0) as u32,
            mm_per_px,
        }
    }

    /// Pixel coordinates (col, row as floats) of a phantom-frame point.
    ///
    /// ```
    /// use magplan::report::pictures::View;
    /// let v = View::of_rect(-10.0, 10.0, -5.0, 5.0, 0.5);
    /// assert_eq!(v.to_px([-10.0, 5.0]), (0.0, 0.0));
    /// assert_eq!(v.to_px([0.0, 0.0]), (20.0, 10.0));
    /// ```
    pub fn to_px(&self, p: [f64; 2]) -> (f32, f32) {
        (
            ((p[0] - self.x_min_mm) / self.mm_per_px) as f32,
            ((self.y_max_mm - p[1]) / self.mm_per_px) as f32,
        )
    }

    /// The phantom-frame point at the centre of pixel (col, row).
    pub fn to_mm(&self, col: u32, row: u32) -> [f64; 2] {
        [
            self.x_min_mm + (col as f64 + 0.5) * self.mm_per_px,
            self.y_max_mm - (row as f64 + 0.5) * self.mm_per_px,
        ]
    }

    /// A blank white picture of this view.
    pub fn blank(&self) -> RgbImage {
        RgbImage::from_pixel(self.width_px, self.height_px, WHITE)
    }
}

/// The phantom behind the drawings: its grey image and scale (SPEC §2 pixel convention).
#[derive(Debug, Clone, Copy)]
pub struct Backdrop<'a> {
    /// The phantom image (or its lumen mask).
    pub image: &'a GrayImage,
    /// Its scale.
    pub mm_per_px: f64,
}

impl Backdrop<'_> {
    /// Width and height of the phantom in mm.
    pub fn size_mm(&self) -> (f64, f64) {
        (
            self.image.width() as f64 * self.mm_per_px,
            self.image.height() as f64 * self.mm_per_px,
        )
    }

    /// Paints the phantom into `img` (nearest neighbour, lightened so drawings stand out);
    /// outside the phantom stays as it is.
    pub fn paint(&self, img: &mut RgbImage, view: &View) {
        let (w, h) = (self.image.width() as f64, self.image.height() as f64);
        for row in 0..view.height_px {
            for col in 0..view.width_px {
                let [x, y] = view.to_mm(col, row);
                let c = (x / self.mm_per_px + w / 2.0).floor();
                let r = (h / 2.0 - y / self.mm_per_px).floor();
                if c >= 0.0 && r >= 0.0 && c < w && r < h {
                    let v = self.image.get_pixel(c as u32, r as u32).0[0] as u16;
                    let g = (120 + v * 135 / 255) as u8;
                    img.put_pixel(col, row, Rgb([g, g, g]));
                }
            }
        }
    }
}

/// Draws a polyline of phantom-frame points, `width_px` thick.
pub fn draw_polyline_mm(
    img: &mut RgbImage,
    view: &View,
    pts: &[[f64; 2]],
    color: Rgb<u8>,
    width_px: f32,
) {
    for w in pts.windows(2) {
        draw_thick_segment(img, view.to_px(w[0]), view.to_px(w[1]), color, width_px);
    }
}

/// The drawn width of the robot's shapes, mm (the default tip's diameter).
const ROBOT_WIDTH_MM: f64 = 0.6;

/// Draws a robot's centerline (phantom-frame points) at the robot's width.
fn draw_robot_mm(img: &mut RgbImage, view: &View, centerline_mm: &[[f64; 2]], color: Rgb<u8>) {
    let width_px = ROBOT_WIDTH_MM as f32 / view.mm_per_px as f32;
    draw_polyline_mm(img, view, centerline_mm, color, width_px);
}

/// A segment of a given thickness: a filled quad with round caps.
pub fn draw_thick_segment(
    img: &mut RgbImage,
    a: (f32, f32),
    b: (f32, f32),
    color: Rgb<u8>,
    width_px: f32,
) {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len = (dx * dx + dy * dy).sqrt();
    let r = (width_px / 2.0).max(0.5);
    if width_px <= 1.5 || len < 1.0 {
        draw_line_segment_mut(img, a, b, color);
        if width_px > 1.5 {
            draw_filled_circle_mut(img, (a.0 as i32, a.1 as i32), r as i32, color);
        }
        return;
    }
    let (nx, ny) = (-dy / len * r, dx / len * r);
    let quad = [
        Point::new((a.0 + nx).round() as i32, (a.1 + ny).round() as i32),
        Point::new((b.0 + nx).round() as i32, (b.1 + ny).round() as i32),
        Point::new((b.0 - nx).round() as i32, (b.1 - ny).round() as i32),
        Point::new((a.0 - nx).round() as i32, (a.1 - ny).round() as i32),
    ];
    if quad[0] != quad[3] && quad[0] != quad[1] {
        draw_polygon_mut(img, &quad, color);
    }
    for p in [a, b] {
        draw_filled_circle_mut(
            img,
            (p.0.round() as i32, p.1.round() as i32),
            r.round() as i32,
            color,
        );
    }
}

/// An arrow from `from_mm` along `vec_mm` (both in mm).
pub fn draw_arrow_mm(
    img: &mut RgbImage,
    view: &View,
    from_mm: [f64; 2],
    vec_mm: [f64; 2],
    color: Rgb<u8>,
) {
    let to = [from_mm[0] + vec_mm[0], from_mm[1] + vec_mm[1]];
    let (a, b) = (view.to_px(from_mm), view.to_px(to));
    draw_thick_segment(img, a, b, color, 2.0);
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len = (dx * dx + dy * dy).sqrt();
    if len < 2.0 {
        return;
    }
    let head = (len * 0.35).min(10.0);
    let (ux, uy) = (dx / len, dy / len);
    let tri = [
        Point::new(b.0.round() as i32, b.1.round() as i32),
        Point::new(
            (b.0 - ux * head - uy * head * 0.5).round() as i32,
            (b.1 - uy * head + ux * head * 0.5).round() as i32,
        ),
        Point::new(
            (b.0 - ux * head + uy * head * 0.5).round() as i32,
            (b.1 - uy * head - ux * head * 0.5).round() as i32,
        ),
    ];
    if tri[0] != tri[2] && tri[0] != tri[1] && tri[1] != tri[2] {
        draw_polygon_mut(img, &tri, color);
    }
}

/// A cylinder magnet seen from above: a `length × diameter` rectangle along its
/// direction, the north half dark red and the south half blue.
pub fn draw_magnet(img: &mut RgbImage, view: &View, m: &PlanMagnet) {
    let c = [m.center_mm[0], m.center_mm[1]];
    let n = (m.direction[0].hypot(m.direction[1])).max(1e-12);
    let u = [m.direction[0] / n, m.direction[1] / n];
    let v = [-u[1], u[0]];
    let (hl, hd) = (m.length_mm / 2.0, m.diameter_mm / 2.0);
    let corner = |a: f64, b: f64| {
        let p = view.to_px([c[0] + u[0] * a + v[0] * b, c[1] + u[1] * a + v[1] * b]);
        Point::new(p.0.round() as i32, p.1.round() as i32)
    };
    for (lo, hi, col) in [
        (-hl, 0.0, Rgb([40, 80, 200])),
        (0.0, hl, Rgb([200, 30, 30])),
    ] {
        let q = [
            corner(lo, -hd),
            corner(hi, -hd),
            corner(hi, hd),
            corner(lo, hd),
        ];
        if q[0] != q[3] && q[0] != q[1] {
            draw_polygon_mut(img, &q, col);
        }
    }
}

/// Text at pixel (x, y), `size_px` high.
pub fn draw_label(img: &mut RgbImage, x: i32, y: i32, size_px: f32, color: Rgb<u8>, text: &str) {
    draw_text_mut(img, color, x, y, PxScale::from(size_px), &font(), text);
}

/// Width and height in pixels of a label.
pub fn label_size(size_px: f32, text: &str) -> (u32, u32) {
    text_size(PxScale::from(size_px), &font(), text)
}

/// The in-plane field of one step at a point (mm → mT), for field arrows.
pub type FieldAt<'a> = dyn Fn(&PlanStep, [f64; 2]) -> [f64; 2] + Sync + 'a;

/// Settings of the plan pictures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PictureSettings {
    /// Scale of the overview and step pictures.
    pub mm_per_px: f64,
    /// Margin around the phantom (magnets may sit outside it).
    pub margin_mm: f64,
    /// Spacing of the field-arrow grid on step pictures.
    pub arrow_spacing_mm: f64,
    /// Arrow length per mT (capped at the spacing).
    pub arrow_mm_per_mt: f64,
}

impl Default for PictureSettings {
    fn default() -> Self {
        Self {
            mm_per_px: 0.1,
            margin_mm: 30.0,
            arrow_spacing_mm: 6.0,
            arrow_mm_per_mt: 1.0,
        }
    }
}

fn plan_view(backdrop: &Backdrop, plan: &PlanFile, settings: &PictureSettings) -> View {
    let (w, h) = backdrop.size_mm();
    let (mut x0, mut x1, mut y0, mut y1) = (-w / 2.0, w / 2.0, -h / 2.0, h / 2.0);
    for m in plan.steps.iter().flat_map(|s| &s.magnets) {
        x0 = x0.min(m.center_mm[0] - 8.0);
        x1 = x1.max(m.center_mm[0] + 8.0);
        y0 = y0.min(m.center_mm[1] - 8.0);
        y1 = y1.max(m.center_mm[1] + 8.0);
    }
    let m = settings.margin_mm;
    View::of_rect(
        x0.max(-w / 2.0 - m),
        x1.min(w / 2.0 + m),
        y0.max(-h / 2.0 - m),
        y1.min(h / 2.0 + m),
        settings.mm_per_px,
    )
}

/// The view of a plan picture and a blank picture with the phantom painted in.
fn canvas(backdrop: &Backdrop, plan: &PlanFile, settings: &PictureSettings) -> (View, RgbImage) {
    let view = plan_view(backdrop, plan, settings);
    let mut img = view.blank();
    backdrop.paint(&mut img, &view);
    (view, img)
}

fn arrow(field_mt: [f64; 2], settings: &PictureSettings) -> [f64; 2] {
    let mag = field_mt[0].hypot(field_mt[1]);
    if mag == 0.0 {
        return [0.0, 0.0];
    }
    let len = (mag * settings.arrow_mm_per_mt).min(settings.arrow_spacing_mm * 0.9);
    [field_mt[0] / mag * len, field_mt[1] / mag * len]
}

/// Hatches the rig's keep-out band on a phantom image (SPEC §3): the pixels outside the
/// lumen within `thickness_m` of it, where no magnet below the phantom's top may reach.
/// `wall_distance` is the phantom's signed wall distance (m, positive inside), `mm_per_px`
/// the image's scale; the image's centre is the frame's origin (SPEC §2). Every fourth
/// diagonal is drawn mid-grey, visible on a bright or a dark background, and the image
/// beneath shows through the rest.
///
/// ```
/// use image::GrayImage;
/// use magplan::report::pictures::hatch_keep_out;
/// // A lumen: the band |y| < 3 mm across a 20 × 20 mm image at 0.1 mm/px.
/// let mut img = GrayImage::new(200, 200);
/// hatch_keep_out(&mut img, 0.1, 1.5e-3, &|p| 3e-3 - p.y.abs());
/// let marked = img.pixels().filter(|p| p.0[0] == 128).count();
/// assert!(marked > 0 && marked < 2 * 15 * 200 / 2);
/// ```
pub fn hatch_keep_out(
    img: &mut GrayImage,
    mm_per_px: f64,
    thickness_m: f64,
    wall_distance: &(dyn Fn(&nalgebra::Point2<f64>) -> f64 + Sync),
) {
    let (w, h) = img.dimensions();
    let s = mm_per_px * 1e-3;
    for (i, j, px) in img.enumerate_pixels_mut() {
        if (i + j) % 4 != 0 {
            continue;
        }
        let p = nalgebra::Point2::new(
            (i as f64 + 0.5 - w as f64 / 2.0) * s,
            (h as f64 / 2.0 - j as f64 - 0.5) * s,
        );
        let d = wall_distance(&p);
        if d < 0.0 && d >= -thickness_m {
            px.0[0] = 128;
        }
    }
}

/// Encodes a picture as PNG bytes.
pub fn png_bytes(img: &RgbImage) -> Result<Vec<u8>, image::ImageError> {
    let mut buf = std::io::Cursor::new(Vec::new());
    img.write_to(&mut buf, image::ImageFormat::Png)?;
    Ok(buf.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::plan_file::tests::example;

    fn backdrop_image() -> GrayImage {
        // A 120 × 80 mm dark phantom with a bright horizontal lumen 6 mm wide at 1 mm/px.
        GrayImage::from_fn(120, 80, |_, r| {
            image::Luma([if (37..43).contains(&r) { 255 } else { 0 }])
        })
    }

    #[test]
    fn the_backdrop_lands_where_the_spec_frame_says() {
        let img = backdrop_image();
        let b = Backdrop {
            image: &img,
            mm_per_px: 1.0,
        };
        let view = View::of_rect(-70.0, 70.0, -50.0, 50.0, 0.5);
        let mut out = view.blank();
        b.paint(&mut out, &view);
        // y = 0 is in the lumen (bright), y = 10 is not (dark), x = 65 outside (white).
        let px = |x: f64, y: f64| {
            let (c, r) = view.to_px([x, y]);
            out.get_pixel(c as u32, r as u32).0[0]
        };
        assert_eq!(px(0.0, 0.2), 255);
        assert_eq!(px(0.0, 10.0), 120);
        assert_eq!(px(65.0, 0.0), 255);
    }

    #[test]
    fn pictures_show_the_shapes_and_magnets() {
        let img = backdrop_image();
        let b = Backdrop {
            image: &img,
            mm_per_px: 1.0,
        };
        let plan = example();
        let field = |_: &PlanStep, _: [f64; 2]| [1.0, 0.0];
        let settings = PictureSettings::default();
        let ov = overview_picture(&b, &plan, &field, &settings);
        let view = plan_view(&b, &plan, &settings);
        // The magnet's north half (red) is at its centre + 1.75 mm along its direction.
        let (c, r) = view.to_px([10.0 + 0.6 * 1.75, -20.0 + 0.8 * 1.75]);
        assert_eq!(ov.get_pixel(c as u32, r as u32), &Rgb([200, 30, 30]));
        // The last sample's shape is drawn in step 2's colour over the lumen.
        let (c, r) = view.to_px([-34.6, 0.005]);
        assert_eq!(ov.get_pixel(c as u32, r as u32), &PALETTE[1]);
        let st = step_picture(&b, &plan, 0, &field, &settings);
        assert_eq!(st.dimensions(), ov.dimensions());
        let clear = clearance_picture(&plan, &[3.0, 3.0]);
        assert!(png_bytes(&clear).unwrap().starts_with(b"\x89PNG"));
        // A step that crosses the wall shows below zero.
        let mut bad = plan.clone();
        bad.steps[1].min_wall_distance_mm = -4.0;
        let low = clearance_picture(&bad, &[3.0, 3.0]);
        let below = (380..470).any(|r| low.get_pixel(600, r) == &PALETTE[1]);
        assert!(below, "the negative bar is drawn below the zero line");
        // The bound (2.9 mm in the example) is drawn as a blue line.
        let blue = clear.pixels().filter(|p| **p == BOUND_BLUE).count();
        assert!(blue > 500, "{blue}");
        // The robust minima (1.25 mm in the example) as orange lines, and the worst
        // case's shape on the step picture.
        let orange = clear.pixels().filter(|p| **p == ROBUST_ORANGE).count();
        assert!(orange > 500, "{orange}");
        let (c, r) = view.to_px([-34.6, 0.2]);
        assert_eq!(st.get_pixel(c as u32, r as u32), &ROBUST_ORANGE);
        let mut plain = plan.clone();
        for s in &mut plain.steps {
            s.robust_min_wall_distance_mm = None;
        }
        plain.summary.robust_mean_min_wall_distance_mm = None;
        let none = clearance_picture(&plain, &[3.0, 3.0]);
        let orange = none.pixels().filter(|p| **p == ROBUST_ORANGE).count();
        assert_eq!(orange, 0, "no robust figures, no orange");
        // The first bar is step 1's colour.
        let coloured = clear.pixels().filter(|p| **p == PALETTE[0]).count();
        assert!(coloured > 1000, "{coloured}");
    }
}
