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

mod energy;
mod model;

use crate::error::{Error, require_positive, require_range};
use crate::field::{DensityField, DirectionField};
use crate::geom::{Point, Polyline, Vector};
use crate::region::Region;
use crate::sparse::{SpdSolver, SymmetricBuilder, adjacency, nested_dissection};
use crate::triangulate::{LineTriangulation, triangulate_lines};
use energy::{weighed, weighted_sum};
use model::{Dof, Model, density_edges};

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
    /// Keep what a slider move ([`Regularizer::set_weights`]) needs: the normal equations
    /// term by term, four values per stored entry. Without, the regulariser holds only
    /// their weighted sum while it factors (22 MB less per 140,000 unknowns) and refuses
    /// `set_weights`. Default: true ([`regularize`], one solve, goes without).
    pub slider: bool,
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
    with_slider => slider: bool,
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
        slider: true,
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

/// The regulariser with its triangulation, symbolic factorisation and (with
/// `RegularizeParams::slider`) per-term equations kept, so a slider move costs one numeric
/// refactorisation and a solve.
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
        Self::build(region, lines.iter().cloned(), direction, density, params)
    }

    /// [`Regularizer::new`] taking the lines: each is dropped once resampled, so the traced
    /// lines (twice the vertices of the resampled ones at the default step) are gone before
    /// the triangulation and the factor are built (issue 17).
    pub fn from_lines<V, A>(
        region: &Region,
        lines: Vec<Vec<Point>>,
        direction: &V,
        density: &A,
        params: &RegularizeParams,
    ) -> Result<Regularizer, Error>
    where
        V: DirectionField + ?Sized,
        A: DensityField + ?Sized,
    {
        Self::build(region, lines.into_iter(), direction, density, params)
    }

    /// [`Regularizer::new`] on the lines one at a time.
    fn build<V, A>(
        region: &Region,
        lines: impl Iterator<Item = Vec<Point>>,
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
            .filter(|line| line.len() >= 2)
            .map(|line| Polyline::new(line).resample(l).points)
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
            || factor(raw, term_of_entry, coords, &params.weights, params.slider),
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

    /// The triangulation of the resampled lines, the rest of the regulariser dropped (its
    /// factor above all): for a join of the regularised lines, which have the same
    /// vertices.
    pub fn into_triangulation(self) -> LineTriangulation {
        self.model.tri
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
        if !self.model.params.slider {
            return Err(Error::Solver {
                reason: "this regulariser was built without the slider (RegularizeParams::slider)",
            });
        }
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

/// Symbolic phase on the pattern of `raw`, its unknowns ordered by nested dissection of
/// their positions `coords`; the values summed per term (`term_of_entry`) over the
/// solver's stored entries (kept with `slider`, else dropped before the numeric phase), and
/// the first factorisation the same weighted sum as a slider move (no weighted copy of the
/// assembled triplets).
fn factor(
    raw: SymmetricBuilder,
    term_of_entry: Vec<u8>,
    coords: Vec<Point>,
    weights: &Weights,
    slider: bool,
) -> Result<(SpdSolver, [Vec<f64>; 4]), Error> {
    // Nested dissection on the vertex positions rather than faer's AMD: measured, it
    // leaves more fill at 20k vertices but less work from 80k on, and its balanced
    // elimination tree is what lets the numeric phase use both cores (docs/benchmarks.md).
    let order = nested_dissection(&coords, &adjacency(&raw));
    drop(coords);
    let mut solver = SpdSolver::analyse(&raw, Some(&order))?;
    drop(order);
    let slots = solver.slots();
    let mut term_values: [Vec<f64>; 4] = Default::default();
    for tv in term_values.iter_mut() {
        *tv = vec![0.0; solver.stored_len()];
    }
    for (k, v) in raw.values().enumerate() {
        term_values[term_of_entry[k] as usize][slots[k] as usize] += v;
    }
    // The triplets are summed into the terms, and with them the slots: gone before the
    // factor is allocated (issue 17). The slider refactors from the terms' values.
    drop((raw, term_of_entry));
    solver.release_slots();
    let weighted = weighted_sum(weights, &term_values);
    if !slider {
        term_values = Default::default();
    }
    solver.refactor_values(&weighted)?;
    Ok((solver, term_values))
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
    let params = params.clone().with_slider(false);
    Ok(Regularizer::new(region, lines, direction, density, &params)?.solve())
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
        // Without the slider's terms: the same solve, bit for bit, and no slider move.
        let params = RegularizeParams::default().with_slider(false);
        let mut once = Regularizer::new(&r, &lines, &v, &a, &params).unwrap();
        assert_eq!(once.solve(), out);
        // Handed the lines: the same solve.
        let owned = Regularizer::from_lines(&r, lines.clone(), &v, &a, &params).unwrap();
        assert_eq!(owned.solve(), out);
        assert_eq!(
            regularize(&r, &lines, &v, &a, &RegularizeParams::default()).unwrap(),
            out
        );
        let e = once.set_weights(&Weights::from_trade_off(0.8)).unwrap_err();
        assert!(e.to_string().contains("without the slider"), "{e}");
    }
}
