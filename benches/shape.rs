//! Shape descriptors and rig checks on free-part centerlines of the size the planner
//! evaluates (25 mm tip, 1 mm and 0.1 mm apart), plus the merge phase's worst case.
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use magplan::rig::Rig;
use magplan::shape::describe;
use nalgebra::{Point2, Point3, Vector2, Vector3};

/// 25 mm: 8 mm straight, 8 mm at +0.08 mm⁻¹, 9 mm at −0.08 mm⁻¹ (class 7), `n` segments.
fn lcc(n: usize) -> Vec<Point2<f64>> {
    let h = 0.025 / n as f64;
    let mut p = Point2::origin();
    let mut theta = 0.0;
    let mut pts = vec![p];
    for i in 0..n {
        let s = (i as f64 + 0.5) * h;
        let kappa = if s < 0.008 {
            0.0
        } else if s < 0.016 {
            80.0
        } else {
            -80.0
        };
        theta += kappa * h;
        p += Vector2::new(theta.cos(), theta.sin()) * h;
        pts.push(p);
    }
    pts
}

/// Curvature marks alternating every point: the most runs the merge phase can get.
fn zigzag(n: usize) -> Vec<Point2<f64>> {
    let h = 0.025 / n as f64;
    let mut theta: f64 = 0.0;
    let mut p = Point2::origin();
    let mut pts = vec![p];
    for i in 0..n {
        theta += if i % 3 == 0 {
            0.0
        } else if i % 3 == 1 {
            0.05
        } else {
            -0.05
        };
        p += Vector2::new(theta.cos(), theta.sin()) * h;
        pts.push(p);
    }
    pts
}

fn shape(c: &mut Criterion) {
    for n in [25, 250] {
        let pts = lcc(n);
        c.bench_function(&format!("describe class 7, {n} segments"), |b| {
            b.iter(|| describe(black_box(&pts), 0.0).unwrap())
        });
    }
    let pts = zigzag(1000);
    c.bench_function("describe zigzag, 1000 segments", |b| {
        b.iter(|| describe(black_box(&pts), 0.0).unwrap())
    });
}

fn rig(c: &mut Criterion) {
    let rig = Rig::default();
    let robot = lcc(25);
    let magnet = rig.arms[0]
        .magnet
        .body(Point3::new(0.01, -0.012, 0.0), Vector3::y_axis());
    c.bench_function("gap margin, 26-point centerline", |b| {
        b.iter(|| rig.gap_margin(black_box(&magnet), black_box(&robot)))
    });
}

criterion_group!(benches, shape, rig);
criterion_main!(benches);
