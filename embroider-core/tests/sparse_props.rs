//! Property tests of the sparse SPD solver: our supernodal numeric phase (parallel over the
//! elimination tree) solves random SPD systems, under faer's AMD and under a nested
//! dissection order, and gives the same bits for any number of threads.

use embroider_core::Point;

use embroider_core::internals::{SpdSolver, SymmetricBuilder, adjacency, nested_dissection};
use proptest::prelude::*;

/// A random SPD matrix on points scattered in a square: each node joined to its `k` nearest
/// following nodes in a sweep order (a planar-ish graph like the regulariser's), weights in
/// [-1, 1], the diagonal dominant by `shift`.
fn system(pts: &[(f64, f64)], weights: &[f64], k: usize, shift: f64) -> SymmetricBuilder {
    let n = pts.len();
    let mut a = SymmetricBuilder::new(n);
    let mut diag = vec![shift; n];
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| pts[i].0.total_cmp(&pts[j].0).then(i.cmp(&j)));
    let mut w = weights.iter().cycle();
    for (pos, &i) in order.iter().enumerate() {
        for &j in order.iter().skip(pos + 1).take(k) {
            let v = *w.next().expect("cycled");
            a.add(i.max(j), i.min(j), v);
            diag[i] += v.abs();
            diag[j] += v.abs();
        }
    }
    for (i, d) in diag.into_iter().enumerate() {
        a.add(i, i, d);
    }
    a
}

fn residual(a: &SymmetricBuilder, x: &[f64], b: &[f64]) -> f64 {
    a.mul_vec(x)
        .iter()
        .zip(b)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max)
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool")
        .install(f)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn solves_random_spd_systems(
        pts in prop::collection::vec((0.0f64..100.0, 0.0f64..100.0), 1..900),
        weights in prop::collection::vec(-1.0f64..1.0, 1..50),
        k in 1usize..8,
        shift in 1e-3f64..1.0,
        nd in any::<bool>(),
    ) {
        let a = system(&pts, &weights, k, shift);
        let b: Vec<f64> = (0..a.dim()).map(|i| ((i * 37) % 11) as f64 - 5.0).collect();
        let solver = if nd {
            let coords: Vec<Point> = pts.iter().map(|&(x, y)| Point::new(x, y)).collect();
            let order = nested_dissection(&coords, &adjacency(&a));
            SpdSolver::with_order(&a, Some(&order)).unwrap()
        } else {
            SpdSolver::new(&a).unwrap()
        };
        let x = solver.solve(&b);
        // Diagonally dominant by at least `shift`: the condition number is bounded, so a
        // backward-stable solve leaves a tiny residual.
        let scale = 1.0 + b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        prop_assert!(residual(&a, &x, &b) <= 1e-8 * scale * (1.0 + 1.0 / shift));
    }

    #[test]
    fn same_bits_for_any_thread_count(
        pts in prop::collection::vec((0.0f64..100.0, 0.0f64..100.0), 200..2500),
        weights in prop::collection::vec(-1.0f64..1.0, 1..50),
        k in 2usize..6,
    ) {
        let a = system(&pts, &weights, k, 0.05);
        let coords: Vec<Point> = pts.iter().map(|&(x, y)| Point::new(x, y)).collect();
        let order = nested_dissection(&coords, &adjacency(&a));
        let b: Vec<f64> = (0..a.dim()).map(|i| (i % 7) as f64).collect();
        let run = |threads| {
            in_pool(threads, || {
                let s = SpdSolver::with_order(&a, Some(&order)).unwrap();
                s.solve(&b)
            })
        };
        let one = run(1);
        for threads in [2, 4] {
            let other = run(threads);
            prop_assert!(one.iter().zip(&other).all(|(p, q)| p.to_bits() == q.to_bits()));
        }
    }

    /// New values on the same pattern (the slider's path) give the solve of the new matrix.
    #[test]
    fn refactor_solves_the_new_values(
        pts in prop::collection::vec((0.0f64..100.0, 0.0f64..100.0), 2..600),
        weights in prop::collection::vec(-1.0f64..1.0, 1..50),
        factor in 0.1f64..10.0,
    ) {
        let a = system(&pts, &weights, 4, 0.1);
        let scaled: Vec<f64> = weights.iter().map(|w| w * factor).collect();
        let a2 = system(&pts, &scaled, 4, 0.1);
        let mut s = SpdSolver::new(&a).unwrap();
        s.refactor(&a2).unwrap();
        let b: Vec<f64> = (0..a.dim()).map(|i| (i % 5) as f64 - 2.0).collect();
        let x = s.solve(&b);
        let fresh = SpdSolver::new(&a2).unwrap().solve(&b);
        let d = x.iter().zip(&fresh).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
        prop_assert!(d <= 1e-9 * (1.0 + fresh.iter().fold(0.0f64, |m, v| m.max(v.abs()))));
        prop_assert!(residual(&a2, &x, &b) <= 1e-7);
    }
}
