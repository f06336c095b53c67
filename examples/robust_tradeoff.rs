//! The trade-off of planning against the uncertainty set (issue 20): the robust mean
//! (`magplan check`'s mean over the steps of their 5th percentile) and the share of draws in
//! which the robot touches a wall, against the size of the set (0, 0.5, 1 and 2 times the
//! SPEC §8 defaults), for the nominal plan and the robust plan of one phantom (default: the
//! shipped serpentine). Prints the table and writes the figure.
//!
//! `cargo run --release --example robust_tradeoff [IMAGE] [DRAWS] [OUT_PNG] [reuse]`
//!
//! DRAWS (default 100) per set size (one at size 0, where every draw is the nominal model);
//! OUT_PNG default `out/robust_tradeoff.png`. Both plans are made with the planner's
//! defaults and the default set, and written beside the PNG as
//! `robust_tradeoff_{nominal,robust}.json` (each with its re-solved robust figures); with
//! `reuse`, plans already there are read instead of made again. The check runs each from
//! its file, as `magplan check` would. The touching share is given over the whole run (every
//! step and move) and over the steps alone (the moves left out).

use std::path::{Path, PathBuf};

use image::{Rgb, RgbImage};
use imageproc::drawing::draw_line_segment_mut;
use magplan::phantom::{Phantom, PhantomOverrides};
use magplan::plan::{Objective, PlanSettings};
use magplan::report::pictures::{draw_label, draw_thick_segment, label_size, png_bytes};
use magplan::report::{PlanFile, write_atomic_bytes};
use magplan::rig::Rig;
use magplan::robust::Uncertainty;
use magplan::rod::Robot;

#[path = "support/args.rs"]
mod args;
#[path = "support/robust_run.rs"]
mod robust_run;

/// The set sizes drawn, as multiples of the defaults.
const SCALES: [f64; 4] = [0.0, 0.5, 1.0, 2.0];

/// One plan's figures at each set size: robust mean (mm) and touching share (0..1).
struct Series {
    name: &'static str,
    color: Rgb<u8>,
    robust_mean_mm: Vec<f64>,
    touching: Vec<f64>,
    steps_touching: Vec<f64>,
}

fn main() {
    let mut args = args::Args::new();
    let image = args.image();
    let draws = args.number(100.0) as usize;
    let out_png = PathBuf::from(args.word("out/robust_tradeoff.png"));
    let reuse = args.word("new") == "reuse";
    let dir = out_png.parent().unwrap_or(Path::new(".")).to_path_buf();
    std::fs::create_dir_all(&dir).expect("the output directory");
    let phantom = Phantom::load(Path::new(&image), &PhantomOverrides::default()).expect("phantom");
    let (robot, rig) = (Robot::default(), Rig::default());
    let mut series = Vec::new();
    for (name, objective, color) in [
        ("nominal", Objective::Nominal, Rgb([90, 90, 90])),
        ("robust", Objective::Robust, Rgb([230, 120, 10])),
    ] {
        let settings = PlanSettings {
            objective,
            ..PlanSettings::default()
        };
        let path = dir.join(format!("robust_tradeoff_{name}.json"));
        let file = match reuse.then(|| PlanFile::read(&path).ok()).flatten() {
            Some(f) => f,
            None => robust_run::plan_and_write(&phantom, &image, &robot, &rig, &settings, &path),
        };
        let mut s = Series {
            name,
            color,
            robust_mean_mm: Vec::new(),
            touching: Vec::new(),
            steps_touching: Vec::new(),
        };
        for k in SCALES {
            let set = Uncertainty::default().scaled(k);
            let n = if k == 0.0 { 1 } else { draws };
            let (sm, secs) = robust_run::check_summary(&file, &path, None, &set, n);
            println!(
                "  {name} plan, set x{k}: {n} draws in {secs:.1} s: robust mean {:.2} mm, robust worst {:.2} mm, median mean {:.2} mm, touching {:.0}% (steps alone {:.0}%)",
                sm.robust_mean_min_wall_distance_mm,
                sm.robust_worst_min_wall_distance_mm,
                sm.median_mean_min_wall_distance_mm,
                100.0 * sm.touching_share,
                100.0 * sm.steps_touching_share
            );
            s.robust_mean_mm.push(sm.robust_mean_min_wall_distance_mm);
            s.touching.push(sm.touching_share);
            s.steps_touching.push(sm.steps_touching_share);
        }
        series.push(s);
    }
    println!(
        "\n| set size | plan | robust mean (mm) | draws touching (steps and moves) | draws touching (steps alone) |\n|--:|---|--:|--:|--:|"
    );
    for (i, k) in SCALES.iter().enumerate() {
        for s in &series {
            println!(
                "| {k} | {} | {:.2} | {:.0}% | {:.0}% |",
                s.name,
                s.robust_mean_mm[i],
                100.0 * s.touching[i],
                100.0 * s.steps_touching[i]
            );
        }
    }
    let img = figure(&series, draws);
    write_atomic_bytes(&out_png, &png_bytes(&img).expect("PNG")).expect("the figure written");
    println!("\nwrote {}", out_png.display());
}

/// Two panels side by side: robust mean and touching share against the set's size.
fn figure(series: &[Series], draws: usize) -> RgbImage {
    let mut img = RgbImage::from_pixel(1000, 480, Rgb([255, 255, 255]));
    let ymax = series
        .iter()
        .flat_map(|s| s.robust_mean_mm.iter().copied())
        .fold(1.0f64, f64::max)
        .ceil();
    let means: Vec<Line> = series
        .iter()
        .map(|s| (s.color, s.robust_mean_mm.clone(), 3.0))
        .collect();
    panel(&mut img, 70, "robust mean [mm]", &means, ymax, 0.5);
    let percent = |v: &[f64]| v.iter().map(|t| 100.0 * t).collect::<Vec<f64>>();
    let shares: Vec<Line> = series
        .iter()
        .flat_map(|s| {
            [
                (s.color, percent(&s.touching), 3.0),
                (s.color, percent(&s.steps_touching), 1.0),
            ]
        })
        .collect();
    panel(
        &mut img,
        570,
        "draws touching a wall [%]",
        &shares,
        100.0,
        20.0,
    );
    let title = format!(
        "robust plan (orange) vs nominal plan (grey) against the uncertainty set's size (x the SPEC defaults), {draws} draws"
    );
    draw_label(&mut img, 10, 8, 16.0, Rgb([0, 0, 0]), &title);
    let note = "thick: touching in any step or move; thin: in the steps alone";
    draw_label(&mut img, 470, 452, 14.0, Rgb([0, 0, 0]), note);
    img
}

/// A line of a panel: colour, values at [`SCALES`], width in px.
type Line = (Rgb<u8>, Vec<f64>, f32);

/// One panel at `left` px: each series' values at [`SCALES`], y from 0 to `ymax` with a
/// grid line every `tick`.
fn panel(img: &mut RgbImage, left: i32, title: &str, lines: &[Line], ymax: f64, tick: f64) {
    let (w, top, bottom) = (380.0f32, 60.0f32, 400.0f32);
    let x0 = left as f32;
    let black = Rgb([0, 0, 0]);
    let xp = |k: f64| x0 + w * (k / SCALES[SCALES.len() - 1]) as f32;
    let yp = |v: f64| bottom - (bottom - top) * (v.clamp(0.0, ymax) / ymax) as f32;
    let mut v = 0.0;
    while v <= ymax + 1e-9 {
        draw_line_segment_mut(img, (x0, yp(v)), (x0 + w, yp(v)), Rgb([210, 210, 210]));
        let label = format!("{v}");
        let (lw, _) = label_size(14.0, &label);
        draw_label(
            img,
            left - 8 - lw as i32,
            yp(v) as i32 - 8,
            14.0,
            black,
            &label,
        );
        v += tick;
    }
    draw_line_segment_mut(img, (x0, top), (x0, bottom), black);
    draw_line_segment_mut(img, (x0, bottom), (x0 + w, bottom), black);
    for k in SCALES {
        let label = format!("x{k}");
        draw_label(
            img,
            xp(k) as i32 - 10,
            bottom as i32 + 8,
            14.0,
            black,
            &label,
        );
    }
    for (color, values, width) in lines {
        let pts: Vec<(f32, f32)> = SCALES
            .iter()
            .zip(values)
            .map(|(&k, &v)| (xp(k), yp(v)))
            .collect();
        for p in pts.windows(2) {
            draw_thick_segment(img, p[0], p[1], *color, *width);
        }
        for &(x, y) in &pts {
            draw_thick_segment(img, (x - 4.0, y), (x + 4.0, y), *color, 2.0 + 2.0 * width);
        }
    }
    draw_label(img, left, 36, 16.0, black, title);
    draw_label(img, left + 120, bottom as i32 + 30, 14.0, black, "set size");
}
