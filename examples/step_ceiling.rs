//! The per-step ceiling: what one condition can hold over a step, from a global search far
//! larger than the planner's, for every step the planner could choose; and the best plan
//! those ceilings allow. It shows with numbers where a bend is too sharp for the targets,
//! step by step rather than depth by depth (a step holds one condition while the robot
//! advances, which is what the bends punish).
//!
//! `cargo run --release --example step_ceiling [IMAGE] [SAMPLES] [MAX_STEP_MM] [SEARCH] [CSV]`
//!
//! CSV, if given, receives every searched step's ceiling (`from_mm,to_mm,ceiling_mm`), so
//! that other layouts can be weighed without searching again.
//!
//! For every candidate step (the planner's breakpoints, every 2 mm, steps up to
//! MAX_STEP_MM long, default 12, and the planner's own steps whatever their length), two
//! independent searches (SEARCH: `window`, `evolve` or `both`, the default):
//! - `window`: SAMPLES conditions of the hybrid strategy (default 30 000) are ranked by the
//!   proxy of [`window_search`], the best 300 followed over the step, the best 16 of those
//!   refined briefly in the search's field;
//! - `evolve`: the differential evolution of [`evolve`] (3 runs of 60 members) from the
//!   centred shape, its members ranked by their score.
//!
//! The window search's best 4 and the evolution's best 6 are refined for the step alone in the exact field (1 mm rod, 15
//! iterations); the best result of either is the step's ceiling. The segmentation of
//! [`magplan::plan::segment`] then picks the best plan over the ceilings, with the
//! planner's step limit; and [`best_plain_mean`] the layout with the highest plain mean
//! of step minima, the mean target, whatever its worst step.

use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use magplan::field::FieldModel;
use magplan::phantom::{Phantom, PhantomOverrides};
use magplan::plan::evaluate::Evaluator;
use magplan::plan::evolve::{EvolveSettings, evolve};
use magplan::plan::refine::{RefineSettings, refine};
use magplan::plan::search::{SampledSeeder, WindowSearchSettings, window_search};
use magplan::plan::segment::{Interval, SegmentSettings, StepScores, segment};
use magplan::plan::{NoProgress, PlanSettings, Strategy, plan};
use magplan::rig::Rig;
use magplan::rod::Robot;
use rayon::prelude::*;

#[path = "support/args.rs"]
mod args;
use args::Args;

/// Ceilings by step, mm.
struct Ceilings(HashMap<Interval, f64>);

impl StepScores for Ceilings {
    fn score(&self, iv: Interval) -> Option<f64> {
        self.0.get(&iv).copied()
    }
}

/// The layout of at most `max_steps` searched steps between `breakpoints` with the highest
/// plain mean of their ceilings (the mean target) among those whose every step
/// holds at least `floor`: the steps and their ceilings, or `None` if no layout holds the
/// floor. Written here because the planner's segmentation weights steps by length on
/// purpose (see [`magplan::plan::segment`]); only the searched steps count, since a longer
/// step's ceiling is not known.
fn best_plain_mean(
    ceilings: &Ceilings,
    breakpoints: &[usize],
    max_steps: usize,
    floor: f64,
) -> Option<(Vec<Interval>, Vec<f64>)> {
    let b = breakpoints.len();
    let iv = |i: usize, j: usize| Interval {
        start: breakpoints[i],
        end: breakpoints[j],
    };
    let ceiling = |i: usize, j: usize| {
        ceilings
            .score(iv(i, j))
            .filter(|v| v.is_finite() && *v >= floor)
    };
    // sum[k][j]: the highest sum of k step scores covering breakpoints 0..=j.
    let kmax = max_steps.min(b - 1);
    let mut sum = vec![vec![f64::NEG_INFINITY; b]; kmax + 1];
    let mut from = vec![vec![usize::MAX; b]; kmax + 1];
    sum[0][0] = 0.0;
    for k in 1..=kmax {
        for j in 1..b {
            for i in 0..j {
                let Some(c) = ceiling(i, j) else { continue };
                let v = sum[k - 1][i] + c;
                if v > sum[k][j] {
                    sum[k][j] = v;
                    from[k][j] = i;
                }
            }
        }
    }
    let k = (1..=kmax)
        .filter(|&k| sum[k][b - 1].is_finite())
        .max_by(|&x, &y| (sum[x][b - 1] / x as f64).total_cmp(&(sum[y][b - 1] / y as f64)))?;
    let (mut steps, mut scores, mut j) = (Vec::new(), Vec::new(), b - 1);
    for k in (1..=k).rev() {
        let i = from[k][j];
        steps.push(iv(i, j));
        scores.push(ceiling(i, j).expect("a chosen step has a ceiling"));
        j = i;
    }
    steps.reverse();
    scores.reverse();
    Some((steps, scores))
}

fn main() {
    let mut args = Args::new();
    let path = args.image();
    let samples = args.number(30000.0) as usize;
    let max_step_mm = args.number(12.0);
    let search_name = args.word("both");
    let (use_window, use_evolve) = match search_name.as_str() {
        "window" => (true, false),
        "evolve" => (false, true),
        "both" => (true, true),
        other => panic!("SEARCH is window, evolve or both, not {other:?}"),
    };
    let csv = args.word("");
    let phantom =
        Phantom::load(std::path::Path::new(&path), &PhantomOverrides::default()).expect("phantom");
    let (robot, rig) = (Robot::default(), Rig::default());
    let settings = PlanSettings::default();
    let t = Instant::now();
    let planned = plan(&phantom, &robot, &rig, &settings, &NoProgress).expect("a plan");
    let plan_s = t.elapsed().as_secs_f64();

    let sampler = settings.sampler(&robot, &rig, &phantom);
    let fine = Evaluator::new(
        &robot,
        &rig,
        &phantom,
        settings.refine_solver,
        FieldModel::Exact,
    );
    let poses: Vec<_> = planned.depths.iter().map(|&d| sampler.pose(d)).collect();
    let n = poses.len();
    let every = settings.breakpoint_every;
    let mut breakpoints: Vec<usize> = (0..n).step_by(every).collect();
    if *breakpoints.last().unwrap() != n - 1 {
        breakpoints.push(n - 1);
    }
    let longest = (max_step_mm * 1e-3 / settings.sample_spacing).round() as usize;
    let mut steps: Vec<Interval> = Vec::new();
    for (i, &a) in breakpoints.iter().enumerate() {
        for &b in &breakpoints[i + 1..] {
            if b - a <= longest {
                steps.push(Interval { start: a, end: b });
            }
        }
    }
    for s in &planned.steps {
        let iv = Interval {
            start: s.range.0,
            end: s.range.1,
        };
        if !steps.contains(&iv) {
            steps.push(iv);
        }
    }
    // The electromagnet only where the planner allowed it (the whole free part inside its
    // sphere); on the serpentine that is nowhere.
    let em_ok = |iv: &Interval| {
        planned
            .steps
            .iter()
            .filter(|s| s.range.0 <= iv.end && iv.start <= s.range.1)
            .all(|s| s.em_allowed)
    };
    let search = WindowSearchSettings {
        samples,
        followed: 300,
        keep: 16,
        ..WindowSearchSettings::default()
    };
    let seeder = SampledSeeder::default();
    let screen = RefineSettings {
        max_iterations: 4,
        ..RefineSettings::default()
    };
    let deep = RefineSettings {
        max_iterations: 15,
        ..RefineSettings::default()
    };
    let evolve_settings = EvolveSettings::default();
    let done = AtomicUsize::new(0);
    let t = Instant::now();
    let ceilings: HashMap<Interval, f64> = steps
        .par_iter()
        .map(|iv| {
            let range = &poses[iv.start..=iv.end];
            let allowed = em_ok(iv);
            let mut finalists: Vec<_> = Vec::new();
            if use_window {
                let found =
                    window_search(&sampler, &seeder, Strategy::Hybrid, range, allowed, &search);
                let mut screened: Vec<_> = found
                    .iter()
                    .map(|c| refine(&sampler, &c.condition, range, allowed, &screen))
                    .collect();
                screened.sort_by(|a, b| b.min_clearance.total_cmp(&a.min_clearance));
                finalists.extend(screened.into_iter().take(4).map(|r| r.condition));
            }
            if use_evolve {
                let found = evolve(
                    &sampler,
                    Strategy::Hybrid,
                    range,
                    allowed,
                    None,
                    &evolve_settings,
                );
                finalists.extend(found.found.into_iter().take(6).map(|c| c.condition));
            }
            let best = finalists
                .iter()
                .map(|c| refine(&fine, c, range, allowed, &deep).min_clearance)
                .fold(f64::NEG_INFINITY, f64::max);
            let k = done.fetch_add(1, Ordering::Relaxed) + 1;
            if k % 25 == 0 {
                eprintln!(
                    "{k} of {} steps, {:.0} s",
                    steps.len(),
                    t.elapsed().as_secs_f64()
                );
            }
            (*iv, best * 1e3)
        })
        .collect();
    let search_s = t.elapsed().as_secs_f64();
    if !csv.is_empty() {
        let mut rows: Vec<(&Interval, &f64)> = ceilings.iter().collect();
        rows.sort_by_key(|(iv, _)| (iv.start, iv.end));
        let mut text = String::from("from_mm,to_mm,ceiling_mm\n");
        for (iv, c) in rows {
            let (a, b) = (planned.depths[iv.start] * 1e3, planned.depths[iv.end] * 1e3);
            text.push_str(&format!("{a:.3},{b:.3},{c:.4}\n"));
        }
        magplan::report::write_atomic_bytes(std::path::Path::new(&csv), text.as_bytes())
            .expect("the CSV is writable");
    }

    let mm = |k: usize| planned.depths[k] * 1e3;
    println!("## The plan's steps against their ceilings\n");
    println!("| step, insertion mm | plan mm | ceiling mm |");
    println!("|---|---|---|");
    for s in &planned.steps {
        let iv = Interval {
            start: s.range.0,
            end: s.range.1,
        };
        println!(
            "| {:.0}-{:.0} | {:.2} | {:.2} |",
            mm(iv.start),
            mm(iv.end),
            s.min_clearance * 1e3,
            ceilings[&iv]
        );
    }
    let ceilings = Ceilings(ceilings);
    let best = segment(
        &ceilings,
        &breakpoints,
        &SegmentSettings {
            max_steps: settings.max_steps,
            ..SegmentSettings::default()
        },
    )
    .expect("a segmentation over the ceilings");
    println!(
        "\n## The best plan over the ceilings ({} steps at most)\n",
        settings.max_steps
    );
    println!("| step, insertion mm | ceiling mm |");
    println!("|---|---|");
    let scores: Vec<f64> = best
        .steps
        .iter()
        .map(|iv| ceilings.score(*iv).expect("a chosen step has a ceiling"))
        .collect();
    for (iv, s) in best.steps.iter().zip(&scores) {
        println!("| {:.0}-{:.0} | {s:.2} |", mm(iv.start), mm(iv.end));
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let worst = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let plan_scores: Vec<f64> = planned
        .steps
        .iter()
        .map(|s| s.min_clearance * 1e3)
        .collect();
    // The narrowest stretch: the 2 mm step with the lowest ceiling, which every plan must
    // cover with a step at least that long.
    let shortest = ceilings
        .0
        .iter()
        .filter(|(iv, _)| iv.end - iv.start == every)
        .min_by(|a, b| a.1.total_cmp(b.1))
        .expect("2 mm steps");
    println!(
        "\nplan: {} steps, mean {:.2} mm, worst {:.2} mm ({plan_s:.1} s)",
        plan_scores.len(),
        mean(&plan_scores),
        worst(&plan_scores)
    );
    println!(
        "best over the ceilings: {} steps, mean {:.2} mm, worst {:.2} mm, length-weighted mean {:.2} mm",
        scores.len(),
        mean(&scores),
        worst(&scores),
        best.mean
    );
    // The plain mean (the target's) can be raised by cutting the straight lead-in into
    // short steps; against a floor on the worst step it says what a plan at least as good
    // as the planner's, or the best the ceilings allow, could reach.
    println!(
        "\n## The highest plain mean over the ceilings ({} steps at most)\n",
        settings.max_steps
    );
    println!("| worst step at least, mm | steps | mean mm | worst mm | layout, insertion mm |");
    println!("|---|---|---|---|---|");
    let floors = [
        ("none", f64::NEG_INFINITY),
        ("the plan's", worst(&plan_scores)),
        ("the best over the ceilings", worst(&scores)),
    ];
    for (name, floor) in floors {
        let Some((steps, scores)) =
            best_plain_mean(&ceilings, &breakpoints, settings.max_steps, floor)
        else {
            println!("| {name} ({floor:.2}) | none | | | |");
            continue;
        };
        let layout: Vec<String> = steps
            .iter()
            .map(|iv| format!("{:.0}-{:.0}", mm(iv.start), mm(iv.end)))
            .collect();
        println!(
            "| {name} ({floor:.2}) | {} | {:.2} | {:.2} | {} |",
            scores.len(),
            mean(&scores),
            worst(&scores),
            layout.join(", ")
        );
    }
    println!(
        "lowest 2 mm step: {:.0}-{:.0} mm insertion, {:.2} mm",
        mm(shortest.0.start),
        mm(shortest.0.end),
        shortest.1
    );
    println!(
        "{} candidate steps searched ({search_name}) in {search_s:.0} s",
        ceilings.0.len()
    );
}
