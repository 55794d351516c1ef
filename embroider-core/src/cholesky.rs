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

use crate::csr::Csr;
use crate::error::Error;
use faer::sparse::linalg::cholesky::supernodal::SymbolicSupernodalCholesky;
use std::ops::Range;
use std::sync::Mutex;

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

/// Below this many multiply-adds a subtree is not split further: a rayon task costs about a
/// microsecond, which is a few thousand multiply-adds.
const MIN_TASK_WORK: f64 = 200_000.0;

/// The schedule is cut off this many levels down (the rest of a subtree runs in one task):
/// an elimination tree shaped like a caterpillar (a long chain with a leaf on every link)
/// would otherwise nest one level per link, and the plan and its execution recurse.
const MAX_PLAN_DEPTH: usize = 24;

/// Updates with at least this many multiply-adds go through faer's dense product (runtime
/// SIMD dispatch) instead of the plain loops.
const DENSE_UPDATE_WORK: usize = 4_096;

/// Columns of one dense update product held in the scratch at a time.
const TMP_COLS: usize = 64;

/// Diagonal blocks with at least this many columns are factored by faer's blocked dense
/// Cholesky and triangular solve; smaller ones by the plain column loop.
const DENSE_BLOCK_COLS: usize = 24;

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

/// Per-task scratch.
struct Workspace {
    /// Global row -> local row of the current supernode (valid for its pattern only).
    g2l: Vec<u32>,
    /// The rows of one update mapped into the current supernode.
    map: Vec<u32>,
    tmp: Vec<f64>,
    /// faer's scratch for dense blocks.
    stack: faer::dyn_stack::MemBuffer,
}

impl std::fmt::Debug for Workspace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Workspace")
            .field("rows", &self.map.len())
            .finish_non_exhaustive()
    }
}

impl Workspace {
    fn new(n: usize, max_rows: usize, max_cols: usize) -> Workspace {
        Workspace {
            g2l: vec![0; n],
            map: vec![0; max_rows],
            tmp: vec![0.0; max_rows * max_rows.min(TMP_COLS)],
            // Sized for the widest block (the scratch grows with the block's width).
            stack: faer::dyn_stack::MemBuffer::new(
                faer::linalg::cholesky::llt::factor::cholesky_in_place_scratch::<f64>(
                    max_cols,
                    faer::Par::Seq,
                    Default::default(),
                ),
            ),
        }
    }
}

fn solver_error(reason: &'static str) -> Error {
    Error::Solver { reason }
}

fn mismatch() -> Error {
    solver_error("the symbolic factorisation does not match the matrix")
}

/// The supernodes of a symbolic factorisation, borrowed while [`Supernodal::new`] derives
/// its structure from them.
struct Layout<'a> {
    /// First column of each supernode, and `n` at the end.
    begin: &'a [usize],
    /// Each supernode's rows below its diagonal block, `rows[row_ptr[s]..row_ptr[s + 1]]`.
    row_ptr: &'a [usize],
    rows: &'a [u32],
    val_ptr: &'a [usize],
    /// The supernode of each column.
    owner: &'a [u32],
}

impl Layout<'_> {
    fn pattern(&self, s: usize) -> &[u32] {
        &self.rows[self.row_ptr[s]..self.row_ptr[s + 1]]
    }

    fn ncols(&self, s: usize) -> usize {
        self.begin[s + 1] - self.begin[s]
    }

    fn n_supernodes(&self) -> usize {
        self.begin.len() - 1
    }

    /// Updates, grouped by the supernode they update; descendants in increasing order.
    fn updates(&self) -> Csr<Update> {
        let mut groups: Vec<(u32, Update)> = Vec::new();
        for d in 0..self.n_supernodes() {
            let p = self.pattern(d);
            let mut i = 0;
            while i < p.len() {
                let s = self.owner[p[i] as usize];
                let mut j = i + 1;
                while j < p.len() && self.owner[p[j] as usize] == s {
                    j += 1;
                }
                groups.push((
                    s,
                    Update {
                        d: d as u32,
                        start: i as u32,
                        mid: (j - i) as u32,
                    },
                ));
                i = j;
            }
        }
        Csr::from_pairs(
            self.n_supernodes(),
            groups.iter().map(|&(s, u)| (s as usize, u)),
        )
    }

    /// Where each value of A (the lower-triangle CSC `(col_ptr, row_idx)`, `inv` the
    /// factorisation's order) lands in L.
    fn a_destinations(
        &self,
        inv: Option<&[usize]>,
        col_ptr: &[usize],
        row_idx: &[usize],
    ) -> Result<Vec<usize>, Error> {
        let mut a_dest = Vec::with_capacity(row_idx.len());
        for j in 0..col_ptr.len() - 1 {
            for &i in &row_idx[col_ptr[j]..col_ptr[j + 1]] {
                let (pi, pj) = match inv {
                    Some(inv) => (inv[i], inv[j]),
                    None => (i, j),
                };
                let (r, c) = (pi.max(pj), pi.min(pj));
                let s = self.owner[c] as usize;
                let nr = self.ncols(s) + self.pattern(s).len();
                let local = if r < self.begin[s + 1] {
                    r - self.begin[s]
                } else {
                    self.ncols(s)
                        + self
                            .pattern(s)
                            .binary_search(&(r as u32))
                            .map_err(|_| mismatch())?
                };
                a_dest.push(self.val_ptr[s] + (c - self.begin[s]) * nr + local);
            }
        }
        Ok(a_dest)
    }

    /// Work per supernode (multiply-adds): its incoming updates and its own block.
    fn work(&self, updates: &Csr<Update>) -> Vec<f64> {
        let mut work = vec![0.0f64; self.n_supernodes()];
        for (s, w) in work.iter_mut().enumerate() {
            let (nc, nr) = (
                self.ncols(s) as f64,
                (self.ncols(s) + self.pattern(s).len()) as f64,
            );
            *w = nr * nc * nc / 2.0;
            for u in updates.row(s) {
                let d = u.d as usize;
                let mq = (self.pattern(d).len() - u.start as usize) as f64;
                *w += mq * u.mid as f64 * self.ncols(d) as f64;
            }
        }
        work
    }

    /// The supernodal elimination tree: each supernode's parent, `usize::MAX` for roots.
    fn parents(&self) -> Vec<usize> {
        let mut parent = vec![usize::MAX; self.n_supernodes()];
        for (s, p) in parent.iter_mut().enumerate() {
            if let Some(&r) = self.pattern(s).first() {
                *p = self.owner[r as usize] as usize;
            }
        }
        parent
    }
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

    fn run(&self, plan: &Plan, vals: &mut [f64], offset: usize) -> Result<(), Error> {
        match plan {
            Plan::Seq(r) => self.run_seq(r.clone(), vals, offset),
            Plan::Fork(a, b, m) => {
                let cut = self.val_ptr[*m] - offset;
                let (va, vb) = vals.split_at_mut(cut);
                let (ra, rb) =
                    rayon::join(|| self.run(a, va, offset), || self.run(b, vb, offset + cut));
                ra.and(rb)
            }
            Plan::Then(inner, r) => {
                let cut = self.val_ptr[r.start] - offset;
                self.run(inner, &mut vals[..cut], offset)?;
                self.run_seq(r.clone(), vals, offset)
            }
        }
    }

    fn run_seq(&self, r: Range<usize>, vals: &mut [f64], offset: usize) -> Result<(), Error> {
        let take = self.pool.lock().map(|mut p| p.pop()).ok().flatten();
        let mut ws = take.unwrap_or_else(|| Workspace::new(self.n, self.max_rows, self.max_cols));
        // Compiled for the best SIMD level the CPU has. Our loops have no reductions whose
        // order depends on the vector width, and Rust never fuses a multiply and an add, so
        // they give the same bits at every level; faer's dense kernels (wide blocks and
        // large updates) may round differently on CPUs of another SIMD level. On one machine
        // the factor never depends on the number of threads.
        let result = pulp::Arch::new().dispatch(SeqTask {
            me: self,
            range: r,
            vals,
            offset,
            ws: &mut ws,
        });
        if let Ok(mut p) = self.pool.lock() {
            p.push(ws);
        }
        result
    }

    /// Gathers the updates of supernode `s` and factors its block. `vals` holds the values
    /// from index `offset` on, which include `s` and all its descendants.
    #[inline(always)]
    fn factor_supernode(
        &self,
        s: usize,
        vals: &mut [f64],
        offset: usize,
        ws: &mut Workspace,
    ) -> Result<(), Error> {
        let b0 = self.begin[s];
        let nc = self.begin[s + 1] - b0;
        let pat = &self.rows[self.row_ptr[s]..self.row_ptr[s + 1]];
        let nr = nc + pat.len();
        let (head, tail) = vals.split_at_mut(self.val_ptr[s] - offset);
        let ls = &mut tail[..nr * nc];
        for (i, &r) in pat.iter().enumerate() {
            ws.g2l[r as usize] = (nc + i) as u32;
        }
        for u in self.updates.row(s) {
            let src = self.update_source(u, b0, head, offset, ws);
            if src.mq * src.mid * src.kd >= DENSE_UPDATE_WORK {
                src.apply_dense(ls, nr, ws);
            } else {
                src.apply_small(ls, nr, ws);
            }
        }
        if nc >= DENSE_BLOCK_COLS {
            return factor_block_dense(ls, nr, nc, &mut ws.stack);
        }
        factor_block_columns(ls, nr, nc)
    }

    /// The rows of descendant `u.d`'s block that update the supernode starting at column
    /// `b0`, their local rows in it left in `ws.map` (`ws.g2l` holds its pattern's). `head`
    /// holds the values from index `offset` up to that supernode's.
    #[inline(always)]
    fn update_source<'a>(
        &self,
        u: &Update,
        b0: usize,
        head: &'a [f64],
        offset: usize,
        ws: &mut Workspace,
    ) -> UpdateSource<'a> {
        let d = u.d as usize;
        let kd = self.begin[d + 1] - self.begin[d];
        let pd = &self.rows[self.row_ptr[d]..self.row_ptr[d + 1]];
        let nrd = kd + pd.len();
        let at = self.val_ptr[d] - offset;
        let ld = &head[at..at + nrd * kd];
        let (start, mid) = (u.start as usize, u.mid as usize);
        let q = &pd[start..];
        let mq = q.len();
        for (i, &r) in q.iter().enumerate() {
            ws.map[i] = if i < mid {
                r - b0 as u32
            } else {
                ws.g2l[r as usize]
            };
        }
        UpdateSource {
            ld,
            nrd,
            kd,
            r0: kd + start,
            mq,
            mid,
        }
    }
}

/// What one update reads of a descendant: `ld`, its `nrd x kd` block (column-major), of
/// which rows `r0..r0 + mq` update the supernode, the first `mid` of them in its columns.
struct UpdateSource<'a> {
    ld: &'a [f64],
    nrd: usize,
    kd: usize,
    r0: usize,
    mq: usize,
    mid: usize,
}

impl UpdateSource<'_> {
    /// A large update: `T = Ld[q, :] * Ld[q_mid, :]^T` with faer's kernel, then scattered
    /// into the `nr`-row block `ls` at the rows of `ws.map`; columns in blocks of `TMP_COLS`
    /// to bound the scratch.
    #[inline(always)]
    fn apply_dense(&self, ls: &mut [f64], nr: usize, ws: &mut Workspace) {
        use faer::{Accum, MatMut, MatRef, Par};
        let (mq, mid) = (self.mq, self.mid);
        let ldq =
            MatRef::from_column_major_slice_with_stride(&self.ld[self.r0..], mq, self.kd, self.nrd);
        for j0 in (0..mid).step_by(TMP_COLS) {
            let w = TMP_COLS.min(mid - j0);
            let rows = ldq.subrows(j0, mq - j0);
            let cols = ldq.subrows(j0, w);
            let mut t =
                MatMut::from_column_major_slice_mut(&mut ws.tmp[..(mq - j0) * w], mq - j0, w);
            faer::linalg::matmul::matmul(
                t.as_mut(),
                Accum::Replace,
                rows,
                cols.transpose(),
                1.0,
                Par::Seq,
            );
            for jj in 0..w {
                let cj = ws.map[j0 + jj] as usize;
                let dst = &mut ls[cj * nr..(cj + 1) * nr];
                for i in jj..mq - j0 {
                    dst[ws.map[j0 + i] as usize] -= t[(i, jj)];
                }
            }
        }
    }

    /// A small update, by plain loops: column `j` of `T = Ld[q, :] * Ld[q_mid, :]^T` at a
    /// time, subtracted from the `nr`-row block `ls` at the rows of `ws.map`.
    #[inline(always)]
    fn apply_small(&self, ls: &mut [f64], nr: usize, ws: &mut Workspace) {
        let (ld, nrd, r0, mq) = (self.ld, self.nrd, self.r0, self.mq);
        let tmp = &mut ws.tmp[..mq];
        for j in 0..self.mid {
            let tj = &mut tmp[j..];
            tj.fill(0.0);
            for t in 0..self.kd {
                let col = &ld[t * nrd + r0 + j..t * nrd + r0 + mq];
                let c = col[0];
                for (x, &y) in tj.iter_mut().zip(col) {
                    *x += y * c;
                }
            }
            let cj = ws.map[j] as usize;
            let dst = &mut ls[cj * nr..(cj + 1) * nr];
            for (&x, &m) in tj.iter().zip(&ws.map[j..mq]) {
                dst[m as usize] -= x;
            }
        }
    }
}

/// The dense block of a narrow supernode: column Cholesky of the `nr x nc` trapezoid `ls`
/// (column-major).
#[inline(always)]
fn factor_block_columns(ls: &mut [f64], nr: usize, nc: usize) -> Result<(), Error> {
    for j in 0..nc {
        let (left, right) = ls.split_at_mut((j + 1) * nr);
        let colj = &mut left[j * nr..];
        let piv = colj[j];
        if !(piv > 0.0) || !piv.is_finite() {
            return Err(solver_error("the system is not positive definite"));
        }
        let dj = piv.sqrt();
        colj[j] = dj;
        let inv = 1.0 / dj;
        for x in &mut colj[j + 1..] {
            *x *= inv;
        }
        for c in j + 1..nc {
            let f = colj[c];
            let dst = &mut right[(c - j - 1) * nr + c..(c - j) * nr];
            for (x, &y) in dst.iter_mut().zip(&colj[c..]) {
                *x -= f * y;
            }
        }
    }
    Ok(())
}

/// The `nr x nc` trapezoid `ls` (column-major) of a wide supernode: faer's dense Cholesky of
/// the top `nc x nc` block, then `L_bottom = A_bottom L_top^-T`.
fn factor_block_dense(
    ls: &mut [f64],
    nr: usize,
    nc: usize,
    stack: &mut faer::dyn_stack::MemBuffer,
) -> Result<(), Error> {
    // `stack` was sized for the widest block of the factorisation.
    use faer::dyn_stack::MemStack;
    use faer::linalg::cholesky::llt::factor::cholesky_in_place;
    use faer::{MatMut, Par};
    let m = MatMut::from_column_major_slice_mut(ls, nr, nc);
    let (mut top, bottom) = m.split_at_row_mut(nc);
    cholesky_in_place(
        top.as_mut(),
        Default::default(),
        Par::Seq,
        MemStack::new(stack),
        Default::default(),
    )
    .map_err(|_| solver_error("the system is not positive definite"))?;
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(
        top.as_ref(),
        bottom.transpose_mut(),
        Par::Seq,
    );
    Ok(())
}

/// Supernodes `range` one after another, as a pulp operation: `with_simd` is instantiated
/// inside a function compiled for the SIMD level found, and everything it calls is inlined
/// into it.
struct SeqTask<'a> {
    me: &'a Supernodal,
    range: Range<usize>,
    vals: &'a mut [f64],
    offset: usize,
    ws: &'a mut Workspace,
}

impl pulp::WithSimd for SeqTask<'_> {
    type Output = Result<(), Error>;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Self::Output {
        for s in self.range {
            self.me
                .factor_supernode(s, self.vals, self.offset, self.ws)?;
        }
        Ok(())
    }
}

/// Builds the [`Plan`] from the supernodal elimination tree.
struct Planner<'a> {
    work: &'a [f64],
    children: Vec<Vec<usize>>,
    /// First supernode of each subtree, and its total work.
    first: Vec<usize>,
    subtree: Vec<f64>,
    roots: Vec<usize>,
    postorder: bool,
}

impl<'a> Planner<'a> {
    fn new(parent: &[usize], work: &'a [f64]) -> Planner<'a> {
        let ns = parent.len();
        let mut children = vec![Vec::new(); ns];
        let mut roots = Vec::new();
        let mut first: Vec<usize> = (0..ns).collect();
        let mut subtree = work.to_vec();
        let mut size = vec![1usize; ns];
        let mut postorder = true;
        for s in 0..ns {
            let p = parent[s];
            if p == usize::MAX {
                roots.push(s);
                continue;
            }
            if p <= s {
                postorder = false;
                break;
            }
            children[p].push(s);
            subtree[p] += subtree[s];
            first[p] = first[p].min(first[s]);
            size[p] += size[s];
        }
        // A postorder numbers every subtree contiguously, ending at its root.
        postorder = postorder && (0..ns).all(|s| s + 1 - first[s] == size[s]);
        Planner {
            work,
            children,
            first,
            subtree,
            roots,
            postorder,
        }
    }

    fn plan(&self) -> Plan {
        let ns = self.work.len();
        if !self.postorder || ns == 0 {
            return Plan::Seq(0..ns);
        }
        self.forest(&self.roots, 0)
    }

    /// The plan of consecutive sibling subtrees `roots`, `depth` levels down.
    fn forest(&self, roots: &[usize], depth: usize) -> Plan {
        let lo = self.first[roots[0]];
        let hi = roots[roots.len() - 1] + 1;
        let total: f64 = roots.iter().map(|&r| self.subtree[r]).sum();
        if total < MIN_TASK_WORK || depth >= MAX_PLAN_DEPTH {
            return Plan::Seq(lo..hi);
        }
        if let [top] = roots {
            let mut q = *top;
            while let [only] = self.children[q][..] {
                q = only;
            }
            if self.children[q].is_empty() {
                return Plan::Seq(lo..hi);
            }
            return Plan::Then(Box::new(self.forest(&self.children[q], depth + 1)), q..hi);
        }
        // Split the siblings where the two sides' work is most even.
        let mut best = (f64::INFINITY, 1);
        let mut acc = 0.0;
        for i in 1..roots.len() {
            acc += self.subtree[roots[i - 1]];
            let m = acc.max(total - acc);
            if m < best.0 {
                best = (m, i);
            }
        }
        let (a, b) = roots.split_at(best.1);
        Plan::Fork(
            Box::new(self.forest(a, depth + 1)),
            Box::new(self.forest(b, depth + 1)),
            self.first[b[0]],
        )
    }
}

/// `order` (`order[new] = old`) followed by a postorder of the elimination tree of the
/// reordered matrix (lower-triangle CSC `col_ptr`, `row_idx` in the original numbering).
/// Elimination is the same, fill and work too, but every subtree becomes a contiguous range
/// of columns, which the parallel schedule needs. Liu's algorithm with path compression.
pub(crate) fn postordered(order: &[usize], col_ptr: &[usize], row_idx: &[usize]) -> Vec<usize> {
    const NONE: usize = usize::MAX;
    let n = order.len();
    let mut inv = vec![0usize; n];
    for (new, &old) in order.iter().enumerate() {
        inv[old] = new;
    }
    let parent = elimination_tree(&inv, col_ptr, row_idx);
    // Children lists in increasing order, then an iterative depth-first postorder.
    let children: Csr<usize> = Csr::from_pairs(
        n,
        parent
            .iter()
            .enumerate()
            .filter(|&(_, &p)| p != NONE)
            .map(|(k, &p)| (p, k)),
    );
    let mut out = Vec::with_capacity(n);
    // (node, its next child to visit)
    let mut stack: Vec<(usize, usize)> = Vec::new();
    for root in (0..n).filter(|&k| parent[k] == NONE) {
        stack.push((root, 0));
        while let Some(top) = stack.last_mut() {
            let (node, next) = *top;
            if let Some(&c) = children.row(node).get(next) {
                top.1 += 1;
                stack.push((c, 0));
            } else {
                out.push(order[node]);
                stack.pop();
            }
        }
    }
    out
}

/// The elimination tree of the matrix (lower-triangle CSC `col_ptr`, `row_idx` in the
/// original numbering) reordered by `inv` (original -> new): each new column's parent,
/// `usize::MAX` for roots. Liu's algorithm with path compression.
fn elimination_tree(inv: &[usize], col_ptr: &[usize], row_idx: &[usize]) -> Vec<usize> {
    const NONE: usize = usize::MAX;
    let n = inv.len();
    // For each new column k, its neighbours of smaller new index.
    let edges = (0..n).flat_map(move |j| {
        row_idx[col_ptr[j]..col_ptr[j + 1]]
            .iter()
            .filter(move |&&i| i != j)
            .map(move |&i| {
                let (a, b) = (inv[i], inv[j]);
                (a.max(b), a.min(b))
            })
    });
    let lower: Csr<usize> = Csr::from_pairs(n, edges);
    let mut parent = vec![NONE; n];
    let mut ancestor = vec![NONE; n];
    for k in 0..n {
        for &i in lower.row(k) {
            let mut r = i;
            while ancestor[r] != NONE && ancestor[r] != k {
                let next = ancestor[r];
                ancestor[r] = k;
                r = next;
            }
            if ancestor[r] == NONE {
                ancestor[r] = k;
                parent[r] = k;
            }
        }
    }
    parent
}

#[cfg(test)]
mod tests {
    use super::*;

    fn depth(p: &Plan) -> usize {
        match p {
            Plan::Seq(_) => 1,
            Plan::Fork(a, b, _) => 1 + depth(a).max(depth(b)),
            Plan::Then(a, _) => 1 + depth(a),
        }
    }

    /// Postorder of a caterpillar: leaf 0, link 0, leaf 1, link 1, ...; link i's children
    /// are link i - 1 and leaf i.
    fn caterpillar(links: usize, work: f64) -> (Vec<usize>, Vec<f64>) {
        let mut parent = vec![usize::MAX; 2 * links];
        for i in 0..links {
            parent[2 * i] = 2 * i + 1;
            if i + 1 < links {
                parent[2 * i + 1] = 2 * i + 3;
            }
        }
        (parent, vec![work; 2 * links])
    }

    #[test]
    fn caterpillar_plans_stay_shallow() {
        let (parent, work) = caterpillar(200_000, 1e5);
        let plan = std::thread::Builder::new()
            .stack_size(128 * 1024)
            .spawn(move || {
                let plan = Planner::new(&parent, &work).plan();
                depth(&plan)
            })
            .unwrap()
            .join()
            .expect("planning overflowed a 128 KiB stack");
        assert!(plan <= MAX_PLAN_DEPTH + 1, "depth {plan}");
    }

    /// A balanced tree is split down to the task size.
    #[test]
    fn balanced_trees_are_split() {
        // A complete binary tree of 2^12 - 1 nodes in postorder.
        fn build(parent: &mut Vec<usize>, levels: u32) -> usize {
            if levels == 0 {
                parent.push(usize::MAX);
                return parent.len() - 1;
            }
            let a = build(parent, levels - 1);
            let b = build(parent, levels - 1);
            parent.push(usize::MAX);
            let me = parent.len() - 1;
            parent[a] = me;
            parent[b] = me;
            me
        }
        let mut parent = Vec::new();
        build(&mut parent, 11);
        let work = vec![1e4; parent.len()];
        let plan = Planner::new(&parent, &work).plan();
        assert!(matches!(plan, Plan::Then(..)));
        assert!(depth(&plan) >= 6, "depth {}", depth(&plan));
    }
}
