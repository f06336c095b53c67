//! Plans a phantom with each strategy and prints the figures and stage times.
//!
//! `cargo run --release --example plan_timing [IMAGE] [STRATEGY...]`
//!
//! With `MAGPLAN_DB_GRID_MM=X` set, a shape database is built first (that strategy-wide
//! sweep on an X mm grid) and the plans are seeded from it as well as from the grid.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use magplan::database::{BuildSettings, ShapeIndex, build};
use magplan::phantom::{Phantom, PhantomOverrides};
use magplan::plan::database_seed::DatabaseSeeder;
use magplan::plan::search::SampledSeeder;
use magplan::plan::{PlanSettings, Progress, Strategy, plan_with_seeder};
use magplan::rig::Rig;
use magplan::rod::Robot;

/// Prints each stage as it starts.
struct Print(Instant, AtomicU64);

impl Progress for Print {
    fn stage(&self, name: &str, total: u64) {
        eprintln!("{:7.2} s  {name} ({total})", self.0.elapsed().as_secs_f64());
        self.1.store(0, Ordering::Relaxed);
    }
    fn tick(&self) {
        let k = self.1.fetch_add(1, Ordering::Relaxed) + 1;
        if k % 10 == 0 {
            eprintln!("{:7.2} s    {k}", self.0.elapsed().as_secs_f64());
        }
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .unwrap_or_else(|| "phantoms/serpentine.png".into());
    let strategies: Vec<Strategy> = args.map(|s| s.parse().unwrap()).collect();
    let strategies = if strategies.is_empty() {
        Strategy::ALL.to_vec()
    } else {
        strategies
    };
    let phantom =
        Phantom::load(std::path::Path::new(&path), &PhantomOverrides::default()).expect("phantom");
    let (robot, rig) = (Robot::default(), Rig::default());
    let db = std::env::var("MAGPLAN_DB_GRID_MM").ok().map(|g| {
        let t = Instant::now();
        let mut s = BuildSettings::default();
        s.sweep.grid_mm = g.parse().expect("MAGPLAN_DB_GRID_MM is a number");
        let db = build(&robot, &rig, &s, None).expect("database");
        let index = ShapeIndex::new(&db.entries);
        eprintln!(
            "database: {} entries in {:.1} s",
            db.entries.len(),
            t.elapsed().as_secs_f64()
        );
        (db, index)
    });
    println!(
        "| strategy | steps | mean min wall mm | worst mm | ideal mm | bound mean mm | bound worst mm | time s |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for strategy in strategies {
        let settings = PlanSettings {
            strategy,
            evolve: std::env::var("MAGPLAN_THOROUGH")
                .is_ok()
                .then(magplan::plan::evolve::EvolveSettings::default),
            ..PlanSettings::default()
        };
        let search = SampledSeeder {
            settings: settings.seeds.clone(),
        };
        let with_db = db.as_ref().map(|(db, index)| DatabaseSeeder {
            entries: &db.entries,
            index,
            neighbours: 8,
            search: search.clone(),
        });
        let seeder: &dyn magplan::plan::search::Seeder = match &with_db {
            Some(s) => s,
            None => &search,
        };
        let p = plan_with_seeder(
            &phantom,
            &robot,
            &rig,
            &settings,
            seeder,
            &Print(Instant::now(), AtomicU64::new(0)),
        )
        .expect("plan");
        for s in &p.steps {
            eprintln!(
                "  step {:?} coarse {:.2} refined {} final {:.2} bound {:.2} mm, {} magnets, em {:.1} mT",
                s.range,
                s.coarse_score * 1e3,
                s.refined_score
                    .map_or("(held)".into(), |v| format!("{:.2}", v * 1e3)),
                s.min_clearance * 1e3,
                s.bound_min_clearance().unwrap_or(f64::NAN) * 1e3,
                s.condition.magnets.len(),
                s.condition.em.norm() * 1e3
            );
        }
        eprintln!("  stages: {:?}", p.stage_times_s);
        let trs: Vec<_> = p
            .steps
            .iter()
            .filter_map(|s| s.transition.as_ref())
            .collect();
        let ts = &settings.transition;
        let count = |f: &dyn Fn(&&magplan::plan::transition::TransitionResult) -> bool| {
            trs.iter().filter(|t| f(t)).count()
        };
        eprintln!(
            "  moves: {} of {} clean (safe and >= 0.3 mm from the walls), {} safe; {} jump over 1 mm, {} bring a magnet inside the gap, {} leave the route; worst {:.2} mm, mean {:.2} mm; {} touch the walls, largest wall force {:.2} mN; {} through a waypoint, {} lifted",
            count(&|t| t.is_clean(ts)),
            trs.len(),
            count(&|t| t.is_safe(ts)),
            count(&|t| t.max_jump > ts.max_jump),
            count(&|t| t.gap_margin < -ts.gap_tolerance),
            count(&|t| t.off_route),
            trs.iter()
                .map(|t| t.min_clearance)
                .fold(f64::INFINITY, f64::min)
                * 1e3,
            trs.iter().map(|t| t.min_clearance).sum::<f64>() * 1e3 / trs.len().max(1) as f64,
            count(&|t| t.max_wall_force > 0.0),
            trs.iter().map(|t| t.max_wall_force).fold(0.0, f64::max) * 1e3,
            count(&|t| t.legs.len() > 1),
            count(&|t| t.legs.iter().any(|l| l.lift > 0.0)),
        );
        println!(
            "| {strategy} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.1} |",
            p.steps.len(),
            p.mean_min_clearance() * 1e3,
            p.worst_min_clearance() * 1e3,
            p.ideal_mean_min_clearance() * 1e3,
            p.bound_mean_min_clearance().unwrap_or(f64::NAN) * 1e3,
            p.bound_worst_min_clearance().unwrap_or(f64::NAN) * 1e3,
            p.planning_time_s
        );
    }
}
