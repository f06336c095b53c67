//! How the default plan's moves between steps hold the robot off the walls, and what
//! planning each as a path ([`magplan::plan::path_move`]) changes. The plan is made with
//! path moves switched off; each of its moves that touches a wall is then made again:
//! straight and lifted, the clearance at each node of the reference route (followed by
//! continuation), as a path along every route, and relayed through each holder (one
//! magnet alone holding the robot while the other crosses, [`magplan::plan::relay`]).
//!
//! `cargo run --release --example move_paths [IMAGE] [MOVE]` (MOVE k: only the move from
//! step k to step k + 1)

use magplan::phantom::{Phantom, PhantomOverrides};
use magplan::plan::evaluate::SampleState;
use magplan::plan::path_move::{PathMove, PathSettings, Sequence, low_lift, path_move};
use magplan::plan::relay::{Relay, holders, relay_through};
use magplan::plan::transition::{TransitionResult, simulate};
use magplan::plan::{NoProgress, Objective, PlanSettings, plan};
use magplan::rig::Rig;
use magplan::rod::Robot;

#[path = "support/args.rs"]
mod args;
use args::Args;

fn main() {
    let mut args = Args::new();
    let path = args.image();
    let only = args.number(-1.0);
    let phantom =
        Phantom::load(std::path::Path::new(&path), &PhantomOverrides::default()).expect("phantom");
    let (robot, rig) = (Robot::default(), Rig::default());
    // Nominal, as BENCHMARKS.md's figures of it.
    let settings = PlanSettings {
        path_move: None,
        objective: Objective::Nominal,
        ..PlanSettings::default()
    };
    let t = std::time::Instant::now();
    let p = plan(&phantom, &robot, &rig, &settings, &NoProgress).expect("plan");
    println!(
        "plan without path moves: mean {:.3} mm, worst {:.3} mm ({:.1} s)",
        p.mean_min_clearance() * 1e3,
        p.worst_min_clearance() * 1e3,
        t.elapsed().as_secs_f64()
    );
    // The planner's own evaluator of moves (its background field too), walls on.
    let mover = settings.mover(&robot, &rig, &phantom);
    let ts = settings.transition;
    let path = PathSettings::default();
    let show = |name: &str, r: &TransitionResult, secs: f64| {
        println!(
            "  {name:<24} min {:.2} mm, jump {:.2} mm, legs {:2}, safe {}, clean {} ({:.2} s)",
            r.min_clearance * 1e3,
            r.max_jump * 1e3,
            r.legs.len(),
            r.is_safe(&ts),
            r.is_clean(&ts),
            secs
        );
    };
    for k in 1..p.steps.len() {
        let (prev, step) = (&p.steps[k - 1], &p.steps[k]);
        let Some(made) = &prev.transition else {
            continue;
        };
        if made.is_clean(&ts) || (only >= 0.0 && k != only as usize) {
            continue;
        }
        let start: &SampleState = prev.samples.last().expect("a step has samples");
        let pose = mover.pose(p.depths[step.range.0]);
        println!(
            "move {k} -> {} at {:.1} mm: planned min {:.2} mm, jump {:.2}, legs {}",
            k + 1,
            p.depths[step.range.0] * 1e3,
            made.min_clearance * 1e3,
            made.max_jump * 1e3,
            made.legs.len()
        );
        for (name, s) in [("straight", ts), ("lifted", ts.lifted())] {
            if std::env::var_os("ONLY_PATHS").is_some() {
                break;
            }
            let t = std::time::Instant::now();
            let r = simulate(&mover, &prev.condition, &step.condition, &pose, start, &s);
            show(name, &r, t.elapsed().as_secs_f64());
        }
        for (name, lift) in [
            ("straight", 0.0),
            ("low", low_lift(&rig)),
            ("lifted", ts.lift_height),
        ] {
            for sequence in Sequence::ALL {
                let m = PathMove {
                    ev: &mover,
                    pose: &pose,
                    start,
                    em_allowed: step.em_allowed,
                    lift,
                    sequence,
                    transition: &ts,
                    path: &path,
                    give_up_below: f64::NEG_INFINITY,
                };
                let t = std::time::Instant::now();
                let r = path_move(&m, &prev.condition, &step.condition).expect("never given up");
                show(
                    &format!("path {name} {sequence:?}"),
                    &r,
                    t.elapsed().as_secs_f64(),
                );
            }
        }
        let relay = Relay {
            path: PathMove {
                ev: &mover,
                pose: &pose,
                start,
                em_allowed: step.em_allowed,
                lift: 0.0,
                sequence: Sequence::Together,
                transition: &ts,
                path: &path,
                give_up_below: ts.contact_clearance,
            },
            refine: &settings.refine,
        };
        for h in holders(&relay, &prev.condition, &step.condition, &[]) {
            let t = std::time::Instant::now();
            let Some(r) = relay_through(&relay, &prev.condition, &h, &step.condition) else {
                println!(
                    "  relay arm{}: its leg in touches",
                    h.condition.magnets[0].arm + 1
                );
                continue;
            };
            let m = &h.condition.magnets[0];
            show(
                &format!(
                    "relay arm{} ({:.0},{:.0}) {:.2}",
                    m.arm + 1,
                    m.center.x * 1e3,
                    m.center.y * 1e3,
                    h.clearance * 1e3
                ),
                &r,
                t.elapsed().as_secs_f64(),
            );
        }
    }
}
