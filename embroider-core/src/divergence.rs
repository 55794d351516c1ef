//! The divergence of `Z = alpha v` on a grid over the region (paper section 3.1, Eq. 1).
//!
//! Sources belong where `div Z > 0` (streamlines must start to raise the density along the
//! flow), sinks where `div Z < 0`. The grid's nodes carry `Z`; the divergence at a node uses
//! central differences between neighbours inside the region and one-sided differences where
//! a neighbour is outside, so nothing wraps around and nothing is read outside the region
//! (the prototype wrapped around the grid border). Each node stands for its dual cell
//! (`spacing` square centred on it), weighted by the share of that cell inside the region,
//! so integrals over the region are right at its border too.

use crate::error::{Error, require_positive};
use crate::field::{DensityField, DirectionField};
use crate::geom::{BBox, Point, Vector, pt};
use crate::grid::GridSpec;
use crate::region::Region;

/// The divergence of `Z = alpha v` sampled on a grid, with the integration weights.
#[derive(Debug, Clone)]
pub struct Divergence {
    /// The nodes. The dual cell of node `(i, j)` is the `spacing` square centred on it.
    pub(crate) spec: GridSpec,
    /// `Z` at each node inside the region where both fields are defined; NaN elsewhere.
    pub(crate) z: Vec<[f64; 2]>,
    /// `div Z` per node, in lines per mm^2; 0 where the dual cell misses the region.
    pub(crate) div: Vec<f64>,
    /// Share of each node's dual cell inside the region, in `[0, 1]`.
    pub(crate) weight: Vec<f64>,
}

/// The most nodes a divergence grid may have: 32 million (about 1.3 GB at 40 bytes a
/// node), a 2.2 m square at the default 0.4 mm spacing. Like the preview's pixel cap, it
/// turns an absurd size into an error instead of an allocation failure.
pub const MAX_GRID_NODES: usize = 32 << 20;

/// Refuses ([`Error::GridTooLarge`]) a grid of the given spacing over `b`, with `margin`
/// extra nodes per side, of more than [`MAX_GRID_NODES`] nodes. Counted in floating point,
/// so an absurd size cannot overflow.
pub(crate) fn require_grid(
    what: &'static str,
    b: BBox,
    spacing: f64,
    margin: f64,
) -> Result<(), Error> {
    let nodes = (b.width() / spacing + 2.0 * margin) * (b.height() / spacing + 2.0 * margin);
    if nodes <= MAX_GRID_NODES as f64 {
        Ok(())
    } else {
        Err(Error::GridTooLarge {
            what,
            nodes,
            max: MAX_GRID_NODES as f64,
        })
    }
}

/// Sub-samples per axis when measuring the share of a dual cell inside the region.
const SUB: usize = 4;

impl Divergence {
    /// The nodes. The dual cell of node `(i, j)` is the `spacing` square centred on it.
    pub fn spec(&self) -> &GridSpec {
        &self.spec
    }

    /// `div Z` at node `k` (row-major, [`GridSpec::index`]), in lines per mm^2; 0 where the
    /// node's dual cell misses the region.
    pub fn div_at(&self, k: usize) -> f64 {
        self.div[k]
    }

    /// The share of node `k`'s dual cell inside the region, in `[0, 1]`.
    pub fn weight_at(&self, k: usize) -> f64 {
        self.weight[k]
    }

    /// Samples `Z = alpha v` on a grid of the given spacing over `region` and differentiates.
    ///
    /// Refuses ([`Error::GridTooLarge`]) a grid of more than [`MAX_GRID_NODES`] nodes
    /// (about 40 bytes each), and a spacing that is not finite and positive.
    pub fn compute<V, A>(
        region: &Region,
        direction: &V,
        density: &A,
        spacing: f64,
    ) -> Result<Divergence, Error>
    where
        V: DirectionField + ?Sized,
        A: DensityField + ?Sized,
    {
        require_positive("spacing", spacing)?;
        let b = region.bbox();
        require_grid("divergence", b, spacing, 2.0)?;
        let spec = GridSpec::covering(b, spacing, 1);
        let (inside, weight) = inside_shares(region, &spec);
        let z = sample_z(&spec, &inside, direction, density);
        let mut div = differences(&spec, &z);
        fill_border_band(&spec, &z, &weight, &mut div);
        Ok(Divergence {
            spec,
            z,
            div,
            weight,
        })
    }

    /// Area of one dual cell, mm^2.
    pub fn cell_area(&self) -> f64 {
        self.spec.spacing * self.spec.spacing
    }

    /// `(integral over Omega+, integral over Omega-)` of `div Z`: the expected numbers of
    /// interior sources and of interior sinks (the second as a positive number).
    pub fn integrals(&self) -> (f64, f64) {
        let a = self.cell_area();
        let (mut pos, mut neg) = (0.0, 0.0);
        for (d, w) in self.div.iter().zip(&self.weight) {
            if *d > 0.0 {
                pos += d * w * a;
            } else {
                neg -= d * w * a;
            }
        }
        (pos, neg)
    }

    /// Per dual cell, the mass `max(sign * div, 0) * weight * area` (sign +1 for sources,
    /// -1 for sinks).
    pub fn masses(&self, sign: f64) -> Vec<f64> {
        let a = self.cell_area();
        self.div
            .iter()
            .zip(&self.weight)
            .map(|(d, w)| (sign * d).max(0.0) * w * a)
            .collect()
    }

    /// `Z` at a node, if it has one.
    pub fn z_at(&self, k: usize) -> Option<Vector> {
        let [x, y] = self.z[k];
        (!x.is_nan()).then(|| Vector::new(x, y))
    }

    /// The node nearest to `p` (clamped to the grid).
    pub fn nearest_node(&self, p: Point) -> usize {
        let s = &self.spec;
        let i = ((p.x - s.origin.x) / s.spacing)
            .round()
            .clamp(0.0, (s.nx - 1) as f64) as usize;
        let j = ((p.y - s.origin.y) / s.spacing)
            .round()
            .clamp(0.0, (s.ny - 1) as f64) as usize;
        s.index(i, j)
    }
}

/// Per node, whether it lies inside the region, and the share of its dual cell inside.
fn inside_shares(region: &Region, spec: &GridSpec) -> (Vec<bool>, Vec<f64>) {
    let (nx, ny) = (spec.nx, spec.ny);
    let h = spec.spacing;
    // Dual cells touched by the outline need their inside share measured; the others
    // are wholly inside or wholly outside, as their node is.
    let dual = GridSpec {
        origin: pt(spec.origin.x - 0.5 * h, spec.origin.y - 0.5 * h),
        spacing: h,
        nx: nx + 1,
        ny: ny + 1,
    };
    let mut boundary = vec![false; nx * ny];
    for (a, b) in region.edges() {
        dual.cells_on_segment(a, b, |i, j| boundary[j * nx + i] = true);
    }
    let mut weight = vec![0.0; nx * ny];
    let mut inside = vec![false; nx * ny];
    for j in 0..ny {
        for i in 0..nx {
            let k = j * nx + i;
            let p = spec.node(i, j);
            inside[k] = region.contains(p);
            weight[k] = if boundary[k] {
                subsampled_share(region, p, h)
            } else if inside[k] {
                1.0
            } else {
                0.0
            };
        }
    }
    (inside, weight)
}

/// The share of the `h` square centred on `p` inside the region, on `SUB x SUB` samples.
fn subsampled_share(region: &Region, p: Point, h: f64) -> f64 {
    let mut hits = 0;
    for sj in 0..SUB {
        for si in 0..SUB {
            let q = pt(
                p.x + h * ((si as f64 + 0.5) / SUB as f64 - 0.5),
                p.y + h * ((sj as f64 + 0.5) / SUB as f64 - 0.5),
            );
            hits += usize::from(region.contains(q));
        }
    }
    hits as f64 / (SUB * SUB) as f64
}

/// `Z = alpha v` at the nodes inside the region where both fields are defined (and `alpha`
/// finite); NaN elsewhere.
fn sample_z<V, A>(spec: &GridSpec, inside: &[bool], direction: &V, density: &A) -> Vec<[f64; 2]>
where
    V: DirectionField + ?Sized,
    A: DensityField + ?Sized,
{
    let nx = spec.nx;
    let mut z = vec![[f64::NAN; 2]; spec.nx * spec.ny];
    for (k, zk) in z.iter_mut().enumerate() {
        if inside[k] {
            let p = spec.node(k % nx, k / nx);
            if let (Some(v), Some(a)) = (direction.direction(p), density.density(p))
                && a.is_finite()
            {
                *zk = [a * v.x, a * v.y];
            }
        }
    }
    z
}

/// `div Z` at the nodes with a value, by [`derivative`] along each axis; 0 elsewhere.
fn differences(spec: &GridSpec, z: &[[f64; 2]]) -> Vec<f64> {
    let (nx, ny) = (spec.nx, spec.ny);
    let h = spec.spacing;
    let has = |k: usize| !z[k][0].is_nan();
    let mut div = vec![0.0; nx * ny];
    for j in 0..ny {
        for i in 0..nx {
            let k = j * nx + i;
            if !has(k) {
                continue;
            }
            let dx = derivative(
                (i > 0 && has(k - 1)).then(|| z[k - 1][0]),
                z[k][0],
                (i + 1 < nx && has(k + 1)).then(|| z[k + 1][0]),
                h,
            );
            let dy = derivative(
                (j > 0 && has(k - nx)).then(|| z[k - nx][1]),
                z[k][1],
                (j + 1 < ny && has(k + nx)).then(|| z[k + nx][1]),
                h,
            );
            div[k] = dx + dy;
        }
    }
    div
}

/// Dual cells that reach into the region but whose node has no value (outside, or where a
/// field is undefined) take the mean of their neighbours with values, so the integral
/// covers the region's border band.
fn fill_border_band(spec: &GridSpec, z: &[[f64; 2]], weight: &[f64], div: &mut [f64]) {
    let (nx, ny) = (spec.nx, spec.ny);
    let has = |k: usize| !z[k][0].is_nan();
    let snapshot = div.to_vec();
    for j in 0..ny {
        for i in 0..nx {
            let k = j * nx + i;
            if weight[k] == 0.0 || has(k) {
                continue;
            }
            let (mut acc, mut cnt) = (0.0, 0);
            for (di, dj) in [
                (-1i64, 0i64),
                (1, 0),
                (0, -1),
                (0, 1),
                (-1, -1),
                (1, -1),
                (-1, 1),
                (1, 1),
            ] {
                let (a, b) = (i as i64 + di, j as i64 + dj);
                if a >= 0 && b >= 0 && (a as usize) < nx && (b as usize) < ny {
                    let q = b as usize * nx + a as usize;
                    if has(q) {
                        acc += snapshot[q];
                        cnt += 1;
                    }
                }
            }
            div[k] = if cnt > 0 { acc / cnt as f64 } else { 0.0 };
        }
    }
}

/// Central difference when both neighbours have values, one-sided when one has, zero when
/// neither (an isolated node has no measurable slope).
fn derivative(prev: Option<f64>, here: f64, next: Option<f64>, h: f64) -> f64 {
    match (prev, next) {
        (Some(a), Some(b)) => (b - a) / (2.0 * h),
        (None, Some(b)) => (b - here) / h,
        (Some(a), None) => (here - a) / h,
        (None, None) => 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(s: f64) -> Region {
        Region::new(vec![pt(0.0, 0.0), pt(s, 0.0), pt(s, s), pt(0.0, s)]).unwrap()
    }

    #[test]
    fn absurd_grids_are_refused_before_allocating() {
        let v = |_: Point| Some(Vector::new(1.0, 0.0));
        let a = |_: Point| Some(1.0);
        // 2 m at 0.05 mm: 1.6e9 nodes (the issue's --size-mm 2000 --thread-mm 0.05).
        let e = Divergence::compute(&square(2000.0), &v, &a, 0.05).unwrap_err();
        assert!(
            matches!(e, Error::GridTooLarge { nodes, .. } if nodes > 1.5e9),
            "{e}"
        );
        assert!(e.to_string().contains("raise the thread width"), "{e}");
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(Divergence::compute(&square(10.0), &v, &a, bad).is_err());
        }
        // Just under the cap is accepted in principle: the estimate matches the grid.
        let d = Divergence::compute(&square(20.0), &v, &a, 0.4).unwrap();
        let b = square(20.0).bbox();
        let est = (b.width() / 0.4 + 4.0) * (b.height() / 0.4 + 4.0);
        assert!(d.spec.len() as f64 <= est, "{} > {est}", d.spec.len());
    }

    #[test]
    fn linear_ramp_along_the_flow() {
        // alpha = 0.1 x, v = (1, 0): div Z = 0.1 everywhere, integral = 0.1 * area.
        let r = square(20.0);
        let v = |_: Point| Some(Vector::new(1.0, 0.0));
        let a = |p: Point| Some(0.1 * p.x);
        let d = Divergence::compute(&r, &v, &a, 0.4).unwrap();
        let (pos, neg) = d.integrals();
        assert!((pos - 40.0).abs() < 0.4, "{pos}");
        assert_eq!(neg, 0.0);
        for (k, &w) in d.weight.iter().enumerate() {
            if w > 0.0 {
                assert!((d.div[k] - 0.1).abs() < 1e-9, "{}", d.div[k]);
            }
        }
    }

    #[test]
    fn density_across_the_flow_has_no_divergence() {
        let r = square(10.0);
        let v = |_: Point| Some(Vector::new(1.0, 0.0));
        let a = |p: Point| Some(1.0 + 0.2 * p.y);
        let d = Divergence::compute(&r, &v, &a, 0.5).unwrap();
        assert!(d.div.iter().all(|x| *x == 0.0));
    }

    #[test]
    fn weights_measure_the_area() {
        let tri = Region::new(vec![pt(0.0, 0.0), pt(30.0, 0.0), pt(0.0, 20.0)]).unwrap();
        let v = |_: Point| Some(Vector::new(1.0, 0.0));
        let a = |_: Point| Some(1.0);
        let d = Divergence::compute(&tri, &v, &a, 0.25).unwrap();
        let area: f64 = d.weight.iter().sum::<f64>() * d.cell_area();
        assert!((area - 300.0).abs() < 0.5, "{area}");
    }
}
