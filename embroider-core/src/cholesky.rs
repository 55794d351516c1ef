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
    upd_ptr: Vec<usize>,
    upd: Vec<Update>,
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
        let mismatch = || solver_error("the symbolic factorisation does not match the matrix");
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
        let pattern = |s: usize| &rows[row_ptr[s]..row_ptr[s + 1]];
        let ncols = |s: usize| begin[s + 1] - begin[s];

        // Updates, grouped by the supernode they update; descendants in increasing order.
        let mut groups: Vec<(u32, Update)> = Vec::new();
        for d in 0..ns {
            let p = pattern(d);
            let mut i = 0;
            while i < p.len() {
                let s = owner[p[i] as usize];
                let mut j = i + 1;
                while j < p.len() && owner[p[j] as usize] == s {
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
        let mut upd_ptr = vec![0usize; ns + 1];
        for &(s, _) in &groups {
            upd_ptr[s as usize + 1] += 1;
        }
        for s in 0..ns {
            upd_ptr[s + 1] += upd_ptr[s];
        }
        let mut fill = upd_ptr.clone();
        let mut upd = vec![
            Update {
                d: 0,
                start: 0,
                mid: 0
            };
            groups.len()
        ];
        for &(s, u) in &groups {
            upd[fill[s as usize]] = u;
            fill[s as usize] += 1;
        }

        // Where each value of A lands in L.
        let mut a_dest = Vec::with_capacity(row_idx.len());
        for j in 0..col_ptr.len() - 1 {
            for &i in &row_idx[col_ptr[j]..col_ptr[j + 1]] {
                let (pi, pj) = match inv {
                    Some(inv) => (inv[i], inv[j]),
                    None => (i, j),
                };
                let (r, c) = (pi.max(pj), pi.min(pj));
                let s = owner[c] as usize;
                let nr = ncols(s) + pattern(s).len();
                let local = if r < begin[s + 1] {
                    r - begin[s]
                } else {
                    ncols(s)
                        + pattern(s)
                            .binary_search(&(r as u32))
                            .map_err(|_| mismatch())?
                };
                a_dest.push(val_ptr[s] + (c - begin[s]) * nr + local);
            }
        }

        // Work per supernode (multiply-adds): its incoming updates and its own block.
        let mut work = vec![0.0f64; ns];
        for (s, w) in work.iter_mut().enumerate() {
            let (nc, nr) = (ncols(s) as f64, (ncols(s) + pattern(s).len()) as f64);
            *w = nr * nc * nc / 2.0;
            for u in &upd[upd_ptr[s]..upd_ptr[s + 1]] {
                let d = u.d as usize;
                let mq = (pattern(d).len() - u.start as usize) as f64;
                *w += mq * u.mid as f64 * ncols(d) as f64;
            }
        }
        let mut parent = vec![usize::MAX; ns];
        for (s, p) in parent.iter_mut().enumerate() {
            if let Some(&r) = pattern(s).first() {
                *p = owner[r as usize] as usize;
            }
        }
        let plan = Planner::new(&parent, &work).plan();
        let max_rows = (0..ns)
            .map(|s| ncols(s) + pattern(s).len())
            .max()
            .unwrap_or(0);
        let max_cols = (0..ns).map(ncols).max().unwrap_or(0);
        Ok(Supernodal {
            n,
            begin,
            row_ptr,
            rows,
            val_ptr,
            upd_ptr,
            upd,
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
        for u in &self.upd[self.upd_ptr[s]..self.upd_ptr[s + 1]] {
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
            let r0 = kd + start;
            if mq * mid * kd >= DENSE_UPDATE_WORK {
                // T = Ld[q, :] * Ld[q_mid, :]^T with faer's kernel, then scattered; columns
                // in blocks of `TMP_COLS` to bound the scratch.
                use faer::{Accum, MatMut, MatRef, Par};
                let ldq = MatRef::from_column_major_slice_with_stride(&ld[r0..], mq, kd, nrd);
                for j0 in (0..mid).step_by(TMP_COLS) {
                    let w = TMP_COLS.min(mid - j0);
                    let rows = ldq.subrows(j0, mq - j0);
                    let cols = ldq.subrows(j0, w);
                    let mut t = MatMut::from_column_major_slice_mut(
                        &mut ws.tmp[..(mq - j0) * w],
                        mq - j0,
                        w,
                    );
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
            } else {
                let tmp = &mut ws.tmp[..mq];
                for j in 0..mid {
                    let tj = &mut tmp[j..];
                    tj.fill(0.0);
                    for t in 0..kd {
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
        if nc >= DENSE_BLOCK_COLS {
            return factor_block_dense(ls, nr, nc, &mut ws.stack);
        }
        // The dense block: column Cholesky of the nr x nc trapezoid.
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
    // For each new column k, its neighbours of smaller new index (CSR).
    let mut start = vec![0usize; n + 1];
    let inv = &inv;
    let edges = || {
        (0..n).flat_map(move |j| {
            row_idx[col_ptr[j]..col_ptr[j + 1]]
                .iter()
                .filter(move |&&i| i != j)
                .map(move |&i| {
                    let (a, b) = (inv[i], inv[j]);
                    (a.max(b), a.min(b))
                })
        })
    };
    for (k, _) in edges() {
        start[k + 1] += 1;
    }
    for k in 0..n {
        start[k + 1] += start[k];
    }
    let mut lower = vec![0usize; start[n]];
    let mut fill = start.clone();
    for (k, i) in edges() {
        lower[fill[k]] = i;
        fill[k] += 1;
    }
    let mut parent = vec![NONE; n];
    let mut ancestor = vec![NONE; n];
    for k in 0..n {
        for &i in &lower[start[k]..start[k + 1]] {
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
    // Children lists in increasing order, then an iterative depth-first postorder.
    let mut child_ptr = vec![0usize; n + 1];
    for &p in &parent {
        if p != NONE {
            child_ptr[p + 1] += 1;
        }
    }
    for k in 0..n {
        child_ptr[k + 1] += child_ptr[k];
    }
    let mut children = vec![0usize; child_ptr[n]];
    let mut fill = child_ptr.clone();
    for (k, &p) in parent.iter().enumerate() {
        if p != NONE {
            children[fill[p]] = k;
            fill[p] += 1;
        }
    }
    let mut out = Vec::with_capacity(n);
    let mut stack: Vec<(usize, usize)> = Vec::new();
    for root in (0..n).filter(|&k| parent[k] == NONE) {
        stack.push((root, child_ptr[root]));
        while let Some(top) = stack.last_mut() {
            let (node, next) = *top;
            if next < child_ptr[node + 1] {
                top.1 += 1;
                let c = children[next];
                stack.push((c, child_ptr[c]));
            } else {
                out.push(order[node]);
                stack.pop();
            }
        }
    }
    out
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
