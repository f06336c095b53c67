//! `bench.png`: a panel per phantom of each row's clearance along the insertion.

use image::{Rgb, RgbImage};
use imageproc::drawing::draw_line_segment_mut;

use super::{BenchReport, BenchRow};
use crate::report::pictures::{PALETTE, draw_label, draw_thick_segment, label_size};

const BLACK: Rgb<u8> = Rgb([0, 0, 0]);
const GREY: Rgb<u8> = Rgb([200, 200, 200]);

/// Layout of [`bench_picture`], pixels.
pub(super) const WIDTH: u32 = 1000;
pub(super) const PANEL_HEIGHT: u32 = 320;
pub(super) const LEFT: i32 = 80;
pub(super) const RIGHT: i32 = 240;
const TOP: i32 = 40;
const BOTTOM: i32 = 50;

/// The bench picture: a panel per phantom of each row's (strategy and mode) per-step
/// minimum wall distance (mm) against insertion depth (mm), a staircase over each step's
/// insertion range (a continuous row's samples joined by a line); the on-centerline
/// ideal in dashed grey; failed rows listed in the legend.
pub fn bench_picture(report: &BenchReport) -> RgbImage {
    let mut phantoms: Vec<&str> = Vec::new();
    for r in &report.results {
        if !phantoms.contains(&r.phantom.as_str()) {
            phantoms.push(&r.phantom);
        }
    }
    let height = PANEL_HEIGHT * phantoms.len().max(1) as u32;
    let mut img = RgbImage::from_pixel(WIDTH, height, Rgb([255, 255, 255]));
    for (k, name) in phantoms.iter().enumerate() {
        let rows: Vec<&BenchRow> = report
            .results
            .iter()
            .filter(|r| r.phantom == *name)
            .collect();
        draw_panel(
            &mut img,
            k as i32 * PANEL_HEIGHT as i32,
            name,
            &rows,
            report,
        );
    }
    img
}

/// The colour of a row: its strategy's place in the report's strategy list, then its
/// mode's in the mode list.
fn row_colour(report: &BenchReport, row: &BenchRow) -> Rgb<u8> {
    let s = report
        .strategies
        .iter()
        .position(|s| *s == row.strategy)
        .unwrap_or(0);
    let m = report
        .modes
        .iter()
        .position(|m| *m == row.mode)
        .unwrap_or(0);
    PALETTE[(s * report.modes.len().max(1) + m) % PALETTE.len()]
}

/// A row's name in the legend: its strategy, and `cont.` for a continuous row.
fn legend_name(row: &BenchRow) -> String {
    if row.mode == super::PlanMode::Step.name() {
        row.strategy.clone()
    } else {
        format!("{} cont.", row.strategy)
    }
}

fn draw_panel(img: &mut RgbImage, y0: i32, name: &str, rows: &[&BenchRow], report: &BenchReport) {
    let steps = || rows.iter().flat_map(|r| &r.per_step);
    let x_max = steps().map(|s| s.insertion_mm[1]).fold(1.0f64, f64::max);
    let x_min = steps()
        .map(|s| s.insertion_mm[0])
        .fold(x_max, f64::min)
        .min(0.0);
    let values = || {
        steps()
            .flat_map(|s| [s.min_wall_distance_mm, s.ideal_min_wall_distance_mm])
            .filter(|v| v.is_finite())
    };
    let y_max = values().fold(1.0f64, f64::max).ceil();
    let y_min = values().fold(0.0f64, f64::min).max(-20.0).floor();
    let (x_right, y_bottom) = (WIDTH as i32 - RIGHT, y0 + PANEL_HEIGHT as i32 - BOTTOM);
    let (pw, ph) = ((x_right - LEFT) as f64, (y_bottom - y0 - TOP) as f64);
    let xp = |x: f64| LEFT as f32 + (pw * (x - x_min) / (x_max - x_min)) as f32;
    let yp = |v: f64| {
        (y0 + TOP) as f32 + (ph * (1.0 - (v.clamp(y_min, y_max) - y_min) / (y_max - y_min))) as f32
    };
    // Grid, ticks and axis labels.
    let y_tick = if y_max - y_min > 6.0 { 2.0 } else { 0.5 };
    let mut v = (y_min / y_tick).ceil() * y_tick;
    while v <= y_max + 1e-9 {
        draw_line_segment_mut(img, (LEFT as f32, yp(v)), (x_right as f32, yp(v)), GREY);
        draw_label(
            img,
            LEFT - 42,
            yp(v) as i32 - 8,
            15.0,
            BLACK,
            &format!("{v:.1}"),
        );
        v += y_tick;
    }
    let x_tick = nice_tick(x_max - x_min);
    let mut x = (x_min / x_tick).ceil() * x_tick;
    while x <= x_max + 1e-9 {
        let px = xp(x);
        draw_line_segment_mut(
            img,
            (px, y_bottom as f32),
            (px, y_bottom as f32 + 5.0),
            BLACK,
        );
        let label = format!("{x:.0}");
        let (lw, _) = label_size(15.0, &label);
        draw_label(
            img,
            px as i32 - lw as i32 / 2,
            y_bottom + 8,
            15.0,
            BLACK,
            &label,
        );
        x += x_tick;
    }
    draw_line_segment_mut(
        img,
        (LEFT as f32, (y0 + TOP) as f32),
        (LEFT as f32, y_bottom as f32),
        BLACK,
    );
    draw_line_segment_mut(
        img,
        (LEFT as f32, yp(0.0)),
        (x_right as f32, yp(0.0)),
        BLACK,
    );
    draw_label(
        img,
        LEFT,
        y0 + 10,
        18.0,
        BLACK,
        &format!("{name}: minimum wall distance per step (mm)"),
    );
    let xlabel = "insertion depth (mm)";
    let (lw, _) = label_size(15.0, xlabel);
    draw_label(
        img,
        (LEFT + x_right) / 2 - lw as i32 / 2,
        y_bottom + 28,
        15.0,
        BLACK,
        xlabel,
    );
    draw_label(img, 6, (y0 + TOP + y_bottom) / 2 - 8, 15.0, BLACK, "mm");

    // One staircase per strategy, the ideal dashed underneath (a sample's from the one
    // before it).
    for r in rows {
        let mut last_end: Option<f32> = None;
        for s in &r.per_step {
            let (a, b) = (xp(s.insertion_mm[0]), xp(s.insertion_mm[1]));
            let yi = yp(s.ideal_min_wall_distance_mm);
            let a = if b > a { a } else { last_end.unwrap_or(a) };
            last_end = Some(b);
            let mut t = a;
            while t < b {
                draw_line_segment_mut(img, (t, yi), ((t + 4.0).min(b), yi), Rgb([130, 130, 130]));
                t += 8.0;
            }
        }
    }
    // Earlier strategies drawn wider, so a strategy that matches another stays visible.
    for (k, r) in rows.iter().enumerate() {
        let colour = row_colour(report, r);
        let width = 3.0 + 2.0 * (rows.len() - 1 - k) as f32;
        let mut last: Option<(f32, f32)> = None;
        for s in &r.per_step {
            let y = yp(s.min_wall_distance_mm);
            let (a, b) = (xp(s.insertion_mm[0]), xp(s.insertion_mm[1]));
            if let Some(p) = last {
                draw_thick_segment(img, p, (a, y), colour, 2.0);
            }
            draw_thick_segment(img, (a, y), (b, y), colour, width);
            last = Some((b, y));
        }
    }
    // Legend.
    let lx = x_right + 14;
    for (k, r) in rows.iter().enumerate() {
        let ly = y0 + TOP + 6 + 22 * k as i32;
        let colour = row_colour(report, r);
        draw_thick_segment(
            img,
            (lx as f32, ly as f32 + 8.0),
            (lx as f32 + 26.0, ly as f32 + 8.0),
            colour,
            3.0,
        );
        let text = match (&r.error, r.mean_min_wall_distance_mm) {
            (Some(_), _) => format!("{} failed", legend_name(r)),
            (None, Some(m)) => format!("{} mean {m:.2}", legend_name(r)),
            (None, None) => legend_name(r),
        };
        draw_label(img, lx + 32, ly, 15.0, BLACK, &text);
    }
    let ly = y0 + TOP + 6 + 22 * rows.len() as i32;
    let mut t = lx as f32;
    while t < lx as f32 + 26.0 {
        draw_line_segment_mut(
            img,
            (t, ly as f32 + 8.0),
            (t + 4.0, ly as f32 + 8.0),
            Rgb([130, 130, 130]),
        );
        t += 8.0;
    }
    draw_label(img, lx + 32, ly, 15.0, BLACK, "ideal");
    if rows.iter().all(|r| r.error.is_some()) {
        let msg = "not planned (see bench.md)";
        draw_label(
            img,
            LEFT + 20,
            (y0 + TOP + y_bottom) / 2,
            18.0,
            Rgb([214, 39, 40]),
            msg,
        );
    }
}

/// A tick spacing of 1, 2 or 5 × 10^k giving about six ticks over `span`.
pub(super) fn nice_tick(span: f64) -> f64 {
    let raw = (span / 6.0).max(1e-9);
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&t| t >= raw)
        .unwrap_or(10.0 * p)
}
