//! Rod equilibrium of the 25 mm default tip in a two-magnet + electromagnet field: cold
//! (from straight) and warm (from the equilibrium before a 0.2 mm magnet move), with the
//! exact cylinder magnets (N50, 3.5 x 7 mm) and with their dipoles.
use std::hint::black_box;

use std::sync::atomic::{AtomicUsize, Ordering};

use criterion::{Criterion, criterion_group, criterion_main};

#[path = "support/cpu_time.rs"]
mod cpu_time;
use magplan::field::{CylinderMagnet, FieldModel, FieldSample, FieldSource, Sources, UniformField};
use magplan::rod::{
    BasePose, Contact, DEFAULT_CONTACT_STIFFNESS_N_PER_M2, Robot, RodProblem, SolverSettings,
    Start, Walls, solve,
};
use nalgebra::{Point2, Point3, Vector3};

/// Magnets at 15-30 mm from the tip's base, out of its reach; 5 mT from the electromagnet.
fn rig(offset_m: f64, model: FieldModel) -> Sources {
    let magnet = |c: Point3<f64>, d: Vector3<f64>| {
        CylinderMagnet::new(c, d, 3.5e-3, 7e-3, 1.42).expect("valid magnet")
    };
    Sources::new(
        vec![
            magnet(Point3::new(0.012 + offset_m, 0.028, 0.0), -Vector3::y()),
            magnet(Point3::new(0.030, -0.018, 0.0), Vector3::x()),
        ],
        UniformField::everywhere(Vector3::new(0.0, 0.005, 0.0)),
        model,
    )
}

/// Benchmarks `f` by wall time and, as `cpu/<name>`, by process CPU time.
fn both_clocks<R>(c: &mut Criterion, name: &str, mut f: impl FnMut() -> R) {
    c.bench_function(name, |b| b.iter(&mut f));
    c.bench_function(&format!("cpu/{name}"), |b| {
        b.iter_custom(|iters| {
            let start = cpu_time::process_cpu_ns();
            for _ in 0..iters {
                black_box(f());
            }
            std::time::Duration::from_nanos(cpu_time::process_cpu_ns() - start)
        })
    });
}

/// Counts field evaluations, to report a solve's cost independently of machine load.
#[derive(Debug)]
struct Counted<'a>(&'a Sources, AtomicUsize);

impl FieldSource for Counted<'_> {
    fn field(&self, p: &Point3<f64>) -> Vector3<f64> {
        self.1.fetch_add(1, Ordering::Relaxed);
        self.0.field(p)
    }
    fn field_and_gradient(&self, p: &Point3<f64>) -> FieldSample {
        self.1.fetch_add(1, Ordering::Relaxed);
        self.0.field_and_gradient(p)
    }
}

fn equilibrium(c: &mut Criterion) {
    for (name, model) in [
        ("cylinders", FieldModel::Exact),
        ("dipoles", FieldModel::Dipole),
    ] {
        solve_in(c, name, model);
    }
    pressed(c);
}

/// Solid beyond the line y = `at` (on the side the field bends the tip to).
struct Ceiling {
    at: f64,
}

impl Walls for Ceiling {
    fn wall_distance(&self, p: &Point2<f64>) -> f64 {
        self.at - p.y
    }
}

/// The same solves with the tip stopped by a wall halfway to where the field takes it.
fn pressed(c: &mut Criterion) {
    let tip = Robot::default().free_part(0.025).unwrap();
    let settings = SolverSettings::default();
    let base = BasePose::new(Point2::origin(), 0.0);
    let (before, after) = (rig(0.0, FieldModel::Exact), rig(0.0002, FieldModel::Exact));
    let problem = |field, contact| RodProblem {
        robot: &tip,
        base,
        field,
        contact,
    };
    let free = solve(&problem(&after, None), &settings, Start::Straight);
    let reach = free.centerline.iter().map(|p| p.y).fold(0.0, f64::max);
    let walls = Ceiling {
        at: 0.5 * reach + 0.3e-3,
    };
    let contact = Some(Contact {
        walls: &walls,
        radius_m: 0.3e-3,
        stiffness_n_per_m2: DEFAULT_CONTACT_STIFFNESS_N_PER_M2,
    });
    let prev = solve(&problem(&before, contact), &settings, Start::Straight);
    let cold = solve(&problem(&after, contact), &settings, Start::Straight);
    let warm = solve(&problem(&after, contact), &settings, Start::Warm(&prev));
    assert!(cold.converged && cold.stable && warm.converged && warm.stable);
    eprintln!(
        "rod bench (cylinders, pressed on a wall at {:.2} mm, free tip reaches {:.2} mm): cold {} iterations, warm {} iterations",
        walls.at * 1e3,
        reach * 1e3,
        cold.iterations,
        warm.iterations
    );
    both_clocks(c, "rod/cold_25mm_tip_2cylinders_em_pressed", || {
        solve(
            black_box(&problem(&after, contact)),
            &settings,
            Start::Straight,
        )
    });
    both_clocks(c, "rod/warm_25mm_tip_2cylinders_em_pressed", || {
        solve(
            black_box(&problem(&after, contact)),
            &settings,
            Start::Warm(&prev),
        )
    });
}

fn solve_in(c: &mut Criterion, name: &str, model: FieldModel) {
    let tip = Robot::default().free_part(0.025).unwrap();
    let settings = SolverSettings::default();
    let base = BasePose::new(Point2::origin(), 0.0);
    let before = rig(0.0, model);
    let after = rig(0.0002, model);
    let prev = solve(
        &RodProblem {
            robot: &tip,
            base,
            field: &before,
            contact: None,
        },
        &settings,
        Start::Straight,
    );
    let problem = RodProblem {
        robot: &tip,
        base,
        field: &after,
        contact: None,
    };
    let cold = solve(&problem, &settings, Start::Straight);
    let warm = solve(&problem, &settings, Start::Warm(&prev));
    assert!(cold.converged && cold.stable && warm.converged && warm.stable);
    let counted = Counted(&after, AtomicUsize::new(0));
    let counted_problem = RodProblem {
        robot: &tip,
        base,
        field: &counted,
        contact: None,
    };
    solve(&counted_problem, &settings, Start::Straight);
    let cold_evals = counted.1.swap(0, Ordering::Relaxed);
    solve(&counted_problem, &settings, Start::Warm(&prev));
    let warm_evals = counted.1.load(Ordering::Relaxed);
    eprintln!("rod bench ({name}): field evaluations: cold {cold_evals}, warm {warm_evals}");
    eprintln!(
        "rod bench ({name}): {} elements, cold {} iterations, warm {} iterations",
        cold.theta.len(),
        cold.iterations,
        warm.iterations
    );
    both_clocks(c, &format!("rod/cold_25mm_tip_2{name}_em"), || {
        solve(black_box(&problem), &settings, Start::Straight)
    });
    both_clocks(c, &format!("rod/warm_25mm_tip_2{name}_em"), || {
        solve(black_box(&problem), &settings, Start::Warm(&prev))
    });
}

/// The parts of one Newton iteration, to see where the time goes.
fn parts(c: &mut Criterion) {
    use magplan::rod::{DiscreteRod, Loading};
    let tip = Robot::default().free_part(0.025).unwrap();
    let settings = SolverSettings::default();
    let rod = DiscreteRod::new(&tip, &settings.discretisation);
    let field = rig(0.0, FieldModel::Exact);
    let load = Loading {
        field: &field,
        base: BasePose::new(Point2::origin(), 0.0),
        load_scale: 1.0,
        contact: None,
    };
    let theta: Vec<f64> = (0..rod.elements()).map(|j| 0.01 * j as f64).collect();
    let p = Point3::new(0.01, 0.002, 0.0);
    c.bench_function("rod/part/one_field_and_gradient", |b| {
        b.iter(|| field.field_and_gradient(black_box(&p)))
    });
    c.bench_function("rod/part/energy", |b| {
        b.iter(|| rod.energy(&load, black_box(&theta)))
    });
    c.bench_function("rod/part/gradient", |b| {
        b.iter(|| rod.evaluate(&load, black_box(&theta), None))
    });
    c.bench_function("rod/part/gradient_hessian", |b| {
        b.iter(|| rod.evaluate(&load, black_box(&theta), Some(1e-5)))
    });
    let h = rod.evaluate(&load, &theta, Some(1e-5)).hessian;
    c.bench_function("rod/part/cholesky", |b| {
        b.iter(|| black_box(&h).clone().cholesky())
    });
}

criterion_group!(benches, equilibrium, parts);
criterion_main!(benches);
