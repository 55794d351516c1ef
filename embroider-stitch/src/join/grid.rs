//! Line vertices bucketed by grid cell, for the neighbour searches of the along
//! connectors and the bridges.

use embroider_core::internals::{Csr, CsrCounter};
use embroider_core::{BBox, Point};

/// Line vertices bucketed in square cells (counting sort), for the along candidates'
/// cone scans and the near bridges.
pub(super) struct VertexGrid {
    pub(super) lo: Point,
    pub(super) cell: f64,
    pub(super) nx: usize,
    pub(super) ny: usize,
    /// The vertices of each cell (`nx * ny` rows), in index order.
    pub(super) ids: Csr<u32, u32>,
}

impl VertexGrid {
    /// Cells `cell` mm wide over the vertices' box (at most 4096 per axis).
    pub(super) fn new(pos: &[Point], cell: f64) -> VertexGrid {
        let b = BBox::from_points(pos).expect("the join has vertices");
        let (lo, hi) = (b.min, b.max);
        let nx = (((hi.x - lo.x) / cell) as usize + 1).min(4096);
        let ny = (((hi.y - lo.y) / cell) as usize + 1).min(4096);
        VertexGrid::with_cells(pos, lo, cell, nx, ny)
    }

    /// `nx` by `ny` cells `cell` mm wide from `lo`; vertices beyond them go to the nearest
    /// border cell.
    pub(super) fn with_cells(
        pos: &[Point],
        lo: Point,
        cell: f64,
        nx: usize,
        ny: usize,
    ) -> VertexGrid {
        let mut g = VertexGrid {
            lo,
            cell,
            nx,
            ny,
            ids: Csr::default(),
        };
        let mut counter = CsrCounter::new(nx * ny);
        for &p in pos {
            counter.count(g.index_of(p));
        }
        let mut filler = counter.filler(0);
        for (v, &p) in pos.iter().enumerate() {
            filler.put(g.index_of(p), v as u32);
        }
        g.ids = filler.finish();
        g
    }

    /// The index of the cell holding `p` (see [`VertexGrid::cell_of`]).
    fn index_of(&self, p: Point) -> usize {
        let (cx, cy) = self.cell_of(p);
        cy * self.nx + cx
    }

    /// The cell holding `p`, clamped to the grid.
    pub(super) fn cell_of(&self, p: Point) -> (usize, usize) {
        (
            (((p.x - self.lo.x) / self.cell).max(0.0) as usize).min(self.nx - 1),
            (((p.y - self.lo.y) / self.cell).max(0.0) as usize).min(self.ny - 1),
        )
    }

    /// The vertices in cell `(x, y)`.
    pub(super) fn cell(&self, x: usize, y: usize) -> &[u32] {
        self.ids.row(y * self.nx + x)
    }
}
