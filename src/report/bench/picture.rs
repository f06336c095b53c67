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
    let frame = PanelFrame::new(y0, rows);
    frame.draw_axes(img, name);
    frame.draw_ideals(img, rows);
    frame.draw_staircases(img, rows, report);
    frame.draw_legend(img, rows, report);
    if rows.iter().all(|r| r.error.is_some()) {
        let msg = "not planned (see bench.md)";
        draw_label(
            img,
            LEFT + 20,
            (y0 + TOP + frame.y_bottom) / 2,
            18.0,
            Rgb([214, 39, 40]),
            msg,
        );
    }
}

/// One panel's plot area and the ranges it shows: insertion depth (mm) across, wall
/// distance (mm) up.
struct PanelFrame {
    y0: i32,
    x_right: i32,
    y_bottom: i32,
    x_range: (f64, f64),
    y_range: (f64, f64),
}

/// The dashed grey of the ideal staircases.
const IDEAL_GREY: Rgb<u8> = Rgb([130, 130, 130]);

impl PanelFrame {
    /// The panel at `y0` sized to every step of `rows` and their ideals.
    fn new(y0: i32, rows: &[&BenchRow]) -> Self {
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
        Self {
            y0,
            x_right: WIDTH as i32 - RIGHT,
            y_bottom: y0 + PANEL_HEIGHT as i32 - BOTTOM,
            x_range: (x_min, x_max),
            y_range: (y_min, y_max),
        }
    }

    /// The pixel column of insertion depth `x` (mm).
    fn xp(&self, x: f64) -> f32 {
        let (x_min, x_max) = self.x_range;
        let pw = (self.x_right - LEFT) as f64;
        LEFT as f32 + (pw * (x - x_min) / (x_max - x_min)) as f32
    }

    /// The pixel row of wall distance `v` (mm), clamped to the panel.
    fn yp(&self, v: f64) -> f32 {
        let (y_min, y_max) = self.y_range;
        let ph = (self.y_bottom - self.y0 - TOP) as f64;
        (self.y0 + TOP) as f32
            + (ph * (1.0 - (v.clamp(y_min, y_max) - y_min) / (y_max - y_min))) as f32
    }

    /// Grid, ticks, axes and their labels, and the panel's title.
    fn draw_axes(&self, img: &mut RgbImage, name: &str) {
        let (y0, x_right, y_bottom) = (self.y0, self.x_right, self.y_bottom);
        let ((x_min, x_max), (y_min, y_max)) = (self.x_range, self.y_range);
        let y_tick = if y_max - y_min > 6.0 { 2.0 } else { 0.5 };
        let mut v = (y_min / y_tick).ceil() * y_tick;
        while v <= y_max + 1e-9 {
            let y = self.yp(v);
            draw_line_segment_mut(img, (LEFT as f32, y), (x_right as f32, y), GREY);
            draw_label(
                img,
                LEFT - 42,
                y as i32 - 8,
                15.0,
                BLACK,
                &format!("{v:.1}"),
            );
            v += y_tick;
        }
        let x_tick = nice_tick(x_max - x_min);
        let mut x = (x_min / x_tick).ceil() * x_tick;
        while x <= x_max + 1e-9 {
            let px = self.xp(x);
            let bottom = y_bottom as f32;
            draw_line_segment_mut(img, (px, bottom), (px, bottom + 5.0), BLACK);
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
        let (left, top) = (LEFT as f32, (y0 + TOP) as f32);
        draw_line_segment_mut(img, (left, top), (left, y_bottom as f32), BLACK);
        let zero = self.yp(0.0);
        draw_line_segment_mut(img, (left, zero), (x_right as f32, zero), BLACK);
        let title = format!("{name}: minimum wall distance per step (mm)");
        draw_label(img, LEFT, y0 + 10, 18.0, BLACK, &title);
        let xlabel = "insertion depth (mm)";
        let (lw, _) = label_size(15.0, xlabel);
        let centre = (LEFT + x_right) / 2 - lw as i32 / 2;
        draw_label(img, centre, y_bottom + 28, 15.0, BLACK, xlabel);
        draw_label(img, 6, (y0 + TOP + y_bottom) / 2 - 8, 15.0, BLACK, "mm");
    }

    /// Each row's ideal staircase, dashed (a sample's from the one before it).
    fn draw_ideals(&self, img: &mut RgbImage, rows: &[&BenchRow]) {
        for r in rows {
            let mut last_end: Option<f32> = None;
            for s in &r.per_step {
                let (a, b) = (self.xp(s.insertion_mm[0]), self.xp(s.insertion_mm[1]));
                let yi = self.yp(s.ideal_min_wall_distance_mm);
                let a = if b > a { a } else { last_end.unwrap_or(a) };
                last_end = Some(b);
                dashed(img, (a, b), yi);
            }
        }
    }

    /// One staircase per row; earlier rows drawn wider, so a row that matches another
    /// stays visible.
    fn draw_staircases(&self, img: &mut RgbImage, rows: &[&BenchRow], report: &BenchReport) {
        for (k, r) in rows.iter().enumerate() {
            let colour = row_colour(report, r);
            let width = 3.0 + 2.0 * (rows.len() - 1 - k) as f32;
            let mut last: Option<(f32, f32)> = None;
            for s in &r.per_step {
                let y = self.yp(s.min_wall_distance_mm);
                let (a, b) = (self.xp(s.insertion_mm[0]), self.xp(s.insertion_mm[1]));
                if let Some(p) = last {
                    draw_thick_segment(img, p, (a, y), colour, 2.0);
                }
                draw_thick_segment(img, (a, y), (b, y), colour, width);
                last = Some((b, y));
            }
        }
    }

    /// The legend right of the plot: a line per row with its mean, then the ideal's.
    fn draw_legend(&self, img: &mut RgbImage, rows: &[&BenchRow], report: &BenchReport) {
        let lx = self.x_right + 14;
        let line_y = |k: usize| self.y0 + TOP + 6 + 22 * k as i32;
        for (k, r) in rows.iter().enumerate() {
            let (ly, colour) = (line_y(k), row_colour(report, r));
            let mark = ly as f32 + 8.0;
            draw_thick_segment(
                img,
                (lx as f32, mark),
                (lx as f32 + 26.0, mark),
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
        let ly = line_y(rows.len());
        dashed(img, (lx as f32, lx as f32 + 26.0), ly as f32 + 8.0);
        draw_label(img, lx + 32, ly, 15.0, BLACK, "ideal");
    }
}

/// A dashed grey line from column `a` to `b` at row `y` (4 px on, 4 off).
fn dashed(img: &mut RgbImage, (a, b): (f32, f32), y: f32) {
    let mut t = a;
    while t < b {
        draw_line_segment_mut(img, (t, y), ((t + 4.0).min(b), y), IDEAL_GREY);
        t += 8.0;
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
