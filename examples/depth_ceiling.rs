//! The per-depth ceiling: an intensive global search at single insertion depths, to show
//! with numbers where a bend is too sharp for the free part (what the planner's own
//! per-depth bound approximates in a fraction of the time).
//!
//! `cargo run --release --example depth_ceiling [IMAGE] [SAMPLES] [REFINED] [EVERY_MM]`
//!
//! At each depth: SAMPLES Halton-sampled conditions of the hybrid strategy (the planner's
//! global search, dipole field, 2 mm rod), the best REFINED of them refined for that depth
//! alone (exact field, 1 mm rod, 15 iterations), the best result printed.

use std::time::Instant;

use magplan::field::FieldModel;
use magplan::phantom::{Phantom, PhantomOverrides};
use magplan::plan::evaluate::Evaluator;
use magplan::plan::refine::{RefineSettings, refine};
use magplan::plan::search::{SampledSeedSettings, SampledSeeder, Seeder};
use magplan::plan::{PlanSettings, Strategy};
use magplan::rig::Rig;
use magplan::rod::Robot;
use rayon::prelude::*;

#[path = "support/args.rs"]
mod args;
use args::Args;

fn main() {
    let mut args = Args::new();
    let path = args.image();
    let samples = args.number(12000.0) as usize;
    let refined = args.number(8.0) as usize;
    let every_mm = args.number(4.0);
    let phantom =
        Phantom::load(std::path::Path::new(&path), &PhantomOverrides::default()).expect("phantom");
    let (robot, rig) = (Robot::default(), Rig::default());
    let plan = PlanSettings::default();
    let sampler = plan.sampler(&robot, &rig, &phantom);
    let fine = Evaluator::new(
        &robot,
        &rig,
        &phantom,
        plan.refine_solver,
        FieldModel::Exact,
    );
    let seeder = SampledSeeder {
        settings: SampledSeedSettings {
            samples,
            keep: refined,
            ..SampledSeedSettings::default()
        },
    };
    let settings = RefineSettings {
        max_iterations: 15,
        ..RefineSettings::default()
    };
    let depths = sampler.insertion.depths(plan.start_depth, every_mm * 1e-3);
    let t = Instant::now();
    let best: Vec<f64> = depths
        .par_iter()
        .map(|&d| {
            let pose = sampler.pose(d);
            seeder
                .seeds(&sampler, Strategy::Hybrid, &pose, false)
                .iter()
                .map(|c| refine(&fine, &c.condition, &[pose], false, &settings).min_clearance)
                .fold(f64::NEG_INFINITY, f64::max)
        })
        .collect();
    println!("| insertion mm | best min wall distance mm |");
    println!("|---|---|");
    for (d, b) in depths.iter().zip(&best) {
        println!("| {:.1} | {:.2} |", d * 1e3, b * 1e3);
    }
    let mean = best.iter().sum::<f64>() / best.len() as f64;
    let worst = best.iter().copied().fold(f64::INFINITY, f64::min);
    println!(
        "\n{} depths, {samples} samples and {refined} refined each: mean {:.2} mm, worst {:.2} mm, {:.1} s",
        depths.len(),
        mean * 1e3,
        worst * 1e3,
        t.elapsed().as_secs_f64()
    );
}
