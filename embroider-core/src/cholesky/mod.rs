//! The numeric phase of a supernodal Cholesky factorisation `P A P^T = L L^T`, over faer's
//! symbolic analysis, with independent subtrees of the elimination tree factored in
//! parallel.
//!
//! Why not faer's own numeric phase: it walks the supernodes one after another, and on the
//! regulariser's systems (thousands of supernodes of one to a few columns) its time goes to
//! per-update overhead rather than arithmetic; it also re-permutes `A` on every call, and
//! its `Par::rayon` parallelises only inside the dense kernels of wide supernodes. Measured
//! against it with its scratch kept and the same symbolic analysis, sequential and on the
//! rayon pool, in docs/benchmarks.md ("Sparse solvers").
//!
//! The scheme is the classic left-looking one: a supernode gathers the updates of the
//! descendants whose patterns reach its columns, then factors its dense block. A supernode
//! reads only its descendants, so two sibling subtrees are independent and run on two
//! threads. Every supernode performs the same operations in the same order however the
//! subtrees are scheduled, so the factor is bit-identical for any number of threads.
//! The values are laid out exactly as faer lays them out, so faer's solve reads them.

mod numeric;
mod symbolic;

use crate::csr::Csr;
use crate::error::Error;
use faer::sparse::linalg::cholesky::supernodal::SymbolicSupernodalCholesky;
use numeric::Workspace;
use std::ops::Range;
use std::sync::Mutex;
use symbolic::{Layout, Planner};

pub(crate) use symbolic::postordered;

/// The update of supernode `s` by descendant `d`: the rows `start..` of `d`'s pattern, of
/// which the first `mid` fall in `s`'s columns.
#[derive(Debug, Clone, Copy)]
struct Update {
    d: u32,
    start: u32,
    mid: u32,
}

/// The schedule: supernodes in a postorder, so every subtree is a contiguous range.
#[derive(Debug)]
enum Plan {
    /// These supernodes, one after another.
    Seq(Range<usize>),
    /// Two adjacent ranges of independent subtrees; the second starts at supernode `.2`.
    Fork(Box<Plan>, Box<Plan>, usize),
    /// A forest, then the chain of supernodes above it.
    Then(Box<Plan>, Range<usize>),
}

/// The numeric structure derived once from a symbolic factorisation.
#[derive(Debug)]
pub(crate) struct Supernodal {
    n: usize,
    /// First column of each supernode, and `n` at the end.
    begin: Vec<usize>,
    /// Each supernode's rows below its diagonal block, `rows[row_ptr[s]..row_ptr[s + 1]]`.
    row_ptr: Vec<usize>,
    rows: Vec<u32>,
    /// Each supernode's values (column-major, `ncols + pattern` rows), as faer stores them.
    val_ptr: Vec<usize>,
    /// The updates each supernode gathers, its descendants in increasing order.
    updates: Csr<Update>,
    /// For each stored value of `A` (the caller's lower-triangle CSC order), its place in `L`.
    a_dest: Vec<usize>,
    plan: Plan,
    max_rows: usize,
    max_cols: usize,
    /// Scratch kept between tasks and calls: a fresh workspace per task cost page faults.
    pool: Mutex<Vec<Workspace>>,
}

fn solver_error(reason: &'static str) -> Error {
    Error::Solver { reason }
}

fn mismatch() -> Error {
    solver_error("the symbolic factorisation does not match the matrix")
}

impl Supernodal {
    /// The structure for faer's supernodal symbolic factorisation `sym` of the matrix whose
    /// lower triangle is the CSC `(col_ptr, row_idx)` in the original numbering; `inv` maps
    /// an original index to its position in the factorisation's order.
    pub(crate) fn new(
        sym: &SymbolicSupernodalCholesky<usize>,
        inv: Option<&[usize]>,
        col_ptr: &[usize],
        row_idx: &[usize],
    ) -> Result<Supernodal, Error> {
        let n = sym.nrows();
        let ns = sym.n_supernodes();
        let mut begin = sym.supernode_begin().to_vec();
        begin.push(n);
        if begin.len() != ns + 1 || sym.supernode_end() != &begin[1..] {
            return Err(mismatch());
        }
        let row_ptr = sym.col_ptr_for_row_idx().to_vec();
        let rows: Vec<u32> = sym.row_idx().iter().map(|&r| r as u32).collect();
        let val_ptr = sym.col_ptr_for_val().to_vec();
        let mut owner = vec![0u32; n];
        for s in 0..ns {
            owner[begin[s]..begin[s + 1]].fill(s as u32);
        }
        let layout = Layout {
            begin: &begin,
            row_ptr: &row_ptr,
            rows: &rows,
            val_ptr: &val_ptr,
            owner: &owner,
        };
        let updates = layout.updates();
        let a_dest = layout.a_destinations(inv, col_ptr, row_idx)?;
        let work = layout.work(&updates);
        let plan = Planner::new(&layout.parents(), &work).plan();
        let max_rows = (0..ns)
            .map(|s| layout.ncols(s) + layout.pattern(s).len())
            .max()
            .unwrap_or(0);
        let max_cols = (0..ns).map(|s| layout.ncols(s)).max().unwrap_or(0);
        Ok(Supernodal {
            n,
            begin,
            row_ptr,
            rows,
            val_ptr,
            updates,
            a_dest,
            plan,
            max_rows,
            max_cols,
            pool: Mutex::new(Vec::new()),
        })
    }

    /// Number of stored values of `L`.
    pub(crate) fn len_val(&self) -> usize {
        *self.val_ptr.last().unwrap_or(&0)
    }

    /// Factors `A` (its stored lower-triangle values, in the order given to [`Supernodal::new`])
    /// into `l`, using the current rayon pool.
    pub(crate) fn factor(&self, a: &[f64], l: &mut [f64]) -> Result<(), Error> {
        if a.len() != self.a_dest.len() || l.len() != self.len_val() {
            return Err(solver_error(
                "refactor needs the same sparsity pattern as the first factorisation",
            ));
        }
        l.fill(0.0);
        for (&k, &v) in self.a_dest.iter().zip(a) {
            l[k] += v;
        }
        self.run(&self.plan, l, 0)
    }
}
