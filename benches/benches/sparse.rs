//! The sparse SPD solvers side by side on the systems we solve: the biharmonic stencil of the
//! stroke field on a square grid. nalgebra-sparse in its own (natural) order, behind our
//! nested dissection order, and faer with AMD (factor, and refactor with the same pattern);
//! then the numeric phase alone, ours against faer's.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use embroider_benches::baselines::{FaerNumeric, NalgebraSpd};
use embroider_core::internals::{SpdSolver, SymmetricBuilder};
use embroider_core::{Point, pt};
use std::hint::black_box;

/// `|L u|^2 + |u|^2` on an `m x m` grid, L the 5-point graph Laplacian.
fn biharmonic(m: usize) -> (SymmetricBuilder, Vec<Point>) {
    let idx = |i: usize, j: usize| j * m + i;
    let mut a = SymmetricBuilder::new(m * m);
    let mut coords = Vec::with_capacity(m * m);
    let mut row = Vec::with_capacity(5);
    for j in 0..m {
        for i in 0..m {
            coords.push(pt(i as f64, j as f64));
            row.clear();
            row.push((idx(i, j), 0.0));
            for (di, dj) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
                let (x, y) = (i as i64 + di, j as i64 + dj);
                if x >= 0 && y >= 0 && (x as usize) < m && (y as usize) < m {
                    row.push((idx(x as usize, y as usize), 1.0));
                }
            }
            row[0].1 = -((row.len() - 1) as f64);
            a.add_outer(&row, 1.0);
            a.add(idx(i, j), idx(i, j), 1.0);
        }
    }
    (a, coords)
}

fn solvers(c: &mut Criterion) {
    let mut g = c.benchmark_group("sparse");
    g.sample_size(10);
    for m in [40usize, 80, 160] {
        let (a, coords) = biharmonic(m);
        let n = m * m;
        if m <= 80 {
            g.bench_with_input(BenchmarkId::new("nalgebra-natural", n), &a, |b, a| {
                b.iter(|| NalgebraSpd::new(black_box(a), None).unwrap())
            });
        }
        g.bench_with_input(
            BenchmarkId::new("nalgebra-nested-dissection", n),
            &a,
            |b, a| b.iter(|| NalgebraSpd::new(black_box(a), Some(&coords)).unwrap()),
        );
        g.bench_with_input(BenchmarkId::new("faer-amd", n), &a, |b, a| {
            b.iter(|| SpdSolver::new(black_box(a)).unwrap())
        });
        let mut s = SpdSolver::new(&a).unwrap();
        g.bench_with_input(BenchmarkId::new("faer-amd-refactor", n), &a, |b, a| {
            b.iter(|| s.refactor(black_box(a)).unwrap())
        });
        // The numeric phase alone, ours (parallel over subtrees) against faer's (on the
        // rayon pool's threads too, then on one; its scratch kept across calls), on the same
        // symbolic analysis and stored values.
        let mut vals = vec![0.0; s.stored_len()];
        for (k, v) in a.values().enumerate() {
            vals[s.slots()[k] as usize] += v;
        }
        g.bench_with_input(BenchmarkId::new("numeric-ours", n), &vals, |b, vals| {
            b.iter(|| s.refactor_values(black_box(vals)).unwrap())
        });
        let mut faer = FaerNumeric::analyse(&a).unwrap();
        assert_eq!(faer.values(&a), vals, "the same stored values");
        g.bench_with_input(BenchmarkId::new("numeric-faer", n), &vals, |b, vals| {
            b.iter(|| faer.refactor_values(black_box(vals)).unwrap())
        });
        let mut faer = faer.sequential();
        g.bench_with_input(BenchmarkId::new("numeric-faer-seq", n), &vals, |b, vals| {
            b.iter(|| faer.refactor_values(black_box(vals)).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, solvers);
criterion_main!(benches);
