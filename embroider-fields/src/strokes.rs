//! The direction field interpolated from the user's strokes (paper section 4.3, "Regions and
//! Direction Field").

use embroider_core::{Point, Vector};

/// A direction stroke: "the thread runs from `start` towards `end` here" (design mm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stroke {
    /// Where the stroke begins.
    pub start: Point,
    /// Where it ends; the direction is `end - start`.
    pub end: Point,
}

impl Stroke {
    /// A stroke from `start` to `end`.
    pub fn new(start: Point, end: Point) -> Stroke {
        Stroke { start, end }
    }

    /// Length in mm.
    pub fn length(&self) -> f64 {
        (self.end - self.start).norm()
    }

    /// The unit direction, or `None` for a zero-length stroke.
    pub fn direction(&self) -> Option<Vector> {
        let d = self.end - self.start;
        let n = d.norm();
        (n > 0.0 && n.is_finite()).then(|| d / n)
    }
}

use crate::Error;
use embroider_core::DirectionField;
use embroider_core::internals::{SpdSolver, SymmetricBuilder, require_positive};
#[cfg(test)]
use embroider_core::pt;
use embroider_core::{Error as CoreError, GridSpec, Region};

/// Settings of the stroke interpolation.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct StrokeFieldParams {
    /// Grid spacing in mm; `None` picks one from the region's size so the system has about
    /// [`StrokeFieldParams::target_nodes`] unknowns. Default: `None`.
    pub spacing_mm: Option<f64>,
    /// Unknowns aimed at when `spacing_mm` is `None`. Default: 6,000 (a direction field from
    /// a few dozen strokes has no detail finer than that; see docs/algorithm.md).
    pub target_nodes: usize,
    /// Weight of a stroke sample against the smoothness energy, per sample. Default: 1,000
    /// (strokes are reproduced to a fraction of a degree unless they contradict each other).
    pub stroke_weight: f64,
    /// Weight of the harmonic (membrane) term added to the biharmonic energy. The two balance
    /// at a wavelength of about `2 pi / sqrt(w)` grid nodes: beyond it the field is harmonic
    /// (no overshoot between strokes, each component stays between the strokes' values),
    /// below it biharmonic (smooth across stroke ends, no cusps). Default: 1 (about 6
    /// nodes; measured in docs/algorithm.md: 0.01 let the field overshoot past the strokes
    /// where two of them meet at an angle).
    pub membrane_weight: f64,
    /// Interpolated vectors shorter than this (strokes pulling in opposite directions) leave
    /// the direction undefined there. Default: 0.05 (stroke samples have length 1).
    pub min_magnitude: f64,
}

impl Default for StrokeFieldParams {
    fn default() -> StrokeFieldParams {
        StrokeFieldParams::DEFAULT
    }
}

embroider_core::setters!(StrokeFieldParams {
    with_spacing_mm => spacing_mm: Option<f64>,
    with_target_nodes => target_nodes: usize,
    with_stroke_weight => stroke_weight: f64,
    with_membrane_weight => membrane_weight: f64,
    with_min_magnitude => min_magnitude: f64,
});

impl StrokeFieldParams {
    /// The defaults written on each field.
    pub const DEFAULT: StrokeFieldParams = StrokeFieldParams {
        spacing_mm: None,
        target_nodes: 6_000,
        stroke_weight: 1_000.0,
        membrane_weight: 1.0,
        min_magnitude: 0.05,
    };

    /// Rejects NaN, zero and negative values.
    pub fn validate(&self) -> Result<(), CoreError> {
        if let Some(s) = self.spacing_mm {
            require_positive("spacing_mm", s)?;
        }
        require_positive("target_nodes", self.target_nodes as f64)?;
        require_positive("stroke_weight", self.stroke_weight)?;
        if !(self.membrane_weight >= 0.0 && self.membrane_weight.is_finite()) {
            return Err(CoreError::InvalidParameter {
                name: "membrane_weight",
                value: self.membrane_weight,
                reason: "must be a finite number, zero or above",
            });
        }
        embroider_core::internals::require_range("min_magnitude", self.min_magnitude, 0.0, 1.0)
    }
}

/// What the interpolation found, for reports and warnings.
#[derive(Debug, Clone, PartialEq)]
pub struct StrokeFieldReport {
    /// Grid spacing used, in mm.
    pub spacing_mm: f64,
    /// Unknown grid nodes (per vector component).
    pub nodes: usize,
    /// Strokes that contributed samples.
    pub strokes_used: usize,
    /// Largest angle, in degrees, between a stroke and the field sampled along it.
    pub max_stroke_error_deg: f64,
    /// Grid nodes inside the region where the interpolated vector is shorter than
    /// `min_magnitude` (direction undefined there).
    pub degenerate_nodes: usize,
    /// One such node, if any: where opposing strokes cancel out.
    pub degenerate_at: Option<Point>,
}

/// A smooth unit direction field over a region, interpolated from strokes.
///
/// Method (see docs/algorithm.md, "Direction field from strokes"): the two components of
/// the stroke directions are interpolated independently on a regular grid restricted to the
/// cells that meet the region, by minimising the discrete biharmonic energy `|L u|^2` plus
/// a membrane term, with the strokes as soft constraints, then normalised. The grid
/// graph only links nodes through cells that meet the region, so a stroke in one lobe does
/// not steer another lobe across a gap. Lookups are bilinear.
#[derive(Debug, Clone)]
pub struct StrokeField {
    spec: GridSpec,
    inv_spacing: f64,
    /// Interpolated (unnormalised) vector per node; NaN outside the active cells.
    values: Vec<[f64; 2]>,
    min_magnitude: f64,
    report: StrokeFieldReport,
}

impl StrokeField {
    /// Interpolates `strokes` over `region`.
    pub fn build(
        region: &Region,
        strokes: &[Stroke],
        params: &StrokeFieldParams,
    ) -> Result<StrokeField, Error> {
        params.validate()?;
        let bbox = region.bbox();
        let spacing = params.spacing_mm.unwrap_or_else(|| {
            let auto = (region.area() / params.target_nodes as f64).sqrt();
            auto.clamp(bbox.longest_side() / 1024.0, bbox.longest_side() / 48.0)
        });
        let spec = GridSpec::covering(bbox, spacing, 1);
        let grid = ActiveGrid::new(region, &spec);
        let mut a = smoothness(&grid.nbrs, params.membrane_weight);
        let strokes = add_strokes(&mut a, region, strokes, &spec, &grid.unknown, params);
        if strokes.used == 0 {
            return Err(Error::NoStrokesInRegion);
        }
        let solver = SpdSolver::new(&a).map_err(Error::Interpolation)?;
        let sol = solver.solve_many(&[&strokes.bx, &strokes.by]);

        let mut values = vec![[f64::NAN; 2]; spec.len()];
        for (k, &u) in grid.unknown.iter().enumerate() {
            if u != u32::MAX {
                values[k] = [sol[0][u as usize], sol[1][u as usize]];
            }
        }
        let mut field = StrokeField {
            spec,
            inv_spacing: 1.0 / spacing,
            values,
            min_magnitude: params.min_magnitude,
            report: StrokeFieldReport {
                spacing_mm: spacing,
                nodes: grid.nbrs.len(),
                strokes_used: strokes.used,
                max_stroke_error_deg: 0.0,
                degenerate_nodes: 0,
                degenerate_at: None,
            },
        };
        field.check(&strokes.samples, &grid.inside, params.min_magnitude);
        Ok(field)
    }

    /// Fills the report's stroke error (the worst angle at any stroke sample) and its
    /// degenerate nodes (inside the region, vector shorter than `min_magnitude`).
    fn check(&mut self, samples: &[(Point, Vector)], inside: &[bool], min_magnitude: f64) {
        let mut worst: f64 = 0.0;
        for &(p, d) in samples {
            match self.direction(p) {
                Some(v) => worst = worst.max(v.dot(&d).clamp(-1.0, 1.0).acos().to_degrees()),
                None => worst = 180.0,
            }
        }
        self.report.max_stroke_error_deg = worst;
        for (k, &ins) in inside.iter().enumerate() {
            let [x, y] = self.values[k];
            if ins && x.hypot(y) < min_magnitude {
                self.report.degenerate_nodes += 1;
                self.report
                    .degenerate_at
                    .get_or_insert(self.spec.node(k % self.spec.nx, k / self.spec.nx));
            }
        }
    }

    /// What the interpolation found.
    pub fn report(&self) -> &StrokeFieldReport {
        &self.report
    }

    /// The grid the field lives on.
    pub fn grid(&self) -> &GridSpec {
        &self.spec
    }

    /// The interpolated vector before normalisation, or `None` off the active cells.
    #[inline]
    pub fn raw(&self, p: Point) -> Option<Vector> {
        let s = &self.spec;
        let gx = (p.x - s.origin.x) * self.inv_spacing;
        let gy = (p.y - s.origin.y) * self.inv_spacing;
        let (mx, my) = ((s.nx - 1) as f64, (s.ny - 1) as f64);
        if !(gx >= 0.0 && gy >= 0.0 && gx <= mx && gy <= my) {
            return None;
        }
        let i = (gx as usize).min(s.nx - 2);
        let j = (gy as usize).min(s.ny - 2);
        let (fx, fy) = (gx - i as f64, gy - j as f64);
        let k = j * s.nx + i;
        let (a, b, c, d) = (
            self.values[k],
            self.values[k + 1],
            self.values[k + s.nx],
            self.values[k + s.nx + 1],
        );
        let x = (a[0] * (1.0 - fx) + b[0] * fx) * (1.0 - fy) + (c[0] * (1.0 - fx) + d[0] * fx) * fy;
        let y = (a[1] * (1.0 - fx) + b[1] * fx) * (1.0 - fy) + (c[1] * (1.0 - fx) + d[1] * fx) * fy;
        // NaN (a node off the active cells) fails this test too.
        (x.is_finite() && y.is_finite()).then(|| Vector::new(x, y))
    }
}

impl DirectionField for StrokeField {
    /// The unit direction at `p`. Defined on every grid cell that meets the region (so on
    /// the whole region, border included, and a little beyond); `None` elsewhere and where
    /// opposing strokes cancel out.
    #[inline]
    fn direction(&self, p: Point) -> Option<Vector> {
        let v = self.raw(p)?;
        let m = v.norm();
        (m >= self.min_magnitude).then(|| v / m)
    }
}

/// The part of the grid the interpolation solves on.
struct ActiveGrid {
    /// Whether each node lies in the region.
    inside: Vec<bool>,
    /// The unknown of each node (`u32::MAX` for nodes of no active cell).
    unknown: Vec<u32>,
    /// Each unknown's neighbours along the sides of active cells.
    nbrs: Vec<Vec<u32>>,
}

impl ActiveGrid {
    fn new(region: &Region, spec: &GridSpec) -> ActiveGrid {
        let (ncx, ncy) = (spec.nx - 1, spec.ny - 1);
        // Cells meeting the region: a corner inside, or an outline edge passing through.
        let inside: Vec<bool> = (0..spec.len())
            .map(|k| region.contains(spec.node(k % spec.nx, k / spec.nx)))
            .collect();
        let mut cell_active = vec![false; ncx * ncy];
        for j in 0..ncy {
            for i in 0..ncx {
                let k = spec.index(i, j);
                cell_active[j * ncx + i] =
                    inside[k] || inside[k + 1] || inside[k + spec.nx] || inside[k + spec.nx + 1];
            }
        }
        for (a, b) in region.edges() {
            spec.cells_on_segment(a, b, |i, j| cell_active[j * ncx + i] = true);
        }

        // Unknowns: corners of active cells.
        let mut unknown = vec![u32::MAX; spec.len()];
        let mut n = 0usize;
        for j in 0..ncy {
            for i in 0..ncx {
                if !cell_active[j * ncx + i] {
                    continue;
                }
                let k = spec.index(i, j);
                for node in [k, k + 1, k + spec.nx, k + spec.nx + 1] {
                    if unknown[node] == u32::MAX {
                        unknown[node] = n as u32;
                        n += 1;
                    }
                }
            }
        }

        // Graph edges: sides of active cells.
        let mut nbrs: Vec<Vec<u32>> = vec![Vec::with_capacity(4); n];
        let mut link = |p: usize, q: usize| {
            let (a, b) = (unknown[p], unknown[q]);
            if !nbrs[a as usize].contains(&b) {
                nbrs[a as usize].push(b);
                nbrs[b as usize].push(a);
            }
        };
        for j in 0..ncy {
            for i in 0..ncx {
                if cell_active[j * ncx + i] {
                    let k = spec.index(i, j);
                    link(k, k + 1);
                    link(k + spec.nx, k + spec.nx + 1);
                    link(k, k + spec.nx);
                    link(k + 1, k + spec.nx + 1);
                }
            }
        }
        ActiveGrid {
            inside,
            unknown,
            nbrs,
        }
    }
}

/// The smoothness energy's matrix over the grid graph: the biharmonic `|L u|^2` plus the
/// membrane term, and a vanishing ridge.
fn smoothness(nbrs: &[Vec<u32>], membrane_weight: f64) -> SymmetricBuilder {
    let mut a = SymmetricBuilder::new(nbrs.len());
    let mut row: Vec<(usize, f64)> = Vec::with_capacity(5);
    for (i, nb) in nbrs.iter().enumerate() {
        // Biharmonic: |L u|^2 with the graph Laplacian row of node i.
        row.clear();
        row.push((i, -(nb.len() as f64)));
        row.extend(nb.iter().map(|&j| (j as usize, 1.0)));
        a.add_outer(&row, 1.0);
        // Membrane: sum over edges of (u_i - u_j)^2, each edge once.
        for &j in nb.iter().filter(|&&j| (j as usize) > i) {
            a.add_outer(&[(i, 1.0), (j as usize, -1.0)], membrane_weight);
        }
        // A vanishing ridge keeps components without strokes solvable (they come out
        // as zero, that is "undefined", and are reported).
        a.add(i, i, 1e-9);
    }
    a
}

/// The strokes' soft constraints, added to the matrix, and the right-hand sides.
struct StrokeTerms {
    bx: Vec<f64>,
    by: Vec<f64>,
    /// Every sample used: position and the stroke's unit direction.
    samples: Vec<(Point, Vector)>,
    /// Strokes with at least one sample inside the region.
    used: usize,
}

/// Stroke samples as soft constraints on the bilinear interpolant: every half grid spacing
/// along each stroke, inside the region.
fn add_strokes(
    a: &mut SymmetricBuilder,
    region: &Region,
    strokes: &[Stroke],
    spec: &GridSpec,
    unknown: &[u32],
    params: &StrokeFieldParams,
) -> StrokeTerms {
    let n = a.dim();
    let mut t = StrokeTerms {
        bx: vec![0.0; n],
        by: vec![0.0; n],
        samples: Vec::new(),
        used: 0,
    };
    for s in strokes {
        let Some(d) = s.direction() else { continue };
        let steps = (s.length() / (0.5 * spec.spacing)).ceil().max(1.0) as usize;
        let mut any = false;
        for k in 0..=steps {
            let p = s.start + (s.end - s.start) * (k as f64 / steps as f64);
            if !region.contains(p) {
                continue;
            }
            let Some(st) = spec.stencil(p) else { continue };
            let g: Vec<(usize, f64)> = st.iter().map(|&(k, w)| (unknown[k] as usize, w)).collect();
            if g.iter().any(|&(u, _)| u == u32::MAX as usize) {
                continue;
            }
            a.add_outer(&g, params.stroke_weight);
            for &(u, w) in &g {
                t.bx[u] += params.stroke_weight * w * d.x;
                t.by[u] += params.stroke_weight * w * d.y;
            }
            t.samples.push((p, d));
            any = true;
        }
        t.used += usize::from(any);
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(w: f64, h: f64) -> Region {
        Region::new(vec![pt(0.0, 0.0), pt(w, 0.0), pt(w, h), pt(0.0, h)]).unwrap()
    }

    #[test]
    fn one_stroke_gives_a_constant_field() {
        let r = rect(40.0, 20.0);
        let s = [Stroke::new(pt(10.0, 10.0), pt(20.0, 12.0))];
        let f = StrokeField::build(&r, &s, &StrokeFieldParams::default()).unwrap();
        let d = s[0].direction().unwrap();
        for &(x, y) in &[(0.0, 0.0), (40.0, 20.0), (25.0, 3.0), (39.9, 0.1)] {
            let v = f.direction(pt(x, y)).unwrap();
            assert!(v.dot(&d) > 0.9999, "{x} {y} {v:?}");
        }
        assert!(f.report().max_stroke_error_deg < 0.1);
        assert!(f.direction(pt(60.0, 0.0)).is_none());
    }

    /// Two strokes turning by 45 degrees (the top of the eagle's beak): the field turns
    /// between them and does not run on turning past the last one, as the biharmonic alone
    /// extrapolates (measured: 0.01 degrees past them; 4.8 with the old membrane weight
    /// 0.01).
    #[test]
    fn the_field_does_not_turn_past_its_strokes() {
        let r = rect(40.0, 30.0);
        let s = [
            Stroke::new(pt(4.0, 10.0), pt(14.0, 10.0)),
            Stroke::new(pt(18.0, 12.0), pt(25.0, 19.0)),
        ];
        let f = StrokeField::build(&r, &s, &StrokeFieldParams::default()).unwrap();
        let mut worst: f64 = 0.0;
        for j in 0..=30 {
            for i in 0..=40 {
                let v = f.direction(pt(i as f64, j as f64)).unwrap();
                let deg = v.y.atan2(v.x).to_degrees();
                worst = worst.max(-deg).max(deg - 45.0);
            }
        }
        assert!(
            worst < 1.0,
            "the field turns {worst} degrees past its strokes"
        );
    }

    #[test]
    fn opposing_strokes_are_reported() {
        let r = rect(40.0, 10.0);
        let s = [
            Stroke::new(pt(2.0, 5.0), pt(8.0, 5.0)),
            Stroke::new(pt(38.0, 5.0), pt(32.0, 5.0)),
        ];
        let f = StrokeField::build(&r, &s, &StrokeFieldParams::default()).unwrap();
        assert!(f.report().degenerate_nodes > 0);
        let at = f.report().degenerate_at.unwrap();
        assert!((at.x - 20.0).abs() < 3.0, "{at:?}");
        assert!(f.direction(pt(20.0, 5.0)).is_none());
    }

    #[test]
    fn no_usable_strokes() {
        let r = rect(10.0, 10.0);
        let s = [
            Stroke::new(pt(1.0, 1.0), pt(1.0, 1.0)),
            Stroke::new(pt(20.0, 1.0), pt(30.0, 1.0)),
        ];
        let e = StrokeField::build(&r, &s, &StrokeFieldParams::default()).unwrap_err();
        assert!(matches!(e, Error::NoStrokesInRegion), "{e}");
    }

    #[test]
    fn lobes_do_not_steer_each_other() {
        // A U shape: two vertical arms 20 mm apart, joined at the bottom. One stroke per arm;
        // near the top of the right arm, the left arm's stroke is close in a straight line
        // but far through the region, so the right arm follows its own stroke.
        let u = Region::new(vec![
            pt(0.0, 0.0),
            pt(10.0, 0.0),
            pt(10.0, 40.0),
            pt(30.0, 40.0),
            pt(30.0, 0.0),
            pt(40.0, 0.0),
            pt(40.0, 50.0),
            pt(0.0, 50.0),
        ])
        .unwrap();
        let s = [
            Stroke::new(pt(5.0, 2.0), pt(5.0, 12.0)),
            Stroke::new(pt(32.0, 30.0), pt(38.0, 30.0)),
        ];
        let f = StrokeField::build(&u, &s, &StrokeFieldParams::default()).unwrap();
        let right = f.direction(pt(31.0, 2.0)).unwrap();
        assert!(right.x > 0.98, "{right:?}");
        let left = f.direction(pt(9.0, 2.0)).unwrap();
        assert!(left.y > 0.98, "{left:?}");
        // Where the arms meet, the field blends the two continuously.
        let corner = f.direction(pt(20.0, 45.0)).unwrap();
        assert!(corner.x > 0.0 && corner.y > 0.0, "{corner:?}");
    }
}
