//! Sparse symmetric positive definite solves: assembly from triplets and a Cholesky
//! factorisation.
//!
//! nalgebra-sparse's `CscCholesky` performs no fill-reducing ordering (its documentation says
//! so). We measured it (docs/benchmarks.md): behind our geometric nested dissection ordering
//! it is usable, but faer's supernodal Cholesky with AMD is 3 to 4 times faster on the
//! biharmonic systems of the stroke field, and it separates the symbolic and numeric phases
//! that the regulariser's slider needs. [`SpdSolver`] is faer's ordering, symbolic analysis
//! and solves around our own numeric phase (`cholesky.rs`, faster on our many small
//! supernodes and parallel). The baselines of that comparison (nalgebra-sparse, and faer's
//! own numeric phase) live in the benches crate (`embroider_benches::baselines`).

use crate::cholesky::{Supernodal, postordered};
use crate::csr::Csr;
use crate::error::Error;
use crate::geom::{BBox, Point};

/// Accumulates the entries of a symmetric matrix. Only `i >= j` is stored; `add(i, j, v)` with
/// `i != j` means both `A[i][j]` and `A[j][i]` receive `v`. Repeated entries are summed.
#[derive(Debug, Clone, Default)]
pub struct SymmetricBuilder {
    n: usize,
    entries: Vec<(u32, u32, f64)>,
}

impl SymmetricBuilder {
    /// An empty `n x n` matrix.
    pub fn new(n: usize) -> SymmetricBuilder {
        SymmetricBuilder {
            n,
            entries: Vec::new(),
        }
    }

    /// An empty `n x n` matrix with room for `entries` `add` calls.
    pub fn with_capacity(n: usize, entries: usize) -> SymmetricBuilder {
        SymmetricBuilder {
            n,
            entries: Vec::with_capacity(entries),
        }
    }

    /// The dimension.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Adds `v` to `A[i][j]` and to `A[j][i]` (once when `i == j`).
    #[inline]
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        debug_assert!(i < self.n && j < self.n);
        let (a, b) = if i >= j { (i, j) } else { (j, i) };
        self.entries.push((a as u32, b as u32, v));
    }

    /// Adds `w * g g^T` for a sparse vector `g` given as `(index, coefficient)` pairs: the
    /// normal-equation contribution of one squared linear residual `w (g . x - c)^2`.
    pub fn add_outer(&mut self, g: &[(usize, f64)], w: f64) {
        for (a, &(i, gi)) in g.iter().enumerate() {
            self.add(i, i, w * gi * gi);
            for &(j, gj) in &g[a + 1..] {
                // Both orders (a, b) and (b, a) of the expanded square land here.
                let v = w * gi * gj;
                if i == j {
                    self.add(i, i, 2.0 * v);
                } else {
                    self.add(i, j, v);
                }
            }
        }
    }

    /// The recorded entries `(i, j, v)` with `i >= j`, in call order (before summing
    /// duplicates).
    pub fn entries(&self) -> impl ExactSizeIterator<Item = (usize, usize, f64)> + '_ {
        self.entries
            .iter()
            .map(|&(i, j, v)| (i as usize, j as usize, v))
    }

    /// The values of the `add` calls, in call order (see [`SpdSolver::slots`]).
    pub fn values(&self) -> impl ExactSizeIterator<Item = f64> + '_ {
        self.entries.iter().map(|e| e.2)
    }

    /// Number of `add` calls recorded (entries before summing duplicates).
    pub fn entries_len(&self) -> usize {
        self.entries.len()
    }

    /// Matrix-vector product, for residual checks and tests.
    pub fn mul_vec(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.n];
        for &(i, j, v) in &self.entries {
            let (i, j) = (i as usize, j as usize);
            y[i] += v * x[j];
            if i != j {
                y[j] += v * x[i];
            }
        }
        y
    }
}

/// Neighbour lists (CSR) of the matrix graph: each node's off-diagonal neighbours, sorted,
/// without repeats. Counting sorts, linear in the entries (a comparison sort of the pairs
/// cost as much as the ordering itself).
pub fn adjacency(m: &SymmetricBuilder) -> (Vec<usize>, Vec<u32>) {
    let n = m.n;
    // Bucket by the neighbour first, then by the node: the second pass leaves every list
    // sorted, so repeats sit next to each other.
    let by_nbr: Csr<(u32, u32)> = Csr::from_pairs(
        n,
        m.entries
            .iter()
            .filter(|&&(i, j, _)| i != j)
            .flat_map(|&(i, j, _)| [(j as usize, (i, j)), (i as usize, (j, i))]),
    );
    let mut nbr: Csr<u32> = Csr::from_pairs(
        n,
        by_nbr
            .values()
            .iter()
            .map(|&(node, other)| (node as usize, other)),
    );
    nbr.dedup_rows();
    nbr.into_parts()
}

/// A fill-reducing order (`order[new] = old`) by recursive coordinate bisection: split the
/// nodes at the median of the longer axis, take the nodes of one half that touch the other
/// as the separator, order both halves recursively and the separator last.
pub fn nested_dissection(coords: &[Point], adjacency: &(Vec<usize>, Vec<u32>)) -> Vec<usize> {
    let n = coords.len();
    let mut nodes: Vec<usize> = (0..n).collect();
    let mut order = Vec::with_capacity(n);
    let mut stamp = vec![0u32; n];
    let mut counter = 0u32;
    dissect(
        &mut nodes,
        coords,
        adjacency,
        &mut stamp,
        &mut counter,
        &mut order,
    );
    order
}

fn dissect(
    nodes: &mut [usize],
    coords: &[Point],
    adj: &(Vec<usize>, Vec<u32>),
    stamp: &mut [u32],
    counter: &mut u32,
    order: &mut Vec<usize>,
) {
    const LEAF: usize = 8;
    if nodes.len() <= LEAF {
        order.extend_from_slice(nodes);
        return;
    }
    let b = BBox::from_points(nodes.iter().map(|&v| &coords[v])).expect("more than a leaf");
    let axis = usize::from(b.height() > b.width());
    let key = |v: usize| (coords[v][axis], v);
    let mid = nodes.len() / 2;
    nodes.select_nth_unstable_by(mid, |&a, &b| {
        let (ka, kb) = (key(a), key(b));
        ka.0.total_cmp(&kb.0).then(ka.1.cmp(&kb.1))
    });
    // Mark the right half, then collect left nodes adjacent to it.
    *counter += 1;
    let right_mark = *counter;
    for &v in &nodes[mid..] {
        stamp[v] = right_mark;
    }
    let (start, nbr) = adj;
    let (left, right) = nodes.split_at_mut(mid);
    let mut sep = Vec::new();
    let mut keep = Vec::with_capacity(left.len());
    for &v in left.iter() {
        let touches = nbr[start[v]..start[v + 1]]
            .iter()
            .any(|&u| stamp[u as usize] == right_mark);
        if touches {
            sep.push(v);
        } else {
            keep.push(v);
        }
    }
    left[..keep.len()].copy_from_slice(&keep);
    let kept = keep.len();
    let left = &mut left[..kept];
    if nodes_len_is_large(kept + right.len(), stamp.len()) {
        // The two halves on two threads. Each gets fresh marks: a half only ever compares
        // its nodes' neighbours against its own newest mark, so the order is exactly the
        // sequential one.
        let fresh = |part: &mut [usize]| {
            let (mut st, mut c, mut o) = (vec![0u32; stamp.len()], 0u32, Vec::new());
            dissect(part, coords, adj, &mut st, &mut c, &mut o);
            o
        };
        let (mut a, mut b) = rayon::join(|| fresh(left), || fresh(right));
        order.append(&mut a);
        order.append(&mut b);
    } else {
        dissect(left, coords, adj, stamp, counter, order);
        dissect(right, coords, adj, stamp, counter, order);
    }
    order.extend_from_slice(&sep);
}

/// Whether a part of `len` of the `n` nodes is split on two threads: the top three levels
/// only, so the fresh mark arrays stay a few times `n`.
fn nodes_len_is_large(len: usize, n: usize) -> bool {
    len >= 4_096 && len * 8 >= n
}

/// The lower triangle of `matrix` as CSC `(col_ptr, row_idx)`: entries (row >= col) sorted
/// by (col, row), duplicates summed; and for each builder entry its slot among the stored
/// values. Two stable counting sorts (by row, then by column): linear in the entries, where
/// a comparison sort of a million entries cost more than the numeric factorisation.
fn lower_csc(matrix: &SymmetricBuilder) -> (Vec<usize>, Vec<usize>, Vec<u32>) {
    let n = matrix.n;
    let entries = &matrix.entries;
    // Entry numbers as u32 (checked by `SpdSolver::analyse`): the two sorts' buckets and
    // the slots are the largest arrays of the analysis after the factor (issue 17).
    let by_row: Csr<u32> = Csr::from_pairs(
        n,
        entries
            .iter()
            .enumerate()
            .map(|(k, &(i, _, _))| (i as usize, k as u32)),
    );
    let by_col: Csr<u32> = Csr::from_pairs(
        n,
        by_row
            .values()
            .iter()
            .map(|&k| (entries[k as usize].1 as usize, k)),
    );
    drop(by_row);
    // Duplicates are now next to each other: keep the first of each, and record where
    // every entry's value is summed.
    let mut slot = vec![0u32; entries.len()];
    let mut last = None;
    let mut stored = 0u32;
    let distinct = by_col.values().iter().filter_map(|&k| {
        let (i, j, _) = entries[k as usize];
        let first = last != Some((i, j));
        if first {
            last = Some((i, j));
            stored += 1;
        }
        slot[k as usize] = stored - 1;
        first.then_some((j as usize, i as usize))
    });
    let (col_ptr, row_idx) = Csr::<usize>::from_sorted(n, distinct).into_parts();
    (col_ptr, row_idx, slot)
}

/// faer's supernodal symbolic factorisation of the lower-triangle CSC `(col_ptr, row_idx)`,
/// under AMD or, when given, `order` followed by a postorder of its elimination tree.
fn symbolic_cholesky(
    n: usize,
    col_ptr: &[usize],
    row_idx: &[usize],
    order: Option<&[usize]>,
) -> Result<faer::sparse::linalg::cholesky::SymbolicCholesky<usize>, Error> {
    use faer::sparse::SymbolicSparseColMatRef;
    use faer::sparse::linalg::cholesky::{
        CholeskySymbolicParams, SymmetricOrdering, factorize_symbolic_cholesky,
    };
    let perm_storage;
    let ord = match order {
        None => SymmetricOrdering::Amd,
        Some(o) => {
            let o = postordered(o, col_ptr, row_idx);
            let mut inv = vec![0usize; n];
            for (new, &old) in o.iter().enumerate() {
                inv[old] = new;
            }
            perm_storage = (o, inv);
            SymmetricOrdering::Custom(faer::perm::PermRef::new_checked(
                &perm_storage.0,
                &perm_storage.1,
                n,
            ))
        }
    };
    let sym = SymbolicSparseColMatRef::new_checked(n, n, col_ptr, None, row_idx);
    factorize_symbolic_cholesky(
        sym,
        faer::Side::Lower,
        ord,
        CholeskySymbolicParams {
            // faer's automatic choice picks its simplicial kernel for our sparser systems,
            // which measured 5x slower than the supernodal one on them.
            supernodal_flop_ratio_threshold:
                faer::sparse::linalg::SupernodalThreshold::FORCE_SUPERNODAL,
            ..CholeskySymbolicParams::default()
        },
    )
    .map_err(|_| Error::Solver {
        reason: "out of memory in the symbolic factorisation",
    })
}

#[cfg(test)]
mod tests;

/// A sparse Cholesky factorisation `P A P^T = L L^T`: faer's approximate minimum degree
/// ordering (or one given), faer's supernodal symbolic analysis and triangular solves, and
/// our numeric phase (`cholesky.rs`), which factors independent subtrees on the rayon
/// pool's threads and gives the same bits for any number of them. The symbolic phase is
/// kept, so a matrix with the same entries and new values is refactored without redoing it
/// (the regulariser's slider, paper section 3.4).
#[derive(Debug)]
pub struct SpdSolver {
    symbolic: faer::sparse::linalg::cholesky::SymbolicCholesky<usize>,
    /// Our numeric phase (see [`crate::cholesky`]); `None` for the simplicial case (and
    /// with the feature `faer-numeric`).
    numeric: Option<Supernodal>,
    /// faer's scratch for its numeric phase, made at its first use and kept.
    scratch: Option<Scratch>,
    l_values: Vec<f64>,
    /// CSC (lower triangle) of A, for faer's numeric phase; empty with ours, which keeps
    /// what it needs of the pattern.
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    /// Number of stored values (the lower triangle's, duplicates summed).
    stored: usize,
    /// For each builder entry, its slot in the CSC values (for `refactor`); empty after
    /// [`SpdSolver::release_slots`].
    slot: Vec<u32>,
    n: usize,
}

/// faer's scratch buffer, which is not `Debug`.
struct Scratch(faer::dyn_stack::MemBuffer);

impl std::fmt::Debug for Scratch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Scratch")
    }
}

impl SpdSolver {
    /// Symbolic and numeric factorisation with faer's AMD ordering.
    pub fn new(matrix: &SymmetricBuilder) -> Result<SpdSolver, Error> {
        SpdSolver::with_order(matrix, None)
    }

    /// Symbolic and numeric factorisation; `order[new] = old` replaces AMD when given (it is
    /// followed by a postorder of its elimination tree, which changes neither fill nor work).
    pub fn with_order(
        matrix: &SymmetricBuilder,
        order: Option<&[usize]>,
    ) -> Result<SpdSolver, Error> {
        let mut s = SpdSolver::analyse(matrix, order)?;
        s.refactor(matrix)?;
        Ok(s)
    }

    /// The symbolic phase only (the pattern of `matrix`; its values are not read): the
    /// solver holds no factor until [`SpdSolver::refactor_values`] or
    /// [`SpdSolver::refactor`] succeeds.
    pub(crate) fn analyse(
        matrix: &SymmetricBuilder,
        order: Option<&[usize]>,
    ) -> Result<SpdSolver, Error> {
        use faer::sparse::linalg::cholesky::SymbolicCholeskyRaw;
        let n = matrix.n;
        if u32::try_from(matrix.entries.len()).is_err() {
            return Err(Error::Solver {
                reason: "the system has 2^32 entries or more",
            });
        }
        let (col_ptr, row_idx, slot) = lower_csc(matrix);
        let symbolic = symbolic_cholesky(n, &col_ptr, &row_idx, order)?;
        // faer keeps tiny systems simplicial whatever the threshold; those are refactored by
        // faer itself (and everything with the feature `faer-numeric`, for the comparison in
        // docs/benchmarks.md).
        let numeric = match symbolic.raw() {
            _ if cfg!(feature = "faer-numeric") => None,
            SymbolicCholeskyRaw::Supernodal(raw) => Some(Supernodal::new(
                raw,
                symbolic.perm().map(|p| p.arrays().1),
                &col_ptr,
                &row_idx,
            )?),
            SymbolicCholeskyRaw::Simplicial(_) => None,
        };
        let stored = row_idx.len();
        // Our numeric phase has its own map of the pattern (issue 17: a million stored
        // values at 400 mm).
        let (col_ptr, row_idx) = match numeric {
            Some(_) => (Vec::new(), Vec::new()),
            None => (col_ptr, row_idx),
        };
        let s = SpdSolver {
            // Allocated by the first numeric phase, once the caller has dropped what the
            // symbolic phase needed (issue 17: L is the largest allocation of a layer).
            l_values: Vec::new(),
            numeric,
            scratch: None,
            symbolic,
            col_ptr,
            row_idx,
            stored,
            slot,
            n,
        };
        Ok(s)
    }

    /// New values, same pattern: numeric factorisation only. `matrix` must have received the
    /// same `add` calls, in the same order, as the one this solver was built from (only the
    /// values may differ).
    pub fn refactor(&mut self, matrix: &SymmetricBuilder) -> Result<(), Error> {
        if self.slot.is_empty() && !matrix.entries.is_empty() {
            return Err(Error::Solver {
                reason: "refactor needs the slots, which this solver released",
            });
        }
        if matrix.n != self.n || matrix.entries.len() != self.slot.len() {
            return Err(Error::Solver {
                reason: "refactor needs the same sparsity pattern as the first factorisation",
            });
        }
        let mut vals = vec![0.0; self.stored];
        for (k, &(_, _, v)) in matrix.entries.iter().enumerate() {
            vals[self.slot[k] as usize] += v;
        }
        self.refactor_values(&vals)
    }

    /// Where each `add` call of the builder this solver was made from landed among the
    /// stored (summed) values: entry `k` adds to `values[slots()[k]]`.
    pub fn slots(&self) -> &[u32] {
        &self.slot
    }

    /// Frees [`SpdSolver::slots`] (four bytes per `add` call) for a solver that is only
    /// ever refactored from stored values ([`SpdSolver::refactor_values`]);
    /// [`SpdSolver::refactor`] is refused afterwards.
    pub fn release_slots(&mut self) {
        self.slot = Vec::new();
    }

    /// Number of stored values of the matrix (its lower triangle, duplicates summed).
    pub fn stored_len(&self) -> usize {
        self.stored
    }

    /// Numeric refactorisation from the stored values directly (see [`SpdSolver::slots`]):
    /// the cheapest slider move, with no builder to copy.
    pub fn refactor_values(&mut self, vals: &[f64]) -> Result<(), Error> {
        self.check_values(vals)?;
        if self.l_values.len() != self.symbolic.len_val() {
            self.l_values = vec![0.0; self.symbolic.len_val()];
        }
        if let Some(numeric) = &self.numeric {
            return numeric.factor(vals, &mut self.l_values);
        }
        self.faer_factor(vals)
    }

    /// `vals` fits the stored pattern and is finite.
    fn check_values(&self, vals: &[f64]) -> Result<(), Error> {
        if vals.len() != self.stored {
            return Err(Error::Solver {
                reason: "refactor needs the same sparsity pattern as the first factorisation",
            });
        }
        if vals.iter().any(|v| !v.is_finite()) {
            return Err(Error::Solver {
                reason: "the system has a non-finite coefficient",
            });
        }
        Ok(())
    }

    /// faer's own numeric phase, sequential (`Par::rayon` measured no faster on our
    /// systems, docs/benchmarks.md), in the scratch buffer of the previous call.
    fn faer_factor(&mut self, vals: &[f64]) -> Result<(), Error> {
        use faer::dyn_stack::{MemBuffer, MemStack};
        use faer::sparse::SparseColMatRef;
        use faer::sparse::SymbolicSparseColMatRef;
        let sym = SymbolicSparseColMatRef::new_checked(
            self.n,
            self.n,
            &self.col_ptr,
            None,
            &self.row_idx,
        );
        let a = SparseColMatRef::new(sym, vals);
        let par = faer::Par::Seq;
        let symbolic = &self.symbolic;
        let Scratch(buf) = self.scratch.get_or_insert_with(|| {
            Scratch(MemBuffer::new(
                symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()),
            ))
        });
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

    /// Solves `A x = b`.
    pub fn solve(&self, rhs: &[f64]) -> Vec<f64> {
        self.solve_many(&[rhs]).pop().expect("one right-hand side")
    }

    /// Solves `A x = b` for several right-hand sides at once.
    pub fn solve_many(&self, rhs: &[&[f64]]) -> Vec<Vec<f64>> {
        use faer::dyn_stack::{MemBuffer, MemStack};
        use faer::sparse::linalg::cholesky::LltRef;
        let mut b = faer::Mat::<f64>::zeros(self.n, rhs.len());
        for (c, r) in rhs.iter().enumerate() {
            for i in 0..self.n {
                b[(i, c)] = r[i];
            }
        }
        let par = faer::Par::Seq;
        let mut buf = MemBuffer::new(self.symbolic.solve_in_place_scratch::<f64>(rhs.len(), par));
        LltRef::<'_, usize, f64>::new(&self.symbolic, &self.l_values).solve_in_place_with_conj(
            faer::Conj::No,
            b.as_mut(),
            par,
            MemStack::new(&mut buf),
        );
        (0..rhs.len())
            .map(|c| (0..self.n).map(|i| b[(i, c)]).collect())
            .collect()
    }

    /// Non-zeros in L.
    pub fn factor_nnz(&self) -> usize {
        self.symbolic.len_val()
    }
}
