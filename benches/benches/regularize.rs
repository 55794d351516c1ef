//! Benches of the regulariser (paper section 3.4): triangulation, assembly and the first
//! solve, then a slider move (new weights, same pattern), over a series of sizes.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use embroider_benches::regularizer_instance;
use embroider_core::{Point, RegularizeParams, Regularizer, Vector, Weights};
use std::hint::black_box;

fn regularize(c: &mut Criterion) {
    let v = |_: Point| Some(Vector::new(1.0, 0.0));
    let a = |_: Point| Some(2.0);
    let params = RegularizeParams::default();
    let mut g = c.benchmark_group("regularize");
    g.sample_size(10);
    for vertices in [5_000usize, 20_000, 80_000, 250_000, 500_000] {
        let (region, lines) = regularizer_instance(vertices, 3);
        let probe = Regularizer::new(&region, &lines, &v, &a, &params).unwrap();
        let unknowns = probe.unknowns();
        drop(probe);
        g.bench_with_input(
            BenchmarkId::new("first-solve", format!("{unknowns}-unknowns")),
            &lines,
            |b, lines| {
                b.iter(|| {
                    Regularizer::new(black_box(&region), lines, &v, &a, &params)
                        .unwrap()
                        .solve()
                })
            },
        );
        let mut reg = Regularizer::new(&region, &lines, &v, &a, &params).unwrap();
        let mut t = 0.2;
        g.bench_function(
            BenchmarkId::new("slider", format!("{unknowns}-unknowns")),
            |b| {
                b.iter(|| {
                    t = if t > 0.7 { 0.2 } else { t + 0.1 };
                    reg.set_weights(&Weights::from_trade_off(t)).unwrap();
                    reg.solve()
                })
            },
        );
    }
    g.finish();
}

criterion_group!(benches, regularize);
criterion_main!(benches);
