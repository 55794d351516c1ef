//! The baselines the sparse solver was measured against (`benches/benches/sparse.rs`,
//! docs/benchmarks.md): nalgebra-sparse's Cholesky, the design card's choice, and faer's own
//! numeric phase on the symbolic analysis `SpdSolver` uses. They live here, not in
//! `embroider-core`, so no user's build carries them.

use embroider_core::{Error, Point};

use embroider_core::internals::{SymmetricBuilder, adjacency, nested_dissection};
use faer::sparse::linalg::cholesky::SymbolicCholesky;
use nalgebra::DMatrix;
use nalgebra_sparse::CscMatrix;
use nalgebra_sparse::factorization::CscCholesky;
use nalgebra_sparse::pattern::SparsityPattern;

/// nalgebra-sparse's Cholesky behind an optional nested dissection permutation `P`
/// (`P A P^T = L L^T`): the design card's choice, measured against embroider-core's
/// `SpdSolver` in `benches/benches/sparse.rs`; see docs/benchmarks.md.
#[derive(Debug, Clone)]
pub struct NalgebraSpd {
    /// `perm[new] = old`.
    perm: Vec<usize>,
    chol: CscCholesky<f64>,
    nnz_l: usize,
}

impl NalgebraSpd {
    /// Factors the matrix. With `coords` (a position per unknown; several unknowns may share
    /// one, as the x and y of a vertex do) the unknowns are reordered by nested dissection;
    /// without, they are factored in their given order, as nalgebra-sparse does by itself.
    pub fn new(matrix: &SymmetricBuilder, coords: Option<&[Point]>) -> Result<NalgebraSpd, Error> {
        let n = matrix.dim();
        let perm = match coords {
            Some(c) => {
                assert_eq!(c.len(), n, "one position per unknown");
                nested_dissection(c, &adjacency(matrix))
            }
            None => (0..n).collect(),
        };
        let mut inv = vec![0usize; n];
        for (new, &old) in perm.iter().enumerate() {
            inv[old] = new;
        }
        // Full symmetric CSC of the permuted matrix, duplicates summed.
        let mut full: Vec<(u32, u32, f64)> = Vec::with_capacity(matrix.entries_len() * 2);
        for (i, j, v) in matrix.entries() {
            let (pi, pj) = (inv[i] as u32, inv[j] as u32);
            full.push((pj, pi, v));
            if pi != pj {
                full.push((pi, pj, v));
            }
        }
        // (column, row) order.
        full.sort_unstable_by_key(|&(c, r, _)| (c, r));
        let mut offsets = vec![0usize; n + 1];
        let mut rows: Vec<usize> = Vec::with_capacity(full.len());
        let mut vals: Vec<f64> = Vec::with_capacity(full.len());
        let mut last: Option<(u32, u32)> = None;
        for &(c, r, v) in &full {
            if last == Some((c, r)) {
                *vals.last_mut().expect("an entry was pushed") += v;
            } else {
                rows.push(r as usize);
                vals.push(v);
                offsets[c as usize + 1] += 1;
                last = Some((c, r));
            }
        }
        for c in 0..n {
            offsets[c + 1] += offsets[c];
        }
        if vals.iter().any(|v| !v.is_finite()) {
            return Err(Error::Solver {
                reason: "the system has a non-finite coefficient",
            });
        }
        let pattern =
            SparsityPattern::try_from_offsets_and_indices(n, n, offsets, rows).map_err(|_| {
                Error::Solver {
                    reason: "internal error: invalid sparsity pattern",
                }
            })?;
        let csc =
            CscMatrix::try_from_pattern_and_values(pattern, vals).map_err(|_| Error::Solver {
                reason: "internal error: invalid matrix values",
            })?;
        let chol = CscCholesky::factor(&csc).map_err(|_| Error::Solver {
            reason: "the system is not positive definite",
        })?;
        let nnz_l = chol.l().nnz();
        Ok(NalgebraSpd { perm, chol, nnz_l })
    }

    /// Non-zeros in the Cholesky factor (a measure of fill).
    pub fn factor_nnz(&self) -> usize {
        self.nnz_l
    }

    /// Solves `A x = b` for several right-hand sides at once.
    pub fn solve_many(&self, rhs: &[&[f64]]) -> Vec<Vec<f64>> {
        let n = self.perm.len();
        let mut b = DMatrix::<f64>::zeros(n, rhs.len());
        for (c, r) in rhs.iter().enumerate() {
            for (new, &old) in self.perm.iter().enumerate() {
                b[(new, c)] = r[old];
            }
        }
        self.chol.solve_mut(&mut b);
        rhs.iter()
            .enumerate()
            .map(|(c, _)| {
                let mut x = vec![0.0; n];
                for (new, &old) in self.perm.iter().enumerate() {
                    x[old] = b[(new, c)];
                }
                x
            })
            .collect()
    }

    /// Solves `A x = b`.
    pub fn solve(&self, rhs: &[f64]) -> Vec<f64> {
        self.solve_many(&[rhs]).pop().expect("one right-hand side")
    }
}

/// faer's own numeric phase on the symbolic analysis [`SpdSolver::new`](embroider_core::internals::SpdSolver::new) makes: AMD
/// ordering, supernodal forced, the lower triangle in (column, row) order with duplicates
/// summed, so its stored values are laid out as `SpdSolver`'s (see [`SpdSolver::slots`](embroider_core::internals::SpdSolver::slots)).
/// Run as a fair baseline: `Par::rayon(0)` (every thread of the current rayon pool, as ours
/// uses; [`FaerNumeric::sequential`] for `Par::Seq`) and one scratch buffer kept across
/// refactorisations (reallocated only when the thread count changes).
pub struct FaerNumeric {
    symbolic: SymbolicCholesky<usize>,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    l_values: Vec<f64>,
    n: usize,
    /// faer's scratch and the thread count it was sized for.
    scratch: Option<(usize, faer::dyn_stack::MemBuffer)>,
    /// `Par::Seq` instead of `Par::rayon(0)`.
    seq: bool,
}

impl std::fmt::Debug for FaerNumeric {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FaerNumeric")
            .field("n", &self.n)
            .field("stored", &self.row_idx.len())
            .field("factor_nnz", &self.l_values.len())
            .finish_non_exhaustive()
    }
}

impl FaerNumeric {
    /// The symbolic phase of `matrix` (its values are not read).
    pub fn analyse(matrix: &SymmetricBuilder) -> Result<FaerNumeric, Error> {
        use faer::sparse::SymbolicSparseColMatRef;
        use faer::sparse::linalg::cholesky::{
            CholeskySymbolicParams, SymmetricOrdering, factorize_symbolic_cholesky,
        };
        let n = matrix.dim();
        let mut pairs: Vec<(usize, usize)> = matrix.entries().map(|(i, j, _)| (j, i)).collect();
        pairs.sort_unstable();
        pairs.dedup();
        let mut col_ptr = vec![0usize; n + 1];
        let mut row_idx = Vec::with_capacity(pairs.len());
        for &(c, r) in &pairs {
            col_ptr[c + 1] += 1;
            row_idx.push(r);
        }
        for c in 0..n {
            col_ptr[c + 1] += col_ptr[c];
        }
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
        let symbolic = factorize_symbolic_cholesky(
            sym,
            faer::Side::Lower,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams {
                supernodal_flop_ratio_threshold:
                    faer::sparse::linalg::SupernodalThreshold::FORCE_SUPERNODAL,
                ..CholeskySymbolicParams::default()
            },
        )
        .map_err(|_| Error::Solver {
            reason: "out of memory in the symbolic factorisation",
        })?;
        Ok(FaerNumeric {
            l_values: vec![0.0; symbolic.len_val()],
            symbolic,
            col_ptr,
            row_idx,
            n,
            scratch: None,
            seq: false,
        })
    }

    /// The same, with faer's numeric phase on one thread (`Par::Seq`).
    pub fn sequential(self) -> FaerNumeric {
        FaerNumeric { seq: true, ..self }
    }

    /// The stored (summed) values of `matrix`, in this solver's layout.
    pub fn values(&self, matrix: &SymmetricBuilder) -> Vec<f64> {
        let mut vals = vec![0.0; self.row_idx.len()];
        for (i, j, v) in matrix.entries() {
            let col = &self.row_idx[self.col_ptr[j]..self.col_ptr[j + 1]];
            let k = col.binary_search(&i).expect("entry in the pattern");
            vals[self.col_ptr[j] + k] += v;
        }
        vals
    }

    /// faer's numeric factorisation of the stored values `vals`, on all the threads of the
    /// current rayon pool, in the scratch buffer of the previous call.
    pub fn refactor_values(&mut self, vals: &[f64]) -> Result<(), Error> {
        use faer::dyn_stack::{MemBuffer, MemStack};
        use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
        if vals.len() != self.row_idx.len() {
            return Err(Error::Solver {
                reason: "refactor needs the same sparsity pattern as the first factorisation",
            });
        }
        let sym = SymbolicSparseColMatRef::new_checked(
            self.n,
            self.n,
            &self.col_ptr,
            None,
            &self.row_idx,
        );
        let a = SparseColMatRef::new(sym, vals);
        let par = if self.seq {
            faer::Par::Seq
        } else {
            faer::Par::rayon(0)
        };
        let threads = par.degree();
        if self.scratch.as_ref().is_none_or(|(t, _)| *t != threads) {
            let req = self
                .symbolic
                .factorize_numeric_llt_scratch::<f64>(par, Default::default());
            self.scratch = Some((threads, MemBuffer::new(req)));
        }
        let (_, buf) = self.scratch.as_mut().expect("scratch was just made");
        self.symbolic
            .factorize_numeric_llt(
                &mut self.l_values,
                a,
                faer::Side::Lower,
                Default::default(),
                par,
                MemStack::new(buf),
                Default::default(),
            )
            .map_err(|_| Error::Solver {
                reason: "the system is not positive definite",
            })?;
        Ok(())
    }

    /// The factor's values, in faer's layout (as `SpdSolver`'s).
    pub fn l_values(&self) -> &[f64] {
        &self.l_values
    }

    /// Number of stored values of the matrix.
    pub fn stored_len(&self) -> usize {
        self.row_idx.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use embroider_core::internals::SpdSolver;
    use embroider_core::pt;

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
    fn nalgebra_agrees_with_ours() {
        let (a, coords) = grid_system(40);
        let b: Vec<f64> = (0..a.dim())
            .map(|i| ((i * 7919) % 13) as f64 - 6.0)
            .collect();
        let s = NalgebraSpd::new(&a, Some(&coords)).unwrap();
        let x = s.solve(&b);
        let r = a.mul_vec(&x);
        let err = r
            .iter()
            .zip(&b)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-9, "residual {err}");
        // Nested dissection keeps the fill well below the banded order's n * m.
        assert!(s.factor_nnz() < 40 * 40 * 40 / 2, "fill {}", s.factor_nnz());
        let plain = NalgebraSpd::new(&a, None).unwrap();
        assert!(plain.factor_nnz() > s.factor_nnz());

        let y = SpdSolver::new(&a).unwrap().solve(&b);
        let diff = x
            .iter()
            .zip(&y)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max);
        assert!(diff < 1e-9, "faer and nalgebra-sparse disagree by {diff}");
    }

    #[test]
    fn faer_numeric_uses_the_solver_layout() {
        let (a, _) = grid_system(30);
        let s = SpdSolver::new(&a).unwrap();
        let mut f = FaerNumeric::analyse(&a).unwrap();
        let mut vals = vec![0.0; s.stored_len()];
        for (k, v) in a.values().enumerate() {
            vals[s.slots()[k] as usize] += v;
        }
        assert_eq!(f.values(&a), vals);
        f.refactor_values(&vals).unwrap();
    }

    #[test]
    fn rejects_indefinite() {
        let mut a = SymmetricBuilder::new(2);
        a.add(0, 0, 1.0);
        a.add(1, 1, -1.0);
        let e = NalgebraSpd::new(&a, Some(&[pt(0.0, 0.0), pt(1.0, 0.0)])).unwrap_err();
        assert!(e.to_string().contains("not positive definite"));
        let mut f = FaerNumeric::analyse(&a).unwrap();
        let vals = f.values(&a);
        assert!(f.refactor_values(&vals).is_err());
    }
}
