//! Rod equilibrium of the 25 mm default tip in a two-magnet + electromagnet field: cold
//! (from straight) and warm (from the equilibrium before a 0.2 mm magnet move).
//!
//! The magnets are point dipoles here (bench-local, analytic gradient) until the exact
//! cylinder model is on this branch.
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use magplan::field::{FieldSample, FieldSource, UniformField};
use magplan::rod::{BasePose, Robot, RodProblem, SolverSettings, Start, solve};
use nalgebra::{Matrix3, Point2, Point3, Vector3};

#[derive(Debug)]
struct Dipole {
    at: Point3<f64>,
    m: Vector3<f64>,
}

impl FieldSource for Dipole {
    fn field_and_gradient(&self, p: &Point3<f64>) -> FieldSample {
        let r = p - self.at;
        let r2 = r.norm_squared();
        let rn = r2.sqrt();
        let r5 = r2 * r2 * rn;
        let mr = self.m.dot(&r);
        let b = 1e-7 * (3.0 * r * mr / r5 - self.m / (r2 * rn));
        let mut g = Matrix3::zeros();
        for i in 0..3 {
            for j in 0..3 {
                let d = if i == j { mr } else { 0.0 };
                g[(i, j)] = 1e-7
                    * (3.0 * (d + r[i] * self.m[j] + self.m[i] * r[j]) / r5
                        - 15.0 * r[i] * r[j] * mr / (r5 * r2));
            }
        }
        FieldSample { b, gradient: g }
    }
}

#[derive(Debug)]
struct Rig(Dipole, Dipole, UniformField);

impl FieldSource for Rig {
    fn field_and_gradient(&self, p: &Point3<f64>) -> FieldSample {
        self.0.field_and_gradient(p) + self.1.field_and_gradient(p) + self.2.field_and_gradient(p)
    }
}

fn rig(offset_m: f64) -> Rig {
    Rig(
        Dipole {
            at: Point3::new(0.012 + offset_m, 0.028, 0.0),
            m: Vector3::new(0.0, -0.076, 0.0),
        },
        Dipole {
            at: Point3::new(0.030, -0.018, 0.0),
            m: Vector3::new(0.076, 0.0, 0.0),
        },
        UniformField::everywhere(Vector3::new(0.0, 0.005, 0.0)),
    )
}

fn equilibrium(c: &mut Criterion) {
    let tip = Robot::default().free_part(0.025).unwrap();
    let settings = SolverSettings::default();
    let base = BasePose::new(Point2::origin(), 0.0);
    let before = rig(0.0);
    let after = rig(0.0002);
    let prev = solve(
        &RodProblem {
            robot: &tip,
            base,
            field: &before,
        },
        &settings,
        Start::Straight,
    );
    let problem = RodProblem {
        robot: &tip,
        base,
        field: &after,
    };
    let cold = solve(&problem, &settings, Start::Straight);
    let warm = solve(&problem, &settings, Start::Warm(&prev));
    assert!(cold.converged && cold.stable && warm.converged && warm.stable);
    eprintln!(
        "rod bench: {} elements, cold {} iterations, warm {} iterations",
        cold.theta.len(),
        cold.iterations,
        warm.iterations
    );
    c.bench_function("rod/cold_25mm_tip_2dipoles_em", |b| {
        b.iter(|| solve(black_box(&problem), &settings, Start::Straight))
    });
    c.bench_function("rod/warm_25mm_tip_2dipoles_em", |b| {
        b.iter(|| solve(black_box(&problem), &settings, Start::Warm(&prev)))
    });
}

/// The parts of one Newton iteration, to see where the time goes.
fn parts(c: &mut Criterion) {
    use magplan::rod::{DiscreteRod, Loading};
    let tip = Robot::default().free_part(0.025).unwrap();
    let settings = SolverSettings::default();
    let rod = DiscreteRod::new(&tip, &settings.discretisation);
    let field = rig(0.0);
    let load = Loading {
        field: &field,
        base: BasePose::new(Point2::origin(), 0.0),
        load_scale: 1.0,
    };
    let theta: Vec<f64> = (0..rod.elements()).map(|j| 0.01 * j as f64).collect();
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
