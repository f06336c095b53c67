//! The continuous plan's trade-off between the samples' clearance and the links: the
//! default serpentine planned `--continuous` under several costs of a link over the rig's
//! increments (`ContinuousSettings::broken_link_cost`), each printed with its per-sample
//! mean and minimum, snap-throughs, the links that touch a wall, how many are made with the
//! insertion held, and the planning time with the part of it the held links take.
//!
//! `cargo run --release --example continuous_link_cost [IMAGE] [OBJECTIVE] [COST_MM...]`
//!
//! OBJECTIVE is `nominal` (default) or `robust`; the costs default to 8 (the planner's
//! default), 5, 4 and 3 mm of summed clearance.

use magplan::phantom::{Phantom, PhantomOverrides};
use magplan::plan::continuous::ContinuousSettings;
use magplan::plan::{NoProgress, Objective, PlanSettings, plan};
use magplan::rig::Rig;
use magplan::rod::Robot;

#[path = "support/args.rs"]
mod support;

fn main() {
    let mut args = support::Args::new();
    let image = args.image();
    let objective = match args.word("nominal").as_str() {
        "robust" => Objective::Robust,
        _ => Objective::Nominal,
    };
    let costs_mm = args.numbers(&[8.0, 5.0, 4.0, 3.0]);
    let phantom =
        Phantom::load(std::path::Path::new(&image), &PhantomOverrides::default()).expect("phantom");
    let (robot, rig) = (Robot::default(), Rig::default());
    println!("{image}, objective {objective:?}");
    println!(
        "| broken-link cost (mm) | mean / min (mm) | snaps | links touching | links held | run min (mm) | plan s | of which held links s |"
    );
    println!("|--:|---|--:|--:|--:|--:|--:|--:|");
    for cost in costs_mm {
        let settings = PlanSettings {
            objective,
            continuous: Some(ContinuousSettings {
                broken_link_cost: cost * 1e-3,
                ..ContinuousSettings::default()
            }),
            ..PlanSettings::default()
        };
        let ts = settings.transition;
        let p = plan(&phantom, &robot, &rig, &settings, &NoProgress).expect("plan");
        let links: Vec<_> = p
            .steps
            .iter()
            .filter_map(|s| s.transition.as_ref())
            .collect();
        let snaps = links.iter().filter(|l| l.snaps_through(&ts)).count();
        let touching = links.iter().filter(|l| l.max_wall_force > 0.0).count();
        let held = links
            .iter()
            .filter(|l| l.insertion_held_at.is_some())
            .count();
        let run_min = links
            .iter()
            .map(|l| l.min_clearance)
            .chain(p.steps.iter().map(|s| s.min_clearance))
            .fold(f64::INFINITY, f64::min);
        for (s, l) in p.steps.iter().zip(&links) {
            if l.snaps_through(&ts) {
                eprintln!(
                    "cost {cost} mm: the link from {:.1} mm snaps through ({:.2} mm), {}",
                    p.depths[s.range.0] * 1e3,
                    l.max_jump * 1e3,
                    l.insertion_held_at
                        .map_or("made while advancing".to_string(), |d| {
                            format!("held at {:.1} mm", d * 1e3)
                        })
                );
            }
        }
        let held_s: f64 = p
            .stage_times_s
            .iter()
            .filter(|(stage, _)| *stage == "held links")
            .map(|(_, s)| s)
            .sum();
        println!(
            "| {cost} | {:.3} / {:.2} | {snaps} | {touching} of {} | {held} | {:.2} | {:.1} | {held_s:.1} |",
            p.mean_min_clearance() * 1e3,
            p.worst_min_clearance() * 1e3,
            links.len(),
            run_min * 1e3,
            p.planning_time_s,
        );
    }
}
