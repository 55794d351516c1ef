//! The acceleration structure of a region: a uniform grid over its bounding box whose cells
//! list the edges through them, with the inside status of the cells no edge touches.

use crate::csr::Csr;
use crate::geom::{BBox, Point, closest_on_segment, pt};
use crate::grid::GridSpec;

/// A uniform grid over the region's box; each cell lists the edges that pass through it and,
/// for cells no edge touches, whether the cell lies inside.
#[derive(Debug, Clone)]
pub(super) struct EdgeGrid {
    pub(super) origin: Point,
    pub(super) cell: f64,
    inv_cell: f64,
    pub(super) nx: usize,
    ny: usize,
    /// The edges through each cell.
    cells: Csr<u32, u32>,
    /// Edges overlapping each row's y band, for ray casting.
    rows: Csr<u32, u32>,
    /// Inside status of each cell's centre (by the parity along the row's centre line).
    pub(super) status: Vec<bool>,
}

impl EdgeGrid {
    /// The grid of the edges `v[i] -> v[next[i]]`.
    pub(super) fn build(v: &[Point], next: &[u32], bbox: BBox) -> EdgeGrid {
        let n = v.len();
        let w = bbox.width().max(bbox.longest_side() * 1e-3);
        let h = bbox.height().max(bbox.longest_side() * 1e-3);
        // About sixteen cells per edge: a thin band of cells along the outline holds the
        // edges, and most of the inside is edge-free cells where queries take the fast path.
        let target = (16 * n).clamp(64, 1 << 20) as f64;
        let cell = (w * h / target).sqrt() * 1.000_001;
        let pad = cell * 1e-6;
        let origin = pt(bbox.min.x - pad, bbox.min.y - pad);
        let nx = ((w + 2.0 * pad) / cell).ceil().max(1.0) as usize;
        let ny = ((h + 2.0 * pad) / cell).ceil().max(1.0) as usize;
        let mut grid = EdgeGrid {
            origin,
            cell,
            inv_cell: 1.0 / cell,
            nx,
            ny,
            cells: Csr::default(),
            rows: Csr::default(),
            status: vec![false; nx * ny],
        };
        // Cell lists.
        let mut pairs: Vec<(u32, u32)> = Vec::with_capacity(n * 4);
        let mut rows: Vec<(u32, u32)> = Vec::with_capacity(n * 2);
        for i in 0..n {
            let (a, b) = (v[i], v[next[i] as usize]);
            grid.for_cells_on_segment(a, b, |c| pairs.push((c as u32, i as u32)));
            let (r0, r1) = (grid.row_of(a.y.min(b.y)), grid.row_of(a.y.max(b.y)));
            for r in r0..=r1 {
                rows.push((r as u32, i as u32));
            }
        }
        pairs.sort_unstable();
        pairs.dedup();
        rows.sort_unstable();
        grid.cells = Csr::from_sorted(nx * ny, pairs.iter().map(|&(c, e)| (c as usize, e)));
        grid.rows = Csr::from_sorted(ny, rows.iter().map(|&(r, e)| (r as usize, e)));
        // Status of edge-free cells from the parity of crossings along each row's centre line.
        for r in 0..ny {
            let y = origin.y + (r as f64 + 0.5) * cell;
            let mut xs: Vec<f64> = Vec::new();
            for &e in grid.row_edges(r) {
                let (a, b) = (v[e as usize], v[next[e as usize] as usize]);
                if (a.y > y) != (b.y > y) {
                    xs.push(a.x + (y - a.y) / (b.y - a.y) * (b.x - a.x));
                }
            }
            xs.sort_by(f64::total_cmp);
            let mut k = 0;
            for col in 0..nx {
                let x = origin.x + (col as f64 + 0.5) * cell;
                while k < xs.len() && xs[k] < x {
                    k += 1;
                }
                grid.status[r * nx + col] = k % 2 == 1;
            }
        }
        grid
    }

    pub(super) fn row_of(&self, y: f64) -> usize {
        (((y - self.origin.y) * self.inv_cell).max(0.0) as usize).min(self.ny - 1)
    }

    fn col_of(&self, x: f64) -> usize {
        (((x - self.origin.x) * self.inv_cell).max(0.0) as usize).min(self.nx - 1)
    }

    pub(super) fn cell_of(&self, p: Point) -> Option<usize> {
        let fx = (p.x - self.origin.x) * self.inv_cell;
        let fy = (p.y - self.origin.y) * self.inv_cell;
        if fx < 0.0 || fy < 0.0 || fx >= self.nx as f64 || fy >= self.ny as f64 {
            return None;
        }
        Some(fy as usize * self.nx + fx as usize)
    }

    pub(super) fn cell_edges(&self, c: usize) -> &[u32] {
        self.cells.row(c)
    }

    pub(super) fn row_edges(&self, r: usize) -> &[u32] {
        self.rows.row(r)
    }

    /// Crossing-number test of `p` against the edges `v[e] -> v[next[e]]` of its row that
    /// `keep` accepts: whether a ray from `p` towards +x crosses them an odd number of times.
    pub(super) fn row_parity(
        &self,
        p: Point,
        v: &[Point],
        next: &[u32],
        keep: impl Fn(usize) -> bool,
    ) -> bool {
        let mut inside = false;
        for &e in self.row_edges(self.row_of(p.y)) {
            let e = e as usize;
            if !keep(e) {
                continue;
            }
            let (a, b) = (v[e], v[next[e] as usize]);
            if (a.y > p.y) != (b.y > p.y) {
                let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
                if x > p.x {
                    inside = !inside;
                }
            }
        }
        inside
    }

    /// Calls `f` for every cell the segment passes through.
    pub(super) fn for_cells_on_segment(&self, a: Point, b: Point, mut f: impl FnMut(usize)) {
        let corners = GridSpec {
            origin: self.origin,
            spacing: self.cell,
            nx: self.nx + 1,
            ny: self.ny + 1,
        };
        corners.cells_on_segment(a, b, |i, j| f(j * self.nx + i));
    }

    /// The edge nearest to `p`: `(edge, t, point, distance)`, by a ring search over cells.
    pub(super) fn nearest_edge(
        &self,
        p: Point,
        v: &[Point],
        next: &[u32],
    ) -> (usize, f64, Point, f64) {
        let cx = self.col_of(p.x) as isize;
        let cy = self.row_of(p.y) as isize;
        let mut best = (usize::MAX, 0.0, p, f64::INFINITY);
        let max_ring = self.nx.max(self.ny) as isize;
        let visit = |c: usize, best: &mut (usize, f64, Point, f64)| {
            for &e in self.cell_edges(c) {
                let e = e as usize;
                let (t, q) = closest_on_segment(p, v[e], v[next[e] as usize]);
                let d = (p - q).norm();
                if d < best.3 || (d == best.3 && e < best.0) {
                    *best = (e, t, q, d);
                }
            }
        };
        for ring in 0..=max_ring {
            let (x0, x1, y0, y1) = (cx - ring, cx + ring, cy - ring, cy + ring);
            for y in y0..=y1 {
                if y < 0 || y >= self.ny as isize {
                    continue;
                }
                let edge_row = y == y0 || y == y1;
                let mut x = x0;
                while x <= x1 {
                    if x >= 0 && x < self.nx as isize {
                        visit(y as usize * self.nx + x as usize, &mut best);
                    }
                    x += if edge_row || x == x1 { 1 } else { x1 - x0 };
                }
            }
            // Every cell of ring r + 1 lies at least r cells away from p.
            if best.3 <= ring as f64 * self.cell {
                break;
            }
        }
        best
    }
}
