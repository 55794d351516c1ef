//! Sources and sinks (paper section 3.2): Algorithm 1 in the interior, Algorithm 2 on the
//! outline.
//!
//! Both partition a mass exactly: the interior mass is `div Z` on `Omega+` (or `-div Z` on
//! `Omega-`), cell-constant on the divergence grid's dual cells; the boundary mass is the
//! inflow flux `-n . Z` along the outline, constant on short pieces. Because the mass is
//! piecewise constant, its prefix integral is piecewise linear, so the position where it
//! reaches `floor(m / 2)` is found exactly by prefix sums and one interpolation inside a cell:
//! every split is exact and the recursion ends (the prototype bisected on spline integrals
//! without an iteration cap).

use crate::divergence::Divergence;
use crate::field::{DensityField, DirectionField};
use crate::geom::{BBox, Point, pt};
use crate::region::{OutlinePoint, Region};

/// One leaf of the k-d partition of Algorithm 1.
#[derive(Debug, Clone, PartialEq)]
pub struct Leaf {
    /// The leaf's rectangle.
    pub rect: BBox,
    /// The (scaled) mass inside it: 1 up to rounding.
    pub mass: f64,
    /// The sample placed in it.
    pub point: Point,
}

/// Interior samples of one sign (sources in `Omega+` or sinks in `Omega-`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct InteriorSamples {
    /// The points, one per leaf.
    pub points: Vec<Point>,
    /// The leaves of the k-d tree, in the same order.
    pub leaves: Vec<Leaf>,
    /// The unscaled integral of the mass (of `div Z` over `Omega+`, or of `-div Z` over
    /// `Omega-`).
    pub integral: f64,
}

/// Samples `round(integral)` points from `sign * div Z` over its positive part
/// (Algorithm 1): `Z` is scaled so the integral is that integer (§3.2), then the bounding box
/// of the positive part is split recursively across its longer side where the mass reaches
/// `floor(m / 2)`, and each leaf of mass 1 gets one point at its centre of mass.
///
/// The centre of mass of a leaf can fall outside `Omega+` or outside a non-convex region;
/// the point then moves to the nearest position of the leaf that lies in both.
pub fn sample_interior(div: &Divergence, region: &Region, sign: f64) -> InteriorSamples {
    let mut mass = div.masses(sign);
    let integral: f64 = mass.iter().sum();
    let n = integral.round();
    if n < 1.0 {
        return InteriorSamples {
            integral,
            ..InteriorSamples::default()
        };
    }
    let scale = n / integral;
    mass.iter_mut().for_each(|m| *m *= scale);
    let cells = CellMass::new(div, mass);
    let Some(rect) = cells.support() else {
        return InteriorSamples {
            integral,
            ..InteriorSamples::default()
        };
    };
    let mut leaves = Vec::with_capacity(n as usize);
    split(&cells, region, rect, &mut leaves);
    InteriorSamples {
        points: leaves.iter().map(|l| l.point).collect(),
        leaves,
        integral,
    }
}

/// Mass per dual cell of the divergence grid: cell `(i, j)` spans
/// `[x0 + i h, x0 + (i + 1) h] x [y0 + j h, y0 + (j + 1) h]` with `(x0, y0)` half a cell
/// before node `(0, 0)`.
struct CellMass {
    x0: f64,
    y0: f64,
    h: f64,
    nx: usize,
    ny: usize,
    mass: Vec<f64>,
}

impl CellMass {
    fn new(div: &Divergence, mass: Vec<f64>) -> CellMass {
        let s = &div.spec;
        CellMass {
            x0: s.origin.x - 0.5 * s.spacing,
            y0: s.origin.y - 0.5 * s.spacing,
            h: s.spacing,
            nx: s.nx,
            ny: s.ny,
            mass,
        }
    }

    /// The bounding box of the cells with mass.
    fn support(&self) -> Option<BBox> {
        let mut b: Option<BBox> = None;
        for (k, &m) in self.mass.iter().enumerate() {
            if m > 0.0 {
                let (i, j) = (k % self.nx, k / self.nx);
                let lo = pt(self.x0 + i as f64 * self.h, self.y0 + j as f64 * self.h);
                let hi = pt(lo.x + self.h, lo.y + self.h);
                match &mut b {
                    Some(b) => {
                        b.include(lo);
                        b.include(hi);
                    }
                    None => b = Some(BBox::new(lo, hi)),
                }
            }
        }
        b
    }

    /// Index range of the cells overlapping `[lo, hi]` along one axis, and the overlap
    /// fraction of a cell.
    fn range(&self, origin: f64, n: usize, lo: f64, hi: f64) -> (usize, usize) {
        let a = ((lo - origin) / self.h).max(0.0) as usize;
        let b = (((hi - origin) / self.h).ceil().max(0.0) as usize).min(n);
        (a.min(n), b)
    }

    fn overlap(&self, origin: f64, i: usize, lo: f64, hi: f64) -> f64 {
        let c0 = origin + i as f64 * self.h;
        ((hi.min(c0 + self.h) - lo.max(c0)) / self.h).max(0.0)
    }

    /// Per cell along `axis` (0 = x), the mass of its slab inside `rect`, with the slab's
    /// index.
    fn profile(&self, rect: &BBox, axis: usize) -> (usize, Vec<f64>) {
        let (i0, i1) = self.range(self.x0, self.nx, rect.min.x, rect.max.x);
        let (j0, j1) = self.range(self.y0, self.ny, rect.min.y, rect.max.y);
        let fx: Vec<f64> = (i0..i1)
            .map(|i| self.overlap(self.x0, i, rect.min.x, rect.max.x))
            .collect();
        let fy: Vec<f64> = (j0..j1)
            .map(|j| self.overlap(self.y0, j, rect.min.y, rect.max.y))
            .collect();
        let mut prof = vec![0.0; if axis == 0 { i1 - i0 } else { j1 - j0 }];
        for (b, j) in (j0..j1).enumerate() {
            let row = &self.mass[j * self.nx..(j + 1) * self.nx];
            for (a, i) in (i0..i1).enumerate() {
                let m = row[i];
                if m > 0.0 {
                    let w = m * fx[a] * fy[b];
                    if axis == 0 {
                        prof[a] += w;
                    } else {
                        prof[b] += w;
                    }
                }
            }
        }
        (if axis == 0 { i0 } else { j0 }, prof)
    }

    /// Mass and centre of mass inside `rect`.
    fn moments(&self, rect: &BBox) -> (f64, Point) {
        let (i0, i1) = self.range(self.x0, self.nx, rect.min.x, rect.max.x);
        let (j0, j1) = self.range(self.y0, self.ny, rect.min.y, rect.max.y);
        let (mut m, mut mx, mut my) = (0.0, 0.0, 0.0);
        for j in j0..j1 {
            let fy = self.overlap(self.y0, j, rect.min.y, rect.max.y);
            let cy0 = (self.y0 + j as f64 * self.h).max(rect.min.y);
            let cy1 = (self.y0 + (j + 1) as f64 * self.h).min(rect.max.y);
            for i in i0..i1 {
                let c = self.mass[j * self.nx + i];
                if c <= 0.0 {
                    continue;
                }
                let fx = self.overlap(self.x0, i, rect.min.x, rect.max.x);
                let cx0 = (self.x0 + i as f64 * self.h).max(rect.min.x);
                let cx1 = (self.x0 + (i + 1) as f64 * self.h).min(rect.max.x);
                let w = c * fx * fy;
                m += w;
                mx += w * 0.5 * (cx0 + cx1);
                my += w * 0.5 * (cy0 + cy1);
            }
        }
        if m > 0.0 {
            (m, pt(mx / m, my / m))
        } else {
            (0.0, rect.center())
        }
    }

    /// The cell `(i, j)` holding `p`, if any.
    fn cell_of(&self, p: Point) -> Option<usize> {
        let i = ((p.x - self.x0) / self.h).floor();
        let j = ((p.y - self.y0) / self.h).floor();
        if i < 0.0 || j < 0.0 || i >= self.nx as f64 || j >= self.ny as f64 {
            return None;
        }
        Some(j as usize * self.nx + i as usize)
    }
}

fn split(cells: &CellMass, region: &Region, rect: BBox, out: &mut Vec<Leaf>) {
    let (m, com) = cells.moments(&rect);
    let count = m.round();
    if count < 1.0 {
        return;
    }
    if count == 1.0 {
        let point = place(cells, region, &rect, com);
        out.push(Leaf {
            rect,
            mass: m,
            point,
        });
        return;
    }
    let target = (count / 2.0).floor();
    let axis = usize::from(rect.height() >= rect.width());
    let (first, prof) = cells.profile(&rect, axis);
    let (lo, hi, origin) = if axis == 0 {
        (rect.min.x, rect.max.x, cells.x0)
    } else {
        (rect.min.y, rect.max.y, cells.y0)
    };
    // Walk the prefix sums to the slab where `target` is reached, then interpolate: the
    // mass is uniform inside a slab along the split axis.
    let mut acc = 0.0;
    let mut cut = None;
    let mut last_nonzero_end = lo;
    for (a, &pm) in prof.iter().enumerate() {
        if pm <= 0.0 {
            continue;
        }
        let c0 = (origin + (first + a) as f64 * cells.h).max(lo);
        let c1 = (origin + (first + a + 1) as f64 * cells.h).min(hi);
        last_nonzero_end = c1;
        if acc + pm >= target {
            let t = ((target - acc) / pm).clamp(0.0, 1.0);
            cut = Some(c0 + t * (c1 - c0));
            break;
        }
        acc += pm;
    }
    let cut = cut.unwrap_or(last_nonzero_end);
    let (mut a, mut b) = (rect, rect);
    if axis == 0 {
        a.max.x = cut;
        b.min.x = cut;
    } else {
        a.max.y = cut;
        b.min.y = cut;
    }
    split(cells, region, a, out);
    split(cells, region, b, out);
}

/// The leaf's sample: its centre of mass when that lies in a cell with mass and inside the
/// region; otherwise the nearest such position in the leaf (sub-sampled per cell).
fn place(cells: &CellMass, region: &Region, rect: &BBox, com: Point) -> Point {
    let ok = |p: Point| {
        cells.cell_of(p).is_some_and(|k| cells.mass[k] > 0.0)
            && region.contains(p)
            && rect.contains(p)
    };
    if ok(com) {
        return com;
    }
    let (i0, i1) = cells.range(cells.x0, cells.nx, rect.min.x, rect.max.x);
    let (j0, j1) = cells.range(cells.y0, cells.ny, rect.min.y, rect.max.y);
    let mut best: Option<(f64, Point)> = None;
    const SUB: usize = 5;
    for j in j0..j1 {
        for i in i0..i1 {
            if cells.mass[j * cells.nx + i] <= 0.0 {
                continue;
            }
            let cx0 = (cells.x0 + i as f64 * cells.h).max(rect.min.x);
            let cx1 = (cells.x0 + (i + 1) as f64 * cells.h).min(rect.max.x);
            let cy0 = (cells.y0 + j as f64 * cells.h).max(rect.min.y);
            let cy1 = (cells.y0 + (j + 1) as f64 * cells.h).min(rect.max.y);
            // The point of this cell's part nearest the centre of mass, then a few
            // sub-samples in case that one is outside the region.
            let near = pt(
                com.x.clamp(cx0, cx1 - 1e-9 * cells.h),
                com.y.clamp(cy0, cy1 - 1e-9 * cells.h),
            );
            let candidates = std::iter::once(near).chain((0..SUB * SUB).map(|s| {
                pt(
                    cx0 + (cx1 - cx0) * ((s % SUB) as f64 + 0.5) / SUB as f64,
                    cy0 + (cy1 - cy0) * ((s / SUB) as f64 + 0.5) / SUB as f64,
                )
            }));
            for c in candidates {
                let d = (c - com).norm_squared();
                if best.is_none_or(|(bd, _)| d < bd) && ok(c) {
                    best = Some((d, c));
                }
            }
        }
    }
    best.map_or_else(|| region.closest_point(com).point, |(_, p)| p)
}

/// Boundary sources (Algorithm 2) and the outflow balance.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BoundarySamples {
    /// The sources, on the outline where the flow enters.
    pub points: Vec<OutlinePoint>,
    /// The inflow flux `integral of max(-n . Z, 0) ds`: the expected number of lines
    /// entering through the outline, i.e. of boundary sources.
    pub inflow: f64,
    /// The outflow flux `integral of max(n . Z, 0) ds`: the expected number of lines leaving
    /// through the outline.
    pub outflow: f64,
}

/// Samples `round(inflow)` sources on the outline where `Z` enters the region (Algorithm 2,
/// with `u = -n . Z` on the inflow part: the paper's `n . Z` with its normal pointing
/// inwards). The outline is cut into pieces at most `piece` mm long with `u` constant on each
/// (its value at the piece's midpoint); the 1-D partition is exact like the 2-D one. A leaf's
/// source sits at its arclength centre of mass, moved to the nearest inflow piece if that
/// falls on an outflow gap between two inflow arcs.
pub fn sample_boundary<V, A>(
    region: &Region,
    direction: &V,
    density: &A,
    piece: f64,
) -> BoundarySamples
where
    V: DirectionField + ?Sized,
    A: DensityField + ?Sized,
{
    // Pieces: (start arclength, length, inflow density u).
    let mut pieces: Vec<(f64, f64, f64)> = Vec::new();
    let mut outflow = 0.0;
    for e in 0..region.len() {
        let (a, b) = region.edge(e);
        let len = (b - a).norm();
        let n = region.edge_normal(e);
        let k = (len / piece).ceil().max(1.0) as usize;
        let s0 = region.arclength_at_vertex(e);
        for q in 0..k {
            let t = (q as f64 + 0.5) / k as f64;
            let m = a + (b - a) * t;
            let z = flux_field(direction, density, m, n, piece);
            let f = n.dot(&z);
            let l = len / k as f64;
            outflow += f.max(0.0) * l;
            pieces.push((s0 + len * q as f64 / k as f64, l, (-f).max(0.0)));
        }
    }
    let inflow: f64 = pieces.iter().map(|p| p.1 * p.2).sum();
    let count = inflow.round();
    let mut points = Vec::new();
    if count >= 1.0 {
        let scale = count / inflow;
        let masses: Vec<f64> = pieces.iter().map(|p| p.1 * p.2 * scale).collect();
        split_curve(
            region,
            &pieces,
            &masses,
            0,
            pieces.len(),
            0.0,
            1.0,
            &mut points,
        );
    }
    BoundarySamples {
        points,
        inflow,
        outflow,
    }
}

/// `Z` at an outline point, or just inside it where a field is undefined on the outline.
fn flux_field<V, A>(
    direction: &V,
    density: &A,
    m: Point,
    n: crate::Vector,
    piece: f64,
) -> crate::Vector
where
    V: DirectionField + ?Sized,
    A: DensityField + ?Sized,
{
    for inset in [0.0, 0.25 * piece, 0.5 * piece] {
        let p = m - n * inset;
        if let (Some(v), Some(a)) = (direction.direction(p), density.density(p))
            && a.is_finite()
        {
            return v * a;
        }
    }
    crate::Vector::zeros()
}

/// Splits the pieces `[k0, k1)`, of which the first is taken from fraction `f0` and the last
/// up to fraction `f1` of its length, into leaves of mass 1.
#[allow(clippy::too_many_arguments)]
fn split_curve(
    region: &Region,
    pieces: &[(f64, f64, f64)],
    masses: &[f64],
    k0: usize,
    k1: usize,
    f0: f64,
    f1: f64,
    out: &mut Vec<OutlinePoint>,
) {
    // The share of piece k inside the interval.
    let share = |k: usize| {
        let lo = if k == k0 { f0 } else { 0.0 };
        let hi = if k + 1 == k1 { f1 } else { 1.0 };
        (lo, (hi - lo).max(0.0))
    };
    let m: f64 = (k0..k1).map(|k| masses[k] * share(k).1).sum();
    let count = m.round();
    if count < 1.0 {
        return;
    }
    if count == 1.0 {
        let (mut w, mut ws) = (0.0, 0.0);
        for k in k0..k1 {
            let (lo, sh) = share(k);
            let mk = masses[k] * sh;
            if mk > 0.0 {
                w += mk;
                ws += mk * (pieces[k].0 + pieces[k].1 * (lo + 0.5 * sh));
            }
        }
        let s = ws / w;
        // The inflow piece holding the centre of mass, or the nearest one when it falls on
        // an outflow gap between two inflow arcs; the source goes strictly inside that
        // piece, so it never lands on a vertex shared with an outflow edge.
        let mut best = (f64::INFINITY, s);
        for k in k0..k1 {
            let (lo, sh) = share(k);
            if masses[k] <= 0.0 || sh <= 0.0 {
                continue;
            }
            let a = pieces[k].0 + pieces[k].1 * lo;
            let b = a + pieces[k].1 * sh;
            let margin = 1e-6 * (b - a);
            let c = s.clamp(a + margin, b - margin);
            if (c - s).abs() < best.0 {
                best = ((c - s).abs(), c);
            }
        }
        let s = best.1;
        out.push(region.point_at(s));
        return;
    }
    let target = (count / 2.0).floor();
    let mut acc = 0.0;
    for k in k0..k1 {
        let (lo, sh) = share(k);
        let mk = masses[k] * sh;
        if mk > 0.0 && acc + mk >= target {
            let f = lo + sh * ((target - acc) / mk).clamp(0.0, 1.0);
            // First part: [k0, k] up to f; second: [k, k1) from f.
            split_curve(
                region,
                pieces,
                masses,
                k0,
                k + 1,
                f0,
                if k + 1 == k1 { f.min(f1) } else { f },
                out,
            );
            let g0 = if k == k0 { f.max(f0) } else { f };
            split_curve(region, pieces, masses, k, k1, g0, f1, out);
            return;
        }
        acc += mk;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Vector;

    fn square(s: f64) -> Region {
        Region::new(vec![pt(0.0, 0.0), pt(s, 0.0), pt(s, s), pt(0.0, s)]).unwrap()
    }

    #[test]
    fn ramp_gives_exact_source_count() {
        let r = square(20.0);
        let v = |_: Point| Some(Vector::new(1.0, 0.0));
        let a = |p: Point| Some(0.1 * p.x + 0.05);
        let d = Divergence::compute(&r, &v, &a, 0.4).unwrap();
        let s = sample_interior(&d, &r, 1.0);
        assert_eq!(s.points.len() as f64, s.integral.round());
        assert!(s.points.len() >= 38, "{}", s.points.len());
        for l in &s.leaves {
            assert!((l.mass - 1.0).abs() < 1e-9, "{}", l.mass);
            assert!(r.contains(l.point));
            assert!(l.rect.contains(l.point));
        }
        let sinks = sample_interior(&d, &r, -1.0);
        assert!(sinks.points.is_empty());
        // Inflow on the left edge: 20 mm at alpha = 0.05 is 1 line.
        let b = sample_boundary(&r, &v, &a, 0.4);
        assert_eq!(b.points.len(), 1);
        assert!(b.points[0].point.x.abs() < 1e-9);
        assert!((b.outflow - 20.0 * 2.05).abs() < 1e-6, "{}", b.outflow);
    }

    #[test]
    fn boundary_sources_follow_the_inflow() {
        let r = square(10.0);
        let v = |_: Point| Some(Vector::new(1.0, 0.0));
        let a = |_: Point| Some(2.0);
        let b = sample_boundary(&r, &v, &a, 0.3);
        // 10 mm of inflow at 2 lines per mm: 20 sources, evenly spaced on the left edge.
        assert_eq!(b.points.len(), 20);
        let mut ys: Vec<f64> = b.points.iter().map(|p| p.point.y).collect();
        ys.sort_by(f64::total_cmp);
        for (k, y) in ys.iter().enumerate() {
            assert!((y - (k as f64 + 0.5) * 0.5).abs() < 1e-9, "{k} {y}");
        }
        assert!(b.points.iter().all(|p| p.point.x == 0.0));
        assert!((b.inflow - 20.0).abs() < 1e-9);
    }
}
