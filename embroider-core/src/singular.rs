//! The singular points of a direction field: where it has no continuous direction and
//! turns around (the paper's section 4.6 names such fields as unsupported; issue 16).
//!
//! A [`DirectionField`] gives oriented unit vectors, not orientations defined up to sign:
//! the engine differentiates `alpha v` (section 3.1, Eq. 1), whose sign matters, and the
//! stroke field interpolates the strokes' components with their sign. Along a closed loop
//! the direction of an oriented field turns by a whole number of turns, so the Poincare
//! index of a singular point is an integer: +1 for a source, a sink or a vortex (centre),
//! -1 for a saddle. The half-integer indices of line fields (a "trisector", -1/2) cannot
//! arise through this trait.
//!
//! Method (docs/algorithm.md, "Singular points"): sample the field on a grid over the
//! region; per cell, add the wrapped angle differences along its four edges (each edge's
//! difference computed once, so the two cells sharing it agree even at a half turn) to get
//! its winding number; keep the cells wholly inside the region, not touched by the outline,
//! whose winding is not zero or where the field is undefined at a corner (interpolated
//! strokes cancel out at the centre of a whirl); merge 4-connected such cells into clusters;
//! a cluster's index is the winding along its boundary. A cluster whose boundary meets an
//! undefined node or a cell left out (at the outline) is dropped: its index is unknown. A
//! cluster of one defined cell is refined by subdividing it into four, keeping the quarter
//! that carries the winding, [`SingularParams::refine_levels`] times; any other cluster is
//! placed at the centroid of its cells.

use crate::divergence::require_grid;
use crate::error::{Error, require_positive, require_range};
use crate::field::DirectionField;
use crate::geom::{DEFAULT_THREAD_WIDTH_MM, Point, Vector, pt};
use crate::grid::GridSpec;
use crate::region::Region;

use std::f64::consts::{PI, TAU};

/// Settings of [`singular_points`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct SingularParams {
    /// Spacing of the sampling grid, in mm. Default: the thread width,
    /// [`DEFAULT_THREAD_WIDTH_MM`] (0.4 mm): a singular point matters at the scale of one
    /// line of thread, and two singular points closer than a cell cancel out (their
    /// cluster's index is the sum).
    pub spacing_mm: f64,
    /// Quad-tree refinement levels of a point found in one cell: each halves the position's
    /// uncertainty. Default: 4 (a sixteenth of a cell, 0.025 mm at the default spacing; 9
    /// field lookups a level).
    pub refine_levels: u32,
}

impl Default for SingularParams {
    fn default() -> SingularParams {
        SingularParams::DEFAULT
    }
}

crate::setters!(SingularParams {
    with_spacing_mm => spacing_mm: f64,
    with_refine_levels => refine_levels: u32,
});

impl SingularParams {
    /// The defaults written on each field.
    pub const DEFAULT: SingularParams = SingularParams {
        spacing_mm: DEFAULT_THREAD_WIDTH_MM,
        refine_levels: 4,
    };

    /// Rejects a spacing that is NaN, zero or negative and more than 30 refinement levels.
    pub fn validate(&self) -> Result<(), Error> {
        require_positive("spacing_mm", self.spacing_mm)?;
        require_range("refine_levels", f64::from(self.refine_levels), 0.0, 30.0)
    }
}

/// What kind of singular point a cluster is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum SingularKind {
    /// Index +1, the field pointing away from the point (a flower's centre).
    Source,
    /// Index +1, the field pointing towards the point.
    Sink,
    /// Index +1, the field going round the point (a whirl's centre, or a spiral more round
    /// than radial).
    Vortex,
    /// Index -1.
    Saddle,
    /// Any other non-zero index (several singular points closer than a grid cell, or a
    /// higher-order one such as a dipole, +2, or a monkey saddle, -2).
    Other,
}

/// A singular point of a direction field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingularPoint {
    /// Where it is, in design mm.
    pub position: Point,
    /// The Poincare index: the turns of the direction along a small loop round the point,
    /// counter-clockwise (the sign does not depend on the axes' handedness).
    pub index: i32,
    /// Its kind, from the index and, for +1, the mean radial component of the field round
    /// it (above `cos 45deg` a source, below `-cos 45deg` a sink, else a vortex).
    pub kind: SingularKind,
    /// Grid cells of its cluster (1 for an isolated point; more where the field is
    /// undefined round it).
    pub cells: usize,
}

/// The singular points of `field` inside `region`, in a deterministic order (by their first
/// cell, row-major). Points closer than one grid cell to the outline are not found.
///
/// Refuses ([`Error::GridTooLarge`]) a grid of more than [`crate::MAX_GRID_NODES`] nodes, and
/// invalid `params`. The time is linear in the number of nodes, `area / spacing^2`.
pub fn singular_points<F>(
    field: &F,
    region: &Region,
    params: &SingularParams,
) -> Result<Vec<SingularPoint>, Error>
where
    F: DirectionField + ?Sized,
{
    params.validate()?;
    let h = params.spacing_mm;
    let b = region.bbox();
    require_grid("singular-point", b, h, 1.0)?;
    let spec = GridSpec::covering(b, h, 0);
    let (nx, ny) = (spec.nx, spec.ny);
    let (ncx, ncy) = (nx - 1, ny - 1);
    // Angle per node; NaN outside the region or where the field is undefined.
    let mut inside = vec![false; nx * ny];
    let mut theta = vec![f64::NAN; nx * ny];
    for j in 0..ny {
        for i in 0..nx {
            let k = spec.index(i, j);
            let p = spec.node(i, j);
            inside[k] = region.contains(p);
            if inside[k] {
                theta[k] = angle_of(field.direction(p));
            }
        }
    }
    // Cells the outline touches, or with a corner outside: left out.
    let mut usable = vec![true; ncx * ncy];
    for (a, c) in region.edges() {
        spec.cells_on_segment(a, c, |i, j| usable[j * ncx + i] = false);
    }
    for j in 0..ncy {
        for i in 0..ncx {
            let k = spec.index(i, j);
            if !(inside[k] && inside[k + 1] && inside[k + nx] && inside[k + nx + 1]) {
                usable[j * ncx + i] = false;
            }
        }
    }
    // Wrapped differences along the edges, each computed once (NaN at an undefined end).
    let hor = |i: usize, j: usize| wrap(theta[spec.index(i + 1, j)] - theta[spec.index(i, j)]);
    let ver = |i: usize, j: usize| wrap(theta[spec.index(i, j + 1)] - theta[spec.index(i, j)]);
    // A candidate: usable, and undefined at a corner or with a non-zero winding.
    let mut candidate = vec![false; ncx * ncy];
    for j in 0..ncy {
        for i in 0..ncx {
            let c = j * ncx + i;
            if usable[c] {
                let w = hor(i, j) + ver(i + 1, j) - hor(i, j + 1) - ver(i, j);
                candidate[c] = w.is_nan() || turns(w) != 0;
            }
        }
    }
    let mut seen = vec![false; ncx * ncy];
    let mut out = Vec::new();
    let mut stack = Vec::new();
    let mut cluster = Vec::new();
    for start in 0..ncx * ncy {
        if !candidate[start] || seen[start] {
            continue;
        }
        cluster.clear();
        seen[start] = true;
        stack.push(start);
        while let Some(c) = stack.pop() {
            cluster.push(c);
            let (i, j) = (c % ncx, c / ncx);
            let mut visit = |n: usize| {
                if candidate[n] && !seen[n] {
                    seen[n] = true;
                    stack.push(n);
                }
            };
            if i > 0 {
                visit(c - 1);
            }
            if i + 1 < ncx {
                visit(c + 1);
            }
            if j > 0 {
                visit(c - ncx);
            }
            if j + 1 < ncy {
                visit(c + ncx);
            }
        }
        cluster.sort_unstable();
        // The winding along the cluster's boundary: every edge of a cell whose neighbour
        // across it is not in the cluster, oriented as the cell's own loop.
        let member = |i: isize, j: isize| {
            i >= 0
                && j >= 0
                && (i as usize) < ncx
                && (j as usize) < ncy
                && candidate[j as usize * ncx + i as usize]
        };
        let (mut sum, mut known) = (0.0, true);
        for &c in &cluster {
            let (i, j) = (c % ncx, c / ncx);
            let (si, sj) = (i as isize, j as isize);
            for (outside, d, neighbour_usable) in [
                (!member(si, sj - 1), hor(i, j), j > 0 && usable[c - ncx]),
                (
                    !member(si + 1, sj),
                    ver(i + 1, j),
                    i + 1 < ncx && usable[c + 1],
                ),
                (
                    !member(si, sj + 1),
                    -hor(i, j + 1),
                    j + 1 < ncy && usable[c + ncx],
                ),
                (!member(si - 1, sj), -ver(i, j), i > 0 && usable[c - 1]),
            ] {
                if outside {
                    known &= neighbour_usable && !d.is_nan();
                    sum += d;
                }
            }
        }
        if !known {
            continue;
        }
        let index = turns(sum);
        if index == 0 {
            continue;
        }
        let position = if cluster.len() == 1 {
            let (i, j) = (cluster[0] % ncx, cluster[0] / ncx);
            let c = refine(field, spec.node(i, j), h, params.refine_levels);
            let centre = spec.node(i, j) + Vector::new(0.5 * h, 0.5 * h);
            c.unwrap_or(centre)
        } else {
            let n = cluster.len() as f64;
            let (sx, sy) = cluster.iter().fold((0.0, 0.0), |(x, y), &c| {
                let p = spec.node(c % ncx, c / ncx);
                (x + p.x, y + p.y)
            });
            pt(sx / n + 0.5 * h, sy / n + 0.5 * h)
        };
        let reach = cluster
            .iter()
            .map(|&c| (spec.node(c % ncx, c / ncx) - position).norm())
            .fold(0.0, f64::max);
        let kind = classify(field, position, index, reach + 1.5 * h);
        out.push(SingularPoint {
            position,
            index,
            kind,
            cells: cluster.len(),
        });
    }
    Ok(out)
}

/// The angle of `v`, NaN for none.
fn angle_of(v: Option<Vector>) -> f64 {
    v.map_or(f64::NAN, |v| v.y.atan2(v.x))
}

/// `d` wrapped into `[-pi, pi)`.
fn wrap(d: f64) -> f64 {
    d - TAU * ((d + PI) / TAU).floor()
}

/// A loop's summed angle differences in whole turns.
fn turns(sum: f64) -> i32 {
    (sum / TAU).round() as i32
}

/// Quad-tree refinement of a singular point in the `h` cell with corner `corner`: the centre
/// of the quarter carrying the winding, `levels` times; `None` when the field is undefined
/// at a sample or the winding does not sit in exactly one quarter.
fn refine<F>(field: &F, corner: Point, h: f64, levels: u32) -> Option<Point>
where
    F: DirectionField + ?Sized,
{
    let (mut o, mut s) = (corner, h);
    for _ in 0..levels {
        let half = 0.5 * s;
        let mut t = [[0.0; 3]; 3];
        for (j, row) in t.iter_mut().enumerate() {
            for (i, a) in row.iter_mut().enumerate() {
                *a = angle_of(field.direction(pt(o.x + i as f64 * half, o.y + j as f64 * half)));
                if a.is_nan() {
                    return None;
                }
            }
        }
        let hor = |i: usize, j: usize| wrap(t[j][i + 1] - t[j][i]);
        let ver = |i: usize, j: usize| wrap(t[j + 1][i] - t[j][i]);
        let mut found = None;
        for j in 0..2 {
            for i in 0..2 {
                let w = hor(i, j) + ver(i + 1, j) - hor(i, j + 1) - ver(i, j);
                if turns(w) != 0 {
                    if found.is_some() {
                        return None;
                    }
                    found = Some((i, j));
                }
            }
        }
        let (i, j) = found?;
        o = pt(o.x + i as f64 * half, o.y + j as f64 * half);
        s = half;
    }
    Some(pt(o.x + 0.5 * s, o.y + 0.5 * s))
}

/// The kind of a singular point of index `index` at `c`, from the field on a circle of
/// radius `r` round it.
fn classify<F>(field: &F, c: Point, index: i32, r: f64) -> SingularKind
where
    F: DirectionField + ?Sized,
{
    match index {
        1 => {}
        -1 => return SingularKind::Saddle,
        _ => return SingularKind::Other,
    }
    const SAMPLES: usize = 16;
    let (mut radial, mut n) = (0.0, 0);
    for k in 0..SAMPLES {
        let a = TAU * k as f64 / SAMPLES as f64;
        let u = Vector::new(a.cos(), a.sin());
        if let Some(v) = field.direction(c + r * u) {
            radial += v.dot(&u);
            n += 1;
        }
    }
    let mean = if n == 0 { 0.0 } else { radial / n as f64 };
    if mean > std::f64::consts::FRAC_1_SQRT_2 {
        SingularKind::Source
    } else if mean < -std::f64::consts::FRAC_1_SQRT_2 {
        SingularKind::Sink
    } else {
        SingularKind::Vortex
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn disc(c: Point, r: f64) -> Region {
        let n = 64;
        Region::new(
            (0..n)
                .map(|k| {
                    let a = TAU * k as f64 / n as f64;
                    pt(c.x + r * a.cos(), c.y + r * a.sin())
                })
                .collect(),
        )
        .unwrap()
    }

    fn unit(v: Vector) -> Option<Vector> {
        let n = v.norm();
        (n > 1e-12).then(|| v / n)
    }

    #[test]
    fn vortex_source_sink_saddle() {
        let region = disc(pt(10.0, 10.0), 8.0);
        let c = pt(11.13, 8.71);
        let p = SingularParams::DEFAULT;
        let cases: [(&dyn DirectionField, i32, SingularKind); 4] = [
            (
                &|q: Point| unit(Vector::new(-(q.y - c.y), q.x - c.x)),
                1,
                SingularKind::Vortex,
            ),
            (&|q: Point| unit(q - c), 1, SingularKind::Source),
            (&|q: Point| unit(c - q), 1, SingularKind::Sink),
            (
                &|q: Point| unit(Vector::new(q.x - c.x, -(q.y - c.y))),
                -1,
                SingularKind::Saddle,
            ),
        ];
        for (f, index, kind) in cases {
            let found = singular_points(f, &region, &p).unwrap();
            assert_eq!(found.len(), 1, "{found:?}");
            assert_eq!(found[0].index, index);
            assert_eq!(found[0].kind, kind);
            assert!((found[0].position - c).norm() < 0.05, "{found:?}");
        }
    }

    #[test]
    fn undefined_core_and_pairs() {
        let region = disc(pt(0.0, 0.0), 10.0);
        // A vortex undefined within 1 mm of its centre: one cluster of many cells.
        let c = pt(0.3, -0.2);
        let holed = |q: Point| {
            let d = q - c;
            (d.norm() > 1.0)
                .then(|| unit(Vector::new(-d.y, d.x)))
                .flatten()
        };
        let found = singular_points(&holed, &region, &SingularParams::DEFAULT).unwrap();
        assert_eq!(found.len(), 1);
        assert_eq!(found[0].index, 1);
        assert!(found[0].cells > 4);
        assert!((found[0].position - c).norm() < 0.2, "{found:?}");
        // A field undefined on a strip across the whole region: its clusters reach the
        // outline, so nothing is claimed.
        let strip = |q: Point| (q.x.abs() > 1.0).then_some(Vector::new(1.0, 0.0));
        assert!(
            singular_points(&strip, &region, &SingularParams::DEFAULT)
                .unwrap()
                .is_empty()
        );
        // A source and a saddle 4 mm apart: both found.
        let (a, b) = (pt(-2.0, 0.0), pt(2.0, 0.0));
        let pair = |q: Point| {
            let (u, v) = (q - a, q - b);
            // z = (q - a) * conj(q - b): the angle of u plus minus that of v.
            unit(Vector::new(u.x * v.x + u.y * v.y, u.y * v.x - u.x * v.y))
        };
        let mut found = singular_points(&pair, &region, &SingularParams::DEFAULT).unwrap();
        found.sort_by(|p, q| p.position.x.total_cmp(&q.position.x));
        assert_eq!(found.iter().map(|s| s.index).collect::<Vec<_>>(), [1, -1]);
        assert!((found[0].position - a).norm() < 0.05);
        assert!((found[1].position - b).norm() < 0.05);
    }

    #[test]
    fn smooth_fields_have_none() {
        let region = disc(pt(0.0, 0.0), 20.0);
        let uniform = |_: Point| Some(Vector::new(0.6, 0.8));
        // Turning by almost 180 degrees across the region.
        let turning = |q: Point| {
            let a = 0.05 * (q.x + q.y);
            Some(Vector::new(a.cos(), a.sin()))
        };
        for f in [&uniform as &dyn DirectionField, &turning] {
            assert!(
                singular_points(f, &region, &SingularParams::DEFAULT)
                    .unwrap()
                    .is_empty()
            );
        }
    }

    #[test]
    fn refuses_bad_params() {
        let region = disc(pt(0.0, 0.0), 20.0);
        let f = |_: Point| Some(Vector::new(1.0, 0.0));
        for s in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let p = SingularParams::DEFAULT.with_spacing_mm(s);
            assert!(matches!(
                singular_points(&f, &region, &p),
                Err(Error::InvalidParameter { .. })
            ));
        }
        let p = SingularParams::DEFAULT.with_spacing_mm(1e-5);
        assert!(matches!(
            singular_points(&f, &region, &p),
            Err(Error::GridTooLarge { .. })
        ));
        let p = SingularParams::DEFAULT.with_refine_levels(31);
        assert!(singular_points(&f, &region, &p).is_err());
    }
}
