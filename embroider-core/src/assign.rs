//! Optimal sink assignment and trimming (paper section 3.3, Figure 6).
//!
//! Each sink trims exactly one streamline and each streamline is trimmed by at most one sink,
//! minimising the total distance from sinks to the lines they trim (distance to the polyline,
//! not only to its vertices). A sink that cannot be given a line within reach stays
//! unassigned at a cost of `reach` (so the objective is
//! `sum of distances + reach * unassigned`, and leaving a sink out is never cheaper than a
//! line within reach of it).
//!
//! Scaling: candidate pairs come from a uniform grid over the lines' segments (the `k`
//! nearest lines of each sink within reach), and the assignment is solved by successive
//! shortest augmenting paths with Dijkstra on reduced costs (Jonker-Volgenant style), each
//! search stopping at the first free column. Optimality over *all* pairs within reach is
//! certified with the dual: an excluded pair `(s, l)` has distance at least `d_k(s)`, the
//! distance of the sink's k-th candidate, and every column potential is at most zero, so its
//! reduced cost is at least `d_k(s) - u_s`. Where that could be negative, the sink gets every
//! line within `1.25 u_s` (no line farther than `u_s` can have a negative reduced cost) and
//! the problem is solved again, until no sink can improve (warm restarts are not worth their
//! complexity: the solve is a small part of the time).

use crate::csr::{Csr, CsrCounter};
use crate::geom::{BBox, Point, PolylineProjection, closest_on_segment};
use crate::grid::GridSpec;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// Settings of the assignment.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct AssignParams {
    /// Candidate lines per sink to start with; a sink whose dual asks for more gets every
    /// line within reach. Default: 16.
    pub candidates: usize,
    /// Largest sink-to-line distance considered, in mm; a sink with no line within reach
    /// stays unassigned. Default: 5 mm (a dozen line spacings at 0.4 mm thread).
    pub reach_mm: f64,
}

impl AssignParams {
    /// The defaults written on each field.
    pub const DEFAULT: AssignParams = AssignParams {
        candidates: 16,
        reach_mm: 5.0,
    };
}

impl Default for AssignParams {
    fn default() -> Self {
        AssignParams::DEFAULT
    }
}

crate::setters!(AssignParams {
    with_candidates => candidates: usize,
    with_reach_mm => reach_mm: f64,
});

/// The result: per sink, the line it trims and where.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Assignment {
    /// Per sink, the index of the line it trims and the point of that line closest to it.
    pub pairs: Vec<Option<(usize, PolylineProjection)>>,
    /// Sum of the distances of the assigned pairs, mm.
    pub total_distance: f64,
    /// Sinks left without a line.
    pub unassigned: usize,
    /// Times the candidate lists had to grow to certify optimality.
    pub expansions: usize,
}

/// Assigns sinks to lines optimally (see the module documentation).
pub fn assign_sinks(lines: &[Vec<Point>], sinks: &[Point], params: &AssignParams) -> Assignment {
    if sinks.is_empty() {
        return Assignment::default();
    }
    let index = SegmentIndex::new(lines, params.reach_mm);
    let k0 = params.candidates.max(1);
    let mut scratch = Scratch::new(lines.len());
    let mut cands: Vec<Candidates> = sinks
        .iter()
        .map(|&s| index.nearest(lines, s, k0, params.reach_mm, &mut scratch))
        .collect();
    let mut expansions = 0;
    loop {
        let rows: Vec<Vec<(usize, f64)>> = cands
            .iter()
            .map(|c| c.lines.iter().map(|&(l, d, _)| (l, d)).collect())
            .collect();
        let sol = solve_sparse_assignment(lines.len(), &rows, params.reach_mm);
        let mut grew = false;
        for s in 0..sinks.len() {
            if let Some(bound) = cands[s].bound
                && sol.row_potential[s] > bound + 1e-12 * (1.0 + bound)
            {
                // An excluded line can only help if it is closer than u_s: take every line
                // within that radius (and a margin, so the next round rarely needs more).
                let radius = (sol.row_potential[s] * 1.25).min(params.reach_mm);
                let mut c = index.nearest(lines, sinks[s], usize::MAX, radius, &mut scratch);
                if radius < params.reach_mm {
                    c.bound = Some(radius);
                }
                cands[s] = c;
                grew = true;
                expansions += 1;
            }
        }
        if !grew {
            let mut out = Assignment {
                pairs: vec![None; sinks.len()],
                expansions,
                ..Assignment::default()
            };
            for (s, col) in sol.col_of_row.iter().enumerate() {
                match col {
                    Some(l) => {
                        let &(_, d, proj) = cands[s]
                            .lines
                            .iter()
                            .find(|c| c.0 == *l)
                            .expect("the solver picks a candidate");
                        out.total_distance += d;
                        out.pairs[s] = Some((*l, proj));
                    }
                    None => out.unassigned += 1,
                }
            }
            return out;
        }
    }
}

/// Cuts `line` at `at`: the part from the start up to that point stays.
pub fn trim(line: &mut Vec<Point>, at: &PolylineProjection) {
    line.truncate(at.segment + 1);
    if line.last() != Some(&at.point) {
        line.push(at.point);
    }
}

/// A sink's candidate lines: `(line, distance, closest point)` sorted by distance, and the
/// distance below which no line was left out (`None` when every line within reach is in).
#[derive(Debug, Clone)]
struct Candidates {
    lines: Vec<(usize, f64, PolylineProjection)>,
    bound: Option<f64>,
}

/// Per-line scratch for candidate searches: `slot[l]` is valid when `stamp[l] == now`.
struct Scratch {
    stamp: Vec<u32>,
    slot: Vec<u32>,
    now: u32,
}

impl Scratch {
    fn new(n: usize) -> Scratch {
        Scratch {
            stamp: vec![0; n],
            slot: vec![0; n],
            now: 0,
        }
    }

    /// Forgets the previous search's entries.
    fn start_query(&mut self) {
        self.now = self.now.wrapping_add(1);
        if self.now == 0 {
            self.stamp.iter_mut().for_each(|s| *s = 0);
            self.now = 1;
        }
    }

    /// Puts `entry` (line, distance, closest point) into `best` as its line's entry, when
    /// that line has none yet or `entry` is closer (or as close on a lower segment).
    fn offer(
        &mut self,
        best: &mut Vec<(usize, f64, PolylineProjection)>,
        entry: (usize, f64, PolylineProjection),
    ) {
        let (l, d, proj) = entry;
        if self.stamp[l] == self.now {
            let e = &mut best[self.slot[l] as usize];
            if d < e.1 || (d == e.1 && proj.segment < e.2.segment) {
                *e = entry;
            }
        } else {
            self.stamp[l] = self.now;
            self.slot[l] = best.len() as u32;
            best.push(entry);
        }
    }
}

/// A uniform grid over the lines' segments.
struct SegmentIndex {
    spec: GridSpec,
    /// `(line, segment)` per entry, bucketed by the cell of the segment's midpoint.
    entries: Csr<(u32, u32), u32>,
    /// Half the longest segment: no point of a segment is farther from its midpoint.
    half_max: f64,
}

impl SegmentIndex {
    fn new(lines: &[Vec<Point>], reach: f64) -> SegmentIndex {
        let bbox = BBox::from_points(lines.iter().flatten())
            .unwrap_or(BBox::new(Point::origin(), Point::origin()));
        let segs: usize = lines
            .iter()
            .map(|l| l.len().saturating_sub(1))
            .sum::<usize>()
            .max(1);
        // Segments go into the cell of their midpoint (one cell each, cheap to build); a
        // query then widens its bound by half the longest segment. About eight segments
        // per cell, but no finer than 1/64 of the reach.
        let area = (bbox.width() * bbox.height()).max(1e-12);
        let cell = (8.0 * area / segs as f64)
            .sqrt()
            .max(reach / 64.0)
            .max(1e-6);
        let spec = GridSpec::covering(bbox, cell, 1);
        let ncx = spec.nx - 1;
        let ncy = spec.ny - 1;
        let cell_of = |p: Point| {
            let i = (((p.x - spec.origin.x) / cell).max(0.0) as usize).min(ncx - 1);
            let j = (((p.y - spec.origin.y) / cell).max(0.0) as usize).min(ncy - 1);
            j * ncx + i
        };
        let half_max = lines
            .iter()
            .flat_map(|line| line.windows(2))
            .fold(0.0f64, |m, w| m.max(0.5 * (w[1] - w[0]).norm()));
        let mut counter = CsrCounter::new(ncx * ncy);
        for_each_entry(lines, cell_of, |c, _| counter.count(c));
        let mut filler = counter.filler((0, 0));
        for_each_entry(lines, cell_of, |c, e| filler.put(c, e));
        SegmentIndex {
            spec,
            entries: filler.finish(),
            half_max,
        }
    }

    /// The `k` nearest lines within `reach` of `p`, by a ring search over cells.
    fn nearest(
        &self,
        lines: &[Vec<Point>],
        p: Point,
        k: usize,
        reach: f64,
        scratch: &mut Scratch,
    ) -> Candidates {
        scratch.start_query();
        let ncx = self.spec.nx - 1;
        let ncy = self.spec.ny - 1;
        let h = self.spec.spacing;
        let ci = (((p.x - self.spec.origin.x) / h).max(0.0) as usize).min(ncx - 1) as i64;
        let cj = (((p.y - self.spec.origin.y) / h).max(0.0) as usize).min(ncy - 1) as i64;
        let mut best: Vec<(usize, f64, PolylineProjection)> = Vec::new();
        let max_ring = ncx.max(ncy) as i64;
        let mut ring = 0i64;
        // Whether lines within reach may remain unseen.
        let mut partial = false;
        loop {
            self.visit_ring(lines, p, (ci, cj), ring, scratch, &mut best);
            // Segments not met yet have their midpoint at least `ring * h` away.
            let reached = (ring as f64 * h - self.half_max).max(0.0);
            if reached > reach || ring > max_ring {
                break;
            }
            if k != usize::MAX && best.iter().filter(|e| e.1 <= reached).count() >= k {
                partial = true;
                break;
            }
            ring += 1;
        }
        best.retain(|e| e.1 <= reach);
        best.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        let full = partial || best.len() > k;
        best.truncate(k);
        // Left-out lines are no closer than the k-th kept one.
        let bound = full.then(|| best.last().map_or(0.0, |e| e.1));
        Candidates { lines: best, bound }
    }

    /// Offers every segment in the cells of ring `ring` around cell `(ci, cj)` (the cell
    /// itself for ring 0) to the line's entry in `best`.
    fn visit_ring(
        &self,
        lines: &[Vec<Point>],
        p: Point,
        (ci, cj): (i64, i64),
        ring: i64,
        scratch: &mut Scratch,
        best: &mut Vec<(usize, f64, PolylineProjection)>,
    ) {
        let ncx = self.spec.nx - 1;
        let ncy = self.spec.ny - 1;
        for j in (cj - ring)..=(cj + ring) {
            if j < 0 || j >= ncy as i64 {
                continue;
            }
            let border = j == cj - ring || j == cj + ring;
            let mut i = ci - ring;
            while i <= ci + ring {
                if i >= 0 && i < ncx as i64 {
                    let c = j as usize * ncx + i as usize;
                    for &(l, s) in self.entries.row(c) {
                        let (l, s) = (l as usize, s as usize);
                        let line = &lines[l];
                        let (a, b) = (line[s], line[(s + 1).min(line.len() - 1)]);
                        let (t, q) = closest_on_segment(p, a, b);
                        let d = (p - q).norm();
                        let proj = PolylineProjection {
                            point: q,
                            segment: s,
                            t,
                            distance: d,
                        };
                        scratch.offer(best, (l, d, proj));
                    }
                }
                i += if border || i == ci + ring {
                    1
                } else {
                    2 * ring
                };
            }
        }
    }
}

/// Calls `f(cell, (line, segment))` for every segment of `lines` in order, `cell` the cell
/// of its midpoint; a line of one point is one entry, segment 0, in its point's cell.
fn for_each_entry(
    lines: &[Vec<Point>],
    cell_of: impl Fn(Point) -> usize,
    mut f: impl FnMut(usize, (u32, u32)),
) {
    for (l, line) in lines.iter().enumerate() {
        if line.len() == 1 {
            f(cell_of(line[0]), (l as u32, 0));
        }
        for (s, w) in line.windows(2).enumerate() {
            f(
                cell_of(nalgebra::center(&w[0], &w[1])),
                (l as u32, s as u32),
            );
        }
    }
}

/// The solution of a sparse assignment with a private "unassigned" column per row.
#[derive(Debug, Clone, PartialEq)]
pub struct SparseAssignment {
    /// Per row, its column, or `None` when the row took its unassigned option.
    pub col_of_row: Vec<Option<usize>>,
    /// The row potentials `u` of the dual (for certificates).
    pub row_potential: Vec<f64>,
    /// The objective: assigned costs plus `unassigned_cost` per unassigned row.
    pub cost: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct HeapItem(f64, usize);
impl Eq for HeapItem {}
impl Ord for HeapItem {
    fn cmp(&self, o: &Self) -> Ordering {
        // Min-heap on distance, ties by column for determinism.
        o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
    }
}
impl PartialOrd for HeapItem {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// Minimum-cost assignment of every row to a distinct column among its `(column, cost)`
/// options, or to its own unassigned option at `unassigned_cost`. Costs must be finite and
/// non-negative. Exact (successive shortest paths on reduced costs).
pub fn solve_sparse_assignment(
    n_cols: usize,
    rows: &[Vec<(usize, f64)>],
    unassigned_cost: f64,
) -> SparseAssignment {
    let mut sp = ShortestPaths::new(n_cols, rows, unassigned_cost);
    sp.greedy_start();
    for start in 0..rows.len() {
        if sp.col_of_row[start] != usize::MAX {
            continue;
        }
        let (delta, free) = sp.shortest_path(start);
        sp.update_potentials(start, delta);
        sp.augment(start, free);
        sp.search.reset();
    }
    sp.finish()
}

/// Each row's options: its `(column, cost)` pairs, then its private "unassigned" column
/// (`n_cols + row`) at `unassigned_cost`.
#[derive(Clone, Copy)]
struct Options<'a> {
    rows: &'a [Vec<(usize, f64)>],
    n_cols: usize,
    unassigned_cost: f64,
}

impl<'a> Options<'a> {
    fn of(self, r: usize) -> impl Iterator<Item = (usize, f64)> + 'a {
        self.rows[r]
            .iter()
            .copied()
            .chain(std::iter::once((self.n_cols + r, self.unassigned_cost)))
    }
}

/// The successive shortest paths: the dual potentials `u` (rows) and `v` (columns), the
/// matching, and the scratch of the Dijkstra searches.
struct ShortestPaths<'a> {
    options: Options<'a>,
    u: Vec<f64>,
    v: Vec<f64>,
    row_of_col: Vec<usize>,
    col_of_row: Vec<usize>,
    search: Search,
}

/// One Dijkstra search's state over the columns, reset after each search. A struct of its
/// own, so that [`Search::relax`] reads the duals from slices apart from what it writes:
/// with all of it in one struct the assignment ran 7 % more instructions (callgrind).
struct Search {
    dist: Vec<f64>,
    pred: Vec<usize>,
    scanned: Vec<bool>,
    /// Columns whose `dist` was set, and those scanned, in this search.
    touched: Vec<usize>,
    done: Vec<usize>,
    heap: BinaryHeap<HeapItem>,
}

impl<'a> ShortestPaths<'a> {
    fn new(n_cols: usize, rows: &'a [Vec<(usize, f64)>], unassigned_cost: f64) -> Self {
        let n_rows = rows.len();
        // Columns: the real ones, then one private "unassigned" column per row.
        let total_cols = n_cols + n_rows;
        ShortestPaths {
            options: Options {
                rows,
                n_cols,
                unassigned_cost,
            },
            u: vec![0.0f64; n_rows],
            v: vec![0.0f64; total_cols],
            row_of_col: vec![usize::MAX; total_cols],
            col_of_row: vec![usize::MAX; n_rows],
            search: Search {
                dist: vec![f64::INFINITY; total_cols],
                pred: vec![usize::MAX; total_cols],
                scanned: vec![false; total_cols],
                touched: Vec::new(),
                done: Vec::new(),
                heap: BinaryHeap::new(),
            },
        }
    }

    /// Greedy start: each row's cheapest option, when still free.
    fn greedy_start(&mut self) {
        for r in 0..self.u.len() {
            let (c, cost) = self
                .options
                .of(r)
                .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
                .expect("a row always has its unassigned option");
            self.u[r] = cost;
            if self.row_of_col[c] == usize::MAX {
                self.row_of_col[c] = r;
                self.col_of_row[r] = c;
            }
        }
    }

    /// Dijkstra on reduced costs from the free row `start` to the first free column:
    /// its distance and the column.
    fn shortest_path(&mut self, start: usize) -> (f64, usize) {
        let s = &mut self.search;
        s.heap.clear();
        s.relax(self.options, start, self.u[start], &self.v, None);
        loop {
            let HeapItem(d, c) = s
                .heap
                .pop()
                .expect("the start row's unassigned column is always reachable");
            if s.scanned[c] || d > s.dist[c] {
                continue;
            }
            if self.row_of_col[c] == usize::MAX {
                return (d, c);
            }
            s.scanned[c] = true;
            s.done.push(c);
            let r = self.row_of_col[c];
            s.relax(self.options, r, self.u[r], &self.v, Some(d));
        }
    }

    /// Potentials after a search of length `delta`: keeps every reduced cost non-negative
    /// and the new path tight.
    fn update_potentials(&mut self, start: usize, delta: f64) {
        let s = &self.search;
        self.u[start] += delta;
        for &c in &s.done {
            let r = self.row_of_col[c];
            self.u[r] += delta - s.dist[c];
            self.v[c] -= delta - s.dist[c];
        }
    }

    /// Flips the matching along the path from `start` to the free column `free`.
    fn augment(&mut self, start: usize, free: usize) {
        let mut c = free;
        loop {
            let r = self.search.pred[c];
            let prev = self.col_of_row[r];
            self.row_of_col[c] = r;
            self.col_of_row[r] = c;
            if r == start {
                break;
            }
            c = prev;
        }
    }

    /// The assignment and its objective.
    fn finish(self) -> SparseAssignment {
        let Options {
            rows,
            n_cols,
            unassigned_cost,
        } = self.options;
        let mut cost = 0.0;
        let col_of_row: Vec<Option<usize>> = self
            .col_of_row
            .iter()
            .enumerate()
            .map(|(r, &c)| {
                if c >= n_cols {
                    cost += unassigned_cost;
                    None
                } else {
                    cost += rows[r].iter().find(|e| e.0 == c).map_or(0.0, |e| e.1);
                    Some(c)
                }
            })
            .collect();
        SparseAssignment {
            col_of_row,
            row_potential: self.u,
            cost,
        }
    }
}

impl Search {
    /// Offers the unscanned options of row `r` (potential `ur`, column potentials `v`),
    /// reached at distance `d` (`None` for the start row), to the search.
    fn relax(&mut self, options: Options<'_>, r: usize, ur: f64, v: &[f64], d: Option<f64>) {
        for (c, cost) in options.of(r) {
            if self.scanned[c] {
                continue;
            }
            let reduced = (cost - ur - v[c]).max(0.0);
            let nd = match d {
                Some(d) => d + reduced,
                None => reduced,
            };
            if nd < self.dist[c] {
                if self.dist[c] == f64::INFINITY {
                    self.touched.push(c);
                }
                self.dist[c] = nd;
                self.pred[c] = r;
                self.heap.push(HeapItem(nd, c));
            }
        }
    }

    /// Clears the search's state for the next one.
    fn reset(&mut self) {
        for &c in &self.touched {
            self.dist[c] = f64::INFINITY;
            self.pred[c] = usize::MAX;
            self.scanned[c] = false;
        }
        self.touched.clear();
        self.done.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::pt;

    #[test]
    fn greedy_fails_where_the_optimum_does_not() {
        // Figure 6: sink A is nearest to line 0 but line 1 is reachable only by A.
        let lines = vec![
            vec![pt(0.0, 0.0), pt(10.0, 0.0)],
            vec![pt(0.0, 2.0), pt(10.0, 2.0)],
        ];
        let sinks = vec![pt(5.0, 0.9), pt(5.0, -0.5)];
        let a = assign_sinks(&lines, &sinks, &AssignParams::default());
        assert_eq!(a.pairs[0].map(|p| p.0), Some(1));
        assert_eq!(a.pairs[1].map(|p| p.0), Some(0));
        assert!((a.total_distance - (1.1 + 0.5)).abs() < 1e-12);
        assert_eq!(a.unassigned, 0);
    }

    #[test]
    fn too_many_sinks_leave_some_unassigned() {
        let lines = vec![vec![pt(0.0, 0.0), pt(10.0, 0.0)]];
        let sinks = vec![pt(5.0, 1.0), pt(5.0, 0.5), pt(5.0, 20.0)];
        let a = assign_sinks(&lines, &sinks, &AssignParams::default());
        assert_eq!(a.pairs[1].map(|p| p.0), Some(0));
        assert!(a.pairs[0].is_none() && a.pairs[2].is_none());
        assert_eq!(a.unassigned, 2);
    }

    #[test]
    fn distance_is_to_the_polyline() {
        let lines = vec![
            vec![pt(0.0, 0.0), pt(10.0, 0.0)],
            vec![pt(4.0, 1.5), pt(6.0, 1.5)],
        ];
        // Nearest vertex would be line 1's; the nearest point is on line 0's long segment.
        let a = assign_sinks(&lines, &[pt(5.0, 0.7)], &AssignParams::default());
        let (l, proj) = a.pairs[0].unwrap();
        assert_eq!(l, 0);
        assert_eq!(proj.point, pt(5.0, 0.0));
        let mut line = lines[0].clone();
        trim(&mut line, &proj);
        assert_eq!(line, vec![pt(0.0, 0.0), pt(5.0, 0.0)]);
    }

    #[test]
    fn certificate_expands_candidates() {
        // Five sinks crowd one spot with many parallel lines: with one candidate each, the
        // dual forces expansions until every sink has its own line.
        let lines: Vec<Vec<Point>> = (0..10)
            .map(|k| vec![pt(0.0, k as f64 * 0.4), pt(10.0, k as f64 * 0.4)])
            .collect();
        let sinks: Vec<Point> = (0..5).map(|k| pt(5.0 + 0.01 * k as f64, 0.1)).collect();
        let params = AssignParams {
            candidates: 1,
            reach_mm: 5.0,
        };
        let a = assign_sinks(&lines, &sinks, &params);
        assert_eq!(a.unassigned, 0);
        assert!(a.expansions > 0);
        let mut used: Vec<usize> = a.pairs.iter().map(|p| p.unwrap().0).collect();
        used.sort_unstable();
        assert_eq!(used, vec![0, 1, 2, 3, 4]);
    }
}
