//! `magplan::measure` on the seed-sized frame: the robot drawn into the shipped serpentine
//! (1200 × 1200 px at 0.1 mm/px), photographed with uneven light, blur and noise (the
//! frame of `tests/measure_phantom.rs`).
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use magplan::measure::{
    ArcPolynomial, Base, MeasureInput, MeasureSettings, PixelFrame, contrast, describe_free,
    measure, trace,
};

#[path = "../tests/measure_support/mod.rs"]
mod measure_support;
use measure_support::{Look, serpentine_case};

fn bench(c: &mut Criterion) {
    let case = serpentine_case();
    let look = Look::default();
    let frame = case.scene.render_over(&case.mask, &look, true);
    let background = case.scene.render_over(&case.mask, &look, false);
    let px = PixelFrame {
        width: frame.width(),
        height: frame.height(),
        mm_per_px: case.phantom.mm_per_px(),
    };
    let base = Some(Base {
        point: case.base,
        heading_rad: Some(case.heading),
    });
    let settings = MeasureSettings::default();
    let with_phantom = MeasureInput {
        background: Some(&background),
        vessel: Some(&case.phantom),
        base,
        ..MeasureInput::new(&frame, px)
    };
    let estimated = MeasureInput {
        background: None,
        ..with_phantom
    };
    let mut g = c.benchmark_group("measure");
    g.sample_size(10);
    g.bench_function("serpentine 1200x1200, phantom background", |b| {
        b.iter(|| measure(black_box(&with_phantom), &settings).unwrap())
    });
    g.bench_function("serpentine 1200x1200, estimated background", |b| {
        b.iter(|| measure(black_box(&estimated), &settings).unwrap())
    });
    g.bench_function("contrast only, phantom background", |b| {
        b.iter(|| contrast::contrast(&frame, contrast::Background::Image(&background), 1.0))
    });
    g.bench_function("contrast only, grey-closing estimate", |b| {
        b.iter(|| contrast::contrast(&frame, contrast::Background::Closing { radius_px: 12 }, 1.0))
    });
    let robot = trace(&with_phantom, &settings).unwrap();
    g.bench_function("free part: fit, descriptors, wall clearance", |b| {
        b.iter(|| describe_free(robot.clone(), base, Some(&case.phantom), &settings).unwrap())
    });
    let free_0p2mm: Vec<_> = case.free.iter().step_by(40).copied().collect();
    g.bench_function("10th-order fit of 126 points", |b| {
        b.iter(|| ArcPolynomial::fit(black_box(&free_0p2mm[..]), 10).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
