//! Unit tests of the sparse solver: the ordering, the symbolic analysis and the factorisation
//! against dense references.

use super::*;
use crate::geom::pt;

/// The 5-point Laplacian of an `m x m` grid plus a small diagonal shift.
fn grid_system(m: usize) -> (SymmetricBuilder, Vec<Point>) {
    let n = m * m;
    let mut a = SymmetricBuilder::new(n);
    let mut coords = Vec::with_capacity(n);
    for j in 0..m {
        for i in 0..m {
            let k = j * m + i;
            coords.push(pt(i as f64, j as f64));
            a.add(k, k, 0.01);
            if i + 1 < m {
                a.add(k, k, 1.0);
                a.add(k + 1, k + 1, 1.0);
                a.add(k, k + 1, -1.0);
            }
            if j + 1 < m {
                a.add(k, k, 1.0);
                a.add(k + m, k + m, 1.0);
                a.add(k, k + m, -1.0);
            }
        }
    }
    (a, coords)
}

#[test]
fn solves_grid_laplacian() {
    // nalgebra-sparse's solution agrees (checked in `embroider_benches::baselines`).
    let (a, _) = grid_system(40);
    let b: Vec<f64> = (0..a.dim())
        .map(|i| ((i * 7919) % 13) as f64 - 6.0)
        .collect();
    let mut f = SpdSolver::new(&a).unwrap();
    let y = f.solve(&b);
    let r = a.mul_vec(&y);
    let err = r
        .iter()
        .zip(&b)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max);
    assert!(err < 1e-9, "residual {err}");
    // Same pattern, doubled values: the solution halves.
    let (mut a2, _) = grid_system(40);
    a2.entries.iter_mut().for_each(|e| e.2 *= 2.0);
    f.refactor(&a2).unwrap();
    let z = f.solve(&b);
    let diff = y
        .iter()
        .zip(&z)
        .map(|(p, q)| (p - 2.0 * q).abs())
        .fold(0.0, f64::max);
    assert!(diff < 1e-9);
    assert!(f.refactor(&SymmetricBuilder::new(3)).is_err());
    // Without its slots: refactored from stored values only, to the same bits.
    let mut vals = vec![0.0; f.stored_len()];
    for (k, v) in a.values().enumerate() {
        vals[f.slots()[k] as usize] += v;
    }
    f.release_slots();
    assert!(f.slots().is_empty());
    assert!(f.refactor(&a).is_err());
    f.refactor_values(&vals).unwrap();
    assert_eq!(f.solve(&b), y);
}

#[test]
fn rejects_indefinite() {
    let mut a = SymmetricBuilder::new(2);
    a.add(0, 0, 1.0);
    a.add(1, 1, -1.0);
    let e = SpdSolver::new(&a).unwrap_err();
    assert!(e.to_string().contains("not positive definite"));
    // A large one, whose failing pivot sits in one of the subtrees factored in parallel.
    let (mut big, _) = grid_system(90);
    big.add(1234, 1234, -10.0);
    let e = SpdSolver::new(&big).unwrap_err();
    assert!(e.to_string().contains("not positive definite"));
}

/// A random sparse SPD matrix: `n` nodes, edges to a few random neighbours and to the
/// next node, weights in [-1, 1], and a diagonal dominating by `shift`.
fn random_spd(n: usize, extra: usize, seed: u64, shift: f64) -> SymmetricBuilder {
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let mut a = SymmetricBuilder::new(n);
    let mut diag = vec![shift; n];
    let mut edge = |a: &mut SymmetricBuilder, i: usize, j: usize, w: f64| {
        a.add(i.max(j), i.min(j), w);
        diag[i] += w.abs();
        diag[j] += w.abs();
    };
    for i in 0..n {
        if i + 1 < n {
            edge(&mut a, i, i + 1, -1.0);
        }
        for _ in 0..extra {
            let j = (next() % n as u64) as usize;
            if j != i {
                let w = (next() % 2001) as f64 / 1000.0 - 1.0;
                edge(&mut a, i, j, w);
            }
        }
    }
    for (i, d) in diag.into_iter().enumerate() {
        a.add(i, i, d);
    }
    a
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max)
}

/// Our numeric phase gives faer's factor, value for value, on supernodes of every size
/// (the grids and the denser random matrices exercise the dense-product updates).
#[test]
#[cfg(not(feature = "faer-numeric"))]
fn numeric_phase_matches_faer() {
    use faer::sparse::linalg::cholesky::SymbolicCholeskyRaw;
    let mut cases: Vec<SymmetricBuilder> = vec![grid_system(3).0, grid_system(60).0];
    for (k, &(n, extra)) in [(2, 1), (17, 2), (300, 1), (1000, 3), (2500, 6)]
        .iter()
        .enumerate()
    {
        cases.push(random_spd(n, extra, k as u64, 0.1));
    }
    for a in &cases {
        let mut f = SpdSolver::new(a).unwrap();
        assert!(f.numeric.is_some() || a.dim() < 4, "n = {}", a.dim());
        let mut ours = f.l_values.clone();
        let mut vals = vec![0.0; f.stored_len()];
        for (k, &(_, _, v)) in a.entries.iter().enumerate() {
            vals[f.slots()[k] as usize] += v;
        }
        // Our numeric phase lets the solver drop the CSC; faer's needs it back.
        (f.col_ptr, f.row_idx, _) = lower_csc(a);
        f.faer_factor(&vals).unwrap();
        // faer leaves scratch in the strict upper part of the diagonal blocks, which no
        // solve reads: compare the lower parts.
        if let SymbolicCholeskyRaw::Supernodal(r) = f.symbolic.raw() {
            for s in 0..r.n_supernodes() {
                let nc = r.supernode_end()[s] - r.supernode_begin()[s];
                let nr = nc + r.col_ptr_for_row_idx()[s + 1] - r.col_ptr_for_row_idx()[s];
                for c in 0..nc {
                    for row in 0..c {
                        let k = r.col_ptr_for_val()[s] + c * nr + row;
                        ours[k] = 0.0;
                        f.l_values[k] = 0.0;
                    }
                }
            }
        }
        let scale = f.l_values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let d = max_diff(&ours, &f.l_values);
        assert!(d <= 1e-12 * scale, "n = {}: differs by {d}", a.dim());
    }
}

/// The factor is bit-identical whatever the number of threads.
#[test]
fn factor_does_not_depend_on_threads() {
    let a = grid_system(90).0;
    let b: Vec<f64> = (0..a.dim()).map(|i| (i % 11) as f64 - 5.0).collect();
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let f = SpdSolver::new(&a).unwrap();
                (f.l_values.clone(), f.solve(&b))
            })
    };
    let one = run(1);
    for threads in [2, 3, 4] {
        let other = run(threads);
        assert!(
            one.0
                .iter()
                .zip(&other.0)
                .all(|(p, q)| p.to_bits() == q.to_bits())
        );
        assert!(
            one.1
                .iter()
                .zip(&other.1)
                .all(|(p, q)| p.to_bits() == q.to_bits())
        );
    }
}

#[test]
fn adjacency_lists_sorted_neighbours_once() {
    let a = random_spd(400, 3, 9, 0.1);
    let (start, nbr) = adjacency(&a);
    let mut naive = vec![Vec::new(); a.dim()];
    for &(i, j, _) in &a.entries {
        if i != j {
            naive[i as usize].push(j);
            naive[j as usize].push(i);
        }
    }
    for (v, list) in naive.iter_mut().enumerate() {
        list.sort_unstable();
        list.dedup();
        assert_eq!(&nbr[start[v]..start[v + 1]], &list[..], "node {v}");
    }
}

/// A long chain with a leaf on every link, in a given order, goes through the whole
/// solver (postorder, symbolic phase, schedule, factor, solve) on a small stack: nothing
/// recurses once per node. (The schedule's own bound is tested in `cholesky`.)
#[test]
fn long_chains_need_no_deep_recursion() {
    let m = 150_000;
    let mut a = SymmetricBuilder::new(2 * m);
    for i in 0..m {
        a.add(i, i, 4.0);
        a.add(m + i, m + i, 2.0);
        a.add(m + i, i, -1.0);
        if i + 1 < m {
            a.add(i + 1, i, -1.0);
        }
    }
    let b = vec![1.0; 2 * m];
    let std::thread::Result::Ok(x) = std::thread::Builder::new()
        .stack_size(256 * 1024)
        .spawn(move || {
            // Leaf, link, leaf, link...: each link's children are the previous link
            // and its leaf.
            let order: Vec<usize> = (0..m).flat_map(|i| [m + i, i]).collect();
            let s = SpdSolver::with_order(&a, Some(&order)).unwrap();
            let x = s.solve(&b);
            (residual_of(&a, &x, &b), x.len())
        })
        .unwrap()
        .join()
    else {
        panic!("the factorisation overflowed a 256 KiB stack");
    };
    assert!(x.0 < 1e-9, "residual {}", x.0);
}

fn residual_of(a: &SymmetricBuilder, x: &[f64], b: &[f64]) -> f64 {
    max_diff(&a.mul_vec(x), b)
}

/// The halves split on threads give the sequential order.
#[test]
fn nested_dissection_does_not_depend_on_threads() {
    let (a, coords) = grid_system(150);
    let adj = adjacency(&a);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| nested_dissection(&coords, &adj))
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(4));
}

#[test]
fn order_is_a_permutation() {
    let (a, coords) = grid_system(30);
    let mut o = nested_dissection(&coords, &adjacency(&a));
    o.sort_unstable();
    assert_eq!(o, (0..900).collect::<Vec<_>>());
}
