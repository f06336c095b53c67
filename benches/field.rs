//! Field models per point: the exact cylinder, its table and the dipole, field only and field +
//! gradient, on one core and batched over all cores (rayon).
//!
//! Each benchmark runs twice: `cpu/...` measures the process's CPU time (so "per point per
//! core" holds on a shared, loaded machine: other processes' work is not counted) and
//! `wall/...` the elapsed time (the batched figures there show the parallel speed-up when
//! the cores are free).
//!
//! `cargo bench --bench field -- --warm-up-time 1 --measurement-time 3`

use criterion::measurement::{Measurement, WallTime};

#[path = "support/cpu_time.rs"]
mod cpu_time;
use cpu_time::CpuTime;
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use magplan::field::{CylinderMagnet, Dipole, FieldModel, FieldSource, Sources, UniformField};
use nalgebra::{Matrix3, Point3, Vector3};
use rayon::prelude::*;
use std::hint::black_box;

/// Points in a 60 mm cube around the magnet, outside it (where the robot is).
fn points(n: usize, magnet: &CylinderMagnet) -> Vec<Point3<f64>> {
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut rnd = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut pts = Vec::with_capacity(n);
    while pts.len() < n {
        let p = magnet.center() + Vector3::new(rnd(), rnd(), rnd()) * 0.06;
        if magnet.surface_distance(&p) > 1e-3 {
            pts.push(p);
        }
    }
    pts
}

fn bench<M: Measurement>(c: &mut Criterion<M>, clock: &str) {
    let magnet = CylinderMagnet::new(
        Point3::new(0.01, -0.02, 0.0),
        Vector3::new(0.3, 0.9, 0.1),
        3.5e-3,
        7e-3,
        1.42,
    )
    .unwrap();
    let dipole = Dipole::from(&magnet);
    let none = UniformField::everywhere(Vector3::zeros());
    let tabulated = Sources::new(vec![magnet.clone()], none, FieldModel::Tabulated);
    let sources: [(&str, &dyn FieldSource); 3] = [
        ("cylinder", &magnet),
        ("tabulated", &tabulated),
        ("dipole", &dipole),
    ];

    let small = points(1_000, &magnet);
    let mut g = c.benchmark_group(format!("{clock}/one_core"));
    g.throughput(Throughput::Elements(small.len() as u64));
    for (name, s) in sources {
        g.bench_function(BenchmarkId::new("field", name), |b| {
            b.iter(|| {
                small
                    .iter()
                    .map(|p| s.field(black_box(p)))
                    .fold(Vector3::zeros(), |a, v| a + v)
            })
        });
        g.bench_function(BenchmarkId::new("field_and_gradient", name), |b| {
            b.iter(|| {
                small
                    .iter()
                    .map(|p| s.field_and_gradient(black_box(p)).gradient)
                    .fold(Matrix3::zeros(), |a, v| a + v)
            })
        });
    }
    g.finish();

    let big = points(200_000, &magnet);
    let mut g = c.benchmark_group(format!("{clock}/all_cores"));
    g.throughput(Throughput::Elements(big.len() as u64));
    g.sample_size(20);
    g.bench_function(BenchmarkId::new("field", "cylinder"), |b| {
        b.iter(|| big.par_iter().map(|p| magnet.field(p)).collect::<Vec<_>>())
    });
    g.bench_function(BenchmarkId::new("field_and_gradient", "cylinder"), |b| {
        b.iter(|| {
            big.par_iter()
                .map(|p| magnet.field_and_gradient(p))
                .collect::<Vec<_>>()
        })
    });
    g.finish();
}

fn cpu(c: &mut Criterion<CpuTime>) {
    bench(c, "cpu");
}

fn wall(c: &mut Criterion<WallTime>) {
    bench(c, "wall");
}

criterion_group! {
    name = cpu_benches;
    config = Criterion::default().with_measurement(CpuTime);
    targets = cpu
}
criterion_group!(wall_benches, wall);
criterion_main!(cpu_benches, wall_benches);
