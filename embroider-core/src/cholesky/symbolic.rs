//! The structure of the factorisation: the supernodes of faer's symbolic analysis (the
//! updates each gathers, where the values of `A` land in `L`, the work), the parallel
//! schedule built from the supernodal elimination tree, and the postorder of the column
//! elimination tree that makes every subtree contiguous.

use super::{Plan, Update, mismatch};
use crate::csr::Csr;
use crate::error::Error;

/// Below this many multiply-adds a subtree is not split further: a rayon task costs about a
/// microsecond, which is a few thousand multiply-adds.
const MIN_TASK_WORK: f64 = 200_000.0;

/// The schedule is cut off this many levels down (the rest of a subtree runs in one task):
/// an elimination tree shaped like a caterpillar (a long chain with a leaf on every link)
/// would otherwise nest one level per link, and the plan and its execution recurse.
const MAX_PLAN_DEPTH: usize = 24;

/// The supernodes of a symbolic factorisation, borrowed while
/// [`Supernodal::new`](super::Supernodal::new) derives its structure from them.
pub(super) struct Layout<'a> {
    /// First column of each supernode, and `n` at the end.
    pub(super) begin: &'a [usize],
    /// Each supernode's rows below its diagonal block, `rows[row_ptr[s]..row_ptr[s + 1]]`.
    pub(super) row_ptr: &'a [usize],
    pub(super) rows: &'a [u32],
    pub(super) val_ptr: &'a [usize],
    /// The supernode of each column.
    pub(super) owner: &'a [u32],
}

impl Layout<'_> {
    pub(super) fn pattern(&self, s: usize) -> &[u32] {
        &self.rows[self.row_ptr[s]..self.row_ptr[s + 1]]
    }

    pub(super) fn ncols(&self, s: usize) -> usize {
        self.begin[s + 1] - self.begin[s]
    }

    fn n_supernodes(&self) -> usize {
        self.begin.len() - 1
    }

    /// Updates, grouped by the supernode they update; descendants in increasing order.
    pub(super) fn updates(&self) -> Csr<Update> {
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
    pub(super) fn a_destinations(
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
    pub(super) fn work(&self, updates: &Csr<Update>) -> Vec<f64> {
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
    pub(super) fn parents(&self) -> Vec<usize> {
        let mut parent = vec![usize::MAX; self.n_supernodes()];
        for (s, p) in parent.iter_mut().enumerate() {
            if let Some(&r) = self.pattern(s).first() {
                *p = self.owner[r as usize] as usize;
            }
        }
        parent
    }
}

/// Builds the [`Plan`] from the supernodal elimination tree.
pub(super) struct Planner<'a> {
    work: &'a [f64],
    children: Vec<Vec<usize>>,
    /// First supernode of each subtree, and its total work.
    first: Vec<usize>,
    subtree: Vec<f64>,
    roots: Vec<usize>,
    postorder: bool,
}

impl<'a> Planner<'a> {
    pub(super) fn new(parent: &[usize], work: &'a [f64]) -> Planner<'a> {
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

    pub(super) fn plan(&self) -> Plan {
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
