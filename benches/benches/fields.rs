//! Benches of the stroke-interpolated direction field: building it for a feather-sized
//! region, and evaluating it a million times.

use criterion::{Criterion, criterion_group, criterion_main};
use embroider_benches::{Rng, flow_strokes, vane_region};
use embroider_core::{DirectionField, pt};
use embroider_fields::{StrokeField, StrokeFieldParams};
use std::hint::black_box;

fn strokes(c: &mut Criterion) {
    let region = vane_region(174, 100.0, 7);
    let strokes = flow_strokes(&region, 47, 11);
    let params = StrokeFieldParams::default();
    let mut g = c.benchmark_group("strokes");
    g.bench_function("build/vane-100mm-174v/47-strokes", |b| {
        b.iter(|| StrokeField::build(black_box(&region), black_box(&strokes), &params).unwrap())
    });
    let field = StrokeField::build(&region, &strokes, &params).unwrap();
    let bb = region.bbox();
    let mut rng = Rng::new(3);
    let points: Vec<_> = (0..1_000_000)
        .map(|_| pt(rng.range(bb.min.x, bb.max.x), rng.range(bb.min.y, bb.max.y)))
        .collect();
    // The real design when the shared fixtures sit beside the checkout (not in a user's
    // clone): region-2 of the feather, 174 vertices and 47 strokes, at 100 mm.
    if let Some(design) = embroider_benches::feather(100.0) {
        let r2 = design.region(2).expect("the feather has a region-2");
        g.bench_function("build/feather-region-2/47-strokes", |b| {
            b.iter(|| {
                StrokeField::build(black_box(&r2.region), black_box(&r2.strokes), &params).unwrap()
            })
        });
    }
    g.sample_size(20);
    g.bench_function("eval/vane-100mm/1M-points", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for &p in &points {
                if let Some(v) = field.direction(p) {
                    acc += v.x;
                }
            }
            black_box(acc)
        })
    });
    g.finish();
}

criterion_group!(benches, strokes);
criterion_main!(benches);
