//! Can the magnets be moved into the evolution's best condition for a step? For each weak
//! step of the default plan, the evolution ([`magplan::plan::evolve`]) runs from the
//! robot's state at the step's start; its best is then reached from there by a dozen
//! routes, each simulated in full with the walls, and the step followed on from where the
//! move leaves the robot.
//!
//! `cargo run --release --example approach_routes [IMAGE] [STEP]`
//!
//! Without STEP, every step the plan holds below 1.5 mm (about a minute on the
//! serpentine). The routes: straight in; lifted over the robot; turned at the old places
//! first; from 10, 20 and 40 mm further out (radially from the free part) and from that
//! far above; one arm at a time, each first; both retracted 40 mm, across, and in.

use magplan::field::FieldModel;
use magplan::phantom::{Phantom, PhantomOverrides};
use magplan::plan::evaluate::{Evaluator, SampleState};
use magplan::plan::evolve::{EvolveSettings, evolve};
use magplan::plan::transition::simulate;
use magplan::plan::{Condition, NoProgress, PlanSettings, plan};
use magplan::rig::Rig;
use magplan::rod::Robot;
use nalgebra::Point3;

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
    let settings = PlanSettings::default();
    let p = plan(&phantom, &robot, &rig, &settings, &NoProgress).expect("plan");
    println!(
        "plan: mean {:.3} mm, worst {:.3} mm",
        p.mean_min_clearance() * 1e3,
        p.worst_min_clearance() * 1e3
    );
    // The planner's evaluators: the search's, its moves' and its final pass's.
    fn walled(ev: Evaluator<'_>) -> Evaluator<'_> {
        Evaluator { walls: true, ..ev }
    }
    let sampler = settings.sampler(&robot, &rig, &phantom);
    let mover = walled(Evaluator::new(
        &robot,
        &rig,
        &phantom,
        settings.coarse_solver,
        settings.refine_model,
    ));
    let fin = walled(Evaluator::new(
        &robot,
        &rig,
        &phantom,
        settings.final_solver,
        FieldModel::Exact,
    ));
    let ts = settings.transition;
    let mm = |v: &[SampleState]| v.iter().map(|s| s.clearance).fold(f64::INFINITY, f64::min) * 1e3;
    for k in 1..p.steps.len() {
        let step = &p.steps[k];
        let wanted = if only >= 0.0 {
            k == only as usize
        } else {
            step.min_clearance < 1.5e-3
        };
        if !wanted {
            continue;
        }
        let prev = &p.steps[k - 1];
        let start = prev.samples.last().expect("a step has samples");
        let range: Vec<_> = (step.range.0..=step.range.1)
            .map(|i| sampler.pose(p.depths[i]))
            .collect();
        let t = std::time::Instant::now();
        let found = evolve(
            &sampler,
            settings.strategy,
            &range,
            step.em_allowed,
            Some(&start.eq),
            &EvolveSettings::default(),
        );
        let Some(best) = found.best() else {
            println!("step {k}: the evolution found no feasible condition");
            continue;
        };
        let target = best.condition.clone();
        let at_once = fin.run_in_lumen(&target, &range, Some(&start.eq));
        println!(
            "step {k}, {:.1}-{:.1} mm: plan {:.2} mm; evolution {:.2} mm ({:.0} s), switched on at once {:.2} mm",
            p.depths[step.range.0] * 1e3,
            p.depths[step.range.1] * 1e3,
            step.min_clearance * 1e3,
            best.score * 1e3,
            t.elapsed().as_secs_f64(),
            mm(&at_once)
        );
        // A route: legs through waypoints to the target, the first one lifted or not.
        let route = |name: &str, legs: &[Condition], lift_first: bool| {
            let (mut from, mut state) = (prev.condition.clone(), start.clone());
            let (mut min, mut jump, mut gap) = (f64::INFINITY, 0.0f64, f64::INFINITY);
            for (i, to) in legs.iter().enumerate() {
                let s = if i == 0 && lift_first {
                    ts.lifted()
                } else {
                    ts
                };
                let r = simulate(&mover, &from, to, &range[0], &state, &s);
                min = min.min(r.min_clearance);
                jump = jump.max(r.max_jump);
                gap = gap.min(r.gap_margin);
                state = r.end;
                from = to.clone();
            }
            let v = fin.run_in_lumen(&target, &range, Some(&state.eq));
            println!(
                "  {name:<22} step {:.2} mm; move: min {:.2} mm, jump {:.2} mm, gap margin {:.2} mm",
                mm(&v),
                min * 1e3,
                jump * 1e3,
                gap * 1e3
            );
        };
        let with_magnets = |c: &Condition, f: &dyn Fn(&mut magplan::plan::PlacedMagnet)| {
            let mut c = c.clone();
            c.magnets.iter_mut().for_each(f);
            c
        };
        route("straight", std::slice::from_ref(&target), false);
        route("lifted", std::slice::from_ref(&target), true);
        let turned = with_magnets(&prev.condition, &|m| {
            if let Some(t) = target.magnets.iter().find(|t| t.arm == m.arm) {
                m.angle = t.angle;
            }
        });
        route("turned first", &[turned, target.clone()], false);
        // Outward: from the middle of the robot's distal half, in the plane.
        let n = start.eq.centerline.len();
        let (tip, mid) = (start.eq.centerline[n - 1], start.eq.centerline[n / 2]);
        let c = Point3::new((tip.x + mid.x) / 2.0, (tip.y + mid.y) / 2.0, 0.0);
        let out = |cond: &Condition, far: f64| {
            with_magnets(cond, &|m| m.center += (m.center - c).normalize() * far)
        };
        for far in [0.01, 0.02, 0.04] {
            let far_mm = far * 1e3;
            route(
                &format!("from {far_mm:.0} mm out"),
                &[out(&target, far), target.clone()],
                false,
            );
            let above = with_magnets(&target, &|m| m.center.z += far);
            route(
                &format!("from {far_mm:.0} mm above"),
                &[above, target.clone()],
                false,
            );
        }
        if target.magnets.len() == 2 && prev.condition.magnets.len() == 2 {
            for first in 0..2 {
                let mut one = prev.condition.clone();
                one.magnets[first] = target.magnets[first];
                route(&format!("arm {first} first"), &[one, target.clone()], false);
            }
        }
        route(
            "out, across, in",
            &[
                out(&prev.condition, 0.04),
                out(&target, 0.04),
                target.clone(),
            ],
            false,
        );
    }
}
