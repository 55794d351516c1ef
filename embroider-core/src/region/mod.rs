//! Simple polygons with the queries the engine needs: containment, distance, closest point,
//! outward normal, arclength and segment crossing, all backed by a uniform edge grid.

mod edge_grid;
mod validate;

use crate::error::Error;
use crate::geom::{BBox, Point, Vector, closest_on_segment, cross, pt};
use edge_grid::EdgeGrid;
use validate::{collinear, find_self_intersection, inside_ring, segment_touch, shoelace};

/// A point on the outline of a [`Region`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutlinePoint {
    /// The point itself.
    pub point: Point,
    /// Index of the edge holding it (from vertex `edge` to `edge + 1`, wrapping).
    pub edge: usize,
    /// Parameter along that edge, in `[0, 1]`.
    pub t: f64,
    /// Arclength from vertex 0, in mm, in `[0, perimeter)`.
    pub s: f64,
    /// Distance from the query point, in mm (0 for arclength lookups).
    pub distance: f64,
}

/// Where a segment first meets the outline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutlineHit {
    /// Parameter along the query segment, in `[0, 1]`.
    pub t: f64,
    /// The point on the outline.
    pub at: OutlinePoint,
}

/// The area to embroider, in design millimetres: a simple polygon, the outline, minus
/// zero or more simple polygons inside it, the holes (section 4.6 of the paper asks for
/// holed regions to be split; we take them whole).
///
/// Invariants, established by [`Region::new`] and [`Region::with_holes`]: every ring (the
/// outline, each hole) has at least 3 vertices, all finite, no two consecutive vertices equal
/// (the last and first included), non-zero area, no two edges anywhere that cross or touch
/// except neighbours at their shared vertex, every hole strictly inside the outline and
/// outside every other hole. The outline is ordered so its shoelace area is positive (with y
/// down that is clockwise on screen), each hole the other way round, so for every edge
/// `a -> b` of any ring the outward normal (pointing out of the material: out of the
/// outline, into a hole) is `(b - a)` turned by -90 degrees, `(dy, -dx) / |b - a|`.
///
/// Edges are numbered over all rings, the outline's first: edge `i` runs from vertex `i` of
/// [`Region::ring_vertices`] to the next vertex of its own ring. Arclengths run over the
/// rings in that order, so `[0, perimeter)` covers the outline and then each hole.
#[derive(Debug, Clone)]
pub struct Region {
    /// Every ring's vertices, the outline's first, each ring in its normalised order.
    vertices: Vec<Point>,
    /// `rings[k]..rings[k + 1]` are ring `k`'s vertices; ring 0 is the outline.
    rings: Vec<usize>,
    /// `next[i]`: the vertex after `i` on its ring (edge `i` ends there).
    next: Vec<u32>,
    /// `cum[i]` is the arclength at vertex `i`; `cum[n]` the perimeter of all rings.
    cum: Vec<f64>,
    area: f64,
    bbox: BBox,
    /// Distances below this count as "on the outline" (relative to the region's size).
    eps: f64,
    grid: EdgeGrid,
}

impl Region {
    /// Validates an outline and builds its spatial index.
    ///
    /// The outline is implicitly closed: do not repeat the first vertex at the end.
    pub fn new(vertices: Vec<Point>) -> Result<Region, Error> {
        Region::with_holes(vertices, Vec::new())
    }

    /// Validates an outline with holes and builds the spatial index. Each ring is implicitly
    /// closed. Errors about a hole name it by its position in `holes`: [`Error::Hole`] for a
    /// hole that is not a simple polygon, [`Error::HoleCrossesOutline`],
    /// [`Error::HolesCross`], [`Error::HoleOutside`] and [`Error::HoleInHole`].
    pub fn with_holes(outline: Vec<Point>, holes: Vec<Vec<Point>>) -> Result<Region, Error> {
        let outline = normalise_ring(outline, true)?;
        let mut vertices = outline;
        let mut rings = vec![0, vertices.len()];
        for (hole, ring) in holes.into_iter().enumerate() {
            let ring = normalise_ring(ring, false).map_err(|source| Error::Hole {
                hole,
                source: Box::new(source),
            })?;
            vertices.extend(ring);
            rings.push(vertices.len());
        }
        let n = vertices.len();
        let mut next = Vec::with_capacity(n);
        for k in 0..rings.len() - 1 {
            let (lo, hi) = (rings[k], rings[k + 1]);
            next.extend((lo + 1..hi).map(|i| i as u32));
            next.push(lo as u32);
        }
        let ring_of = |e: usize| rings.partition_point(|&s| s <= e) - 1;
        if rings.len() > 2 {
            // Each ring is simple on its own; what is left is where two rings meet.
            if let Err(Error::SelfIntersection {
                first,
                second,
                x,
                y,
            }) = find_self_intersection(&vertices, &next)
            {
                let (a, b) = (ring_of(first), ring_of(second));
                return Err(if a == 0 {
                    Error::HoleCrossesOutline { hole: b - 1, x, y }
                } else {
                    Error::HolesCross {
                        first: a - 1,
                        second: b - 1,
                        x,
                        y,
                    }
                });
            }
        }
        let outer = &vertices[..rings[1]];
        let bbox = BBox::from_points(outer).expect("at least 3 vertices");
        let scale = bbox.longest_side();
        let eps = 1e-9 * (1.0 + scale);
        // No ring meets another, so one vertex tells on which side of a ring a whole other
        // ring lies. Both tests go through edge grids (row by row), so a region with many
        // holes is not quadratic in them: first the outline's own, then, every hole being
        // inside, the region's.
        if rings.len() > 2 {
            // The outline's part of the next-vertex table is its own.
            let outer_next = &next[..rings[1]];
            let outer_grid = EdgeGrid::build(outer, outer_next, bbox);
            for k in 1..rings.len() - 1 {
                let probe = vertices[rings[k]];
                if !bbox.contains(probe)
                    || !outer_grid.row_parity(probe, outer, outer_next, |_| true)
                {
                    return Err(Error::HoleOutside {
                        hole: k - 1,
                        x: probe.x,
                        y: probe.y,
                    });
                }
            }
        }
        let grid = EdgeGrid::build(&vertices, &next, bbox);
        let mut area = shoelace(outer);
        for k in 1..rings.len() - 1 {
            let ring = &vertices[rings[k]..rings[k + 1]];
            let probe = ring[0];
            let others = |e: usize| {
                let r = ring_of(e);
                r != 0 && r != k
            };
            if grid.row_parity(probe, &vertices, &next, others) {
                // Inside some other hole: which one (an error, so a plain scan will do).
                let other = (1..rings.len() - 1)
                    .find(|&j| j != k && inside_ring(&vertices[rings[j]..rings[j + 1]], probe))
                    .unwrap_or(k);
                return Err(Error::HoleInHole {
                    hole: k - 1,
                    other: other - 1,
                });
            }
            area += shoelace(ring);
        }
        let mut cum = Vec::with_capacity(n + 1);
        let mut acc = 0.0;
        cum.push(0.0);
        for i in 0..n {
            acc += (vertices[next[i] as usize] - vertices[i]).norm();
            cum.push(acc);
        }
        Ok(Region {
            vertices,
            rings,
            next,
            cum,
            area,
            bbox,
            eps,
            grid,
        })
    }

    /// The outline's vertices, positively oriented (see the type's documentation). The
    /// holes' vertices follow in [`Region::ring_vertices`].
    pub fn vertices(&self) -> &[Point] {
        &self.vertices[..self.rings[1]]
    }

    /// Every ring's vertices in edge order: the outline's, then each hole's.
    pub fn ring_vertices(&self) -> &[Point] {
        &self.vertices
    }

    /// The rings: the outline first, then the holes, each in its normalised order.
    pub fn rings(&self) -> impl ExactSizeIterator<Item = &[Point]> + '_ {
        self.rings.windows(2).map(|w| &self.vertices[w[0]..w[1]])
    }

    /// The holes, in the order given to [`Region::with_holes`], each oriented negatively.
    pub fn holes(&self) -> impl ExactSizeIterator<Item = &[Point]> + '_ {
        self.rings
            .windows(2)
            .skip(1)
            .map(|w| &self.vertices[w[0]..w[1]])
    }

    /// Number of holes.
    pub fn hole_count(&self) -> usize {
        self.rings.len() - 2
    }

    /// The vertex (and edge) indices of ring `k`: 0 the outline, `k + 1` hole `k`.
    pub fn ring_range(&self, k: usize) -> std::ops::Range<usize> {
        self.rings[k]..self.rings[k + 1]
    }

    /// The ring holding edge (or vertex) `i`: 0 for the outline, `k + 1` for hole `k`.
    pub fn ring_of_edge(&self, i: usize) -> usize {
        self.rings.partition_point(|&s| s <= i) - 1
    }

    /// Number of edges (and of vertices) over all rings.
    pub fn len(&self) -> usize {
        self.vertices.len()
    }

    /// Always false: a region has at least three vertices. Present for API symmetry.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Edge `i` as `(start, end)` (taken modulo [`Region::len`]).
    pub fn edge(&self, i: usize) -> (Point, Point) {
        let i = i % self.vertices.len();
        (self.vertices[i], self.vertices[self.next[i] as usize])
    }

    /// All edges, in order: the outline's, then each hole's.
    pub fn edges(&self) -> impl Iterator<Item = (Point, Point)> + '_ {
        (0..self.vertices.len()).map(|i| self.edge(i))
    }

    /// The enclosed area in mm^2 (positive, holes excluded).
    pub fn area(&self) -> f64 {
        self.area
    }

    /// The bounding box.
    pub fn bbox(&self) -> BBox {
        self.bbox
    }

    /// The length of all rings together in mm.
    pub fn perimeter(&self) -> f64 {
        self.cum[self.vertices.len()]
    }

    /// The tolerance in mm under which a point counts as lying on the outline.
    pub fn tolerance(&self) -> f64 {
        self.eps
    }

    /// The centroid of the enclosed area (holes excluded).
    pub fn centroid(&self) -> Point {
        let (mut cx, mut cy, mut a2) = (0.0, 0.0, 0.0);
        let o = self.vertices[0];
        for (p, q) in self.edges() {
            let (p, q) = (p - o, q - o);
            let c = cross(p, q);
            a2 += c;
            cx += (p.x + q.x) * c;
            cy += (p.y + q.y) * c;
        }
        pt(o.x + cx / (3.0 * a2), o.y + cy / (3.0 * a2))
    }

    /// The outward unit normal of edge `i`.
    pub fn edge_normal(&self, i: usize) -> Vector {
        let (a, b) = self.edge(i);
        let d = (b - a).normalize();
        Vector::new(d.y, -d.x)
    }

    /// The edge before edge `i` on its ring.
    fn prev_edge(&self, i: usize) -> usize {
        let k = self.ring_of_edge(i);
        if i == self.rings[k] {
            self.rings[k + 1] - 1
        } else {
            i - 1
        }
    }

    /// Whether `p` lies in the closed region (points within [`Region::tolerance`] of the
    /// outline count as inside).
    pub fn contains(&self, p: Point) -> bool {
        if !self.bbox.inflate(self.eps).contains(p) {
            return false;
        }
        match self.grid.cell_of(p) {
            Some(c) if self.grid.cell_edges(c).is_empty() => self.grid.status[c],
            Some(c) => {
                for &e in self.grid.cell_edges(c) {
                    let (a, b) = self.edge(e as usize);
                    let (_, q) = closest_on_segment(p, a, b);
                    if (p - q).norm() <= self.eps {
                        return true;
                    }
                }
                self.cell_parity(c, p)
            }
            None => self.ray_parity(p),
        }
    }

    /// Crossing-number test local to `p`'s cell `c`: the inside status of the cell's centre
    /// (from the row parities of [`EdgeGrid::build`]), toggled by every edge that crosses the
    /// path from the centre vertically to `p`'s height, then horizontally to `p`. Both legs
    /// lie in the cell, so only its edges count: a row crossed by many edges (the teeth of a
    /// comb) no longer makes each query scan them all.
    fn cell_parity(&self, c: usize, p: Point) -> bool {
        let g = &self.grid;
        let cx = g.origin.x + ((c % g.nx) as f64 + 0.5) * g.cell;
        let cy = g.origin.y + ((c / g.nx) as f64 + 0.5) * g.cell;
        let mut inside = g.status[c];
        for &e in g.cell_edges(c) {
            let (a, b) = self.edge(e as usize);
            // Vertical leg x = cx, from cy to p.y.
            if (a.x > cx) != (b.x > cx) {
                let y = a.y + (cx - a.x) / (b.x - a.x) * (b.y - a.y);
                if (y > p.y) != (y > cy) {
                    inside = !inside;
                }
            }
            // Horizontal leg y = p.y, from cx to p.x (the same half-open rule as the rays).
            if (a.y > p.y) != (b.y > p.y) {
                let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
                if (x > p.x) != (x > cx) {
                    inside = !inside;
                }
            }
        }
        inside
    }

    /// Crossing-number test against the edges of `p`'s grid row only.
    fn ray_parity(&self, p: Point) -> bool {
        let row = self.grid.row_of(p.y);
        let mut inside = false;
        for &e in self.grid.row_edges(row) {
            let (a, b) = self.edge(e as usize);
            if (a.y > p.y) != (b.y > p.y) {
                let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
                if x > p.x {
                    inside = !inside;
                }
            }
        }
        inside
    }

    /// The closest point of the outline to `p`.
    pub fn closest_point(&self, p: Point) -> OutlinePoint {
        let (edge, t, point, distance) = self.grid.nearest_edge(p, &self.vertices, &self.next);
        let (a, b) = self.edge(edge);
        OutlinePoint {
            point,
            edge,
            t,
            s: self.cum[edge] + t * (b - a).norm(),
            distance,
        }
    }

    /// Distance to the outline, negative inside and positive outside, in mm.
    pub fn signed_distance(&self, p: Point) -> f64 {
        let d = self.closest_point(p).distance;
        if self.contains(p) { -d } else { d }
    }

    /// The outward unit normal of the outline at the point closest to `p`. At a vertex it is
    /// the normalised sum of the two edge normals, so it is continuous around convex corners.
    pub fn outward_normal(&self, p: Point) -> Vector {
        let c = self.closest_point(p);
        let len = (self.edge(c.edge).1 - self.edge(c.edge).0).norm();
        let tol = self.eps / len.max(self.eps);
        let here = self.edge_normal(c.edge);
        let other = if c.t <= tol {
            Some(self.edge_normal(self.prev_edge(c.edge)))
        } else if c.t >= 1.0 - tol {
            Some(self.edge_normal(self.next[c.edge] as usize))
        } else {
            None
        };
        match other {
            Some(o) if (here + o).norm() > 1e-12 => (here + o).normalize(),
            _ => here,
        }
    }

    /// The point at arclength `s` from vertex 0 (taken modulo the perimeter), counting the
    /// rings in order (see the type's documentation).
    pub fn point_at(&self, s: f64) -> OutlinePoint {
        let per = self.perimeter();
        let s = s.rem_euclid(per);
        // First vertex whose arclength exceeds s, minus one.
        let edge = self.cum.partition_point(|&c| c <= s).saturating_sub(1);
        let edge = edge.min(self.vertices.len() - 1);
        let (a, b) = self.edge(edge);
        let len = self.cum[edge + 1] - self.cum[edge];
        let t = if len > 0.0 {
            ((s - self.cum[edge]) / len).clamp(0.0, 1.0)
        } else {
            0.0
        };
        OutlinePoint {
            point: a + (b - a) * t,
            edge,
            t,
            s,
            distance: 0.0,
        }
    }

    /// The arclength of vertex `i` (edge `i` starts there).
    pub fn arclength_at_vertex(&self, i: usize) -> f64 {
        self.cum[i % self.vertices.len()]
    }

    /// Whether both points lie in one cell of the edge grid that no edge touches: then the
    /// segment between them neither meets the outline nor changes side, and the answer is
    /// whether that cell is inside. `None` when they do not (ask [`Region::contains`] and
    /// [`Region::first_crossing`]). A constant-time answer for most short segments.
    #[inline]
    pub fn same_clear_cell(&self, a: Point, b: Point) -> Option<bool> {
        match (self.grid.cell_of(a), self.grid.cell_of(b)) {
            (Some(ca), Some(cb)) if ca == cb && self.grid.cell_edges(ca).is_empty() => {
                Some(self.grid.status[ca])
            }
            _ => None,
        }
    }

    /// For a step `a -> b` from a point `a` in the region: where it first meets the outline,
    /// or `None` when it stays inside. A step that ends outside without touching the outline
    /// (`a` a rounding error outside it) reports the outline point closest to `b`. This is
    /// the tracer's one query per step, with a fast path for steps inside one clear cell.
    pub fn clip_step(&self, a: Point, b: Point) -> Option<OutlineHit> {
        if self.same_clear_cell(a, b).is_some() {
            return None;
        }
        if let Some(hit) = self.first_crossing(a, b) {
            return Some(hit);
        }
        if self.contains(b) {
            return None;
        }
        Some(OutlineHit {
            t: 1.0,
            at: self.closest_point(b),
        })
    }

    /// Where the segment `a -> b` first meets the outline (smallest parameter along the
    /// segment), or `None` when it does not. Touching counts.
    pub fn first_crossing(&self, a: Point, b: Point) -> Option<OutlineHit> {
        if self.same_clear_cell(a, b).is_some() {
            return None;
        }
        let mut best: Option<(f64, usize, f64)> = None;
        self.grid.for_cells_on_segment(a, b, |cell| {
            for &e in self.grid.cell_edges(cell) {
                let e = e as usize;
                let (p, q) = self.edge(e);
                if let Some((s, t)) = segment_touch(a, b, p, q)
                    && best.is_none_or(|(bs, be, _)| s < bs || (s == bs && e < be))
                {
                    best = Some((s, e, t));
                }
            }
        });
        best.map(|(s, edge, t)| {
            let (p, q) = self.edge(edge);
            let point = p + (q - p) * t;
            OutlineHit {
                t: s,
                at: OutlinePoint {
                    point,
                    edge,
                    t,
                    s: self.cum[edge] + t * (q - p).norm(),
                    distance: (point - (a + (b - a) * s)).norm(),
                },
            }
        })
    }
}

/// Checks one ring on its own (finite, at least 3 distinct vertices, no repeated neighbours,
/// an area, no self-crossing) and orders it positively (`positive`, the outline) or
/// negatively (a hole), keeping vertex 0 first so messages and arclengths refer to the
/// user's vertex.
fn normalise_ring(vertices: Vec<Point>, positive: bool) -> Result<Vec<Point>, Error> {
    for (index, p) in vertices.iter().enumerate() {
        if !p.x.is_finite() || !p.y.is_finite() {
            return Err(Error::NonFinite {
                index,
                x: p.x,
                y: p.y,
            });
        }
    }
    let n = vertices.len();
    let mut distinct: Vec<Point> = vertices.clone();
    distinct.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    distinct.dedup();
    if distinct.len() < 3 {
        return Err(Error::TooFewVertices {
            count: distinct.len(),
        });
    }
    for i in 0..n {
        let prev = vertices[(i + n - 1) % n];
        if vertices[i] == prev {
            return Err(Error::RepeatedVertex {
                index: i,
                x: prev.x,
                y: prev.y,
            });
        }
    }
    let next: Vec<u32> = (0..n).map(|i| ((i + 1) % n) as u32).collect();
    let area = shoelace(&vertices);
    let bbox = BBox::from_points(&vertices).expect("at least 3 vertices");
    let scale = bbox.longest_side();
    if !(area.abs() > 1e-10 * scale * scale) {
        // A bow-tie's lobes cancel out: name the crossing rather than the area, unless
        // the outline is flat (every vertex on one line), where "no area" says it best.
        if !collinear(&vertices, 1e-10 * scale) {
            find_self_intersection(&vertices, &next)?;
        }
        return Err(Error::ZeroArea { area });
    }
    let mut vertices = vertices;
    if (area < 0.0) == positive {
        vertices[1..].reverse();
    }
    find_self_intersection(&vertices, &next)?;
    Ok(vertices)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Region {
        Region::new(vec![
            pt(0.0, 0.0),
            pt(10.0, 0.0),
            pt(10.0, 10.0),
            pt(0.0, 10.0),
        ])
        .unwrap()
    }

    #[test]
    fn orientation_is_normalised() {
        let r = Region::new(vec![
            pt(0.0, 0.0),
            pt(0.0, 10.0),
            pt(10.0, 10.0),
            pt(10.0, 0.0),
        ])
        .unwrap();
        assert_eq!(r.vertices()[0], pt(0.0, 0.0));
        assert!(shoelace(r.vertices()) > 0.0);
        assert_eq!(r.area(), 100.0);
        // Edge 0 runs along y = 0; outside is y < 0.
        assert_eq!(r.edge_normal(0), Vector::new(0.0, -1.0));
    }

    #[test]
    fn containment_and_distance() {
        let r = square();
        assert!(r.contains(pt(5.0, 5.0)));
        assert!(r.contains(pt(0.0, 5.0)));
        assert!(r.contains(pt(10.0, 10.0)));
        assert!(!r.contains(pt(10.1, 5.0)));
        assert!(!r.contains(pt(-5.0, -5.0)));
        assert!((r.signed_distance(pt(5.0, 2.0)) + 2.0).abs() < 1e-12);
        assert!((r.signed_distance(pt(13.0, 5.0)) - 3.0).abs() < 1e-12);
        assert!((r.signed_distance(pt(40.0, 50.0)) - 50.0).abs() < 1e-9);
        let n = r.outward_normal(pt(9.0, 5.0));
        assert!((n - Vector::new(1.0, 0.0)).norm() < 1e-12);
        let c = r.outward_normal(pt(11.0, 11.0));
        assert!((c - Vector::new(1.0, 1.0).normalize()).norm() < 1e-12);
        assert_eq!(r.centroid(), pt(5.0, 5.0));
    }

    #[test]
    fn arclength() {
        let r = square();
        assert_eq!(r.perimeter(), 40.0);
        let p = r.point_at(15.0);
        assert_eq!(p.edge, 1);
        assert_eq!(p.point, pt(10.0, 5.0));
        assert_eq!(r.point_at(40.0).point, pt(0.0, 0.0));
        let c = r.closest_point(pt(12.0, 5.0));
        assert!((c.s - 15.0).abs() < 1e-12);
    }

    #[test]
    fn crossing() {
        let r = square();
        let h = r.first_crossing(pt(5.0, 5.0), pt(15.0, 5.0)).unwrap();
        assert!((h.t - 0.5).abs() < 1e-12);
        assert_eq!(h.at.point, pt(10.0, 5.0));
        assert_eq!(h.at.edge, 1);
        assert!(r.first_crossing(pt(2.0, 2.0), pt(8.0, 8.0)).is_none());
        let h = r.first_crossing(pt(-5.0, 5.0), pt(15.0, 5.0)).unwrap();
        assert_eq!(h.at.point, pt(0.0, 5.0));
    }

    #[test]
    fn rejections() {
        let bow = Region::new(vec![
            pt(0.0, 0.0),
            pt(10.0, 10.0),
            pt(10.0, 0.0),
            pt(0.0, 10.0),
        ]);
        match bow {
            Err(Error::SelfIntersection { x, y, .. }) => {
                assert!((x - 5.0).abs() < 1e-9 && (y - 5.0).abs() < 1e-9)
            }
            other => panic!("{other:?}"),
        }
        let line = Region::new(vec![pt(0.0, 0.0), pt(1.0, 1.0), pt(2.0, 2.0)]);
        assert!(matches!(line, Err(Error::ZeroArea { .. })));
        let dup = Region::new(vec![pt(0.0, 0.0), pt(1.0, 0.0), pt(1.0, 0.0), pt(0.0, 1.0)]);
        assert!(matches!(dup, Err(Error::RepeatedVertex { index: 2, .. })));
        let two = Region::new(vec![pt(0.0, 0.0), pt(1.0, 0.0), pt(0.0, 0.0)]);
        assert!(matches!(two, Err(Error::TooFewVertices { count: 2 })));
        let nan = Region::new(vec![pt(0.0, 0.0), pt(f64::NAN, 0.0), pt(0.0, 1.0)]);
        assert!(matches!(nan, Err(Error::NonFinite { index: 1, .. })));
        // A vertex touching a non-adjacent edge.
        let touch = Region::new(vec![
            pt(0.0, 0.0),
            pt(10.0, 0.0),
            pt(10.0, 10.0),
            pt(5.0, 0.0),
            pt(0.0, 10.0),
        ]);
        assert!(matches!(touch, Err(Error::SelfIntersection { .. })));
        // A spike folding back along its own edge.
        let spike = Region::new(vec![
            pt(0.0, 0.0),
            pt(10.0, 0.0),
            pt(5.0, 0.0),
            pt(5.0, 5.0),
        ]);
        assert!(matches!(spike, Err(Error::SelfIntersection { .. })));
        let msg = bow.unwrap_err().to_string();
        assert!(
            msg.starts_with("outline crosses itself at (5.000, 5.000) mm"),
            "{msg}"
        );
    }

    fn square_ring(x0: f64, y0: f64, s: f64) -> Vec<Point> {
        vec![
            pt(x0, y0),
            pt(x0 + s, y0),
            pt(x0 + s, y0 + s),
            pt(x0, y0 + s),
        ]
    }

    /// A 10 mm square with a 4 mm square hole in the middle, the hole given in either order.
    #[test]
    fn a_hole_is_outside_and_its_outline_a_boundary() {
        for hole in [
            square_ring(3.0, 3.0, 4.0),
            square_ring(3.0, 3.0, 4.0).into_iter().rev().collect(),
        ] {
            let r = Region::with_holes(square_ring(0.0, 0.0, 10.0), vec![hole]).unwrap();
            assert_eq!(r.hole_count(), 1);
            assert_eq!(r.len(), 8);
            assert_eq!(r.vertices().len(), 4);
            assert!(shoelace(r.holes().next().unwrap()) < 0.0);
            assert_eq!(r.area(), 84.0);
            assert!((r.perimeter() - 56.0).abs() < 1e-12);
            assert!((r.centroid() - pt(5.0, 5.0)).norm() < 1e-12);
            assert!(r.contains(pt(1.0, 5.0)));
            assert!(!r.contains(pt(5.0, 5.0)));
            assert!(
                r.contains(pt(3.0, 5.0)),
                "the hole's outline belongs to the region"
            );
            // Inside the hole: 1 mm outside the region, its nearest boundary the hole's.
            assert!((r.signed_distance(pt(5.0, 4.0)) - 1.0).abs() < 1e-12);
            let c = r.closest_point(pt(5.0, 4.0));
            assert_eq!(r.ring_of_edge(c.edge), 1);
            assert_eq!(c.point, pt(5.0, 3.0));
            // Out of the material is into the hole: from (5, 2), down (+y).
            let n = r.outward_normal(pt(5.0, 2.5));
            assert!((n - Vector::new(0.0, 1.0)).norm() < 1e-12, "{n:?}");
            for i in 4..8 {
                let (a, b) = r.edge(i);
                let m = a + (b - a) * 0.5;
                assert!(!r.contains(m + r.edge_normal(i) * 0.1));
                assert!(r.contains(m - r.edge_normal(i) * 0.1));
            }
            // A step from the material into the hole stops on the hole's outline.
            let h = r.clip_step(pt(5.0, 1.0), pt(5.0, 5.0)).unwrap();
            assert_eq!(h.at.point, pt(5.0, 3.0));
            assert_eq!(r.ring_of_edge(h.at.edge), 1);
            assert!(r.first_crossing(pt(1.0, 1.0), pt(1.0, 9.0)).is_none());
            // Arclength continues from the outline onto the hole.
            let p = r.point_at(41.0);
            assert_eq!(r.ring_of_edge(p.edge), 1);
            assert!(r.point_at(40.0 + 16.0 - 1e-9).point.x - 3.0 < 1e-6);
            assert_eq!(r.arclength_at_vertex(4), 40.0);
        }
    }

    #[test]
    fn hole_rejections() {
        let outer = || square_ring(0.0, 0.0, 10.0);
        let err = |holes: Vec<Vec<Point>>| Region::with_holes(outer(), holes).unwrap_err();
        match err(vec![square_ring(8.0, 4.0, 4.0)]) {
            Error::HoleCrossesOutline { hole: 0, x, .. } => assert!((x - 10.0).abs() < 1e-9),
            other => panic!("{other:?}"),
        }
        // Touching the outline at a vertex counts as crossing.
        assert!(matches!(
            err(vec![vec![pt(2.0, 2.0), pt(10.0, 5.0), pt(2.0, 8.0)]]),
            Error::HoleCrossesOutline { hole: 0, .. }
        ));
        assert!(matches!(
            err(vec![square_ring(1.0, 1.0, 2.0), square_ring(2.0, 2.0, 3.0)]),
            Error::HolesCross {
                first: 0,
                second: 1,
                ..
            }
        ));
        assert!(matches!(
            err(vec![
                square_ring(1.0, 1.0, 2.0),
                square_ring(20.0, 1.0, 2.0)
            ]),
            Error::HoleOutside { hole: 1, .. }
        ));
        // A hole round the whole region is outside it too.
        assert!(matches!(
            err(vec![square_ring(-1.0, -1.0, 12.0)]),
            Error::HoleOutside { hole: 0, .. }
        ));
        assert!(matches!(
            err(vec![square_ring(1.0, 1.0, 6.0), square_ring(2.0, 2.0, 1.0)]),
            Error::HoleInHole { hole: 1, other: 0 }
        ));
        let bow = vec![pt(2.0, 2.0), pt(4.0, 4.0), pt(4.0, 2.0), pt(2.0, 4.0)];
        let e = err(vec![square_ring(6.0, 6.0, 1.0), bow]);
        assert!(
            matches!(&e, Error::Hole { hole: 1, source } if matches!(**source, Error::SelfIntersection { .. })),
            "{e:?}"
        );
        assert!(
            e.to_string()
                .starts_with("hole 1: outline crosses itself at (3.000, 3.000) mm"),
            "{e}"
        );
        let nan = vec![pt(2.0, 2.0), pt(f64::NAN, 2.0), pt(2.0, 4.0)];
        assert!(matches!(err(vec![nan]), Error::Hole { hole: 0, .. }));
    }

    /// A comb: the cell-local parity agrees with the row crossing count at points
    /// spread over teeth, gaps and spine.
    #[test]
    fn cell_parity_matches_the_row_parity_on_a_comb() {
        let teeth = 60;
        let mut v = Vec::new();
        for i in 0..teeth {
            v.push(pt(i as f64, 50.0));
            v.push(pt(i as f64 + 0.5, 0.0));
        }
        v.extend([
            pt(teeth as f64, 50.0),
            pt(teeth as f64, 100.0),
            pt(0.0, 100.0),
        ]);
        let r = Region::new(v).unwrap();
        let mut seed = 12345u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut inside = 0;
        for _ in 0..20_000 {
            let p = pt(next() * teeth as f64, next() * 100.0);
            let c = r.grid.cell_of(p).unwrap();
            assert_eq!(r.cell_parity(c, p), r.ray_parity(p), "at {p:?}");
            inside += usize::from(r.contains(p));
        }
        assert!(inside > 10_000 && inside < 20_000, "{inside}");
    }
}
