//! The regulariser (paper section 3.4): one quadratic energy trading local density against
//! direction, minimised by one sparse solve, with a slider that only changes values.
//!
//! Unknowns are vertex displacements `d_i = p_i - pbar_i` from the resampled streamlines. Line
//! ends that lie on the outline slide along it (one unknown along the outline's tangent)
//! instead of being fixed: density can then be corrected up to the border, and the ends stay
//! on the outline (projected back onto it after the linear step). The four terms of Eq. (2),
//! as written, with `e` replaced by `ebar` in `E_stretch` so the energy stays quadratic:
//!
//! - `E_dir = sum_edges ((e . nbar) / (theta0 l))^2`
//! - `E_den = sum_D (alpha(mbar) (p_j - p_i) . vperp(mbar) - 1)^2`
//! - `E_stretch = sum_edges ((ebar / l) . d_i / b)^2 + ((ebar / l) . d_(i+1) / b)^2`
//! - `E_reg = sum_vertices |d_i / b|^2`
//!
//! Units: every term is dimensionless, so the same weights give the same pattern at any
//! physical size. `l` is the vertex spacing (default: the thread width `b`); lengths along
//! the line are measured in `l`, displacements in `b`, and direction deviations in
//! `theta0 = 0.01 rad`. The paper's weights (w_den 1, w_dir 0.1, w_stretch 100, w_reg 1e-8)
//! were tuned in the authors' unit-square coordinates, where, taken literally, the density
//! term outweighs the direction term by about six orders of magnitude and the slider range of
//! Figure 7 would show no change; `theta0` is calibrated so that the paper's default ratio
//! `w_den / w_dir = 10` bends lines over about ten line spacings and Figure 7's range
//! (ratios 1e2 to 1e5) runs from gentle to strong regularisation. docs/algorithm.md has the
//! derivation.

use crate::error::{Error, require_positive, require_range};
use crate::field::{DensityField, DirectionField};
use crate::geom::{Point, Polyline, Vector, perp};
use crate::region::Region;
use crate::sparse::{SpdSolver, SymmetricBuilder, adjacency, nested_dissection};
use crate::triangulate::{LineTriangulation, triangulate_lines};

/// The four weights of Eq. (2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights {
    /// `w_den`. Default: 1 (paper §3.4).
    pub den: f64,
    /// `w_dir`. Default: 0.1 (paper §3.4).
    pub dir: f64,
    /// `w_stretch`. Default: 100 (paper §3.4).
    pub stretch: f64,
    /// `w_reg`. Default: 1e-8 (paper §3.4).
    pub reg: f64,
}

impl Weights {
    /// The paper's weights (§3.4), as written on each field.
    pub const DEFAULT: Weights = Weights {
        den: 1.0,
        dir: 0.1,
        stretch: 100.0,
        reg: 1e-8,
    };
}

impl Default for Weights {
    fn default() -> Self {
        Weights::DEFAULT
    }
}

/// Decades of `w_den / w_dir` the slider spans: from 1 (`trade_off = 0`) to 1e6 (`1`).
pub const TRADE_OFF_DECADES: f64 = 6.0;

impl Weights {
    /// The slider (§3.4, Figure 7): `trade_off` in `[0, 1]`, 0 favouring direction, 1
    /// favouring density, sets `w_den / w_dir = 10^(6 trade_off)` with `w_dir = 0.1` and the
    /// regularisation weights at the paper's values. The paper's default (ratio 10) sits at
    /// `trade_off = 1/6`; Figure 7's four panels (w_den 10 to 1e4) at 1/3, 1/2, 2/3, 5/6.
    pub fn from_trade_off(trade_off: f64) -> Weights {
        let t = trade_off.clamp(0.0, 1.0);
        let dir = 0.1;
        Weights {
            den: dir * 10f64.powf(TRADE_OFF_DECADES * t),
            dir,
            ..Weights::default()
        }
    }

    /// The slider position of these weights (`log10(w_den / w_dir) / 6`, clamped).
    pub fn trade_off(&self) -> f64 {
        ((self.den / self.dir).log10() / TRADE_OFF_DECADES).clamp(0.0, 1.0)
    }

    /// Rejects NaN, negative and infinite weights, and an all-zero direction/regularisation
    /// (the system would be singular).
    pub fn validate(&self) -> Result<(), Error> {
        for (name, v) in [
            ("weights.den", self.den),
            ("weights.dir", self.dir),
            ("weights.stretch", self.stretch),
            ("weights.reg", self.reg),
        ] {
            require_range(name, v, 0.0, 1e12)?;
        }
        require_positive("weights.reg", self.reg)
    }
}

/// Settings of the regulariser.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct RegularizeParams {
    /// Thread width `b` in mm: displacements are measured in it. Default:
    /// [`crate::DEFAULT_THREAD_WIDTH_MM`], 0.4 mm.
    pub thread_width_mm: f64,
    /// Vertex spacing `l` the lines are resampled to; `None` means `b`. Default: `None`
    /// (as the authors' prototype).
    pub vertex_spacing_mm: Option<f64>,
    /// The weights. Default: the paper's (§3.4).
    pub weights: Weights,
    /// `theta0`, the angle a direction deviation is measured in (radians). Default: 0.01
    /// (calibrated, see the module documentation).
    pub direction_unit_rad: f64,
    /// Density edges longer than `max_gap / alpha` are dropped: they span a gap, not a
    /// neighbour. Default: 3.
    pub max_gap: f64,
    /// Density edges must run across the flow: `|e . vperp| >= min_across |e|`. Default:
    /// cos 45 degrees.
    pub min_across: f64,
    /// Let vertices move only across their line (one unknown per vertex, along the line's
    /// normal) instead of freely (two). `E_stretch` already penalises motion along the line
    /// at weight 100; making that a constraint halves the unknowns and cuts the
    /// factorisation by about 5x (docs/benchmarks.md), and moves the optimum by far less
    /// than a thread width (tested). Default: true.
    pub across_only: bool,
}

impl Default for RegularizeParams {
    fn default() -> Self {
        RegularizeParams::DEFAULT
    }
}

crate::setters!(RegularizeParams {
    with_thread_width_mm => thread_width_mm: f64,
    with_vertex_spacing_mm => vertex_spacing_mm: Option<f64>,
    with_weights => weights: Weights,
    with_direction_unit_rad => direction_unit_rad: f64,
    with_max_gap => max_gap: f64,
    with_min_across => min_across: f64,
    with_across_only => across_only: bool,
});

impl RegularizeParams {
    /// The defaults written on each field.
    pub const DEFAULT: RegularizeParams = RegularizeParams {
        thread_width_mm: crate::DEFAULT_THREAD_WIDTH_MM,
        vertex_spacing_mm: None,
        weights: Weights::DEFAULT,
        direction_unit_rad: 0.01,
        max_gap: 3.0,
        min_across: std::f64::consts::FRAC_1_SQRT_2,
        across_only: true,
    };

    /// Rejects NaN, zero and negative values.
    pub fn validate(&self) -> Result<(), Error> {
        require_positive("thread_width_mm", self.thread_width_mm)?;
        if let Some(l) = self.vertex_spacing_mm {
            require_positive("vertex_spacing_mm", l)?;
        }
        self.weights.validate()?;
        require_positive("direction_unit_rad", self.direction_unit_rad)?;
        require_positive("max_gap", self.max_gap)?;
        require_range("min_across", self.min_across, 0.0, 1.0)
    }

    fn spacing(&self) -> f64 {
        self.vertex_spacing_mm.unwrap_or(self.thread_width_mm)
    }
}

/// The energy of Eq. (2), term by term (unweighted) and in total (weighted).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Energy {
    /// `E_den`.
    pub den: f64,
    /// `E_dir`.
    pub dir: f64,
    /// `E_stretch`.
    pub stretch: f64,
    /// `E_reg`.
    pub reg: f64,
    /// `w_den E_den + w_dir E_dir + w_stretch E_stretch + w_reg E_reg`.
    pub total: f64,
}

/// A density edge of `D`: vertices `a -> b` (flat indices) oriented so that
/// `(pbar_b - pbar_a) . vperp > 0`, with `alpha` and `vperp` at the rest midpoint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DensityEdge {
    /// First vertex (flat index).
    pub a: u32,
    /// Second vertex (flat index).
    pub b: u32,
    /// `alpha(mbar)`, lines per mm.
    pub alpha: f64,
    /// `v^perp(mbar)`, unit.
    pub vperp: Vector,
}

/// What the regulariser produced.
#[derive(Debug, Clone, PartialEq)]
pub struct Regularized {
    /// The moved lines (same order as the input).
    pub lines: Vec<Vec<Point>>,
    /// The energy of the resampled, unmoved lines.
    pub before: Energy,
    /// The energy of the result (after projection onto the outline and clipping).
    pub after: Energy,
    /// Vertices moved back onto the outline because the solve pushed them outside.
    pub clipped: usize,
    /// True when the clipped result was worse than the unmoved lines and these were kept.
    pub kept_input: bool,
}

/// One squared residual `w_term (g . x - c)^2`.
#[derive(Debug, Clone, Copy)]
struct Row {
    start: u32,
    len: u8,
    c: f64,
}

/// Per vertex, how its displacement maps to unknowns.
#[derive(Debug, Clone, Copy)]
enum Dof {
    /// Free: unknowns `u` (x) and `u + 1` (y).
    Free(u32),
    /// One unknown `u` along a unit direction: the outline's tangent for a line end on the
    /// outline (`true`: projected back onto the outline after the step), or the line's
    /// normal when only motion across the line is allowed (`false`).
    Along(u32, Vector, bool),
}

/// The regulariser with its triangulation, energy rows and symbolic factorisation kept, so a
/// slider move costs one numeric refactorisation and a solve.
#[derive(Debug)]
pub struct Regularizer {
    model: Model,
    /// The unweighted normal equations per term, over the solver's stored values.
    term_values: [Vec<f64>; 4],
    solver: SpdSolver,
    weights: Weights,
    /// The energy terms of the unmoved lines.
    rest_terms: Energy,
}

/// The resampled lines and the energy of Eq. (2) written on them: everything of the
/// regulariser but the weights and the factorisation.
#[derive(Debug)]
struct Model {
    params: RegularizeParams,
    rest: Vec<Vec<Point>>,
    flat: Vec<Point>,
    tri: LineTriangulation,
    density_edges: Vec<DensityEdge>,
    dofs: Vec<Dof>,
    n_unknowns: usize,
    coeffs: Vec<(u32, f64)>,
    /// Rows per term: den, dir, stretch, reg.
    rows: [Vec<Row>; 4],
    rhs: [Vec<f64>; 4],
    region: Region,
}

impl Regularizer {
    /// Resamples `lines` to the vertex spacing, triangulates them, builds the energy and
    /// factors it for `params.weights`.
    pub fn new<V, A>(
        region: &Region,
        lines: &[Vec<Point>],
        direction: &V,
        density: &A,
        params: &RegularizeParams,
    ) -> Result<Regularizer, Error>
    where
        V: DirectionField + ?Sized,
        A: DensityField + ?Sized,
    {
        params.validate()?;
        let l = params.spacing();
        let rest: Vec<Vec<Point>> = lines
            .iter()
            .filter(|line| line.len() >= 2)
            .map(|line| Polyline::new(line.clone()).resample(l).points)
            .collect();
        let tri = triangulate_lines(&rest, 1e-6 * l)?;
        let flat: Vec<Point> = rest.iter().flatten().copied().collect();
        let density_edges = density_edges(region, &tri, &flat, direction, density, params);
        let mut model = Model::new(region, rest, flat, tri, density_edges, params);
        let (raw, term_of_entry) = model.assemble();
        let coords = model.unknown_coords();
        // The factorisation and the unmoved lines' energy, which needs none of it, on two
        // threads.
        let (factored, rest_terms) = rayon::join(
            || factor(&raw, &term_of_entry, &coords, &params.weights),
            || weighed(&params.weights, model.terms(&model.flat)),
        );
        let (solver, term_values) = factored?;
        Ok(Regularizer {
            model,
            term_values,
            solver,
            weights: params.weights,
            rest_terms,
        })
    }

    /// Non-zeros in the Cholesky factor.
    pub fn factor_nnz(&self) -> usize {
        self.solver.factor_nnz()
    }

    /// Number of unknowns of the linear system.
    pub fn unknowns(&self) -> usize {
        self.model.n_unknowns
    }

    /// The triangulation of the resampled lines.
    pub fn triangulation(&self) -> &LineTriangulation {
        &self.model.tri
    }

    /// The density edges `D` kept.
    pub fn density_edges(&self) -> &[DensityEdge] {
        &self.model.density_edges
    }

    /// The resampled, unmoved lines.
    pub fn rest_lines(&self) -> &[Vec<Point>] {
        &self.model.rest
    }

    /// Solves with the weights given at construction (or the last `set_weights`).
    pub fn solve(&self) -> Regularized {
        let (pos, clipped) = self.displaced(true);
        // The unmoved lines' terms were computed once; only the weighting changes.
        let before = self.weigh(self.rest_terms);
        let after = self.energy(&pos);
        let kept_input = after.total > before.total;
        let final_pos = if kept_input { &self.model.flat } else { &pos };
        let offsets = &self.model.tri.offsets;
        let lines = (0..self.model.rest.len())
            .map(|l| final_pos[offsets[l]..offsets[l + 1]].to_vec())
            .collect();
        Regularized {
            lines,
            before,
            after: if kept_input { before } else { after },
            clipped,
            kept_input,
        }
    }

    /// The exact minimiser of Eq. (2) for the current weights, before anything is moved
    /// back into the region (flat, line by line as [`Regularizer::rest_lines`]): what
    /// [`Regularizer::solve`] clips. For tests and diagnostics; [`Regularizer::energy`]
    /// evaluates it.
    pub fn minimiser(&self) -> Vec<Point> {
        self.displaced(false).0
    }

    /// The rest vertices moved by one linear solve; with `clip`, ends on the outline are
    /// put back onto it and vertices pushed outside onto the closest outline point
    /// (counted).
    fn displaced(&self, clip: bool) -> (Vec<Point>, usize) {
        let m = &self.model;
        let ws = [
            self.weights.den,
            self.weights.dir,
            self.weights.stretch,
            self.weights.reg,
        ];
        let mut b = vec![0.0; m.n_unknowns];
        for (w, rhs) in ws.iter().zip(&m.rhs) {
            for (bi, r) in b.iter_mut().zip(rhs) {
                *bi += w * r;
            }
        }
        let x = self.solver.solve(&b);
        let mut pos = m.flat.clone();
        let mut clipped = 0;
        for (v, p) in pos.iter_mut().enumerate() {
            let on_outline = matches!(m.dofs[v], Dof::Along(_, _, true));
            *p += match m.dofs[v] {
                Dof::Free(u) => Vector::new(x[u as usize], x[u as usize + 1]),
                Dof::Along(u, t, _) => t * x[u as usize],
            };
            if !clip {
                continue;
            }
            if on_outline {
                *p = m.region.closest_point(*p).point;
            } else if !m.region.contains(*p) {
                *p = m.region.closest_point(*p).point;
                clipped += 1;
            }
        }
        (pos, clipped)
    }

    /// New weights, same sparsity: a numeric refactorisation only (the slider).
    pub fn set_weights(&mut self, weights: &Weights) -> Result<(), Error> {
        weights.validate()?;
        self.solver
            .refactor_values(&weighted_sum(weights, &self.term_values))?;
        self.weights = *weights;
        Ok(())
    }

    /// The energy of Eq. (2) for vertex positions `pos` (flat, same layout as the rest lines),
    /// with the current weights.
    pub fn energy(&self, pos: &[Point]) -> Energy {
        self.weigh(self.model.terms(pos))
    }

    /// `e` with its total recomputed for the current weights.
    fn weigh(&self, e: Energy) -> Energy {
        weighed(&self.weights, e)
    }
}

impl Model {
    /// The unknowns and the rows of Eq. (2) on the resampled lines `rest` (`flat`, their
    /// vertices line by line), their triangulation and density edges.
    fn new(
        region: &Region,
        rest: Vec<Vec<Point>>,
        flat: Vec<Point>,
        tri: LineTriangulation,
        density_edges: Vec<DensityEdge>,
        params: &RegularizeParams,
    ) -> Model {
        let (dofs, n_unknowns) = vertex_dofs(region, &rest, params);
        let mut model = Model {
            params: params.clone(),
            rest,
            flat,
            tri,
            density_edges,
            dofs,
            n_unknowns,
            coeffs: Vec::new(),
            rows: Default::default(),
            rhs: Default::default(),
            region: region.clone(),
        };
        model.build_rows(params.thread_width_mm, params.spacing());
        model
    }

    /// Pushes a row `(sum over (vertex, vector) of vector . d_vertex) - c`.
    fn push_row(&mut self, term: usize, parts: &[(usize, Vector)], c: f64) {
        let start = self.coeffs.len() as u32;
        for &(v, g) in parts {
            match self.dofs[v] {
                Dof::Free(u) => {
                    self.coeffs.push((u, g.x));
                    self.coeffs.push((u + 1, g.y));
                }
                Dof::Along(u, t, _) => self.coeffs.push((u, g.dot(&t))),
            }
        }
        let len = (self.coeffs.len() as u32 - start) as u8;
        self.rows[term].push(Row { start, len, c });
    }

    fn build_rows(&mut self, b: f64, l: f64) {
        let theta0 = self.params.direction_unit_rad;
        // Density (term 0).
        for k in 0..self.density_edges.len() {
            let e = self.density_edges[k];
            let (pa, pb) = (self.flat[e.a as usize], self.flat[e.b as usize]);
            let g = e.vperp * e.alpha;
            let c = 1.0 - e.alpha * (pb - pa).dot(&e.vperp);
            self.push_row(0, &[(e.b as usize, g), (e.a as usize, -g)], c);
        }
        // Direction (1) and stretch (2) per streamline edge.
        let edges: Vec<(usize, usize, Vector)> = self.line_edges().collect();
        for (i, j, eb) in edges {
            let nbar = perp(eb.normalize()) / (theta0 * l);
            self.push_row(1, &[(j, nbar), (i, -nbar)], 0.0);
            let s = eb / (l * b);
            self.push_row(2, &[(i, s)], 0.0);
            self.push_row(2, &[(j, s)], 0.0);
        }
        // Regularity (3): |d / b|^2 per vertex, as one row per unknown direction.
        for v in 0..self.flat.len() {
            match self.dofs[v] {
                Dof::Free(_) => {
                    self.push_row(3, &[(v, Vector::new(1.0 / b, 0.0))], 0.0);
                    self.push_row(3, &[(v, Vector::new(0.0, 1.0 / b))], 0.0);
                }
                Dof::Along(_, t, _) => self.push_row(3, &[(v, t / b)], 0.0),
            }
        }
    }

    /// The streamline edges of the rest lines, `(i, j, pbar_j - pbar_i)` with flat vertex
    /// indices; zero-length edges (which carry no direction) are left out.
    fn line_edges(&self) -> impl Iterator<Item = (usize, usize, Vector)> + '_ {
        (0..self.rest.len()).flat_map(move |li| {
            let off = self.tri.offsets[li];
            (0..self.rest[li].len() - 1).filter_map(move |k| {
                let (i, j) = (off + k, off + k + 1);
                let eb = self.flat[j] - self.flat[i];
                (eb.norm() > 0.0).then_some((i, j, eb))
            })
        })
    }

    /// The unweighted normal equations, term by term, and the term of each entry.
    fn assemble(&mut self) -> (SymmetricBuilder, Vec<u8>) {
        let mut raw = SymmetricBuilder::new(self.n_unknowns);
        let mut term_of_entry = Vec::new();
        let mut g: Vec<(usize, f64)> = Vec::with_capacity(8);
        for term in 0..4 {
            let mut rhs = vec![0.0; self.n_unknowns];
            let before = raw.entries_len();
            for r in &self.rows[term] {
                g.clear();
                g.extend(
                    self.coeffs[r.start as usize..(r.start as usize + r.len as usize)]
                        .iter()
                        .map(|&(u, c)| (u as usize, c)),
                );
                raw.add_outer(&g, 1.0);
                for &(u, c) in &g {
                    rhs[u] += r.c * c;
                }
            }
            term_of_entry.resize(term_of_entry.len() + raw.entries_len() - before, term as u8);
            self.rhs[term] = rhs;
        }
        (raw, term_of_entry)
    }

    /// The rest position of each unknown's vertex, for the nested dissection.
    fn unknown_coords(&self) -> Vec<Point> {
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

    /// The terms of Eq. (2) for vertex positions `pos` (flat, same layout as the rest
    /// lines), unweighted (`total` left at 0).
    fn terms(&self, pos: &[Point]) -> Energy {
        let b = self.params.thread_width_mm;
        let l = self.params.spacing();
        let theta0 = self.params.direction_unit_rad;
        let d = |v: usize| pos[v] - self.flat[v];
        let mut e = Energy::default();
        for de in &self.density_edges {
            let r = de.alpha * (pos[de.b as usize] - pos[de.a as usize]).dot(&de.vperp) - 1.0;
            e.den += r * r;
        }
        for (i, j, eb) in self.line_edges() {
            let nbar = perp(eb.normalize());
            let r = (pos[j] - pos[i]).dot(&nbar) / (theta0 * l);
            e.dir += r * r;
            let s = eb / (l * b);
            e.stretch += s.dot(&d(i)).powi(2) + s.dot(&d(j)).powi(2);
        }
        for v in 0..pos.len() {
            e.reg += d(v).norm_squared() / (b * b);
        }
        e
    }
}

/// Density edges D (section 3.4): the cross edges of the triangulation that run across the
/// flow, do not span a gap, and have their midpoint inside the region.
fn density_edges<V, A>(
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

/// Symbolic phase on the pattern of `raw`, its unknowns ordered by nested dissection of
/// their positions `coords`; the values summed per term (`term_of_entry`) over the
/// solver's stored entries, and the first factorisation the same weighted sum as a slider
/// move (no weighted copy of the assembled triplets).
fn factor(
    raw: &SymmetricBuilder,
    term_of_entry: &[u8],
    coords: &[Point],
    weights: &Weights,
) -> Result<(SpdSolver, [Vec<f64>; 4]), Error> {
    // Nested dissection on the vertex positions rather than faer's AMD: measured, it
    // leaves more fill at 20k vertices but less work from 80k on, and its balanced
    // elimination tree is what lets the numeric phase use both cores (docs/benchmarks.md).
    let order = nested_dissection(coords, &adjacency(raw));
    let mut solver = SpdSolver::analyse(raw, Some(&order))?;
    let slots = solver.slots();
    let mut term_values: [Vec<f64>; 4] = Default::default();
    for tv in term_values.iter_mut() {
        *tv = vec![0.0; solver.stored_len()];
    }
    for (k, v) in raw.values().enumerate() {
        term_values[term_of_entry[k] as usize][slots[k]] += v;
    }
    solver.refactor_values(&weighted_sum(weights, &term_values))?;
    Ok((solver, term_values))
}

/// `e` with its total for `weights`.
fn weighed(weights: &Weights, mut e: Energy) -> Energy {
    let w = weights;
    e.total = w.den * e.den + w.dir * e.dir + w.stretch * e.stretch + w.reg * e.reg;
    e
}

/// The stored values of the weighted normal equations: `sum over terms of w_term * values`.
fn weighted_sum(weights: &Weights, term_values: &[Vec<f64>; 4]) -> Vec<f64> {
    let ws = [weights.den, weights.dir, weights.stretch, weights.reg];
    let mut vals = vec![0.0; term_values[0].len()];
    for (w, tv) in ws.iter().zip(term_values) {
        for (v, t) in vals.iter_mut().zip(tv) {
            *v += w * t;
        }
    }
    vals
}

/// One-shot: regularise `lines` over `region` with `params`.
pub fn regularize<V, A>(
    region: &Region,
    lines: &[Vec<Point>],
    direction: &V,
    density: &A,
    params: &RegularizeParams,
) -> Result<Regularized, Error>
where
    V: DirectionField + ?Sized,
    A: DensityField + ?Sized,
{
    Ok(Regularizer::new(region, lines, direction, density, params)?.solve())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::pt;

    fn rect(w: f64, h: f64) -> Region {
        Region::new(vec![pt(0.0, 0.0), pt(w, 0.0), pt(w, h), pt(0.0, h)]).unwrap()
    }

    #[test]
    fn slider_maps_the_paper_default() {
        let w = Weights::from_trade_off(1.0 / 6.0);
        assert!((w.den - 1.0).abs() < 1e-12 && w.dir == 0.1);
        assert!((Weights::default().trade_off() - 1.0 / 6.0).abs() < 1e-12);
        assert!((Weights::from_trade_off(5.0 / 6.0).den - 1e4).abs() < 1e-6);
    }

    #[test]
    fn uneven_lines_even_out() {
        // Three horizontal lines at y = 4, 5.2, 6 in a 10 x 10 square with alpha = 1: the
        // middle one should move towards 5.
        let r = rect(10.0, 10.0);
        let v = |_: Point| Some(Vector::new(1.0, 0.0));
        let a = |_: Point| Some(1.0);
        let lines: Vec<Vec<Point>> = [4.0, 5.2, 6.0]
            .iter()
            .map(|&y| vec![pt(0.0, y), pt(10.0, y)])
            .collect();
        let mut reg = Regularizer::new(&r, &lines, &v, &a, &RegularizeParams::default()).unwrap();
        let out = reg.solve();
        assert!(out.after.total <= out.before.total);
        let mid = out.lines[1][out.lines[1].len() / 2].y;
        assert!(mid < 5.2 && mid > 4.9, "{mid}");
        // Ends stay on the outline.
        for l in &out.lines {
            assert!(l[0].x.abs() < 1e-9 && (l[l.len() - 1].x - 10.0).abs() < 1e-9);
        }
        // Favouring density moves it no less (straight lines whose ends slide move as a whole,
        // at no cost in direction, so even the default gets there).
        reg.set_weights(&Weights::from_trade_off(0.8)).unwrap();
        let strong = reg.solve();
        let at = |k: usize| strong.lines[k][strong.lines[k].len() / 2].y;
        assert!(at(1) <= mid + 1e-6, "{} vs {mid}", at(1));
        // Both gaps near 1 / alpha = 1 mm (the ends slide, so the trio may shift as a whole).
        assert!((at(1) - at(0) - 1.0).abs() < 0.05, "{}", at(1) - at(0));
        assert!((at(2) - at(1) - 1.0).abs() < 0.05, "{}", at(2) - at(1));
    }
}
