//! Regular grids of samples over a box, with bilinear lookups. The divergence (section 3.1),
//! the interpolated stroke field and raster densities all live on such grids.

use crate::geom::{BBox, Point, pt};

/// The geometry of a regular grid of nodes: node `(i, j)` sits at
/// `origin + (i * spacing, j * spacing)`, `i < nx`, `j < ny`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridSpec {
    /// Position of node `(0, 0)`, in mm.
    pub origin: Point,
    /// Distance between neighbouring nodes, in mm.
    pub spacing: f64,
    /// Nodes along x.
    pub nx: usize,
    /// Nodes along y.
    pub ny: usize,
}

/// Bilinear weights: four `(node index, weight)` pairs.
pub type Stencil = [(usize, f64); 4];

impl GridSpec {
    /// The smallest grid of the given spacing whose nodes cover `bbox` with `margin` cells to
    /// spare on every side.
    pub fn covering(bbox: BBox, spacing: f64, margin: usize) -> GridSpec {
        let m = margin as f64 * spacing;
        let origin = pt(bbox.min.x - m, bbox.min.y - m);
        let nx = ((bbox.width() + 2.0 * m) / spacing).ceil() as usize + 1;
        let ny = ((bbox.height() + 2.0 * m) / spacing).ceil() as usize + 1;
        GridSpec {
            origin,
            spacing,
            nx: nx.max(2),
            ny: ny.max(2),
        }
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }

    /// Whether the grid has no node.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Linear index of node `(i, j)`.
    #[inline]
    pub fn index(&self, i: usize, j: usize) -> usize {
        j * self.nx + i
    }

    /// Position of node `(i, j)`.
    #[inline]
    pub fn node(&self, i: usize, j: usize) -> Point {
        pt(
            self.origin.x + i as f64 * self.spacing,
            self.origin.y + j as f64 * self.spacing,
        )
    }

    /// The box spanned by the nodes.
    pub fn bbox(&self) -> BBox {
        BBox::new(self.origin, self.node(self.nx - 1, self.ny - 1))
    }

    /// The cell `(i, j)` holding `p` and the fractional position `(fx, fy)` in it, or `None`
    /// outside the grid. Points on the far border belong to the last cell.
    #[inline]
    pub fn locate(&self, p: Point) -> Option<(usize, usize, f64, f64)> {
        let gx = (p.x - self.origin.x) / self.spacing;
        let gy = (p.y - self.origin.y) / self.spacing;
        let (mx, my) = ((self.nx - 1) as f64, (self.ny - 1) as f64);
        // The negated comparisons also reject NaN.
        if !(gx >= 0.0 && gy >= 0.0 && gx <= mx && gy <= my) {
            return None;
        }
        let i = (gx as usize).min(self.nx - 2);
        let j = (gy as usize).min(self.ny - 2);
        Some((i, j, gx - i as f64, gy - j as f64))
    }

    /// Calls `f(i, j)` for every cell (the square between nodes `(i, j)` and `(i + 1, j + 1)`)
    /// that the segment `a`-`b` passes through: per row of cells, the x range the segment
    /// spans there, widened by a hair so touching counts. Parts outside the grid are clamped
    /// to the border cells.
    pub fn cells_on_segment(&self, a: Point, b: Point, mut f: impl FnMut(usize, usize)) {
        let (ncx, ncy) = (self.nx - 1, self.ny - 1);
        let h = self.spacing;
        let hair = h * 1e-9;
        // `x.max(0.0) as usize` is floor for the clamped values: no libm call in this hot
        // path (f64::floor is a function call on baseline x86-64).
        let row_of = |y: f64| (((y - self.origin.y) / h).max(0.0) as usize).min(ncy - 1);
        let col_of = |x: f64| (((x - self.origin.x) / h).max(0.0) as usize).min(ncx - 1);
        // Most segments we see are short: both ends, widened, in one cell.
        let (c0, c1) = (col_of(a.x.min(b.x) - hair), col_of(a.x.max(b.x) + hair));
        let (r0, r1) = (row_of(a.y.min(b.y) - hair), row_of(a.y.max(b.y) + hair));
        if c0 == c1 && r0 == r1 {
            f(c0, r0);
            return;
        }
        let (lo, hi) = if a.y <= b.y { (a, b) } else { (b, a) };
        for r in row_of(lo.y - hair)..=row_of(hi.y + hair) {
            let (xa, xb) = if hi.y == lo.y {
                (lo.x.min(hi.x), lo.x.max(hi.x))
            } else {
                let y0 = (self.origin.y + r as f64 * h).max(lo.y);
                let y1 = (self.origin.y + (r + 1) as f64 * h).min(hi.y);
                let x_at = |y: f64| lo.x + (y - lo.y) / (hi.y - lo.y) * (hi.x - lo.x);
                let (p, q) = (x_at(y0.min(hi.y)), x_at(y1.max(lo.y)));
                (p.min(q), p.max(q))
            };
            for c in col_of(xa - hair)..=col_of(xb + hair) {
                f(c, r);
            }
        }
    }

    /// The bilinear stencil at `p`, or `None` outside the grid.
    #[inline]
    pub fn stencil(&self, p: Point) -> Option<Stencil> {
        let (i, j, fx, fy) = self.locate(p)?;
        let k = self.index(i, j);
        Some([
            (k, (1.0 - fx) * (1.0 - fy)),
            (k + 1, fx * (1.0 - fy)),
            (k + self.nx, (1.0 - fx) * fy),
            (k + self.nx + 1, fx * fy),
        ])
    }
}

/// Scalar samples on a [`GridSpec`], with NaN marking nodes that carry no value.
#[derive(Debug, Clone, PartialEq)]
pub struct ScalarGrid {
    /// The grid geometry.
    pub spec: GridSpec,
    /// One value per node, row-major (`spec.index(i, j)`); NaN where undefined.
    pub values: Vec<f64>,
}

impl ScalarGrid {
    /// A grid filled with `value`.
    pub fn filled(spec: GridSpec, value: f64) -> ScalarGrid {
        ScalarGrid {
            spec,
            values: vec![value; spec.len()],
        }
    }

    /// The bilinear interpolation at `p`; `None` outside the grid or where any of the four
    /// nodes is undefined.
    #[inline]
    pub fn sample(&self, p: Point) -> Option<f64> {
        let st = self.spec.stencil(p)?;
        let mut acc = 0.0;
        for (k, w) in st {
            acc += w * self.values[k];
        }
        (!acc.is_nan()).then_some(acc)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_reproduces_linear_functions() {
        let spec = GridSpec::covering(BBox::new(pt(0.0, 0.0), pt(4.0, 3.0)), 0.5, 1);
        let mut g = ScalarGrid::filled(spec, 0.0);
        for j in 0..spec.ny {
            for i in 0..spec.nx {
                let p = spec.node(i, j);
                g.values[spec.index(i, j)] = 2.0 * p.x - 3.0 * p.y + 1.0;
            }
        }
        for &(x, y) in &[(0.1, 0.2), (3.99, 2.5), (4.0, 3.0), (-0.5, -0.5)] {
            let v = g.sample(pt(x, y)).unwrap();
            assert!((v - (2.0 * x - 3.0 * y + 1.0)).abs() < 1e-12);
        }
        assert!(g.sample(pt(-0.6, 0.0)).is_none());
        assert!(g.sample(pt(f64::NAN, 0.0)).is_none());
        g.values[0] = f64::NAN;
        assert!(g.sample(pt(-0.4, -0.4)).is_none());
    }

    #[test]
    fn segment_cells() {
        let spec = GridSpec {
            origin: pt(0.0, 0.0),
            spacing: 1.0,
            nx: 11,
            ny: 11,
        };
        let mut cells = Vec::new();
        spec.cells_on_segment(pt(0.5, 0.5), pt(3.5, 1.5), |i, j| cells.push((i, j)));
        cells.sort_unstable();
        assert_eq!(cells, vec![(0, 0), (1, 0), (1, 1), (2, 0), (2, 1), (3, 1)]);
        let mut diag = Vec::new();
        spec.cells_on_segment(pt(0.2, 0.2), pt(2.8, 2.8), |i, j| diag.push((i, j)));
        for k in 0..3 {
            assert!(diag.contains(&(k, k)));
        }
    }
}
