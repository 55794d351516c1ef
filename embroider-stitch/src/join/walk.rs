//! Walking the spanning tree into one path: depth first, every edge out and back (paper
//! section 3.5), or the longest route sewn once (`JoinParams::single_route`).

use super::bridges::nearest;
use super::{JoinEdge, JoinEdgeKind, JoinedPath};
use embroider_core::Point;
use embroider_core::internals::{Csr, CsrCounter};

/// Depth-first walk of the spanning forest from `root`. Every tree edge is traversed out
/// and back (paper section 3.5) except those on the route from the root to the walk's end,
/// which are sewn once: the end is the vertex whose route from the root holds the most
/// connector length (a connector sewn once shows half as much), and at each vertex
/// of that route the excursions come first and the step along the route last. Elsewhere the
/// next vertex of the same line comes first, so the outward pass sews each line in one run
/// and the excursions to neighbouring lines happen on the way back. Components the forest
/// does not connect are reached by a jump, starting at their vertex nearest to the current
/// position.
pub(super) fn traverse(
    pos: &[Point],
    tree: &[JoinEdge],
    root: u32,
    single_route: bool,
    free_start: bool,
) -> JoinedPath {
    let n = pos.len();
    let adj = tree_adjacency(n, tree);
    let mut walk = Walk {
        pos,
        adj: &adj,
        out: JoinedPath {
            points: Vec::with_capacity(2 * n),
            vertices: Vec::with_capacity(2 * n),
            ..JoinedPath::default()
        },
        visited: vec![false; n],
        route_next: vec![u32::MAX; n],
        stack: Vec::new(),
    };
    let mut parent = vec![u32::MAX; n];
    let mut weight = vec![0.0f64; n];
    let mut order: Vec<u32> = Vec::new();
    let mut next_root = Some(root);
    while let Some(r) = next_root {
        if !walk.out.points.is_empty() {
            walk.out.jumps_before.push(walk.out.points.len());
        }
        let r = if single_route {
            mark_route(
                pos,
                &adj,
                r,
                free_start,
                &mut parent,
                &mut weight,
                &mut order,
                &mut walk.route_next,
            )
        } else {
            r
        };
        walk.sew_tree(r);
        let here = *walk.out.points.last().unwrap_or(&pos[r as usize]);
        next_root = nearest(pos, here, |i| !walk.visited[i]);
    }
    let mut out = walk.out;
    out.jumps = out.jumps_before.len();
    out
}

/// The spanning forest's adjacency, each vertex's neighbours ordered by (kind, neighbour).
pub(super) fn tree_adjacency(n: usize, tree: &[JoinEdge]) -> Csr<(JoinEdgeKind, u32), u32> {
    let mut counter = CsrCounter::new(n);
    for e in tree {
        counter.count(e.a as usize);
        counter.count(e.b as usize);
    }
    let mut filler = counter.filler((JoinEdgeKind::Line, 0));
    for e in tree {
        filler.put(e.a as usize, (e.kind, e.b));
        filler.put(e.b as usize, (e.kind, e.a));
    }
    let mut adj = filler.finish();
    for v in 0..n {
        adj.row_mut(v).sort_unstable();
    }
    adj
}

/// The depth-first walk of [`traverse`] in progress.
pub(super) struct Walk<'a> {
    pos: &'a [Point],
    adj: &'a Csr<(JoinEdgeKind, u32), u32>,
    out: JoinedPath,
    visited: Vec<bool>,
    /// The step along the route to the walk's end, per vertex (u32::MAX off the route).
    route_next: Vec<u32>,
    /// (vertex, next index into its neighbours, kind of the edge that led here, route step
    /// taken)
    stack: Vec<(u32, u32, JoinEdgeKind, bool)>,
}

impl Walk<'_> {
    /// Sews the tree of `r`, from `r`: out and back along every edge, except the route
    /// marked in `route_next`, sewn once and last at each of its vertices.
    fn sew_tree(&mut self, r: u32) {
        let adj = self.adj;
        self.visited[r as usize] = true;
        self.out.points.push(self.pos[r as usize]);
        self.out.vertices.push(r);
        self.stack.push((r, 0, JoinEdgeKind::Line, false));
        while let Some(top) = self.stack.last_mut() {
            let v = top.0;
            let next = adj.row(v as usize);
            if (top.1 as usize) < next.len() {
                let (kind, w) = next[top.1 as usize];
                top.1 += 1;
                if self.visited[w as usize] || w == self.route_next[v as usize] {
                    continue;
                }
                self.step(v, w, kind);
            } else if !top.3 && self.route_next[v as usize] != u32::MAX {
                // The excursions are done: step along the route, never to come back.
                top.3 = true;
                let w = self.route_next[v as usize];
                let kind = next
                    .iter()
                    .find(|&&(_, x)| x == w)
                    .map_or(JoinEdgeKind::Line, |&(k, _)| k);
                self.step(v, w, kind);
            } else {
                let kind = top.2;
                self.stack.pop();
                if let Some(&(p, _, _, on_route)) = self.stack.last()
                    && !on_route
                {
                    self.out
                        .add_length(kind, (self.pos[p as usize] - self.pos[v as usize]).norm());
                    self.out.points.push(self.pos[p as usize]);
                    self.out.vertices.push(p);
                } else if !self.stack.is_empty() {
                    // Reached along the route: the rest of the route is sewn, the walk
                    // ends here.
                    self.stack.clear();
                }
            }
        }
    }

    /// Sews the edge `v`-`w` of `kind` forward and continues from `w`.
    fn step(&mut self, v: u32, w: u32, kind: JoinEdgeKind) {
        self.visited[w as usize] = true;
        self.out
            .add_length(kind, (self.pos[w as usize] - self.pos[v as usize]).norm());
        self.out.points.push(self.pos[w as usize]);
        self.out.vertices.push(w);
        self.stack.push((w, 0, kind, false));
    }
}

/// The vertex of `root`'s tree whose path from `root` holds the most connector length (ties:
/// the most line length, then the first found), leaving in `parent` that tree's paths to
/// `root` and in `order` its vertices. `parent` is `u32::MAX` off the trees searched.
pub(super) fn farthest(
    pos: &[Point],
    adj: &Csr<(JoinEdgeKind, u32), u32>,
    root: u32,
    parent: &mut [u32],
    weight: &mut [f64],
    order: &mut Vec<u32>,
) -> u32 {
    // Connector length counts fully, line length a little: of two routes with the same
    // connectors the longer one saves more thread.
    const LINE_WEIGHT: f64 = 1e-3;
    order.clear();
    order.push(root);
    parent[root as usize] = root;
    weight[root as usize] = 0.0;
    let mut k = 0;
    while k < order.len() {
        let v = order[k];
        k += 1;
        for &(kind, w) in adj.row(v as usize) {
            if parent[w as usize] != u32::MAX {
                continue;
            }
            let len = (pos[w as usize] - pos[v as usize]).norm();
            let step = match kind {
                JoinEdgeKind::Line => LINE_WEIGHT * len,
                JoinEdgeKind::Connector | JoinEdgeKind::Bridge => len,
            };
            parent[w as usize] = v;
            weight[w as usize] = weight[v as usize] + step;
            order.push(w);
        }
    }
    let mut end = root;
    for &v in order.iter() {
        if weight[v as usize] > weight[end as usize] {
            end = v;
        }
    }
    end
}

/// Marks in `route_next` the route through `root`'s tree that the walk sews once, and
/// returns where the walk starts: from `root` to its [`farthest`] vertex, or, with
/// `free_start`, between the two ends of the tree's longest route (two sweeps, exact on a
/// tree: the far end of the far end). `parent`, `weight` and `order` are scratch space.
#[allow(clippy::too_many_arguments)]
pub(super) fn mark_route(
    pos: &[Point],
    adj: &Csr<(JoinEdgeKind, u32), u32>,
    root: u32,
    free_start: bool,
    parent: &mut [u32],
    weight: &mut [f64],
    order: &mut Vec<u32>,
    route_next: &mut [u32],
) -> u32 {
    let mut start = root;
    let mut end = farthest(pos, adj, start, parent, weight, order);
    if free_start {
        for &v in order.iter() {
            parent[v as usize] = u32::MAX;
        }
        start = end;
        end = farthest(pos, adj, start, parent, weight, order);
    }
    let mut v = end;
    while v != start {
        let p = parent[v as usize];
        route_next[p as usize] = v;
        v = p;
    }
    start
}

impl JoinedPath {
    fn add_length(&mut self, kind: JoinEdgeKind, len: f64) {
        match kind {
            JoinEdgeKind::Line => self.line_length_mm += len,
            JoinEdgeKind::Connector | JoinEdgeKind::Bridge => self.connector_length_mm += len,
        }
    }
}
