//! The constrained Delaunay triangulation over streamline vertices (paper section 3.4,
//! Figure 8): every streamline segment is a constraint, and the other edges joining two
//! different lines are the candidate density edges `D`.

use crate::error::Error;
use crate::geom::Point;
use spade::handles::FixedVertexHandle;
use spade::{
    ConstrainedDelaunayTriangulation, HasPosition, Intersection, LineIntersectionIterator,
    Triangulation as _,
};

/// A vertex of a streamline: line index and position along it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct VertexRef {
    /// The line.
    pub line: u32,
    /// The vertex's index in that line.
    pub index: u32,
}

/// The triangulation's edges, by kind.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LineTriangulation {
    /// All vertices, line by line (`offsets[l]..offsets[l + 1]` are line `l`'s).
    pub vertices: Vec<VertexRef>,
    /// Where each line's vertices start in `vertices`; one more entry than lines.
    pub offsets: Vec<usize>,
    /// Edges of the triangulation that join two different lines, as indices into
    /// `vertices` (smaller first), sorted. Not yet filtered for density.
    pub cross_edges: Vec<(u32, u32)>,
    /// Vertices left out of the triangulation because they (nearly) coincide with a vertex
    /// already in it.
    pub merged: usize,
    /// Streamline segments that could not be made constraints because they cross another
    /// line's segment.
    pub skipped_constraints: usize,
}

impl LineTriangulation {
    /// The flat index of `line`'s vertex `index`.
    pub fn flat(&self, line: usize, index: usize) -> usize {
        self.offsets[line] + index
    }
}

#[derive(Debug, Clone, Copy)]
struct Vtx {
    p: spade::Point2<f64>,
    id: u32,
}

impl HasPosition for Vtx {
    type Scalar = f64;
    fn position(&self) -> spade::Point2<f64> {
        self.p
    }
}

/// Triangulates the vertices of `lines` with every segment as a constraint.
///
/// Never panics on awkward input: a vertex at the position of one already in the
/// triangulation is left out (it stays an unknown of the regulariser but takes no part in
/// density edges), segments shorter than `merge_tolerance` are not constraints, and a segment
/// that would cross an existing constraint (lines touching or crossing) is skipped rather
/// than forced, with both counted in the result.
///
/// One triangulation, not two: the plain Delaunay triangulation of the vertices is built in
/// bulk, the streamline segments already among its edges (nearly all: the vertices along a
/// line are closer than the lines are apart) are found in one pass over the edges, and only
/// the others are inserted, each unless it crosses a segment. The result is the constrained
/// Delaunay triangulation either way. Building the plain triangulation first and, when a segment was missing (at
/// 400 mm always), the constrained one in bulk from scratch cost 2.5 times as much
/// (issue 17, docs/benchmarks.md).
pub fn triangulate_lines(
    lines: &[Vec<Point>],
    merge_tolerance: f64,
) -> Result<LineTriangulation, Error> {
    let (vertices, offsets) = flat_vertices(lines);
    let input = spade_input(lines, &vertices)?;
    let mut cdt = ConstrainedDelaunayTriangulation::<Vtx>::bulk_load(input).map_err(|_| {
        Error::Triangulation {
            reason: "the streamline vertices cannot be triangulated (huge coordinates)",
        }
    })?;
    // Vertices that coincide with one already in the triangulation are left out by spade;
    // their segments attach to the vertex kept at their position.
    let merged = vertices.len() - cdt.num_vertices();
    let mut handle: Vec<Option<FixedVertexHandle>> = vec![None; vertices.len()];
    for v in cdt.vertices() {
        handle[v.data().id as usize] = Some(v.fix());
    }
    if merged > 0 {
        for (k, h) in handle.iter_mut().enumerate() {
            if h.is_none() {
                let v = vertices[k];
                let p = lines[v.line as usize][v.index as usize];
                *h = cdt
                    .locate_vertex(spade::Point2::new(p.x, p.y))
                    .map(|v| v.fix());
            }
        }
    }
    // Flat vertices `a` and `b` are neighbours on a line: their edge is a segment.
    let is_segment = |a: u32, b: u32| {
        let (a, b) = (a.min(b), a.max(b));
        b == a + 1 && vertices[a as usize].line == vertices[b as usize].line
    };
    // present[k]: the segment from flat vertex k to k + 1 is an edge already; one pass over
    // the edges, in memory order (a lookup per segment cost twice as much).
    let mut present = vec![false; vertices.len()];
    for e in cdt.undirected_edges() {
        let [a, b] = e.vertices();
        let (a, b) = (a.data().id, b.data().id);
        if is_segment(a, b) {
            present[a.min(b) as usize] = true;
        }
    }
    let mut skipped = 0;
    for (l, line) in lines.iter().enumerate() {
        for k in 0..line.len().saturating_sub(1) {
            let at = offsets[l] + k;
            if present[at] || (line[k + 1] - line[k]).norm() <= merge_tolerance.max(0.0) {
                continue;
            }
            let (Some(a), Some(b)) = (handle[at], handle[at + 1]) else {
                continue;
            };
            if a == b || cdt.get_edge_from_neighbors(a, b).is_some() {
                continue;
            }
            // Skipped, as spade's constrained bulk load skips a constraint crossing one
            // already in: here every segment counts (present or inserted), as a missing one
            // must not flip a present one away.
            let crosses = LineIntersectionIterator::new_from_handles(&cdt, a, b).any(|x| {
                matches!(x, Intersection::EdgeIntersection(e)
                if e.is_constraint_edge() || {
                    let [p, q] = e.vertices();
                    is_segment(p.data().id, q.data().id)
                })
            });
            if crosses || cdt.try_add_constraint(a, b).is_empty() {
                skipped += 1;
            }
        }
    }
    let mut cross_edges: Vec<(u32, u32)> = Vec::with_capacity(2 * vertices.len());
    for e in cdt.undirected_edges() {
        if cdt.is_constraint_edge(e.fix()) {
            continue;
        }
        let [a, b] = e.vertices();
        let (a, b) = (a.data().id, b.data().id);
        if vertices[a as usize].line != vertices[b as usize].line {
            cross_edges.push((a.min(b), a.max(b)));
        }
    }
    cross_edges.sort_unstable();
    Ok(LineTriangulation {
        vertices,
        offsets,
        cross_edges,
        merged,
        skipped_constraints: skipped,
    })
}

/// Every vertex of `lines`, line by line, and where each line's start (one more entry than
/// lines).
fn flat_vertices(lines: &[Vec<Point>]) -> (Vec<VertexRef>, Vec<usize>) {
    let mut vertices = Vec::new();
    let mut offsets = Vec::with_capacity(lines.len() + 1);
    for (l, line) in lines.iter().enumerate() {
        offsets.push(vertices.len());
        for k in 0..line.len() {
            vertices.push(VertexRef {
                line: l as u32,
                index: k as u32,
            });
        }
    }
    offsets.push(vertices.len());
    (vertices, offsets)
}

/// spade's vertices, each with its flat index; a non-finite vertex is an error.
fn spade_input(lines: &[Vec<Point>], vertices: &[VertexRef]) -> Result<Vec<Vtx>, Error> {
    let mut input = Vec::with_capacity(vertices.len());
    for (k, v) in vertices.iter().enumerate() {
        let p = lines[v.line as usize][v.index as usize];
        if !p.x.is_finite() || !p.y.is_finite() {
            return Err(Error::NonFiniteLineVertex {
                line: v.line as usize,
                index: v.index as usize,
                x: p.x,
                y: p.y,
            });
        }
        input.push(Vtx {
            p: spade::Point2::new(p.x, p.y),
            id: k as u32,
        });
    }
    Ok(input)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::{pt, segment_intersection};

    #[test]
    fn a_non_finite_vertex_is_named_by_line_and_index() {
        let mut lines: Vec<Vec<Point>> = (0..3)
            .map(|k| (0..5).map(|i| pt(i as f64, k as f64)).collect())
            .collect();
        lines[2][3] = pt(f64::NAN, 1.0);
        let e = triangulate_lines(&lines, 1e-9).unwrap_err();
        assert!(
            matches!(
                e,
                Error::NonFiniteLineVertex {
                    line: 2,
                    index: 3,
                    ..
                }
            ),
            "{e:?}"
        );
        assert!(e.to_string().starts_with("line 2 vertex 3 "), "{e}");
    }

    #[test]
    fn parallel_lines_are_linked_across() {
        let lines: Vec<Vec<Point>> = (0..3)
            .map(|k| (0..11).map(|i| pt(i as f64, k as f64 * 0.5)).collect())
            .collect();
        let t = triangulate_lines(&lines, 1e-9).unwrap();
        assert_eq!(t.vertices.len(), 33);
        assert_eq!(t.skipped_constraints, 0);
        // Every cross edge joins neighbouring lines, never line 0 with line 2.
        for &(a, b) in &t.cross_edges {
            let (la, lb) = (t.vertices[a as usize].line, t.vertices[b as usize].line);
            assert_eq!(la.abs_diff(lb), 1);
        }
        assert!(t.cross_edges.len() >= 2 * 20);
    }

    /// The cross edges of spade's constrained bulk load of `lines`, every segment a
    /// constraint: what [`triangulate_lines`] must give.
    fn bulk_cdt_cross_edges(lines: &[Vec<Point>]) -> Vec<(u32, u32)> {
        let (vertices, _) = flat_vertices(lines);
        let input = spade_input(lines, &vertices).unwrap();
        let mut edges = Vec::new();
        for k in 0..vertices.len().saturating_sub(1) {
            if vertices[k].line == vertices[k + 1].line {
                edges.push([k, k + 1]);
            }
        }
        let cdt = ConstrainedDelaunayTriangulation::<Vtx>::bulk_load_cdt(input, edges).unwrap();
        let mut cross: Vec<(u32, u32)> = cdt
            .undirected_edges()
            .filter(|e| !cdt.is_constraint_edge(e.fix()))
            .map(|e| {
                let [a, b] = e.vertices();
                (a.data().id.min(b.data().id), a.data().id.max(b.data().id))
            })
            .filter(|&(a, b)| vertices[a as usize].line != vertices[b as usize].line)
            .collect();
        cross.sort_unstable();
        cross
    }

    #[test]
    fn equals_the_constrained_bulk_load() {
        // Lines close along, far across: every segment is a Delaunay edge already.
        let lines: Vec<Vec<Point>> = (0..5)
            .map(|k| {
                (0..30)
                    .map(|i| pt(i as f64 * 0.4, k as f64 * 0.5 + 0.05 * (i as f64).sin()))
                    .collect()
            })
            .collect();
        let t = triangulate_lines(&lines, 1e-9).unwrap();
        assert_eq!(t.cross_edges, bulk_cdt_cross_edges(&lines));
        // Long segments between close lines are no Delaunay edges and must be inserted; a
        // wavy line beside a straight one leaves some segments out of the plain
        // triangulation too.
        let lines = vec![
            vec![pt(0.0, 0.0), pt(10.0, 0.0)],
            (0..11).map(|i| pt(i as f64, 0.3)).collect(),
            (0..41)
                .map(|i| pt(i as f64 * 0.25, 0.9 + 0.2 * (i as f64 * 0.7).sin()))
                .collect(),
            vec![pt(-1.0, 1.5), pt(4.0, 1.4), pt(11.0, 1.6)],
        ];
        let t = triangulate_lines(&lines, 1e-9).unwrap();
        assert_eq!(t.skipped_constraints, 0);
        assert_eq!(t.cross_edges, bulk_cdt_cross_edges(&lines));
        // No cross edge crosses a segment: here each segment's own cross edges would.
        for &(a, b) in &t.cross_edges {
            let (va, vb) = (t.vertices[a as usize], t.vertices[b as usize]);
            let (pa, pb) = (
                lines[va.line as usize][va.index as usize],
                lines[vb.line as usize][vb.index as usize],
            );
            for line in &lines {
                for s in line.windows(2) {
                    if let Some((u, v)) = segment_intersection(pa, pb, s[0], s[1]) {
                        let inside = |x: f64| x > 1e-9 && x < 1.0 - 1e-9;
                        assert!(
                            !(inside(u) && inside(v)),
                            "cross edge {a}-{b} crosses a line"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn awkward_input_does_not_panic() {
        let lines = vec![
            vec![pt(0.0, 0.0), pt(2.0, 2.0)],
            // Crosses the first line.
            vec![pt(0.0, 2.0), pt(2.0, 0.0)],
            // Duplicates and collinear runs.
            vec![
                pt(0.0, 0.0),
                pt(1.0, 0.0),
                pt(1.0 + 1e-12, 0.0),
                pt(3.0, 0.0),
            ],
            vec![pt(5.0, 5.0)],
        ];
        let t = triangulate_lines(&lines, 1e-9).unwrap();
        assert_eq!(t.skipped_constraints, 1);
        // The exact duplicate of (0, 0) is merged; the one 1e-12 away stays (spade's
        // predicates are exact), its zero-length segment is no constraint.
        assert_eq!(t.merged, 1);
    }
}
