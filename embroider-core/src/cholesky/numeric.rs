//! The numeric kernels of the factorisation: the execution of the schedule, the per-task
//! scratch, the gathering of the descendants' updates into a supernode and the
//! factorisation of its dense block.

use super::{Plan, Supernodal, Update, solver_error};
use crate::error::Error;
use std::ops::Range;

/// Updates with at least this many multiply-adds go through faer's dense product (runtime
/// SIMD dispatch) instead of the plain loops.
const DENSE_UPDATE_WORK: usize = 4_096;

/// Columns of one dense update product held in the scratch at a time.
const TMP_COLS: usize = 64;

/// Diagonal blocks with at least this many columns are factored by faer's blocked dense
/// Cholesky and triangular solve; smaller ones by the plain column loop.
const DENSE_BLOCK_COLS: usize = 24;

/// Per-task scratch.
pub(super) struct Workspace {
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

impl Supernodal {
    pub(super) fn run(&self, plan: &Plan, vals: &mut [f64], offset: usize) -> Result<(), Error> {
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
