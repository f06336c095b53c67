//! Field models per point: the exact cylinder and the dipole, field only and field +
//! gradient, on one core and batched over all cores (rayon).
//!
//! Each benchmark runs twice: `cpu/...` measures the process's CPU time (so "per point per
//! core" holds on a shared, loaded machine: other processes' work is not counted) and
//! `wall/...` the elapsed time (the batched figures there show the parallel speed-up when
//! the cores are free).
//!
//! `cargo bench --bench field -- --warm-up-time 1 --measurement-time 3`

use criterion::measurement::{Measurement, ValueFormatter, WallTime};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use magplan::field::{CylinderMagnet, Dipole, FieldSource};
use nalgebra::{Matrix3, Point3, Vector3};
use rayon::prelude::*;
use std::hint::black_box;

/// CPU time of the whole process (all threads), in nanoseconds.
struct CpuTime;

fn process_cpu_ns() -> u64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid, writable timespec; the clock id is a constant.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut t) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_PROCESS_CPUTIME_ID) failed");
    t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64
}

impl Measurement for CpuTime {
    type Intermediate = u64;
    type Value = u64;
    fn start(&self) -> u64 {
        process_cpu_ns()
    }
    fn end(&self, start: u64) -> u64 {
        process_cpu_ns() - start
    }
    fn add(&self, a: &u64, b: &u64) -> u64 {
        a + b
    }
    fn zero(&self) -> u64 {
        0
    }
    fn to_f64(&self, v: &u64) -> f64 {
        *v as f64
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        &CpuNanos
    }
}

struct CpuNanos;

impl ValueFormatter for CpuNanos {
    fn scale_values(&self, typical: f64, values: &mut [f64]) -> &'static str {
        let (div, unit) = match typical {
            t if t < 1e3 => (1.0, "ns cpu"),
            t if t < 1e6 => (1e3, "µs cpu"),
            t if t < 1e9 => (1e6, "ms cpu"),
            _ => (1e9, "s cpu"),
        };
        values.iter_mut().for_each(|v| *v /= div);
        unit
    }
    fn scale_throughputs(&self, _typical: f64, t: &Throughput, values: &mut [f64]) -> &'static str {
        let n = match t {
            Throughput::Elements(n) | Throughput::Bytes(n) | Throughput::BytesDecimal(n) => *n,
            _ => 1,
        } as f64;
        // Elements per CPU-second, in millions.
        values.iter_mut().for_each(|v| *v = n * 1e3 / *v);
        "Melem/cpu-s"
    }
    fn scale_for_machines(&self, _values: &mut [f64]) -> &'static str {
        "ns"
    }
}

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
    let sources: [(&str, &dyn FieldSource); 2] = [("cylinder", &magnet), ("dipole", &dipole)];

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
