//! The checks [`Region::new`](super::Region::new) makes of an outline (area, collinearity,
//! self-intersection), and the segment contact test they share with the crossing queries.

use crate::error::Error;
use crate::geom::{BBox, Point, cross, orient};

/// Whether every vertex lies within `tol` of the line through the two that are farthest
/// apart along the longer axis.
pub(super) fn collinear(v: &[Point], tol: f64) -> bool {
    let bbox = BBox::from_points(v).expect("non-empty");
    let axis = usize::from(bbox.height() > bbox.width());
    let a = *v
        .iter()
        .min_by(|p, q| p[axis].total_cmp(&q[axis]))
        .expect("non-empty");
    let b = *v
        .iter()
        .max_by(|p, q| p[axis].total_cmp(&q[axis]))
        .expect("non-empty");
    let len = (b - a).norm();
    len == 0.0 || v.iter().all(|&p| (orient(a, b, p) / len).abs() <= tol)
}

/// The shoelace signed area (positive for x-right/y-up counter-clockwise order).
pub(super) fn shoelace(v: &[Point]) -> f64 {
    let n = v.len();
    let o = v[0];
    let mut a2 = 0.0;
    for i in 0..n {
        a2 += cross(v[i] - o, v[(i + 1) % n] - o);
    }
    0.5 * a2
}

/// Where segments `a-b` and `p-q` share a point, as parameters along each; collinear overlaps
/// report the overlap's point nearest to `a`.
pub(super) fn segment_touch(a: Point, b: Point, p: Point, q: Point) -> Option<(f64, f64)> {
    let d1 = orient(p, q, a);
    let d2 = orient(p, q, b);
    let d3 = orient(a, b, p);
    let d4 = orient(a, b, q);
    if d1 == 0.0 && d2 == 0.0 {
        // Collinear: project everything on a-b.
        let ab = b - a;
        let l2 = ab.norm_squared();
        let pq = q - p;
        let lpq = pq.norm_squared();
        if l2 == 0.0 || lpq == 0.0 {
            return None;
        }
        let tp = (p - a).dot(&ab) / l2;
        let tq = (q - a).dot(&ab) / l2;
        let (lo, hi) = (tp.min(tq), tp.max(tq));
        if hi < 0.0 || lo > 1.0 {
            return None;
        }
        let s = lo.max(0.0);
        let x = a + ab * s;
        let t = ((x - p).dot(&pq) / lpq).clamp(0.0, 1.0);
        return Some((s, t));
    }
    if (d1 > 0.0 && d2 > 0.0) || (d1 < 0.0 && d2 < 0.0) {
        return None;
    }
    if (d3 > 0.0 && d4 > 0.0) || (d3 < 0.0 && d4 < 0.0) {
        return None;
    }
    // Proper crossing or an endpoint touching the other segment.
    let s = if d1 == d2 { 0.0 } else { d1 / (d1 - d2) };
    let t = if d3 == d4 { 0.0 } else { d3 / (d3 - d4) };
    Some((s.clamp(0.0, 1.0), t.clamp(0.0, 1.0)))
}

/// Rejects rings whose edges cross or touch (a sweep over edges sorted by smallest x). Edge
/// `i` runs from `v[i]` to `v[next[i]]`; edges of several rings may be given at once, and
/// only neighbours on one ring may share their common vertex.
pub(super) fn find_self_intersection(v: &[Point], next: &[u32]) -> Result<(), Error> {
    let n = v.len();
    let nx = |i: usize| next[i] as usize;
    let edge = |i: usize| (v[i], v[nx(i)]);
    let mut order: Vec<usize> = (0..n).collect();
    let xmin = |i: usize| v[i].x.min(v[nx(i)].x);
    order.sort_by(|&i, &j| xmin(i).total_cmp(&xmin(j)).then(i.cmp(&j)));
    for (k, &i) in order.iter().enumerate() {
        let (a, b) = edge(i);
        let xmax = a.x.max(b.x);
        let (ylo, yhi) = (a.y.min(b.y), a.y.max(b.y));
        for &j in &order[k + 1..] {
            if xmin(j) > xmax {
                break;
            }
            let (p, q) = edge(j);
            if p.y.min(q.y) > yhi || p.y.max(q.y) < ylo {
                continue;
            }
            let (first, second) = (i.min(j), i.max(j));
            // `before` ends where `after` starts.
            let pair = if nx(first) == second {
                Some((first, second))
            } else if nx(second) == first {
                Some((second, first))
            } else {
                None
            };
            if let Some((before, after)) = pair {
                // Neighbours share one vertex; they may only overlap beyond it when they are
                // collinear and fold back (a spike).
                let (x, shared, y) = (v[before], v[after], v[nx(after)]);
                if orient(x, shared, y) == 0.0 && (x - shared).dot(&(y - shared)) > 0.0 {
                    let near = if (x - shared).norm() < (y - shared).norm() {
                        x
                    } else {
                        y
                    };
                    return Err(Error::SelfIntersection {
                        first,
                        second,
                        x: near.x,
                        y: near.y,
                    });
                }
                continue;
            }
            if let Some((s, _)) = segment_touch(a, b, p, q) {
                let at = a + (b - a) * s;
                return Err(Error::SelfIntersection {
                    first,
                    second,
                    x: at.x,
                    y: at.y,
                });
            }
        }
    }
    Ok(())
}

/// Whether `p` lies inside the closed polygon `ring` (crossing number; for a point known not
/// to lie on the ring).
pub(super) fn inside_ring(ring: &[Point], p: Point) -> bool {
    let n = ring.len();
    let mut inside = false;
    for i in 0..n {
        let (a, b) = (ring[i], ring[(i + 1) % n]);
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
            if x > p.x {
                inside = !inside;
            }
        }
    }
    inside
}
