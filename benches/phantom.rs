//! Phantom image → centerline + walls + distance field (issue 4 target: ≤ 40 ms for a
//! 1200 × 1200 phantom on one core), and the fast wall-distance query the planner calls.
//!
//! `cargo bench --bench phantom -- --warm-up-time 1 --measurement-time 3`
//!
//! Measured in thread CPU time (`CLOCK_THREAD_CPUTIME_ID`), so the figure is the work of
//! one core even when the shared build machine is busy; the wall-clock figure on an idle
//! machine is the same.

use std::hint::black_box;
use std::path::Path;

use criterion::measurement::{Measurement, ValueFormatter};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use magplan::phantom::{Phantom, PhantomOverrides, PhantomSettings, PhantomSpec};
use nalgebra::{Point2, Vector2};

/// CPU time of the calling thread, ns.
struct ThreadCpu;

fn thread_cpu_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

struct NsFormatter;

impl ValueFormatter for NsFormatter {
    fn scale_values(&self, typical: f64, values: &mut [f64]) -> &'static str {
        let (f, unit) = if typical < 1e3 {
            (1.0, "ns")
        } else if typical < 1e6 {
            (1e-3, "µs")
        } else {
            (1e-6, "ms")
        };
        values.iter_mut().for_each(|v| *v *= f);
        unit
    }
    fn scale_throughputs(&self, _t: f64, _th: &Throughput, values: &mut [f64]) -> &'static str {
        values.iter_mut().for_each(|v| *v = 1e9 / *v);
        "iter/s"
    }
    fn scale_for_machines(&self, _values: &mut [f64]) -> &'static str {
        "ns"
    }
}

impl Measurement for ThreadCpu {
    type Intermediate = u64;
    type Value = u64;
    fn start(&self) -> u64 {
        thread_cpu_ns()
    }
    fn end(&self, i: u64) -> u64 {
        thread_cpu_ns() - i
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
        &NsFormatter
    }
}

fn image(name: &str) -> image::GrayImage {
    image::open(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("phantoms")
            .join(name),
    )
    .unwrap()
    .into_luma8()
}

fn extraction(c: &mut Criterion<ThreadCpu>) {
    let mut g = c.benchmark_group("phantom_to_centerline");
    g.sample_size(20);
    for (name, scale) in [("serpentine.png", 0.1), ("photo.jpg", 0.125)] {
        let img = image(name);
        let spec = PhantomSpec::from_overrides(
            name,
            &PhantomOverrides {
                mm_per_px: Some(scale),
                ..Default::default()
            },
            "bench",
        );
        let settings = PhantomSettings::default();
        g.bench_function(format!("{name} {}x{}", img.width(), img.height()), |b| {
            b.iter(|| Phantom::from_image(black_box(img.clone()), &spec, &settings).unwrap())
        });
    }
    g.finish();
}

fn wall_distance(c: &mut Criterion<ThreadCpu>) {
    let ph = Phantom::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("phantoms/serpentine.png"),
        &PhantomOverrides::default(),
    )
    .unwrap();
    let cl = ph.centerline();
    // 1000 points spread along and across the lumen.
    let pts: Vec<Point2<f64>> = (0..1000)
        .map(|i| {
            let s = cl.length() * (i as f64 + 0.5) / 1000.0;
            let t = cl.tangent_at(s);
            cl.point_at(s)
                + Vector2::new(-t.y, t.x) * (((i * 37) % 100) as f64 / 100.0 - 0.5) * 5e-3
        })
        .collect();
    let mut g = c.benchmark_group("wall_distance_1000_points");
    g.bench_function("fast", |b| {
        b.iter(|| {
            pts.iter()
                .map(|p| ph.wall_distance(black_box(p)))
                .sum::<f64>()
        })
    });
    g.bench_function("exact_bvh", |b| {
        b.iter(|| {
            pts.iter()
                .map(|p| ph.wall_distance_exact(black_box(p)))
                .sum::<f64>()
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().with_measurement(ThreadCpu);
    targets = extraction, wall_distance
}
criterion_main!(benches);
