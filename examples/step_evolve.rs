//! The evolutionary search ([`magplan::plan::evolve`]) on one step, from the centred shape,
//! its best refined finely: what one condition can hold over that step, found by a search
//! other than the step ceiling's sampling.
//!
//! `cargo run --release --example step_evolve [IMAGE] FROM_MM TO_MM [HALF_WIDTH_MM] [SEED]`
//!
//! Samples every 1 mm (at most) from FROM_MM to TO_MM insertion; the hybrid strategy with
//! the electromagnet off (as on the serpentine, where no free part fits in its sphere); the
//! search in the planner's sampling field (dipole, 2 mm rod), the refinement in its fine one
//! (tabulated field, 1 mm rod, 15 iterations).

use magplan::field::FieldModel;
use magplan::phantom::{Phantom, PhantomOverrides};
use magplan::plan::evaluate::Evaluator;
use magplan::plan::evolve::{EvolveSettings, evolve};
use magplan::plan::refine::{RefineSettings, refine};
use magplan::plan::{PlanSettings, Strategy};
use magplan::rig::Rig;
use magplan::rod::Robot;

#[path = "support/args.rs"]
mod args;
use args::Args;

fn main() {
    let mut args = Args::new();
    let path = args.image();
    let (from_mm, to_mm) = (args.number(55.7), args.number(61.7));
    let half_width_mm = args.number(35.0);
    let seed = args.number(0.0) as u64;
    let phantom =
        Phantom::load(std::path::Path::new(&path), &PhantomOverrides::default()).expect("phantom");
    let (robot, rig) = (Robot::default(), Rig::default());
    let settings = PlanSettings::default();
    let search = settings.sampler(&robot, &rig, &phantom);
    let fine = Evaluator::new(
        &robot,
        &rig,
        &phantom,
        settings.refine_solver,
        FieldModel::Tabulated,
    );
    let n = ((to_mm - from_mm) / 1.0).ceil().max(1.0) as usize;
    let poses: Vec<_> = (0..=n)
        .map(|k| search.pose((from_mm + (to_mm - from_mm) * k as f64 / n as f64) * 1e-3))
        .collect();
    let es = EvolveSettings {
        half_width: half_width_mm * 1e-3,
        seed: EvolveSettings::default().seed.wrapping_add(seed),
        ..EvolveSettings::default()
    };
    let t = std::time::Instant::now();
    let found = evolve(&search, Strategy::Hybrid, &poses, false, None, &es);
    let search_s = t.elapsed().as_secs_f64();
    let Some(best) = found.best() else {
        println!("{from_mm}-{to_mm} mm: no feasible condition found ({search_s:.1} s)");
        return;
    };
    let refined = refine(
        &fine,
        &best.condition,
        &poses,
        false,
        &RefineSettings {
            max_iterations: 15,
            ..RefineSettings::default()
        },
    );
    println!(
        "{from_mm}-{to_mm} mm: search {:.3} mm ({} generations, {} solves, {} of {} runs stalled, {search_s:.1} s), refined {:.3} mm",
        best.score * 1e3,
        found.generations,
        found.evaluations,
        found.stalled,
        es.runs,
        refined.min_clearance * 1e3
    );
}
