//! Benches of joining (paper section 3.5) and stitch planning: 500 lines of 40 vertices
//! (20,000 vertices) in a 173 x 25 mm rectangle, joined into one path, then planned into
//! needle points; and 250 lines from outline to outline, joined with and without turns.

use criterion::{Criterion, criterion_group, criterion_main};
use embroider_benches::Rng;
use embroider_core::{Point, Region, pt, triangulate_lines};
use embroider_stitch::{JoinParams, PlanParams, join_lines, join_lines_with, plan_stitches};
use std::hint::black_box;

/// 50 rows 0.5 mm apart, each of 10 lines of 40 vertices 0.4 mm apart with 0.8 mm gaps,
/// jittered and gently waved, staggered from row to row.
fn instance(seed: u64) -> (Region, Vec<Vec<Point>>) {
    let mut rng = Rng::new(seed);
    let (rows, per_row, verts) = (50, 10, 40);
    let pitch = (verts - 1) as f64 * 0.4 + 0.8;
    let w = (per_row as f64 + 0.5) * pitch + 1.0;
    let h = (rows + 1) as f64 * 0.5;
    let region = Region::new(vec![pt(-1.0, 0.0), pt(w, 0.0), pt(w, h), pt(-1.0, h)])
        .expect("a rectangle is simple");
    let mut lines = Vec::with_capacity(rows * per_row);
    for r in 0..rows {
        let y0 = (r + 1) as f64 * 0.5 + rng.range(-0.05, 0.05);
        let shift = if r % 2 == 0 { 0.0 } else { pitch / 2.0 };
        for k in 0..per_row {
            let x0 = k as f64 * pitch + shift;
            let phase = rng.range(0.0, std::f64::consts::TAU);
            lines.push(
                (0..verts)
                    .map(|i| {
                        let x = x0 + i as f64 * 0.4;
                        pt(x, y0 + 0.04 * (0.5 * x + phase).sin())
                    })
                    .collect(),
            );
        }
    }
    (region, lines)
}

/// 250 gently waved lines 0.4 mm apart, each from the bottom edge of a 100 x 24 mm
/// rectangle to its top edge in 61 vertices (15,250 vertices).
fn outline_instance() -> (Region, Vec<Vec<Point>>) {
    let (n, verts, h) = (250, 61, 24.0);
    let w = n as f64 * 0.4 + 1.0;
    let region = Region::new(vec![pt(0.0, 0.0), pt(w, 0.0), pt(w, h), pt(0.0, h)])
        .expect("a rectangle is simple");
    let lines = (0..n)
        .map(|k| {
            let x0 = 0.7 + k as f64 * 0.4;
            (0..verts)
                .map(|i| {
                    let y = h * i as f64 / (verts - 1) as f64;
                    pt(x0 + 0.05 * (0.3 * y).sin(), y)
                })
                .collect()
        })
        .collect();
    (region, lines)
}

fn join(c: &mut Criterion) {
    let (region, lines) = instance(7);
    let alpha = |p: Point| Some(1.5 + 0.01 * p.x);
    let params = JoinParams::default();
    let tri = triangulate_lines(&lines, params.merge_tolerance_mm).expect("triangulates");
    let mut g = c.benchmark_group("join");
    g.sample_size(20);
    g.bench_function("500-lines/20k-vertices", |b| {
        b.iter(|| join_lines(black_box(&region), &lines, &alpha, &params).expect("joins"))
    });
    g.bench_function("500-lines/20k-vertices/given-triangulation", |b| {
        b.iter(|| {
            join_lines_with(black_box(&region), &lines, &tri, &alpha, &params).expect("joins")
        })
    });
    // Lines from outline to outline, where the foreground turns at the border
    // (`JoinParams::turn_reach_mm`): with turns the layer is joined twice over.
    let (region_t, lines_t) = outline_instance();
    g.bench_function("250-lines-outline-to-outline/turns", |b| {
        b.iter(|| join_lines(black_box(&region_t), &lines_t, &alpha, &params).expect("joins"))
    });
    let no_turns = params.clone().with_turn_reach_mm(0.0);
    g.bench_function("250-lines-outline-to-outline/no-turns", |b| {
        b.iter(|| join_lines(black_box(&region_t), &lines_t, &alpha, &no_turns).expect("joins"))
    });
    g.finish();

    let path = join_lines(&region, &lines, &alpha, &params).expect("joins");
    let plan = PlanParams::default();
    let mut g = c.benchmark_group("plan");
    g.sample_size(20);
    g.bench_function(
        format!("500-lines/{}k-path-points", path.points.len() / 1000),
        |b| b.iter(|| plan_stitches(black_box(&path.points), &plan).expect("plans")),
    );
    g.finish();
}

criterion_group!(benches, join);
criterion_main!(benches);
