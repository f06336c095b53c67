//! Shape database: query times on 10⁵ entries, and sweep throughput per equilibrium.
//!
//! `cargo bench --bench database -- --warm-up-time 1 --measurement-time 3`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use magplan::database::{
    Actuation, BuildSettings, CENTERLINE_POINTS, Entry, Family, Provenance, ShapeIndex, Strategy,
    build, resample_mm,
};
use magplan::rig::Rig;
use magplan::rod::Robot;
use nalgebra::Point2;

/// A free part of 25 mm made of three constant-curvature thirds (curvatures in 1/mm):
/// the kind of shapes the classes describe.
fn three_arcs(k: [f64; 3]) -> Vec<Point2<f64>> {
    let n = 150;
    let h = 25.0 / n as f64;
    let (mut x, mut y, mut th) = (0.0, 0.0, 0.0f64);
    let mut pts = vec![Point2::new(0.0, 0.0)];
    for i in 0..n {
        let kk = k[(3 * i / n).min(2)];
        th += kk * h;
        x += th.cos() * h;
        y += th.sin() * h;
        pts.push(Point2::new(x * 1e-3, y * 1e-3));
    }
    pts
}

/// Deterministic pseudo-random numbers in [−1, 1).
fn lcg(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

fn synthetic_entries(n: usize) -> Vec<Entry> {
    let mut s = 7u64;
    (0..n)
        .map(|i| {
            let k = [0.12 * lcg(&mut s), 0.12 * lcg(&mut s), 0.12 * lcg(&mut s)];
            Entry {
                family: Family::ALL[i % 8],
                actuation: Actuation {
                    magnets: vec![],
                    em_field_mt: [0.0, 0.0],
                },
                class: (i % 10) as u8 + 1,
                tda_deg: 180.0 * lcg(&mut s),
                tip_angle_deg: 0.0,
                centerline_mm: resample_mm(&three_arcs(k), CENTERLINE_POINTS),
                provenance: Provenance::Simulated,
            }
        })
        .collect()
}

fn queries(c: &mut Criterion) {
    let entries = synthetic_entries(100_000);
    let index = ShapeIndex::new(&entries);
    let mut s = 99u64;
    let wanted: Vec<Vec<Point2<f64>>> = (0..64)
        .map(|_| three_arcs([0.1 * lcg(&mut s), 0.1 * lcg(&mut s), 0.1 * lcg(&mut s)]))
        .collect();
    let mut g = c.benchmark_group("database_query_1e5");
    let mut i = 0;
    g.bench_function("nearest_k10", |b| {
        b.iter(|| {
            i = (i + 1) % wanted.len();
            black_box(index.nearest(&wanted[i], 0.0, 10))
        })
    });
    g.bench_function("by_class_tda_10deg", |b| {
        b.iter(|| black_box(index.by_class(black_box(3), 10.0..=20.0)))
    });
    g.bench_function("index_build", |b| {
        b.iter(|| black_box(ShapeIndex::new(&entries)))
    });
    g.finish();
}

fn sweep(c: &mut Criterion) {
    let (robot, rig) = (Robot::default(), Rig::default());
    let mut settings = BuildSettings::default();
    settings.sweep.strategy = Strategy::Pm1;
    let mut g = c.benchmark_group("database_sweep");
    g.sample_size(10);
    // 2 families × 14 × 9 grid points, both cores.
    g.bench_function("pm1_252_conditions", |b| {
        b.iter(|| black_box(build(&robot, &rig, &settings, None).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, queries, sweep);
criterion_main!(benches);
