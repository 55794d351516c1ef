//! Benches of the streamline engine (paper sections 3.1 to 3.3): the whole engine on a
//! feather-sized region, the sink assignment alone, and a series in the number of lines.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use embroider_benches::{BenchFlow, assignment_instance, assignment_instance_uniform, vane_region};
use embroider_core::{AssignParams, EngineParams, assign_sinks, streamlines};
use std::hint::black_box;

fn engine(c: &mut Criterion) {
    let region = vane_region(174, 100.0, 7);
    // t from 0.2 to 1 at 0.4 mm thread: alpha from 0.5 to 2.5 lines per mm.
    let flow = BenchFlow {
        a0: 0.5,
        a1: 2.5,
        length_mm: 100.0,
        period_mm: 25.0,
    };
    let params = EngineParams::default();
    let n = streamlines(&region, &flow, &flow, &params)
        .unwrap()
        .lines
        .len();
    let mut g = c.benchmark_group("engine");
    g.sample_size(20);
    g.bench_function(format!("vane-100mm/{n}-lines"), |b| {
        b.iter(|| streamlines(black_box(&region), &flow, &flow, &params).unwrap())
    });
    // Series in the number of lines: the same region, grid and step, with the density
    // scaled up (as a thinner thread would), so each line keeps its length.
    for scale in [0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0] {
        let p = EngineParams::DEFAULT
            .with_grid_spacing_mm(Some(0.4))
            .with_step_mm(Some(0.2));
        let scaled = BenchFlow {
            a0: 0.5 * scale,
            a1: 2.5 * scale,
            ..flow
        };
        let n = streamlines(&region, &scaled, &scaled, &p)
            .unwrap()
            .lines
            .len();
        g.bench_with_input(BenchmarkId::new("series", n), &p, |b, p| {
            b.iter(|| streamlines(black_box(&region), &scaled, &scaled, p).unwrap())
        });
    }
    g.finish();

    let mut g = c.benchmark_group("assign");
    g.sample_size(10);
    for n in [100usize, 1000, 5000, 10_000] {
        let (lines, sinks) = assignment_instance(n, 5);
        g.bench_with_input(BenchmarkId::new("sinks-x-lines", n), &n, |b, _| {
            b.iter(|| {
                assign_sinks(
                    black_box(&lines),
                    black_box(&sinks),
                    &AssignParams::default(),
                )
            })
        });
        if n <= 5000 {
            // Stress: sinks uniformly at random, many far from every line.
            let (lines, sinks) = assignment_instance_uniform(n, 5);
            g.bench_with_input(BenchmarkId::new("uniform-sinks", n), &n, |b, _| {
                b.iter(|| {
                    assign_sinks(
                        black_box(&lines),
                        black_box(&sinks),
                        &AssignParams::default(),
                    )
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, engine);
criterion_main!(benches);
