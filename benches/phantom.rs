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

use criterion::{Criterion, criterion_group, criterion_main};

#[path = "support/cpu_time.rs"]
mod cpu_time;
use cpu_time::ThreadCpuTime;
use magplan::phantom::{Phantom, PhantomOverrides, PhantomSettings, PhantomSpec};
use nalgebra::{Point2, Vector2};

fn image(name: &str) -> image::GrayImage {
    image::open(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("phantoms")
            .join(name),
    )
    .unwrap()
    .into_luma8()
}

fn extraction(c: &mut Criterion<ThreadCpuTime>) {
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

fn wall_distance(c: &mut Criterion<ThreadCpuTime>) {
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
    config = Criterion::default().with_measurement(ThreadCpuTime);
    targets = extraction, wall_distance
}
criterion_main!(benches);
