//! `check.png`: per step the clearance's median, 5th percentile and minimum over the draws
//! (with the nominal run's and the plan's per-depth bound), and below it the share of draws
//! in which the robot touches.

use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_filled_rect_mut, draw_line_segment_mut};
use imageproc::rect::Rect;

use super::verdict::{CheckFile, CheckItem};
use crate::report::pictures::{draw_label, draw_thick_segment, label_size};

const WHITE: Rgb<u8> = Rgb([255, 255, 255]);
const BLACK: Rgb<u8> = Rgb([0, 0, 0]);
const GREY: Rgb<u8> = Rgb([200, 200, 200]);
const BLUE: Rgb<u8> = Rgb([31, 119, 180]);
const LIGHT: Rgb<u8> = Rgb([174, 199, 232]);
const RED: Rgb<u8> = Rgb([214, 39, 40]);
/// The per-depth bound's mark.
const PURPLE: Rgb<u8> = Rgb([148, 103, 189]);

/// The picture of a verdict.
pub fn check_picture(check: &CheckFile) -> RgbImage {
    let layout = Layout::new(check);
    let mut img = RgbImage::from_pixel(WIDTH, HEIGHT, WHITE);
    let mut v = layout.y_range.0;
    let (ymin, ymax) = layout.y_range;
    while v <= ymax + 1e-9 {
        layout.hline(&mut img, layout.yp(v), GREY);
        draw_label(
            &mut img,
            20,
            layout.yp(v) - 9,
            16.0,
            BLACK,
            &format!("{v:.1}"),
        );
        v += if ymax - ymin > 6.0 { 1.0 } else { 0.5 };
    }
    for (k, s) in check.steps.iter().enumerate() {
        layout.draw_step(&mut img, k, s);
    }
    layout.hline(&mut img, layout.yp(check.robot_radius_mm), RED);
    layout.hline(&mut img, SHARE_TOP, GREY);
    layout.hline(&mut img, SHARE_BOTTOM, BLACK);
    draw_label(&mut img, 20, SHARE_TOP - 9, 14.0, BLACK, "100%");
    draw_label(&mut img, 30, SHARE_BOTTOM - 9, 14.0, BLACK, "0%");
    draw_titles(&mut img, check);
    img
}

/// The picture's size, px.
const WIDTH: u32 = 900;
const HEIGHT: u32 = 640;
/// The plot's margins, px.
const LEFT: i32 = 80;
const RIGHT: i32 = 20;
const TOP: i32 = 70;
/// The bottom of the wall-distance plot, px.
const PLOT_BOTTOM: i32 = 420;
/// The touching-share panel's top and bottom, px.
const SHARE_TOP: i32 = 460;
const SHARE_BOTTOM: i32 = 580;

/// Where the check's figures go: a cell per step across, wall distance (mm) up.
struct Layout {
    steps: usize,
    y_range: (f64, f64),
}

impl Layout {
    /// The layout sized to every step's minimum, median, nominal and bound.
    fn new(check: &CheckFile) -> Self {
        let finite: Vec<f64> = check
            .steps
            .iter()
            .flat_map(|s| {
                [
                    s.min_wall_distance_mm.min,
                    s.min_wall_distance_mm.median,
                    s.nominal_min_wall_distance_mm,
                    s.bound_min_wall_distance_mm.unwrap_or(f64::NAN),
                ]
            })
            .filter(|v| v.is_finite())
            .collect();
        let ymax = finite.iter().copied().fold(3.0f64, f64::max).ceil();
        let ymin = finite
            .iter()
            .copied()
            .fold(0.0f64, f64::min)
            .max(-5.0)
            .floor();
        Self {
            steps: check.steps.len().max(1),
            y_range: (ymin, ymax),
        }
    }

    /// The pixel row of wall distance `v` (mm), clamped to the plot.
    fn yp(&self, v: f64) -> i32 {
        let (ymin, ymax) = self.y_range;
        let f = (v.clamp(ymin, ymax) - ymin) / (ymax - ymin);
        TOP + ((PLOT_BOTTOM - TOP) as f64 * (1.0 - f)).round() as i32
    }

    /// The pixel column `k` cells in (a fraction of a step's cell from its left).
    fn xp(&self, k: f64) -> i32 {
        let pw = (WIDTH as i32 - LEFT - RIGHT) as f64;
        LEFT + (pw * k / self.steps as f64).round() as i32
    }

    /// A line across the plot at row `y`.
    fn hline(&self, img: &mut RgbImage, y: i32, color: Rgb<u8>) {
        let (a, b) = (LEFT as f32, (WIDTH as i32 - RIGHT) as f32);
        draw_line_segment_mut(img, (a, y as f32), (b, y as f32), color);
    }

    /// Step `k`'s cell: the draws' minimum to 5th percentile and 5th percentile to
    /// median as bars, the minimum, the nominal and the per-depth bound as lines, and
    /// the share of draws that touch as a bar in the lower panel.
    fn draw_step(&self, img: &mut RgbImage, k: usize, s: &CheckItem) {
        let (x0, x1) = (self.xp(k as f64 + 0.2), self.xp(k as f64 + 0.8));
        let bar = |img: &mut RgbImage, a: f64, b: f64, color| {
            let (ya, yb) = (self.yp(a.max(b)), self.yp(a.min(b)));
            let r = Rect::at(x0, ya).of_size((x1 - x0).max(1) as u32, (yb - ya).max(1) as u32);
            draw_filled_rect_mut(img, r, color);
        };
        let d = &s.min_wall_distance_mm;
        bar(img, d.min, d.p5, LIGHT);
        bar(img, d.p5, d.median, BLUE);
        let (fx0, fx1) = (x0 as f32, x1 as f32);
        let ym = self.yp(d.min) as f32;
        draw_thick_segment(img, (fx0, ym), (fx1, ym), BLACK, 2.0);
        let yn = self.yp(s.nominal_min_wall_distance_mm) as f32;
        let nominal_grey = Rgb([110, 110, 110]);
        draw_thick_segment(img, (fx0 - 3.0, yn), (fx1 + 3.0, yn), nominal_grey, 3.0);
        if let Some(b) = s.bound_min_wall_distance_mm {
            // Across the whole cell, as on clearance.png: the best any condition found
            // reaches at the step's depths alone.
            let yb = self.yp(b) as f32;
            let (xa, xb) = (self.xp(k as f64) as f32, self.xp(k as f64 + 1.0) as f32);
            draw_thick_segment(img, (xa, yb), (xb, yb), PURPLE, 2.0);
        }
        let share_h = ((SHARE_BOTTOM - SHARE_TOP) as f64 * s.touching_share).round() as i32;
        if share_h > 0 {
            let r = Rect::at(x0, SHARE_BOTTOM - share_h)
                .of_size((x1 - x0).max(1) as u32, share_h as u32);
            draw_filled_rect_mut(img, r, RED);
        }
        let label = s.step.to_string();
        let (lw, _) = label_size(14.0, &label);
        let xc = (x0 + x1) / 2 - lw as i32 / 2;
        draw_label(img, xc, SHARE_BOTTOM + 6, 14.0, BLACK, &label);
    }
}

/// The title, the legend, the summary line and the panels' labels.
fn draw_titles(img: &mut RgbImage, check: &CheckFile) {
    let sm = &check.summary;
    let title = format!(
        "min wall distance per step, {} draws [mm]: blue median to 5th percentile, light to minimum",
        check.draws
    );
    draw_label(img, 10, 6, 14.0, BLACK, &title);
    let legend = "grey nominal; purple per-depth bound (the best any condition reaches there alone); red robot radius";
    draw_label(img, 10, 26, 14.0, BLACK, legend);
    let sub = format!(
        "robust mean {:.2}, robust worst {:.2}, nominal mean {:.2}; touching in {:.0}% of draws",
        sm.robust_mean_min_wall_distance_mm,
        sm.robust_worst_min_wall_distance_mm,
        sm.nominal_mean_min_wall_distance_mm,
        100.0 * sm.touching_share
    );
    draw_label(img, 10, 46, 14.0, BLACK, &sub);
    let share = "share of draws touching a wall in the step";
    draw_label(img, LEFT, PLOT_BOTTOM + 12, 14.0, RED, share);
    let (w, h) = (WIDTH as i32, HEIGHT as i32);
    draw_label(img, w / 2 - 20, h - 30, 16.0, BLACK, "step");
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::verdict::tests::{run, step};
    use crate::check::{CheckRuns, CheckSettings};
    use crate::robust::Uncertainty;

    /// The verdict of two steps and their move over four draws, as `magplan check` makes it.
    fn verdict(bound_mm: Option<f64>) -> CheckFile {
        let runs = CheckRuns {
            nominal: run(&[1.5e-3, 1.5e-3], &[1.2e-3]),
            draws: vec![
                run(&[1.2e-3, 0.3e-3], &[1e-3]),
                run(&[0.8e-3, 1.2e-3], &[0.5e-3]),
                run(&[1.2e-3, 1.2e-3], &[1e-3]),
                run(&[1.3e-3, 0.8e-3], &[1e-3]),
            ],
            robot_radius: 0.3e-3,
        };
        let steps = [step(1, bound_mm), step(2, bound_mm)];
        let p = std::path::Path::new("p.json");
        runs.to_file(
            p,
            &steps,
            &Uncertainty::default(),
            &CheckSettings::default(),
            0.0,
        )
    }

    #[test]
    fn the_bound_is_marked_at_its_height_where_the_plan_has_one() {
        let purple_rows = |img: &RgbImage| {
            let mut rows: Vec<u32> = img
                .enumerate_pixels()
                .filter(|(_, _, p)| **p == PURPLE)
                .map(|(_, y, _)| y)
                .collect();
            rows.dedup();
            rows
        };
        assert!(purple_rows(&check_picture(&verdict(None))).is_empty());
        let high = purple_rows(&check_picture(&verdict(Some(2.5))));
        let low = purple_rows(&check_picture(&verdict(Some(1.0))));
        assert!(!high.is_empty() && !low.is_empty());
        // Image rows grow downwards: the higher bound is drawn above the lower.
        assert!(high.iter().max() < low.iter().min(), "{high:?} vs {low:?}");
    }
}
