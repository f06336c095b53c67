//! `check.png`: per step the clearance's median, 5th percentile and minimum over the draws
//! (with the nominal run's and the plan's per-depth bound), and below it the share of draws
//! in which the robot touches.

use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_filled_rect_mut, draw_line_segment_mut};
use imageproc::rect::Rect;

use super::verdict::CheckFile;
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
    let (w, h) = (900u32, 640u32);
    let (left, right, top) = (80i32, 20i32, 70i32);
    let (plot_bottom, share_top, share_bottom) = (420i32, 460i32, 580i32);
    let mut img = RgbImage::from_pixel(w, h, WHITE);
    let n = check.steps.len().max(1);
    let values = check.steps.iter().flat_map(|s| {
        [
            s.min_wall_distance_mm.min,
            s.min_wall_distance_mm.median,
            s.nominal_min_wall_distance_mm,
            s.bound_min_wall_distance_mm.unwrap_or(f64::NAN),
        ]
    });
    let finite: Vec<f64> = values.filter(|v| v.is_finite()).collect();
    let ymax = finite.iter().copied().fold(3.0f64, f64::max).ceil();
    let ymin = finite
        .iter()
        .copied()
        .fold(0.0f64, f64::min)
        .max(-5.0)
        .floor();
    let yp = |v: f64| {
        let f = (v.clamp(ymin, ymax) - ymin) / (ymax - ymin);
        top + ((plot_bottom - top) as f64 * (1.0 - f)).round() as i32
    };
    let pw = (w as i32 - left - right) as f64;
    let xp = |k: f64| left + (pw * k / n as f64).round() as i32;
    let hline = |img: &mut RgbImage, y: i32, color: Rgb<u8>| {
        draw_line_segment_mut(
            img,
            (left as f32, y as f32),
            ((w as i32 - right) as f32, y as f32),
            color,
        )
    };
    let mut v = ymin;
    while v <= ymax + 1e-9 {
        hline(&mut img, yp(v), GREY);
        draw_label(&mut img, 20, yp(v) - 9, 16.0, BLACK, &format!("{v:.1}"));
        v += if ymax - ymin > 6.0 { 1.0 } else { 0.5 };
    }
    for (k, s) in check.steps.iter().enumerate() {
        let (x0, x1) = (xp(k as f64 + 0.2), xp(k as f64 + 0.8));
        let bar = |img: &mut RgbImage, a: f64, b: f64, color| {
            let (ya, yb) = (yp(a.max(b)), yp(a.min(b)));
            let r = Rect::at(x0, ya).of_size((x1 - x0).max(1) as u32, (yb - ya).max(1) as u32);
            draw_filled_rect_mut(img, r, color);
        };
        let d = &s.min_wall_distance_mm;
        bar(&mut img, d.min, d.p5, LIGHT);
        bar(&mut img, d.p5, d.median, BLUE);
        let (fx0, fx1) = (x0 as f32, x1 as f32);
        draw_thick_segment(
            &mut img,
            (fx0, yp(d.min) as f32),
            (fx1, yp(d.min) as f32),
            BLACK,
            2.0,
        );
        let yn = yp(s.nominal_min_wall_distance_mm) as f32;
        draw_thick_segment(
            &mut img,
            (fx0 - 3.0, yn),
            (fx1 + 3.0, yn),
            Rgb([110, 110, 110]),
            3.0,
        );
        if let Some(b) = s.bound_min_wall_distance_mm {
            // Across the whole cell, as on clearance.png: the best any condition found
            // reaches at the step's depths alone.
            let yb = yp(b) as f32;
            let (xa, xb) = (xp(k as f64) as f32, xp(k as f64 + 1.0) as f32);
            draw_thick_segment(&mut img, (xa, yb), (xb, yb), PURPLE, 2.0);
        }
        // The share of draws that touch, as a bar from the bottom of the lower panel.
        let share_h = ((share_bottom - share_top) as f64 * s.touching_share).round() as i32;
        if share_h > 0 {
            let r = Rect::at(x0, share_bottom - share_h)
                .of_size((x1 - x0).max(1) as u32, share_h as u32);
            draw_filled_rect_mut(&mut img, r, RED);
        }
        let label = s.step.to_string();
        let (lw, _) = label_size(14.0, &label);
        let xc = (x0 + x1) / 2 - lw as i32 / 2;
        draw_label(&mut img, xc, share_bottom + 6, 14.0, BLACK, &label);
    }
    hline(&mut img, yp(check.robot_radius_mm), RED);
    hline(&mut img, share_top, GREY);
    hline(&mut img, share_bottom, BLACK);
    draw_label(&mut img, 20, share_top - 9, 14.0, BLACK, "100%");
    draw_label(&mut img, 30, share_bottom - 9, 14.0, BLACK, "0%");
    let sm = &check.summary;
    let title = format!(
        "min wall distance per step, {} draws [mm]: blue median to 5th percentile, light to minimum",
        check.draws
    );
    draw_label(&mut img, 10, 6, 14.0, BLACK, &title);
    let legend = "grey nominal; purple per-depth bound (the best any condition reaches there alone); red robot radius";
    draw_label(&mut img, 10, 26, 14.0, BLACK, legend);
    let sub = format!(
        "robust mean {:.2}, robust worst {:.2}, nominal mean {:.2}; touching in {:.0}% of draws",
        sm.robust_mean_min_wall_distance_mm,
        sm.robust_worst_min_wall_distance_mm,
        sm.nominal_mean_min_wall_distance_mm,
        100.0 * sm.touching_share
    );
    draw_label(&mut img, 10, 46, 14.0, BLACK, &sub);
    draw_label(
        &mut img,
        left,
        plot_bottom + 12,
        14.0,
        RED,
        "share of draws touching a wall in the step",
    );
    draw_label(
        &mut img,
        w as i32 / 2 - 20,
        h as i32 - 30,
        16.0,
        BLACK,
        "step",
    );
    img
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
