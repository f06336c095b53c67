//! Measure targets (issue 23): frames rendered from plans' own shapes, measured, and
//! compared with the rendered truth.
//!
//! `cargo run --example measure_run -- PLAN.json... [--all-samples] [--frames DIR]`
//!
//! For every step of each plan (its first, middle and last sample; every sample with
//! `--all-samples`), the robot is drawn by the tests' independent renderer
//! (tests/measure_support: a 0.6 mm anti-aliased capsule, uneven light, Gaussian blur
//! 1.2 px, noise σ 3 grey levels) over the plan's phantom: the body behind the base along
//! the phantom's centerline from 20 mm before the entry, the free part the sample's
//! centerline. The truth is the part of it in the picture. One frame of each plan goes through a JPEG (quality 85). Each frame is
//! measured with the phantom (walls and background) and the sample's base, and compared
//! with the truth: shape (largest distance either way and at the tip), TDA, free-part wall
//! distance, class. Prints a line per plan and the totals against the targets (shape
//! ≤ 0.1 mm, TDA ≤ 1°, wall ≤ 0.05 mm in every frame; class right in ≥ 9 of 10).
//!
//! `--frames DIR` also writes the first plan's frames, DIR/background.png (the same view
//! without the robot) and DIR/frames.csv, for
//! `magplan measure --run DIR/frames.csv --plan PLAN.json --phantom DIR/background.png --out OUT`.

#[path = "../tests/measure_support/mod.rs"]
mod measure_support;

use std::path::Path;

use image::GrayImage;
use magplan::measure::{
    Base, MeasureInput, MeasureSettings, PixelFrame, PredictedSample, measure, read_plan,
};
use magplan::phantom::{Phantom, PhantomOverrides};
use magplan::shape::shape_class;
use measure_support::*;
use nalgebra::Point2;
use rayon::prelude::*;

/// One frame's errors against the truth.
#[derive(Debug, Clone, Copy)]
struct Errors {
    shape_mm: f64,
    tda_deg: f64,
    wall_mm: f64,
    class_right: bool,
    margin: Option<f64>,
}

/// The robot of `sample` in `phantom`: on the centerline from 20 mm before the entry to
/// the base, then the sample's free part.
fn robot_of(phantom: &Phantom, sample: &PredictedSample) -> Vec<Point2<f64>> {
    let c = phantom.centerline();
    let (s_base, _) = c.project(&sample.base);
    let t0 = c.tangent_at(0.0);
    let mut robot = vec![c.point_at(0.0) - t0 * 20.0 * MM];
    let n = (s_base / (0.05 * MM)).ceil().max(1.0) as usize;
    robot.extend((0..n).map(|i| c.point_at(s_base * i as f64 / n as f64)));
    robot.extend_from_slice(&sample.centerline);
    robot
}

fn jpeg(img: &GrayImage) -> GrayImage {
    let mut buf = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut buf, 85)
        .encode_image(img)
        .expect("JPEG encodes");
    image::load_from_memory(&buf)
        .expect("JPEG decodes")
        .into_luma8()
}

/// The frame of `sample` and the same view without the robot.
fn render(
    phantom: &Phantom,
    mask: &GrayImage,
    sample: &PredictedSample,
    through_jpeg: bool,
) -> (GrayImage, GrayImage) {
    let (w, h) = phantom.size_px();
    let scene = Scene {
        width: w,
        height: h,
        mm_per_px: phantom.mm_per_px(),
        tube: Tube {
            pieces: vec![],
            half_width: 0.0,
        },
        robot: robot_of(phantom, sample),
        radius: 0.3 * MM,
    };
    let look = Look::default();
    let mut frame = scene.render_over(mask, &look, true);
    if through_jpeg {
        frame = jpeg(&frame);
    }
    (frame, scene.render_over(mask, &look, false))
}

fn frame_errors(
    phantom: &Phantom,
    mask: &GrayImage,
    sample: &PredictedSample,
    through_jpeg: bool,
) -> Errors {
    let (w, h) = phantom.size_px();
    let (frame, background) = render(phantom, mask, sample, through_jpeg);
    let input = MeasureInput {
        background: Some(&background),
        vessel: Some(phantom),
        base: Some(Base {
            point: sample.base,
            heading_rad: Some(sample.base_heading_rad),
        }),
        ..MeasureInput::new(
            &frame,
            PixelFrame {
                width: w,
                height: h,
                mm_per_px: phantom.mm_per_px(),
            },
        )
    };
    // Nothing past the picture's edge can be measured: the truth is the part in view.
    let truth = &in_view(&sample.centerline, phantom);
    let heading = sample.base_heading_rad;
    let Ok(m) = measure(&input, &MeasureSettings::default()) else {
        return Errors {
            shape_mm: f64::INFINITY,
            tda_deg: f64::INFINITY,
            wall_mm: f64::INFINITY,
            class_right: false,
            margin: None,
        };
    };
    let fwd = m
        .free
        .centerline
        .iter()
        .map(|p| dist_to(truth, p))
        .fold(0.0, f64::max);
    let back = (0..=200)
        .map(|i| {
            dist_to(
                &m.free.centerline,
                &point_at(truth, length(truth) * i as f64 / 200.0),
            )
        })
        .fold(0.0, f64::max);
    let tip = (m.tip() - truth.last().expect("a centerline")).norm();
    let a = m.free.descriptors.tda_rad - tda(truth, heading);
    let truth_wall = (0..=2000)
        .map(|i| phantom.wall_distance(&point_at(truth, length(truth) * i as f64 / 2000.0)))
        .fold(f64::INFINITY, f64::min);
    let class = shape_class(truth, heading).expect("the plan's shape has a class");
    Errors {
        shape_mm: fwd.max(back).max(tip) / MM,
        tda_deg: a.sin().atan2(a.cos()).to_degrees().abs(),
        wall_mm: m.wall.map_or(f64::INFINITY, |w| {
            (w.free_min_distance - truth_wall).abs() / MM
        }),
        class_right: m.free.descriptors.class == class,
        margin: m.free.class_margin.relative_curvature,
    }
}

/// Writes the frames of `samples` (of `plan`), background.png and frames.csv into `dir`.
fn write_frames(
    dir: &Path,
    phantom: &Phantom,
    mask: &GrayImage,
    plan: &magplan::measure::PredictedPlan,
    samples: &[&PredictedSample],
) {
    std::fs::create_dir_all(dir).expect("the frames directory");
    let mut csv = String::from("frame,step,insertion_mm\n");
    for (i, s) in samples.iter().enumerate() {
        let step = plan
            .steps
            .iter()
            .find(|(_, ss)| ss.iter().any(|x| std::ptr::eq(x, *s)))
            .map(|(k, _)| *k)
            .expect("the sample is the plan's");
        let (frame, background) = render(phantom, mask, s, false);
        let name = format!("frame_{i:03}.png");
        frame.save(dir.join(&name)).expect("a frame is written");
        if i == 0 {
            background
                .save(dir.join("background.png"))
                .expect("the background");
        }
        csv.push_str(&format!("{name},{step},{}\n", s.insertion * 1e3));
    }
    std::fs::write(dir.join("frames.csv"), csv).expect("frames.csv");
}

/// The polyline up to where it first leaves the picture (the rectangle through the edge
/// pixels' centres), cut there.
fn in_view(line: &[Point2<f64>], phantom: &Phantom) -> Vec<Point2<f64>> {
    let (w, h) = phantom.size_px();
    let px = PixelFrame {
        width: w,
        height: h,
        mm_per_px: phantom.mm_per_px(),
    };
    let (lo, hi) = (
        px.to_m(0.0, f64::from(h) - 1.0),
        px.to_m(f64::from(w) - 1.0, 0.0),
    );
    let inside = |p: &Point2<f64>| p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y;
    let mut out = vec![line[0]];
    for seg in line.windows(2) {
        if inside(&seg[1]) {
            out.push(seg[1]);
            continue;
        }
        // Bisect for the crossing.
        let (mut a, mut b) = (0.0, 1.0);
        for _ in 0..50 {
            let m = 0.5 * (a + b);
            if inside(&(seg[0] + (seg[1] - seg[0]) * m)) {
                a = m;
            } else {
                b = m;
            }
        }
        out.push(seg[0] + (seg[1] - seg[0]) * a);
        break;
    }
    out
}

/// The phantom as a mask (lumen 255, walls 0, anti-aliased by the wall distance).
fn mask_of(phantom: &Phantom) -> GrayImage {
    let (w, h) = phantom.size_px();
    let px = PixelFrame {
        width: w,
        height: h,
        mm_per_px: phantom.mm_per_px(),
    };
    GrayImage::from_fn(w, h, |c, r| {
        let d = phantom.wall_distance(&px.to_m(f64::from(c), f64::from(r)));
        image::Luma([((0.5 + d / px.m_per_px()).clamp(0.0, 1.0) * 255.0).round() as u8])
    })
}

fn main() {
    let (mut all, mut frames_dir, mut plans) = (false, None, Vec::new());
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--all-samples" => all = true,
            "--frames" => frames_dir = args.next().map(std::path::PathBuf::from),
            _ => plans.push(a),
        }
    }
    assert!(
        !plans.is_empty(),
        "give PLAN.json files (made by magplan plan)"
    );
    let mut totals: Vec<Errors> = Vec::new();
    for path in plans {
        let t = std::time::Instant::now();
        let plan = read_plan(Path::new(&path)).expect("a readable plan");
        let ph = plan.phantom.as_ref().expect("the plan names its phantom");
        let image = ph.image.as_ref().expect("the plan names its phantom image");
        let overrides = PhantomOverrides {
            mm_per_px: ph.mm_per_px,
            ..Default::default()
        };
        let phantom = Phantom::load(image, &overrides).expect("the plan's phantom loads");
        let mask = mask_of(&phantom);
        let samples: Vec<&PredictedSample> = plan
            .steps
            .iter()
            .flat_map(|(_, s)| {
                let n = s.len();
                let pick: Vec<usize> = if all || n <= 3 {
                    (0..n).collect()
                } else {
                    vec![0, n / 2, n - 1]
                };
                pick.into_iter().map(move |i| &s[i])
            })
            .collect();
        let jpeg_at = samples.len() / 2;
        if let Some(dir) = frames_dir.as_ref().filter(|_| totals.is_empty()) {
            write_frames(dir, &phantom, &mask, &plan, &samples);
        }
        let errs: Vec<Errors> = samples
            .par_iter()
            .enumerate()
            .map(|(i, s)| frame_errors(&phantom, &mask, s, i == jpeg_at))
            .collect();
        for (s, e) in samples.iter().zip(&errs) {
            if e.shape_mm > 0.1 || e.tda_deg > 1.0 || e.wall_mm > 0.05 || !e.class_right {
                println!(
                    "  at {:.1} mm (plan clearance {:.3} mm): shape {:.3} mm, TDA {:.3}°, wall {:.4} mm, class {}",
                    s.insertion * 1e3,
                    s.min_wall_distance.unwrap_or(f64::NAN) * 1e3,
                    e.shape_mm,
                    e.tda_deg,
                    e.wall_mm,
                    if e.class_right { "right" } else { "wrong" }
                );
            }
        }
        let worst = |f: fn(&Errors) -> f64| errs.iter().map(f).fold(0.0, f64::max);
        let right = errs.iter().filter(|e| e.class_right).count();
        let borderline = errs
            .iter()
            .filter(|e| e.margin.is_some_and(|m| m < 0.1))
            .count();
        println!(
            "{}: {} frames of {} steps in {:.0} s: worst shape {:.3} mm, TDA {:.3}°, wall {:.4} mm; class right {right}/{} ({borderline} within 10 % of the next class)",
            phantom.name(),
            errs.len(),
            plan.steps.len(),
            t.elapsed().as_secs_f64(),
            worst(|e| e.shape_mm),
            worst(|e| e.tda_deg),
            worst(|e| e.wall_mm),
            errs.len()
        );
        totals.extend(errs);
    }
    let worst = |f: fn(&Errors) -> f64| totals.iter().map(f).fold(0.0, f64::max);
    let right = totals.iter().filter(|e| e.class_right).count();
    let n = totals.len();
    let met = |ok: bool| if ok { "met" } else { "NOT met" };
    println!(
        "all {n} frames: shape ≤ {:.3} mm (target 0.1: {}), TDA ≤ {:.3}° (target 1: {}), wall ≤ {:.4} mm (target 0.05: {}), class right in {right}/{n} = {:.0} % (target 90 %: {})",
        worst(|e| e.shape_mm),
        met(worst(|e| e.shape_mm) <= 0.1),
        worst(|e| e.tda_deg),
        met(worst(|e| e.tda_deg) <= 1.0),
        worst(|e| e.wall_mm),
        met(worst(|e| e.wall_mm) <= 0.05),
        100.0 * right as f64 / n.max(1) as f64,
        met(10 * right >= 9 * n),
    );
}
