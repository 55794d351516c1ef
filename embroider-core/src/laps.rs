//! Closed flow round holes (beyond the paper, issue 16).
//!
//! The paper's lines start at sources (where `div Z > 0`, or where the flow enters through
//! the outline) and end at sinks or on the outline (section 3.1, Eq. 1). Flow that circles a
//! hole (strokes round a ring, or a whirl whose centre became a hole) crosses no outline and
//! may have no divergence at all: it needs closed lines, and no source makes them. Round a
//! hole, though, the number of lines is fixed by the flux of `Z = alpha v` through any cut
//! from the hole to the outline: the lines crossing a cut must be about `Int_cut Z . m ds`
//! of them (`m` the cut's normal), as for a piece of outline (Algorithm 2). So each hole
//! gets a cut (a straight segment from it to the nearest ring along its inward normal, the
//! one of 16 tried with the smallest flux), the crossings of the lines already traced are
//! counted along it in unit-mass leaves of that flux, and each leaf short of a line gets a
//! seed at its centre of mass, traced until it comes round to the cut again (a lap, ending
//! [`EndReason::Loop`]).

use crate::field::{DensityField, DirectionField};
use crate::geom::{Point, perp};
use crate::region::Region;
use crate::streamlines::Streamline;
use crate::trace::{Cut, EndReason, SourceKind, TraceParams, trace_to};

/// Cuts tried per hole (their starts evenly spaced along the hole's outline).
const CANDIDATES: usize = 16;

/// The lap lines `lines` lacks round each of the region's holes, appended to it; returns how
/// many were added. `h` is the sampling step along the cuts (the grid spacing).
pub(crate) fn add_laps<V, A>(
    region: &Region,
    direction: &V,
    density: &A,
    h: f64,
    params: &TraceParams,
    lines: &mut Vec<Streamline>,
) -> usize
where
    V: DirectionField + ?Sized,
    A: DensityField + ?Sized,
{
    let mut added = 0;
    for hole in 1..=region.hole_count() {
        let Some(cut) = best_cut(region, direction, density, h, hole) else {
            continue;
        };
        let c = cut.cut;
        for seed in seeds(&cut, lines) {
            let (mut points, mut end) = trace_to(region, direction, seed, false, params, Some(&c));
            if end != EndReason::Loop {
                // Not a closed lap (the flow spirals out to the outline, say): the seed is
                // mid-line, so trace it backwards too and join the halves.
                let back = |p: Point| direction.direction(p).map(|v| -v);
                let rc = Cut {
                    normal: -c.normal,
                    ..c
                };
                let (before, b_end) = trace_to(region, &back, seed, false, params, Some(&rc));
                if before.len() >= 2 {
                    let mut joined: Vec<Point> = before.into_iter().rev().collect();
                    joined.extend_from_slice(&points[1..]);
                    points = joined;
                    if b_end == EndReason::Loop {
                        end = EndReason::Loop;
                    }
                }
            }
            if points.len() >= 2 {
                lines.push(Streamline {
                    points,
                    source: SourceKind::Lap,
                    end,
                });
                added += 1;
            }
        }
    }
    added
}

/// A cut and the flux through it, sampled.
struct CutFlux {
    /// The cut, its normal turned so the flux through it is positive.
    cut: Cut,
    /// Sample positions along the cut (distance from `a`, mm) and the mass of lines crossing
    /// each sample's piece along `normal` (flux the other way counts nothing).
    samples: Vec<(f64, f64)>,
}

/// The cut of hole `hole` (ring index, 1 for the first hole) with the smallest flux, or
/// `None` when it carries under half a line. The smallest: where the density changes along
/// the flow, sources and sinks add and remove lines between the cuts (their lines cross
/// some cuts and not others), and the laps are the lines every cut needs, the least flux
/// round the hole; filled at the largest, they would run too dense everywhere else.
fn best_cut<V, A>(
    region: &Region,
    direction: &V,
    density: &A,
    h: f64,
    hole: usize,
) -> Option<CutFlux>
where
    V: DirectionField + ?Sized,
    A: DensityField + ?Sized,
{
    let ring = region.ring_range(hole);
    let s0 = region.arclength_at_vertex(ring.start);
    let len = ring
        .map(|i| {
            let (a, b) = region.edge(i);
            (b - a).norm()
        })
        .sum::<f64>();
    let reach = 2.0 * (region.bbox().width() + region.bbox().height());
    let nudge = 1e-6 * (1.0 + region.bbox().longest_side());
    let mut best: Option<(f64, CutFlux)> = None;
    for j in 0..CANDIDATES {
        let at = region.point_at(s0 + len * (j as f64 + 0.5) / CANDIDATES as f64);
        // Into the material: against the edge's outward normal (which points into the hole).
        let d = -region.edge_normal(at.edge);
        let a = at.point;
        let Some(hit) = region.first_crossing(a + d * nudge, a + d * reach) else {
            continue;
        };
        let b = hit.at.point;
        let length = (b - a).norm();
        if length <= 2.0 * nudge {
            continue;
        }
        let m = perp(d);
        let k = (length / (0.5 * h)).ceil().max(1.0) as usize;
        let piece = length / k as f64;
        let mut flux = 0.0;
        let mut z = Vec::with_capacity(k);
        for q in 0..k {
            let s = (q as f64 + 0.5) * piece;
            let p = a + d * s;
            let f = match (direction.direction(p), density.density(p)) {
                (Some(v), Some(alpha)) if alpha.is_finite() && alpha > 0.0 => alpha * v.dot(&m),
                _ => 0.0,
            };
            flux += f * piece;
            z.push((s, f));
        }
        if best.as_ref().is_none_or(|(f, _)| flux.abs() < *f) {
            let sign = if flux < 0.0 { -1.0 } else { 1.0 };
            let samples = z
                .into_iter()
                .map(|(s, f)| (s, (sign * f).max(0.0) * piece))
                .collect();
            best = Some((
                flux.abs(),
                CutFlux {
                    cut: Cut {
                        a,
                        b,
                        normal: m * sign,
                    },
                    samples,
                },
            ));
        }
    }
    best.filter(|(f, _)| *f >= 0.5).map(|(_, c)| c)
}

/// Seeds along the cut where the lines crossing it fall short of its flux: the cut's mass
/// in unit leaves, each crossing (along the normal) counted in its leaf, and a seed at the
/// centre of mass of each leaf left short, carrying any surplus or deficit to the next.
fn seeds(flux: &CutFlux, lines: &[Streamline]) -> Vec<Point> {
    let cut = &flux.cut;
    let total: f64 = flux.samples.iter().map(|s| s.1).sum();
    let count = total.round() as usize;
    if count == 0 {
        return Vec::new();
    }
    let unit = total / count as f64;
    let length = (cut.b - cut.a).norm();
    let dir = (cut.b - cut.a) / length;
    // Each leaf's centre of mass and upper end, in distance along the cut; the last leaf
    // takes what rounding leaves.
    let mut centres = Vec::with_capacity(count);
    let mut bounds = Vec::with_capacity(count);
    let (mut filled, mut moment) = (0.0, 0.0);
    for &(s, mut w) in &flux.samples {
        while w > 0.0 {
            let last = centres.len() + 1 == count;
            let take = if last { w } else { w.min(unit - filled) };
            moment += take * s;
            filled += take;
            w -= take;
            if !last && filled >= unit * (1.0 - 1e-12) {
                centres.push(moment / filled);
                bounds.push(s);
                (filled, moment) = (0.0, 0.0);
            }
        }
    }
    if filled > 0.0 {
        centres.push(moment / filled);
        bounds.push(length);
    }
    // Crossings of the lines so far, by leaf.
    let mut crossed = vec![0usize; centres.len()];
    let (lo, hi) = (cut.a.inf(&cut.b), cut.a.sup(&cut.b));
    // Half-open in the side of the cut, with a tolerance: a lap starts on the cut and ends
    // on it, and counts once (where it comes back).
    let eps = 1e-9 * (1.0 + length);
    let side = |p: Point| (p - cut.a).dot(&cut.normal);
    for line in lines {
        for w in line.points.windows(2) {
            let (p, q) = (w[0], w[1]);
            if p.x.max(q.x) < lo.x
                || p.x.min(q.x) > hi.x
                || p.y.max(q.y) < lo.y
                || p.y.min(q.y) > hi.y
            {
                continue;
            }
            let (sp, sq) = (side(p), side(q));
            if !(sp < -eps && sq >= -eps) {
                continue;
            }
            let t = (p + (q - p) * (-sp / (sq - sp)) - cut.a).dot(&dir);
            if (0.0..=length).contains(&t) {
                let leaf = bounds.partition_point(|&b| b < t).min(crossed.len() - 1);
                crossed[leaf] += 1;
            }
        }
    }
    let mut out = Vec::new();
    let mut balance = 0i64;
    for (leaf, &c) in centres.iter().enumerate() {
        balance += 1 - crossed[leaf] as i64;
        if balance > 0 {
            out.push(cut.a + dir * c);
            balance -= 1;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::{Vector, pt};

    fn ring(c: Point, r: f64, n: usize) -> Vec<Point> {
        (0..n)
            .map(|k| {
                let t = std::f64::consts::TAU * k as f64 / n as f64;
                pt(c.x + r * t.cos(), c.y + r * t.sin())
            })
            .collect()
    }

    /// A vortex round a hole: no divergence, so no source, but as many laps as the flux
    /// through a radius says, evenly spaced, each closing on itself.
    #[test]
    fn a_vortex_round_a_hole_gets_its_laps() {
        let c = pt(20.0, 20.0);
        let region = Region::with_holes(ring(c, 15.0, 96), vec![ring(c, 3.0, 48)]).unwrap();
        let dir = |p: Point| {
            let r = p - c;
            (r.norm() > 1e-9).then(|| Vector::new(-r.y, r.x) / r.norm())
        };
        let alpha = 2.0; // lines per mm
        let den = |_: Point| Some(alpha);
        let params = TraceParams::new(0.2, 400.0);
        let mut lines = Vec::new();
        let added = add_laps(&region, &dir, &den, 0.4, &params, &mut lines);
        // 12 mm of radius at 2 lines/mm, less a little where the polygons cut the circles.
        assert!((22..=24).contains(&added), "{added}");
        let mut radii: Vec<f64> = lines
            .iter()
            .map(|l| {
                assert_eq!(l.end, EndReason::Loop);
                assert_eq!(l.source, SourceKind::Lap);
                let first = l.points[0];
                let last = *l.points.last().unwrap();
                assert!((first - last).norm() < 0.2, "{first:?} {last:?}");
                (first - c).norm()
            })
            .collect();
        radii.sort_by(f64::total_cmp);
        for w in radii.windows(2) {
            assert!((w[1] - w[0] - 0.5).abs() < 0.05, "{radii:?}");
        }
        // Run again with the laps present: nothing more is needed.
        assert_eq!(add_laps(&region, &dir, &den, 0.4, &params, &mut lines), 0);
    }

    /// Radial flow out of a hole crosses every cut along it: no laps.
    #[test]
    fn radial_flow_gets_no_laps() {
        let c = pt(20.0, 20.0);
        let region = Region::with_holes(ring(c, 15.0, 96), vec![ring(c, 3.0, 48)]).unwrap();
        let dir = |p: Point| {
            let r = p - c;
            (r.norm() > 1e-9).then(|| r / r.norm())
        };
        let den = |_: Point| Some(2.0);
        let mut lines = Vec::new();
        let params = TraceParams::new(0.2, 400.0);
        assert_eq!(add_laps(&region, &dir, &den, 0.4, &params, &mut lines), 0);
    }
}
