//! The clearance plot: minimum wall distance per step (seed 000 Fig. 11).

use super::*;
/// The clearance plot: a bar per step of its minimum wall distance (seed Fig. 11), the
/// transitions' minimum as black ticks, the ideal per step as a grey line, the per-depth
/// bound (the step's smallest `best_possible_min_wall_distance_mm`) as a blue line, and the
/// mean; where plan.json has them, each step's robust minimum (`robust_min_wall_distance_mm`,
/// SPEC §8) as an orange line and the robust mean as a dashed orange one. `ideal_mm[k]` is
/// step k's minimum if the robot lay on the centerline.
pub fn clearance_picture(plan: &PlanFile, ideal_mm: &[f64]) -> RgbImage {
    let bound: Vec<Option<f64>> = plan.steps.iter().map(step_bound_mm).collect();
    let (ymin, ymax) = y_range(plan, ideal_mm, &bound);
    let plot = Plot {
        w: 900,
        h: 520,
        left: 80,
        right: 20,
        top: 70,
        bottom: 60,
        ymin,
        ymax,
        n: plan.steps.len().max(1),
    };
    let mut img = RgbImage::from_pixel(plot.w as u32, plot.h as u32, WHITE);
    draw_grid(&mut img, &plot);
    for (k, s) in plan.steps.iter().enumerate() {
        let marks = StepMarks {
            ideal: ideal_mm.get(k).copied(),
            bound: bound[k],
            robust: s.robust_min_wall_distance_mm,
        };
        draw_step(&mut img, &plot, k, s, &marks);
    }
    draw_means(&mut img, &plot, plan);
    draw_axes(&mut img, &plot);
    draw_titles(&mut img, &plot, plan);
    img
}

/// The plot's frame: picture size and margins (px), steps across, distances up (mm).
struct Plot {
    w: i32,
    h: i32,
    left: i32,
    right: i32,
    top: i32,
    bottom: i32,
    ymin: f64,
    ymax: f64,
    n: usize,
}

impl Plot {
    /// The row of distance `v`, mm (clamped to the range).
    fn y(&self, v: f64) -> i32 {
        let ph = (self.h - self.top - self.bottom) as f64;
        let t = (v.clamp(self.ymin, self.ymax) - self.ymin) / (self.ymax - self.ymin);
        self.top + (ph * (1.0 - t)).round() as i32
    }

    /// The column of step position `k` (0 the first step's left edge).
    fn x(&self, k: f64) -> i32 {
        let pw = (self.w - self.left - self.right) as f64;
        self.left + (pw * k / self.n as f64).round() as i32
    }

    /// The plot's right edge.
    fn x_end(&self) -> i32 {
        self.w - self.right
    }
}

/// The distances the plot spans, mm: up to the largest step or ideal (at least 3, the
/// lumen's half-width); down to 0, or below it to the worst step, move, bound or robust
/// figure (not below −20), so a predicted crossing of the wall is never hidden.
fn y_range(plan: &PlanFile, ideal_mm: &[f64], bound: &[Option<f64>]) -> (f64, f64) {
    let ymax = ideal_mm
        .iter()
        .copied()
        .chain(plan.steps.iter().map(|s| s.min_wall_distance_mm))
        .fold(3.0f64, f64::max)
        .ceil();
    let ymin = plan
        .steps
        .iter()
        .zip(bound)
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
    (ymin, ymax)
}

/// Grid lines and y labels every 0.5 mm (every 2 mm when the range is wide).
fn draw_grid(img: &mut RgbImage, plot: &Plot) {
    let grey = Rgb([200, 200, 200]);
    let tick = if plot.ymax - plot.ymin > 6.0 {
        2.0
    } else {
        0.5
    };
    let mut v = (plot.ymin / tick).ceil() * tick;
    while v <= plot.ymax + 1e-9 {
        let y = plot.y(v);
        draw_line_segment_mut(
            img,
            (plot.left as f32, y as f32),
            (plot.x_end() as f32, y as f32),
            grey,
        );
        draw_label(img, 20, y - 9, 16.0, BLACK, &format!("{v:.1}"));
        v += tick;
    }
}

/// What is marked on a step's bar besides its minimum, mm.
struct StepMarks {
    /// The on-centerline ideal.
    ideal: Option<f64>,
    /// The per-depth bound.
    bound: Option<f64>,
    /// The robust minimum.
    robust: Option<f64>,
}

/// Step `k`'s bar, its move to the next step, its marks and its number.
fn draw_step(img: &mut RgbImage, plot: &Plot, k: usize, s: &PlanStep, marks: &StepMarks) {
    let (x0, x1) = (plot.x(k as f64 + 0.15), plot.x(k as f64 + 0.85));
    let (ya, yb) = (
        plot.y(s.min_wall_distance_mm.max(0.0)),
        plot.y(s.min_wall_distance_mm.min(0.0)),
    );
    let rect = Rect::at(x0, ya).of_size((x1 - x0).max(1) as u32, (yb - ya).max(1) as u32);
    draw_filled_rect_mut(img, rect, PALETTE[k % PALETTE.len()]);
    if let Some(t) = &s.transition {
        let xr = plot.x(k as f64 + 1.0);
        level(
            img,
            (x1 - 4, xr + 4),
            plot.y(t.min_wall_distance_mm),
            BLACK,
            3.0,
        );
    }
    if let Some(id) = marks.ideal {
        level(img, (x0, x1), plot.y(id), Rgb([110, 110, 110]), 3.0);
    }
    if let Some(b) = marks.bound {
        let span = (plot.x(k as f64), plot.x(k as f64 + 1.0));
        level(img, span, plot.y(b), BOUND_BLUE, 3.0);
    }
    if let Some(r) = marks.robust {
        level(img, (x0 - 3, x1 + 3), plot.y(r), ROBUST_ORANGE, 4.0);
    }
    let label = s.index.to_string();
    let (lw, _) = label_size(16.0, &label);
    draw_label(
        img,
        (x0 + x1) / 2 - lw as i32 / 2,
        plot.h - plot.bottom + 6,
        16.0,
        BLACK,
        &label,
    );
}

/// A horizontal mark from column `xs.0` to `xs.1` at row `y`, `width` px thick.
fn level(img: &mut RgbImage, xs: (i32, i32), y: i32, color: Rgb<u8>, width: f32) {
    let y = y as f32;
    draw_thick_segment(img, (xs.0 as f32, y), (xs.1 as f32, y), color, width);
}

/// The mean (red) and, where plan.json has it, the robust mean (dashed orange).
fn draw_means(img: &mut RgbImage, plot: &Plot, plan: &PlanFile) {
    let ym = plot.y(plan.summary.mean_min_wall_distance_mm) as f32;
    draw_thick_segment(
        img,
        (plot.left as f32, ym),
        (plot.x_end() as f32, ym),
        Rgb([214, 39, 40]),
        2.0,
    );
    if let Some(rm) = plan.summary.robust_mean_min_wall_distance_mm {
        // Dashed: 12 px on, 8 off.
        let y = plot.y(rm) as f32;
        let mut x = plot.left;
        while x < plot.x_end() {
            let xe = (x + 12).min(plot.x_end());
            draw_thick_segment(img, (x as f32, y), (xe as f32, y), ROBUST_ORANGE, 2.0);
            x += 20;
        }
    }
}

/// The y axis and the zero line.
fn draw_axes(img: &mut RgbImage, plot: &Plot) {
    let left = plot.left as f32;
    draw_line_segment_mut(
        img,
        (left, plot.top as f32),
        (left, plot.y(plot.ymin) as f32),
        BLACK,
    );
    let y0 = plot.y(0.0) as f32;
    draw_line_segment_mut(img, (left, y0), (plot.x_end() as f32, y0), BLACK);
}

/// The title, the bound's and the robust figures' lines under it, and the x label.
fn draw_titles(img: &mut RgbImage, plot: &Plot, plan: &PlanFile) {
    let sm = &plan.summary;
    let title = format!(
        "minimum wall distance per step [mm]: mean {:.2} (red), worst {:.2}; grey: on-centerline ideal; black: transitions",
        sm.mean_min_wall_distance_mm, sm.worst_min_wall_distance_mm
    );
    draw_label(img, 10, 6, 15.0, BLACK, &title);
    if let Some(bm) = sm.bound_mean_min_wall_distance_mm {
        let sub = format!(
            "blue: best any condition reaches at each depth alone (global search), mean {bm:.2}"
        );
        draw_label(img, 10, 26, 15.0, BOUND_BLUE, &sub);
    }
    if let (Some(rm), Some(rw)) = (
        sm.robust_mean_min_wall_distance_mm,
        sm.robust_worst_min_wall_distance_mm,
    ) {
        let sub = format!(
            "orange: robust, the worst over the uncertainty set re-solved with the walls; mean {rm:.2} (dashed), worst {rw:.2}"
        );
        draw_label(img, 10, 46, 15.0, ROBUST_ORANGE, &sub);
    }
    draw_label(img, plot.w / 2 - 20, plot.h - 28, 16.0, BLACK, "step");
}

/// A step's smallest per-depth bound, mm (none if no sample has one).
fn step_bound_mm(step: &PlanStep) -> Option<f64> {
    step.samples
        .iter()
        .filter_map(|s| s.best_possible_min_wall_distance_mm)
        .reduce(f64::min)
}
