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

static FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSansMono.ttf");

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

/// The overview: the phantom with each step's last predicted shape in the step's colour,
/// its magnets, and an arrow of the field at the middle of the free part.
pub fn overview_picture(
    backdrop: &Backdrop,
    plan: &PlanFile,
    field_at: &FieldAt,
    settings: &PictureSettings,
) -> RgbImage {
    let (view, mut img) = canvas(backdrop, plan, settings);
    for (k, step) in plan.steps.iter().enumerate() {
        let col = PALETTE[k % PALETTE.len()];
        if let Some(s) = step.samples.last() {
            draw_polyline_mm(
                &mut img,
                &view,
                &s.centerline_mm,
                col,
                0.6 / view.mm_per_px as f32,
            );
            let mid = s.centerline_mm[s.centerline_mm.len() / 2];
            draw_arrow_mm(
                &mut img,
                &view,
                mid,
                arrow(field_at(step, mid), settings),
                col,
            );
        }
        for m in &step.magnets {
            draw_magnet(&mut img, &view, m);
            let (x, y) = view.to_px([m.center_mm[0], m.center_mm[1]]);
            draw_label(
                &mut img,
                x as i32 + 14,
                y as i32 - 10,
                20.0,
                col,
                &step.index.to_string(),
            );
        }
    }
    let title = format!(
        "{}  {} steps  mean min wall distance {:.2} mm (ideal {:.2})  worst {:.2} mm",
        plan.strategy,
        plan.summary.steps,
        plan.summary.mean_min_wall_distance_mm,
        plan.summary.ideal_mean_min_wall_distance_mm,
        plan.summary.worst_min_wall_distance_mm
    );
    draw_label(&mut img, 10, 8, 24.0, BLACK, &title);
    img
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

/// One step: every sample's shape, the magnets, and the field on a grid of arrows.
pub fn step_picture(
    backdrop: &Backdrop,
    plan: &PlanFile,
    k: usize,
    field_at: &FieldAt,
    settings: &PictureSettings,
) -> RgbImage {
    let (view, mut img) = canvas(backdrop, plan, settings);
    let step = &plan.steps[k];
    let sp = settings.arrow_spacing_mm;
    let (nx, ny) = (
        (view.width_px as f64 * view.mm_per_px / sp) as i64,
        (view.height_px as f64 * view.mm_per_px / sp) as i64,
    );
    for i in 0..=nx {
        for j in 0..=ny {
            let p = [
                view.x_min_mm + (i as f64 + 0.5) * sp,
                view.y_max_mm - (j as f64 + 0.5) * sp,
            ];
            draw_arrow_mm(
                &mut img,
                &view,
                p,
                arrow(field_at(step, p), settings),
                Rgb([90, 140, 90]),
            );
        }
    }
    let col = PALETTE[k % PALETTE.len()];
    for s in &step.samples {
        draw_polyline_mm(
            &mut img,
            &view,
            &s.centerline_mm,
            col,
            0.6 / view.mm_per_px as f32,
        );
    }
    // The worst cases' shapes (plan.json's `robust_centerline_mm`), thin: the envelope of
    // where the robot may lie over the uncertainty set.
    let worst: Vec<&Vec<[f64; 2]>> = step
        .samples
        .iter()
        .filter_map(|s| s.robust_centerline_mm.as_ref())
        .collect();
    for c in &worst {
        draw_polyline_mm(&mut img, &view, c, ROBUST_ORANGE, 1.5);
    }
    // Shapes that rest on a wall, over the others in the contact colour.
    let touching: Vec<f64> = step
        .samples
        .iter()
        .filter_map(|s| s.wall_force_mn)
        .collect();
    for s in step.samples.iter().filter(|s| s.wall_force_mn.is_some()) {
        draw_polyline_mm(
            &mut img,
            &view,
            &s.centerline_mm,
            CONTACT,
            0.3 / view.mm_per_px as f32,
        );
    }
    for m in &step.magnets {
        draw_magnet(&mut img, &view, m);
    }
    let b = step.em_field_mt;
    let contact = if touching.is_empty() {
        String::new()
    } else {
        format!(
            "  {} shapes on a wall (red, {:.3} mN)",
            touching.len(),
            touching.iter().copied().fold(0.0, f64::max)
        )
    };
    if let Some(r) = step.robust_min_wall_distance_mm {
        let sub = format!(
            "orange, thin: the worst case's shape over the uncertainty set at each depth; robust min wall distance {r:.2} mm"
        );
        draw_label(&mut img, 10, 36, 20.0, ROBUST_ORANGE, &sub);
    }
    let title = format!(
        "step {}  insertion {:.1}-{:.1} mm  EM ({:.1}, {:.1}) mT  min wall distance {:.2} mm{contact}",
        step.index,
        step.insertion_mm[0],
        step.insertion_mm[1],
        b[0],
        b[1],
        step.min_wall_distance_mm
    );
    draw_label(&mut img, 10, 8, 24.0, BLACK, &title);
    img
}

/// The clearance plot: a bar per step of its minimum wall distance (seed Fig. 11), the
/// transitions' minimum as black ticks, the ideal per step as a grey line, the per-depth
/// bound (the step's smallest `best_possible_min_wall_distance_mm`) as a blue line, and the
/// mean; where plan.json has them, each step's robust minimum (`robust_min_wall_distance_mm`,
/// SPEC §8) as an orange line and the robust mean as a dashed orange one. `ideal_mm[k]` is
/// step k's minimum if the robot lay on the centerline.
pub fn clearance_picture(plan: &PlanFile, ideal_mm: &[f64]) -> RgbImage {
    let (w, h) = (900u32, 520u32);
    let (left, right, top, bottom) = (80i32, 20i32, 70i32, 60i32);
    let mut img = RgbImage::from_pixel(w, h, WHITE);
    let n = plan.steps.len().max(1);
    let bound: Vec<Option<f64>> = plan.steps.iter().map(step_bound_mm).collect();
    let robust: Vec<Option<f64>> = plan
        .steps
        .iter()
        .map(|s| s.robust_min_wall_distance_mm)
        .collect();
    let ymax = ideal_mm
        .iter()
        .copied()
        .chain(plan.steps.iter().map(|s| s.min_wall_distance_mm))
        .fold(3.0f64, f64::max)
        .ceil();
    // Negative distances (a predicted crossing of the wall) are drawn below zero, down to
    // the worst step or transition, so a poor step is never hidden.
    let ymin = plan
        .steps
        .iter()
        .zip(&bound)
        .flat_map(|(s, b)| {
            std::iter::once(s.min_wall_distance_mm)
                .chain(s.transition.as_ref().map(|t| t.min_wall_distance_mm))
                .chain(*b)
                .chain(s.robust_min_wall_distance_mm)
        })
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::min)
        .max(-20.0)
        .floor();
    let ph = (h as i32 - top - bottom) as f64;
    let pw = (w as i32 - left - right) as f64;
    let yp =
        |v: f64| top + (ph * (1.0 - (v.clamp(ymin, ymax) - ymin) / (ymax - ymin))).round() as i32;
    let xp = |k: f64| left + (pw * k / n as f64).round() as i32;
    let grey = Rgb([200, 200, 200]);
    // Grid and y labels every 0.5 mm (every 2 mm when the range is wide).
    let tick = if ymax - ymin > 6.0 { 2.0 } else { 0.5 };
    let mut v = (ymin / tick).ceil() * tick;
    while v <= ymax + 1e-9 {
        let y = yp(v);
        draw_line_segment_mut(
            &mut img,
            (left as f32, y as f32),
            ((w as i32 - right) as f32, y as f32),
            grey,
        );
        draw_label(&mut img, 20, y - 9, 16.0, BLACK, &format!("{v:.1}"));
        v += tick;
    }
    for (k, s) in plan.steps.iter().enumerate() {
        let (x0, x1) = (xp(k as f64 + 0.15), xp(k as f64 + 0.85));
        let (ya, yb) = (
            yp(s.min_wall_distance_mm.max(0.0)),
            yp(s.min_wall_distance_mm.min(0.0)),
        );
        let rect = Rect::at(x0, ya).of_size((x1 - x0).max(1) as u32, (yb - ya).max(1) as u32);
        draw_filled_rect_mut(&mut img, rect, PALETTE[k % PALETTE.len()]);
        if let Some(t) = &s.transition {
            let yt = yp(t.min_wall_distance_mm);
            let xr = xp(k as f64 + 1.0);
            draw_thick_segment(
                &mut img,
                ((x1 - 4) as f32, yt as f32),
                ((xr + 4) as f32, yt as f32),
                BLACK,
                3.0,
            );
        }
        if let Some(&id) = ideal_mm.get(k) {
            draw_thick_segment(
                &mut img,
                (x0 as f32, yp(id) as f32),
                (x1 as f32, yp(id) as f32),
                Rgb([110, 110, 110]),
                3.0,
            );
        }
        if let Some(b) = bound[k] {
            draw_thick_segment(
                &mut img,
                (xp(k as f64) as f32, yp(b) as f32),
                (xp(k as f64 + 1.0) as f32, yp(b) as f32),
                BOUND_BLUE,
                3.0,
            );
        }
        if let Some(r) = robust[k] {
            draw_thick_segment(
                &mut img,
                ((x0 - 3) as f32, yp(r) as f32),
                ((x1 + 3) as f32, yp(r) as f32),
                ROBUST_ORANGE,
                4.0,
            );
        }
        let label = s.index.to_string();
        let (lw, _) = label_size(16.0, &label);
        draw_label(
            &mut img,
            (x0 + x1) / 2 - lw as i32 / 2,
            h as i32 - bottom + 6,
            16.0,
            BLACK,
            &label,
        );
    }
    let ym = yp(plan.summary.mean_min_wall_distance_mm);
    draw_thick_segment(
        &mut img,
        (left as f32, ym as f32),
        ((w as i32 - right) as f32, ym as f32),
        Rgb([214, 39, 40]),
        2.0,
    );
    if let Some(rm) = plan.summary.robust_mean_min_wall_distance_mm {
        // Dashed: 12 px on, 8 off.
        let y = yp(rm) as f32;
        let mut x = left;
        while x < w as i32 - right {
            let xe = (x + 12).min(w as i32 - right);
            draw_thick_segment(&mut img, (x as f32, y), (xe as f32, y), ROBUST_ORANGE, 2.0);
            x += 20;
        }
    }
    draw_line_segment_mut(
        &mut img,
        (left as f32, top as f32),
        (left as f32, yp(ymin) as f32),
        BLACK,
    );
    draw_line_segment_mut(
        &mut img,
        (left as f32, yp(0.0) as f32),
        ((w as i32 - right) as f32, yp(0.0) as f32),
        BLACK,
    );
    let title = format!(
        "minimum wall distance per step [mm]: mean {:.2} (red), worst {:.2}; grey: on-centerline ideal; black: transitions",
        plan.summary.mean_min_wall_distance_mm, plan.summary.worst_min_wall_distance_mm
    );
    draw_label(&mut img, 10, 6, 15.0, BLACK, &title);
    if let Some(bm) = plan.summary.bound_mean_min_wall_distance_mm {
        let sub = format!(
            "blue: best any condition reaches at each depth alone (global search), mean {bm:.2}"
        );
        draw_label(&mut img, 10, 26, 15.0, BOUND_BLUE, &sub);
    }
    if let (Some(rm), Some(rw)) = (
        plan.summary.robust_mean_min_wall_distance_mm,
        plan.summary.robust_worst_min_wall_distance_mm,
    ) {
        let sub = format!(
            "orange: robust, the worst over the uncertainty set re-solved with the walls; mean {rm:.2} (dashed), worst {rw:.2}"
        );
        draw_label(&mut img, 10, 46, 15.0, ROBUST_ORANGE, &sub);
    }
    draw_label(
        &mut img,
        w as i32 / 2 - 20,
        h as i32 - 28,
        16.0,
        BLACK,
        "step",
    );
    img
}

/// The per-depth bound's colour on the clearance plot.
const BOUND_BLUE: Rgb<u8> = Rgb([31, 80, 200]);

/// The robust figures' colour on the clearance plot and the worst cases' shapes on the
/// step pictures.
const ROBUST_ORANGE: Rgb<u8> = Rgb([230, 120, 10]);

/// A step's smallest per-depth bound, mm (none if no sample has one).
fn step_bound_mm(step: &PlanStep) -> Option<f64> {
    step.samples
        .iter()
        .filter_map(|s| s.best_possible_min_wall_distance_mm)
        .reduce(f64::min)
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
