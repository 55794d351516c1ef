//! Singular points of the direction field (beyond the paper, issue 16; its section 4.6 says
//! such fields "are not supported"): a small disc round each becomes a hole of the
//! foreground, so its lines start, end or circle at the disc's edge instead of piling up
//! or turning into diamonds at the centre (the engine's laps close the flow round it), and
//! a small dot of the layer's thread, at the layer's density, covers the disc.

use embroider_core::{DensityField, DirectionField, Point, Region, SingularPoint, Vector};

/// The disc's radius in thread widths: wide enough that the lines round it are no longer
/// turning sharply (at `3 b` a circle of lines 0.4 mm apart holds three turns), narrow
/// enough that the spiral in it stays a dot.
const RADIUS_THREADS: f64 = 3.0;
/// The disc's radius bounds, mm: the "1 to 2 mm".
const RADIUS_MM: (f64, f64) = (1.0, 2.0);

/// A disc cut out of the foreground round a singular point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Disc {
    pub(crate) centre: Point,
    pub(crate) radius: f64,
}

/// The foreground's region with a disc cut round each singular point, and the discs.
#[derive(Debug, Clone)]
pub(crate) struct SingularCut {
    pub(crate) region: Region,
    pub(crate) discs: Vec<Disc>,
}

/// The discs round `points` in `region` at thread width `b`, each shrunk to keep a thread
/// width from the outline, the holes and its neighbours (half the distance between two
/// points each), and left out below one thread width of radius: `None` when there is no
/// disc.
pub(crate) fn singular_cut(
    region: &Region,
    points: &[SingularPoint],
    b: f64,
) -> Option<SingularCut> {
    let want = (RADIUS_THREADS * b).clamp(RADIUS_MM.0, RADIUS_MM.1);
    let mut discs = Vec::new();
    for (i, p) in points.iter().enumerate() {
        let c = p.position;
        if !region.contains(c) {
            continue;
        }
        let mut r = want.min(region.closest_point(c).distance - b);
        for (j, q) in points.iter().enumerate() {
            if i != j {
                r = r.min(0.5 * ((q.position - c).norm() - b));
            }
        }
        if r >= b {
            discs.push(Disc {
                centre: c,
                radius: r,
            });
        }
    }
    if discs.is_empty() {
        return None;
    }
    let mut holes: Vec<Vec<Point>> = region.holes().map(<[Point]>::to_vec).collect();
    holes.extend(discs.iter().map(|d| disc_polygon(d, b)));
    // The margins above keep every disc clear of the rings; should rounding still make one
    // touch, the foreground goes without discs rather than fail.
    let region = Region::with_holes(region.vertices().to_vec(), holes).ok()?;
    Some(SingularCut { region, discs })
}

/// The disc as a polygon whose edges are at most half a thread width long (the polygon is
/// inscribed: its edges lie within `b^2 / (32 r)` of the circle).
fn disc_polygon(d: &Disc, b: f64) -> Vec<Point> {
    let n = polygon_sides(d, b);
    (0..n)
        .map(|k| {
            let t = std::f64::consts::TAU * k as f64 / n as f64;
            d.centre + Vector::new(t.cos(), t.sin()) * d.radius
        })
        .collect()
}

/// The number of sides of [`disc_polygon`].
fn polygon_sides(d: &Disc, b: f64) -> usize {
    ((std::f64::consts::TAU * d.radius / (0.5 * b)).ceil() as usize).max(16)
}

/// The dots covering the discs, one line each: chords of the disc `1 / alpha` apart
/// (`alpha` the layer's density just outside it, the count across the diameter rounded),
/// each ending half a thread width inside the circle, joined end to end along the rim (a
/// small fill of straight stitches, as a satin dot is sewn). Its thread length is about
/// `pi R^2 alpha`, the tone's coverage of the disc, and its stitches are as long as the
/// chords: a spiral there needs short stitches for its tight turns, which pile needle
/// holes up at the centre. The chords run along the field at the disc's rim on the +x
/// side (a singular point has no direction of its own). A disc whose tone asks for under
/// half a line across its diameter gets none. Each dot starts on the rim, at a vertex of the
/// disc's polygon (see [`disc_polygon`]).
pub(crate) fn dot_lines<V, A>(discs: &[Disc], direction: &V, density: &A, b: f64) -> Vec<Vec<Point>>
where
    V: DirectionField + ?Sized,
    A: DensityField + ?Sized,
{
    let mut out = Vec::new();
    for d in discs {
        let (mut alpha, mut n) = (0.0, 0);
        for k in 0..16 {
            let t = std::f64::consts::TAU * k as f64 / 16.0;
            // The density just outside the disc, where the lines round it are.
            let p = d.centre + Vector::new(t.cos(), t.sin()) * (d.radius + 0.5 * b);
            if let Some(a) = density.density(p).filter(|a| a.is_finite() && *a > 0.0) {
                alpha += a;
                n += 1;
            }
        }
        if n == 0 {
            continue;
        }
        let alpha = alpha / f64::from(n);
        let count = (2.0 * d.radius * alpha).round() as usize;
        if count == 0 {
            continue;
        }
        let u = direction
            .direction(d.centre + Vector::new(d.radius, 0.0))
            .filter(|v| v.norm() > 0.0)
            .map_or(Vector::new(1.0, 0.0), |v| v.normalize());
        let across = Vector::new(-u.y, u.x);
        let pitch = 2.0 * d.radius / count as f64;
        let mut pts = Vec::with_capacity(2 * count);
        for j in 0..count {
            let y = -d.radius + (j as f64 + 0.5) * pitch;
            let half = ((d.radius * d.radius - y * y).max(0.0).sqrt() - 0.5 * b).max(0.0);
            let sign = if j % 2 == 0 { 1.0 } else { -1.0 };
            let mid = d.centre + across * y;
            pts.push(mid - u * (sign * half));
            pts.push(mid + u * (sign * half));
        }
        // In from the rim: a vertex of the disc's polygon, on the foreground's outline, so
        // the joiner can reach the dot without a connector across the disc.
        if let Some(&first) = pts.first() {
            let n = polygon_sides(d, b) as f64;
            let a = (first - d.centre).y.atan2((first - d.centre).x);
            let k = (a / std::f64::consts::TAU * n).round();
            let t = std::f64::consts::TAU * k / n;
            pts.insert(0, d.centre + Vector::new(t.cos(), t.sin()) * d.radius);
        }
        pts.dedup();
        if pts.len() >= 2 {
            out.push(pts);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use embroider_core::{SingularKind, pt};

    fn point(x: f64, y: f64) -> SingularPoint {
        SingularPoint {
            position: pt(x, y),
            index: 1,
            kind: SingularKind::Vortex,
            cells: 1,
        }
    }

    fn square() -> Region {
        Region::new(vec![
            pt(0.0, 0.0),
            pt(20.0, 0.0),
            pt(20.0, 20.0),
            pt(0.0, 20.0),
        ])
        .unwrap()
    }

    #[test]
    fn discs_keep_clear_of_the_outline_and_each_other() {
        let b = 0.4;
        let cut = singular_cut(&square(), &[point(10.0, 10.0)], b).unwrap();
        assert_eq!(cut.discs.len(), 1);
        assert_eq!(cut.discs[0].centre, pt(10.0, 10.0));
        assert!((cut.discs[0].radius - 1.2).abs() < 1e-12);
        assert_eq!(cut.region.hole_count(), 1);
        assert!(!cut.region.contains(pt(10.0, 10.0)));
        assert!((cut.region.area() - (400.0 - std::f64::consts::PI * 1.44)).abs() < 0.05);
        // Near the outline: shrunk to a thread width off it; too near: none.
        let cut = singular_cut(&square(), &[point(1.0, 10.0), point(0.3, 3.0)], b).unwrap();
        assert_eq!(cut.discs.len(), 1);
        assert!((cut.discs[0].radius - 0.6).abs() < 1e-12);
        // Two points 2 mm apart share the room between them.
        let cut = singular_cut(&square(), &[point(9.0, 10.0), point(11.0, 10.0)], b).unwrap();
        assert!(cut.discs.iter().all(|d| (d.radius - 0.8).abs() < 1e-12));
        assert!(singular_cut(&square(), &[], b).is_none());
    }

    #[test]
    fn the_dot_covers_the_disc_at_the_tone() {
        let b = 0.4;
        let d = Disc {
            centre: pt(10.0, 10.0),
            radius: 1.2,
        };
        let c = d.centre;
        let whirl = move |p: Point| {
            let r = p - c;
            Some(Vector::new(r.y, -r.x) / r.norm())
        };
        for alpha in [1.0, 1.8, 2.5] {
            let lines = dot_lines(&[d], &whirl, &|_: Point| Some(alpha), b);
            assert_eq!(lines.len(), 1);
            let line = &lines[0];
            let len: f64 = line.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
            let want = std::f64::consts::PI * d.radius * d.radius * alpha;
            assert!(
                (len / want - 1.0).abs() < 0.3,
                "alpha {alpha}: {len} vs {want}"
            );
            // In from the rim, then inside the disc, each chord stopping short of the circle.
            assert!(((line[0] - c).norm() - d.radius).abs() < 1e-9);
            assert!(
                line[1..]
                    .iter()
                    .all(|p| (p - c).norm() < d.radius - 0.1 * b)
            );
            // The chords run along the field at (c.x + r, c.y): vertical.
            let chord = line[2] - line[1];
            assert!(chord.x.abs() < 1e-9 && chord.y.abs() > 0.5, "{chord:?}");
        }
        // Under half a line across the diameter: no dot.
        assert!(dot_lines(&[d], &whirl, &|_: Point| Some(0.2), b).is_empty());
    }
}
