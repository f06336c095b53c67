//! The free part's length against the bends: plans a phantom (hybrid, default rig and
//! settings) with the default robot's magnetised tip cut to each length, the body
//! lengthened to keep the robot 125 mm long, and prints the plan's figures.
//!
//! `cargo run --release --example tip_length [IMAGE] [TIP_MM...]` (default 10 15 20 25)
//!
//! What it shows: how much of the gap to a centred robot is the 25 mm tip's. A step holds
//! one condition while the robot advances, and the shorter the free part, the less of a
//! bend (and of the next bend's reversal) it spans at once. The insertion model lays the
//! body behind the free part along the centerline, so a shorter tip also means more of the
//! robot taken as centred by assumption: read the figures as the tip's share, not as a
//! design study.

use std::time::Instant;

use magplan::phantom::{Phantom, PhantomOverrides};
use magplan::plan::{NoProgress, PlanSettings, plan};
use magplan::rig::Rig;
use magplan::rod::Robot;

#[path = "support/args.rs"]
mod args;
use args::Args;

fn main() {
    let mut args = Args::new();
    let path = args.image();
    let lengths = args.numbers(&[10.0, 15.0, 20.0, 25.0]);
    let phantom =
        Phantom::load(std::path::Path::new(&path), &PhantomOverrides::default()).expect("phantom");
    let rig = Rig::default();
    let settings = PlanSettings::default();
    println!(
        "| tip mm | steps | mean min wall mm | worst mm | bound mean mm | bound worst mm | time s |"
    );
    println!("|---|---|---|---|---|---|---|");
    for tip_mm in lengths {
        let mut robot = Robot::default();
        let [body, tip] = &mut robot.sections[..] else {
            panic!("the default robot is a body and a tip")
        };
        body.length_mm += tip.length_mm - tip_mm;
        tip.length_mm = tip_mm;
        let t = Instant::now();
        let p = plan(&phantom, &robot, &rig, &settings, &NoProgress).expect("plan");
        let mm = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{:.2}", v * 1e3));
        println!(
            "| {tip_mm} | {} | {:.2} | {:.2} | {} | {} | {:.1} |",
            p.steps.len(),
            p.mean_min_clearance() * 1e3,
            p.worst_min_clearance() * 1e3,
            mm(p.bound_mean_min_clearance()),
            mm(p.bound_worst_min_clearance()),
            t.elapsed().as_secs_f64()
        );
    }
}
