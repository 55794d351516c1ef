//! The regulariser's slider move (paper section 3.4) split into its parts: the numeric
//! refactorisation alone (`Regularizer::set_weights`), the solve alone (`Regularizer::solve`:
//! triangular solves, clipping, energy) and both (`move`), with the weights alternating
//! between two trade-offs so every refactorisation sees new values. On the generated systems
//! of `benches/benches/regularize.rs` at about 20k and 80k unknowns, and, when the shared
//! fixtures sit beside the checkout, on the feather at 99 mm: the background layer of its
//! largest region, built as the pipeline builds it (stroke field turned by the background
//! angle, density `1 / b`, the pipeline's trade-off).

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use embroider_benches::{feather_largest_layer, regularizer_instance};
use embroider_core::{Point, RegularizeParams, Regularizer, Vector, Weights};
use std::hint::black_box;

/// Times `set_weights`, `solve` and both on `reg`, alternating between two trade-offs.
fn slider_parts(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    reg: &mut Regularizer,
    trade_offs: [f64; 2],
) {
    let w = trade_offs.map(Weights::from_trade_off);
    let mut k = 0usize;
    g.bench_function(BenchmarkId::new("refactor", name), |b| {
        b.iter(|| {
            k ^= 1;
            reg.set_weights(black_box(&w[k])).unwrap()
        })
    });
    g.bench_function(BenchmarkId::new("solve", name), |b| {
        b.iter(|| black_box(reg.solve()))
    });
    g.bench_function(BenchmarkId::new("move", name), |b| {
        b.iter(|| {
            k ^= 1;
            reg.set_weights(black_box(&w[k])).unwrap();
            black_box(reg.solve())
        })
    });
}

fn slider(c: &mut Criterion) {
    let mut g = c.benchmark_group("slider");
    g.sample_size(20);
    let v = |_: Point| Some(Vector::new(1.0, 0.0));
    let a = |_: Point| Some(2.0);
    let params = RegularizeParams::default();
    for vertices in [20_000usize, 80_000] {
        let (region, lines) = regularizer_instance(vertices, 3);
        let mut reg = Regularizer::new(&region, &lines, &v, &a, &params).unwrap();
        let name = format!("generated-{}-unknowns", reg.unknowns());
        slider_parts(&mut g, &name, &mut reg, [0.3, 0.7]);
    }
    if let Some((number, mut reg)) = feather_largest_layer(99.0) {
        let name = format!(
            "feather-99mm-region-{number}-background-{}-unknowns",
            reg.unknowns()
        );
        slider_parts(&mut g, &name, &mut reg, [0.4, 0.6]);
    }
    g.finish();
}

criterion_group!(benches, slider);
criterion_main!(benches);
