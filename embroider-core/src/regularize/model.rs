//! The energy of Eq. (2) written on the resampled lines (section 3.4): the unknowns of each
//! vertex (free, or sliding along the outline), the density edges `D`, and the rows of the
//! four terms, assembled into the normal equations.

use super::{DensityEdge, RegularizeParams};
use crate::field::{DensityField, DirectionField};
use crate::geom::{Point, Vector, perp};
use crate::region::Region;
use crate::sparse::SymmetricBuilder;
use crate::triangulate::LineTriangulation;

/// Per vertex, how its displacement maps to unknowns.
#[derive(Debug, Clone, Copy)]
pub(super) enum Dof {
    /// Free: unknowns `u` (x) and `u + 1` (y).
    Free(u32),
    /// One unknown `u` along a unit direction: the outline's tangent for a line end on the
    /// outline (`true`: projected back onto the outline after the step), or the line's
    /// normal when only motion across the line is allowed (`false`).
    Along(u32, Vector, bool),
}

impl Dof {
    /// Number of unknowns.
    fn width(self) -> usize {
        match self {
            Dof::Free(_) => 2,
            Dof::Along(..) => 1,
        }
    }
}

/// The resampled lines and the energy of Eq. (2) written on them: everything of the
/// regulariser but the weights and the factorisation.
#[derive(Debug)]
pub(super) struct Model {
    pub(super) params: RegularizeParams,
    pub(super) rest: Vec<Vec<Point>>,
    pub(super) flat: Vec<Point>,
    pub(super) tri: LineTriangulation,
    pub(super) density_edges: Vec<DensityEdge>,
    pub(super) dofs: Vec<Dof>,
    pub(super) n_unknowns: usize,
    pub(super) rhs: [Vec<f64>; 4],
    pub(super) region: Region,
}

impl Model {
    /// The unknowns and the rows of Eq. (2) on the resampled lines `rest` (`flat`, their
    /// vertices line by line), their triangulation and density edges.
    pub(super) fn new(
        region: &Region,
        rest: Vec<Vec<Point>>,
        flat: Vec<Point>,
        tri: LineTriangulation,
        density_edges: Vec<DensityEdge>,
        params: &RegularizeParams,
    ) -> Model {
        let (dofs, n_unknowns) = vertex_dofs(region, &rest, params);
        Model {
            params: params.clone(),
            rest,
            flat,
            tri,
            density_edges,
            dofs,
            n_unknowns,
            rhs: Default::default(),
            region: region.clone(),
        }
    }

    /// Calls `row(parts, c)` for every row `(sum over (vertex, vector) of vector .
    /// d_vertex) - c` of `term` (den, dir, stretch, reg), always in the same order.
    fn term_rows(&self, term: usize, mut row: impl FnMut(&[(usize, Vector)], f64)) {
        let (b, l) = (self.params.thread_width_mm, self.params.spacing());
        match term {
            0 => {
                for e in &self.density_edges {
                    let (pa, pb) = (self.flat[e.a as usize], self.flat[e.b as usize]);
                    let g = e.vperp * e.alpha;
                    let c = 1.0 - e.alpha * (pb - pa).dot(&e.vperp);
                    row(&[(e.b as usize, g), (e.a as usize, -g)], c);
                }
            }
            // Direction and stretch per streamline edge.
            1 => {
                let theta0 = self.params.direction_unit_rad;
                for (i, j, eb) in self.line_edges() {
                    let nbar = perp(eb.normalize()) / (theta0 * l);
                    row(&[(j, nbar), (i, -nbar)], 0.0);
                }
            }
            2 => {
                for (i, j, eb) in self.line_edges() {
                    let s = eb / (l * b);
                    row(&[(i, s)], 0.0);
                    row(&[(j, s)], 0.0);
                }
            }
            // Regularity: |d / b|^2 per vertex, as one row per unknown direction.
            _ => {
                for v in 0..self.flat.len() {
                    match self.dofs[v] {
                        Dof::Free(_) => {
                            row(&[(v, Vector::new(1.0 / b, 0.0))], 0.0);
                            row(&[(v, Vector::new(0.0, 1.0 / b))], 0.0);
                        }
                        Dof::Along(_, t, _) => row(&[(v, t / b)], 0.0),
                    }
                }
            }
        }
    }

    /// The streamline edges of the rest lines, `(i, j, pbar_j - pbar_i)` with flat vertex
    /// indices; zero-length edges (which carry no direction) are left out.
    pub(super) fn line_edges(&self) -> impl Iterator<Item = (usize, usize, Vector)> + '_ {
        (0..self.rest.len()).flat_map(move |li| {
            let off = self.tri.offsets[li];
            (0..self.rest[li].len() - 1).filter_map(move |k| {
                let (i, j) = (off + k, off + k + 1);
                let eb = self.flat[j] - self.flat[i];
                (eb.norm() > 0.0).then_some((i, j, eb))
            })
        })
    }

    /// The unweighted normal equations, term by term, and the term of each entry. The rows
    /// are made as they are summed, never stored: the energy is evaluated from the geometry
    /// ([`Model::terms`]), and stored they were the largest allocation of the assembly
    /// (issue 17: 31 MB for a 400 mm background).
    pub(super) fn assemble(&mut self) -> (SymmetricBuilder, Vec<u8>) {
        // A row of `m` coefficients adds `m (m + 1) / 2` entries: reserved exactly (a first
        // pass counts them), as the doubling growth left up to half of the largest
        // allocation of the layer unused.
        let mut entries = 0;
        for term in 0..4 {
            self.term_rows(term, |parts, _| {
                let m: usize = parts.iter().map(|&(v, _)| self.dofs[v].width()).sum();
                entries += m * (m + 1) / 2;
            });
        }
        let mut raw = SymmetricBuilder::with_capacity(self.n_unknowns, entries);
        let mut term_of_entry = Vec::with_capacity(entries);
        let mut g: Vec<(usize, f64)> = Vec::with_capacity(8);
        let mut rhs: [Vec<f64>; 4] = Default::default();
        for (term, rhs) in rhs.iter_mut().enumerate() {
            *rhs = vec![0.0; self.n_unknowns];
            let before = raw.entries_len();
            self.term_rows(term, |parts, c| {
                g.clear();
                for &(v, gv) in parts {
                    match self.dofs[v] {
                        Dof::Free(u) => {
                            g.push((u as usize, gv.x));
                            g.push((u as usize + 1, gv.y));
                        }
                        Dof::Along(u, t, _) => g.push((u as usize, gv.dot(&t))),
                    }
                }
                raw.add_outer(&g, 1.0);
                for &(u, cu) in &g {
                    rhs[u] += c * cu;
                }
            });
            term_of_entry.resize(term_of_entry.len() + raw.entries_len() - before, term as u8);
        }
        self.rhs = rhs;
        (raw, term_of_entry)
    }

    /// The rest position of each unknown's vertex, for the nested dissection.
    pub(super) fn unknown_coords(&self) -> Vec<Point> {
        let mut coords = vec![Point::origin(); self.n_unknowns];
        for (v, d) in self.dofs.iter().enumerate() {
            match *d {
                Dof::Free(u) => {
                    coords[u as usize] = self.flat[v];
                    coords[u as usize + 1] = self.flat[v];
                }
                Dof::Along(u, _, _) => coords[u as usize] = self.flat[v],
            }
        }
        coords
    }
}

/// Density edges D (section 3.4): the cross edges of the triangulation that run across the
/// flow, do not span a gap, and have their midpoint inside the region.
pub(super) fn density_edges<V, A>(
    region: &Region,
    tri: &LineTriangulation,
    flat: &[Point],
    direction: &V,
    density: &A,
    params: &RegularizeParams,
) -> Vec<DensityEdge>
where
    V: DirectionField + ?Sized,
    A: DensityField + ?Sized,
{
    let mut density_edges = Vec::new();
    for &(a, bb) in &tri.cross_edges {
        let (pa, pb) = (flat[a as usize], flat[bb as usize]);
        let m = nalgebra::center(&pa, &pb);
        if !region.contains(m) {
            continue;
        }
        let (Some(v), Some(alpha)) = (direction.direction(m), density.density(m)) else {
            continue;
        };
        if !(alpha > 1e-9) || !alpha.is_finite() {
            continue;
        }
        let d = pb - pa;
        let len = d.norm();
        let mut vp = perp(v);
        let proj = d.dot(&vp);
        if proj.abs() < params.min_across * len || len > params.max_gap / alpha {
            continue;
        }
        if proj < 0.0 {
            vp = -vp;
        }
        density_edges.push(DensityEdge {
            a,
            b: bb,
            alpha,
            vperp: vp,
        });
    }
    density_edges.shrink_to_fit();
    density_edges
}

/// The unknowns of each vertex of the `rest` lines, and their number: one along the
/// outline for a line end on it, one across the line with `params.across_only`, two
/// otherwise.
fn vertex_dofs(
    region: &Region,
    rest: &[Vec<Point>],
    params: &RegularizeParams,
) -> (Vec<Dof>, usize) {
    let l = params.spacing();
    let tol = 1e-6 * (1.0 + l);
    let mut dofs = Vec::with_capacity(rest.iter().map(Vec::len).sum());
    let mut n = 0u32;
    for line in rest {
        for k in 0..line.len() {
            let p = line[k];
            let end = k == 0 || k + 1 == line.len();
            let on = end && {
                let c = region.closest_point(p);
                c.distance <= tol
            };
            if on {
                let c = region.closest_point(p);
                let (ea, eb) = region.edge(c.edge);
                dofs.push(Dof::Along(n, (eb - ea).normalize(), true));
                n += 1;
            } else if params.across_only {
                // The normal of the line at the vertex: of the mean of its two edges.
                let prev = line[k.saturating_sub(1)];
                let next = line[(k + 1).min(line.len() - 1)];
                let t = next - prev;
                let normal = if t.norm() > 0.0 {
                    perp(t.normalize())
                } else {
                    Vector::new(0.0, 1.0)
                };
                dofs.push(Dof::Along(n, normal, false));
                n += 1;
            } else {
                dofs.push(Dof::Free(n));
                n += 2;
            }
        }
    }
    (dofs, n as usize)
}
