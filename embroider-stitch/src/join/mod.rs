//! Joining the streamlines of a layer into one continuous path (paper section 3.5).
//!
//! The nodes of the graph are the line vertices; its edges are every streamline segment,
//! forced into the tree, and the cross edges of the constrained Delaunay triangulation
//! (paper Figure 8) with the cost `w = |p_j^l - p_i^k| / alpha(m)` of paper section 3.5,
//! `m` the connector's midpoint. Connectors that would leave the region are not candidates.
//! A minimum spanning tree (Kruskal, deterministic tie-breaking) is walked depth first, so
//! every tree edge is sewn twice, out and back, as the paper says; with
//! [`JoinParams::single_route`] the route from the walk's start to its end is sewn once
//! (`walk.rs`), and lines that end on the outline may turn into each other there so that
//! more of them lie on that route ([`JoinParams::turn_reach_mm`], `turns.rs`).

use along::{along_candidates, tangents};
use bridges::{bridge_components, nearest};
use embroider_core::internals::{require_positive, require_range};
use embroider_core::{DensityField, LineTriangulation, Point, Region, triangulate_lines};
use turns::{turn_candidates, turns_on_route, walk_cost};
use walk::traverse;

use crate::Error;
use crate::error::check_finite;

mod along;
mod bridges;
mod grid;
#[cfg(test)]
mod tests;
mod turns;
mod walk;

pub use bridges::admissible;

/// Parameters of [`join_lines`].
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct JoinParams {
    /// Where the layer should start: the path starts at the line vertex nearest to this point
    /// (the end of the previous layer, say). `None` starts at the first vertex of the first
    /// non-empty line, or with [`JoinParams::single_route`] at one end of the longest route
    /// (the most connector length) through the tree. Default: `None`.
    pub entry: Option<Point>,
    /// Smallest density, in lines per mm, used in the connector cost `w = length / alpha`;
    /// where `alpha` is undefined, zero or lower, this value is used, so every cost stays
    /// finite and such connectors are taken last. Default: 0.05 lines/mm (our choice; the
    /// paper's `alpha` is positive by definition).
    pub min_density: f64,
    /// Vertices closer than this are merged by the triangulation
    /// ([`embroider_core::triangulate_lines`]). Default: 1e-6 mm.
    pub merge_tolerance_mm: f64,
    /// Largest number of vertex pairs examined when two components of the graph must be
    /// bridged by the shortest admissible connector (a fallback the paper does not need:
    /// its triangulation always connects). Larger components are subsampled evenly.
    /// Default: 1,000,000.
    pub max_bridge_candidates: usize,
    /// Weight `k` of a connector's angle to the lines it joins in its cost
    /// `w = |e| (1 + k sin^2 theta) / alpha(m)`, `theta` the angle between the connector and
    /// the lines' tangents at its two ends (mean of the two `sin^2`). A hop along the lines
    /// (the end of one line to the start of the next, or a shallow one into a neighbour)
    /// hides among the stitches; one across them is what shows. With `k > 3` a
    /// shallow hop of about `asin(1 / sqrt(k))` costs less than the perpendicular one between
    /// the same parallel lines. 0 is the paper's cost. Default: [`ACROSS_WEIGHT`].
    pub across_weight: f64,
    /// Whether the walk ends at the far end of the route holding the most connector length,
    /// sewing that route once instead of out and back (a tree's edges can be sewn once only
    /// on the route from the walk's start to its end). Without an `entry` the
    /// walk starts at one end of the tree's longest such route, otherwise at the entry.
    /// `false` is the paper's closed walk. Default: `true`.
    pub single_route: bool,
    /// How much more a connector across the lines costs than one along them:
    /// the triangulation's cross edges cost `across_factor |e| / alpha(m)`, the connectors
    /// from a line's end forward along it (see `along_cone_deg`), which the triangulation
    /// rarely offers, `|e| / alpha(m)`. 1 is the paper's cost with no extra candidates.
    /// Default: [`ACROSS_FACTOR`].
    pub across_factor: f64,
    /// Largest angle, in degrees, between a connector from a line's end and the line's last
    /// segment for it to count as along the line. Default: 25 degrees (the scorer's
    /// off-direction threshold is 30; measured in `docs/stitching.md`).
    pub along_cone_deg: f64,
    /// Longest connector along a line, in mm. Default: 4 mm (as far as the sparsest
    /// foreground's lines are apart; 6 mm measured the same).
    pub along_reach_mm: f64,
    /// Connectors (and bridges) longer than this, in mm, are cut: the path ends there and a
    /// new one starts (a jump in [`JoinedPath::jumps_before`]; the layer ties off and trims
    /// there). 0 never cuts. Default: 0 (measured in `docs/stitching.md`).
    pub max_connector_mm: f64,
    /// With [`JoinParams::single_route`]: where lines end on the outline, the route may
    /// turn from one line's end into another's at most this far away (mm), so that lines
    /// running side by side from outline to outline are each sewn once instead of out and
    /// back, as a fill turns at its border. The layer is walked with and without the turns
    /// and the turns kept only when the walk costs less: all its thread, plus
    /// [`TURN_ACROSS_WEIGHT`] times the thread its connectors lay across the lines.
    /// 0 never turns. Default: [`TURN_REACH_MM`].
    pub turn_reach_mm: f64,
}

/// The default [`JoinParams::turn_reach_mm`]: 3 mm, about the foreground's widest line
/// spacing in the evaluation designs (measured in `docs/stitching.md`).
pub const TURN_REACH_MM: f64 = 3.0;

/// The default [`JoinParams::across_factor`]: 5, measured on the feather and the eagle
/// (`docs/stitching.md`; 3 and 10 do worse).
pub const ACROSS_FACTOR: f64 = 5.0;

/// How much more a millimetre of thread across the lines weighs than one along them when
/// the walks with and without turns are compared ([`JoinParams::turn_reach_mm`]): 20,
/// measured (`docs/stitching.md`; at 5 the eagle's beak takes turns and its thread off the
/// flow rises from 3.5 to 4.7 %).
pub const TURN_ACROSS_WEIGHT: f64 = 20.0;

/// The default [`JoinParams::across_weight`], measured on the feather and the eagle
/// (`docs/stitching.md`).
pub const ACROSS_WEIGHT: f64 = 0.0;

impl Default for JoinParams {
    fn default() -> JoinParams {
        JoinParams::DEFAULT
    }
}

embroider_core::setters!(JoinParams {
    with_entry => entry: Option<Point>,
    with_min_density => min_density: f64,
    with_merge_tolerance_mm => merge_tolerance_mm: f64,
    with_max_bridge_candidates => max_bridge_candidates: usize,
    with_across_weight => across_weight: f64,
    with_single_route => single_route: bool,
    with_across_factor => across_factor: f64,
    with_along_cone_deg => along_cone_deg: f64,
    with_along_reach_mm => along_reach_mm: f64,
    with_max_connector_mm => max_connector_mm: f64,
    with_turn_reach_mm => turn_reach_mm: f64,
});

impl JoinParams {
    /// The defaults written on each field.
    pub const DEFAULT: JoinParams = JoinParams {
        entry: None,
        min_density: 0.05,
        merge_tolerance_mm: 1e-6,
        max_bridge_candidates: 1_000_000,
        across_weight: ACROSS_WEIGHT,
        single_route: true,
        across_factor: ACROSS_FACTOR,
        along_cone_deg: 25.0,
        along_reach_mm: 4.0,
        max_connector_mm: 0.0,
        turn_reach_mm: TURN_REACH_MM,
    };

    /// Rejects NaN, zero and negative values.
    pub fn validate(&self) -> Result<(), Error> {
        require_positive("min_density", self.min_density)?;
        require_positive("merge_tolerance_mm", self.merge_tolerance_mm)?;
        require_positive("max_bridge_candidates", self.max_bridge_candidates as f64)?;
        require_range("across_weight", self.across_weight, 0.0, 1000.0)?;
        require_range("max_connector_mm", self.max_connector_mm, 0.0, 1e6)?;
        require_range("turn_reach_mm", self.turn_reach_mm, 0.0, 1000.0)?;
        require_range("across_factor", self.across_factor, 1.0, 1000.0)?;
        require_range("along_cone_deg", self.along_cone_deg, 1.0, 89.0)?;
        require_range("along_reach_mm", self.along_reach_mm, 0.01, 1000.0)?;
        if let Some(e) = self.entry
            && !(e.x.is_finite() && e.y.is_finite())
        {
            return Err(embroider_core::Error::InvalidParameter {
                name: "entry",
                value: if e.x.is_finite() { e.y } else { e.x },
                reason: "must be a finite point",
            }
            .into());
        }
        Ok(())
    }
}

/// What an edge of the spanning tree is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum JoinEdgeKind {
    /// A streamline segment (forced into the tree).
    Line,
    /// A cross edge of the triangulation chosen by the minimum spanning tree.
    Connector,
    /// The shortest admissible connector between two components that the triangulation's
    /// admissible edges left apart (fallback).
    Bridge,
}

/// An edge of the spanning tree, between two flat vertex indices (line by line, as in
/// [`LineTriangulation::vertices`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct JoinEdge {
    /// One end (the smaller index).
    pub a: u32,
    /// The other end.
    pub b: u32,
    /// What the edge is.
    pub kind: JoinEdgeKind,
}

/// The continuous path of one layer.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JoinedPath {
    /// The path, in sewing order. Every point is a line vertex.
    pub points: Vec<Point>,
    /// For each point, the flat index (line by line) of the line vertex it is.
    pub vertices: Vec<u32>,
    /// Indices `i` into `points` where `points[i - 1] -> points[i]` is a jump rather than a
    /// move along the path: only where a component could not be reached by any connector
    /// inside the region, or where [`JoinParams::max_connector_mm`] cut a connector. Empty
    /// for a connected layer.
    pub jumps_before: Vec<usize>,
    /// The spanning forest: every streamline segment, then the chosen connectors and bridges.
    pub tree: Vec<JoinEdge>,
    /// Thread laid along connectors and bridges, in mm: each is walked twice, out and back,
    /// except those on the single route (see [`JoinParams::single_route`]), walked once. This
    /// is the stitching that runs against the direction field.
    pub connector_length_mm: f64,
    /// Connectors and bridges in the spanning forest (after any cut).
    pub connectors: usize,
    /// The longest of them, in mm (0 without any).
    pub longest_connector_mm: f64,
    /// Thread laid along streamline segments, in mm (twice the lines' total length, less the
    /// single route's lines).
    pub line_length_mm: f64,
    /// Connected components of the graph of streamline segments and admissible cross edges
    /// (1 for a well-formed layer).
    pub components: usize,
    /// Bridges added to connect components (see [`JoinEdgeKind::Bridge`]).
    pub bridges: usize,
    /// Jumps in the path (`jumps_before.len()`).
    pub jumps: usize,
    /// Cross edges of the triangulation left out because they would leave the region.
    pub rejected_connectors: usize,
    /// Turns at the outline in the tree (see [`JoinParams::turn_reach_mm`]); 0 when the
    /// walk without them cost less.
    pub turns: usize,
}

impl JoinedPath {
    /// The runs of the path between jumps, each one continuous polyline.
    pub fn runs(&self) -> impl Iterator<Item = &[Point]> + '_ {
        let mut cuts = Vec::with_capacity(self.jumps_before.len() + 2);
        cuts.push(0);
        cuts.extend_from_slice(&self.jumps_before);
        cuts.push(self.points.len());
        (0..cuts.len() - 1)
            .map(move |k| &self.points[cuts[k]..cuts[k + 1]])
            .filter(|r| !r.is_empty())
    }
}

/// Joins `lines` into one continuous path through every vertex (paper section 3.5),
/// triangulating them first with [`embroider_core::triangulate_lines`].
///
/// `density` is the layer's `alpha` in lines per mm, read at connector midpoints.
pub fn join_lines<A>(
    region: &Region,
    lines: &[Vec<Point>],
    density: &A,
    params: &JoinParams,
) -> Result<JoinedPath, Error>
where
    A: DensityField + ?Sized,
{
    params.validate()?;
    check_finite_lines(lines)?;
    // Core's constrained Delaunay triangulation (with its plain-Delaunay shortcut).
    let tri = triangulate_lines(lines, params.merge_tolerance_mm)?;
    join_checked(region, lines, &tri, density, params)
}

/// Like [`join_lines`], with a triangulation already computed on the same `lines` (for
/// example [`embroider_core::Regularizer::triangulation`] when the lines did not move, or a
/// fresh [`embroider_core::triangulate_lines`] of the regularised lines).
pub fn join_lines_with<A>(
    region: &Region,
    lines: &[Vec<Point>],
    tri: &LineTriangulation,
    density: &A,
    params: &JoinParams,
) -> Result<JoinedPath, Error>
where
    A: DensityField + ?Sized,
{
    params.validate()?;
    check_finite_lines(lines)?;
    check_triangulation(lines, tri)?;
    join_checked(region, lines, tri, density, params)
}

/// The join itself, on parameters and lines already checked and a triangulation of them.
fn join_checked<A>(
    region: &Region,
    lines: &[Vec<Point>],
    tri: &LineTriangulation,
    density: &A,
    params: &JoinParams,
) -> Result<JoinedPath, Error>
where
    A: DensityField + ?Sized,
{
    let pos: Vec<Point> = lines.iter().flatten().copied().collect();
    let n = pos.len();
    if n == 0 {
        return Ok(JoinedPath {
            components: 0,
            ..JoinedPath::default()
        });
    }
    let line_of: Vec<u32> = lines
        .iter()
        .enumerate()
        .flat_map(|(l, line)| std::iter::repeat_n(l as u32, line.len()))
        .collect();

    let (candidates, rejected) = candidates(region, lines, tri, &pos, &line_of, density, params);
    let root = match params.entry {
        Some(e) => nearest(&pos, e, |_| true).unwrap_or(0),
        None => 0,
    };
    let mut path = walk_tree(region, lines, &pos, &candidates, &[], root, params);
    if params.single_route && params.turn_reach_mm > 0.0 {
        let turns = turn_candidates(region, lines, params.turn_reach_mm);
        let turns = if turns.is_empty() {
            turns
        } else {
            let free_start = params.entry.is_none();
            turns_on_route(lines, &pos, &candidates, &turns, root, free_start)
        };
        if !turns.is_empty() {
            let turned = walk_tree(region, lines, &pos, &candidates, &turns, root, params);
            let tangent = tangents(lines);
            let cost = |p: &JoinedPath| walk_cost(p, &tangent, &line_of, TURN_ACROSS_WEIGHT);
            if cost(&turned) < cost(&path) {
                path = turned;
            }
        }
    }
    path.rejected_connectors = rejected;
    Ok(path)
}

/// The spanning tree of `turns` (each line end taking at most one) then `candidates`,
/// bridged, cut at [`JoinParams::max_connector_mm`] and walked from `root`.
fn walk_tree(
    region: &Region,
    lines: &[Vec<Point>],
    pos: &[Point],
    candidates: &[(f64, u32, u32)],
    turns: &[(f64, u32, u32)],
    root: u32,
    params: &JoinParams,
) -> JoinedPath {
    let (mut tree, mut uf, turned) = spanning_tree(lines, pos.len(), candidates, turns);
    let components = uf.sets;
    let bridges = bridge_components(region, pos, &mut uf, &mut tree, params);

    if params.max_connector_mm > 0.0 {
        tree.retain(|e| {
            e.kind == JoinEdgeKind::Line
                || (pos[e.b as usize] - pos[e.a as usize]).norm() <= params.max_connector_mm
        });
    }
    let mut path = traverse(
        pos,
        &tree,
        root,
        params.single_route,
        params.entry.is_none(),
    );
    for e in &tree {
        if e.kind != JoinEdgeKind::Line {
            let len = (pos[e.b as usize] - pos[e.a as usize]).norm();
            path.connectors += 1;
            path.longest_connector_mm = path.longest_connector_mm.max(len);
        }
    }
    path.turns = turned;
    path.tree = tree;
    path.components = components;
    path.bridges = bridges;
    path
}

/// The candidate connectors sorted by cost, and how many of the triangulation's cross
/// edges left the region: the cross edges at the paper's cost `w = |e| / alpha(m)` (times
/// [`JoinParams::across_factor`], with the optional angle term), and the
/// [`along_candidates`].
fn candidates<A: DensityField + ?Sized>(
    region: &Region,
    lines: &[Vec<Point>],
    tri: &LineTriangulation,
    pos: &[Point],
    line_of: &[u32],
    density: &A,
    params: &JoinParams,
) -> (Vec<(f64, u32, u32)>, usize) {
    // Candidate connectors with the paper's cost w = |e| / alpha(midpoint).
    let mut rejected = 0;
    let mut candidates: Vec<(f64, u32, u32)> = Vec::with_capacity(tri.cross_edges.len());
    // The tangents only matter with a weight on the angle (not by default).
    let tangent = if params.across_weight > 0.0 {
        tangents(lines)
    } else {
        Vec::new()
    };
    for &(a, b) in &tri.cross_edges {
        let (a, b) = (a.min(b), a.max(b));
        if line_of[a as usize] == line_of[b as usize] {
            continue;
        }
        let (pa, pb) = (pos[a as usize], pos[b as usize]);
        if !admissible(region, pa, pb) {
            rejected += 1;
            continue;
        }
        let mid = pa + (pb - pa) * 0.5;
        let alpha = density
            .density(mid)
            .filter(|d| d.is_finite())
            .unwrap_or(0.0)
            .max(params.min_density);
        let len = (pb - pa).norm();
        let across = if len > 0.0 && !tangent.is_empty() {
            let d = (pb - pa) / len;
            let (ta, tb) = (tangent[a as usize], tangent[b as usize]);
            let (sa, sb) = (d.x * ta.y - d.y * ta.x, d.x * tb.y - d.y * tb.x);
            0.5 * (sa * sa + sb * sb)
        } else {
            0.0
        };
        candidates.push((len * (1.0 + params.across_weight * across) / alpha, a, b));
    }
    if params.across_factor > 1.0 {
        for c in candidates.iter_mut() {
            c.0 *= params.across_factor;
        }
        along_candidates(
            region,
            lines,
            pos,
            line_of,
            density,
            params,
            &mut candidates,
        );
    }
    // Costs are finite and non-negative, so their bit patterns sort like the values.
    candidates.sort_unstable_by_key(|&(c, a, b)| (c.to_bits(), a, b));

    (candidates, rejected)
}

/// Kruskal: the streamline segments first (cost 0, they never form a cycle), then the
/// `turns` in order with each vertex taking at most one (see [`turns`]), then the
/// connectors in cost order; returns the tree (a forest when the candidates do not connect
/// every line), its union-find and the number of turns taken.
fn spanning_tree(
    lines: &[Vec<Point>],
    n: usize,
    candidates: &[(f64, u32, u32)],
    turns: &[(f64, u32, u32)],
) -> (Vec<JoinEdge>, UnionFind, usize) {
    // Kruskal: streamline segments first (cost 0, they never form a cycle), then connectors.
    let mut uf = UnionFind::new(n);
    let mut tree = Vec::with_capacity(n);
    let mut start = 0u32;
    for line in lines {
        for k in 1..line.len() as u32 {
            uf.union(start + k - 1, start + k);
            tree.push(JoinEdge {
                a: start + k - 1,
                b: start + k,
                kind: JoinEdgeKind::Line,
            });
        }
        start += line.len() as u32;
    }
    let mut turned = vec![false; if turns.is_empty() { 0 } else { n }];
    let mut taken = 0;
    for &(_, a, b) in turns {
        let (ia, ib) = (a as usize, b as usize);
        if !turned[ia] && !turned[ib] && uf.union(a, b) {
            turned[ia] = true;
            turned[ib] = true;
            taken += 1;
            tree.push(JoinEdge {
                a,
                b,
                kind: JoinEdgeKind::Connector,
            });
        }
    }
    for &(_, a, b) in candidates {
        if uf.union(a, b) {
            tree.push(JoinEdge {
                a,
                b,
                kind: JoinEdgeKind::Connector,
            });
        }
    }
    (tree, uf, taken)
}

fn check_finite_lines(lines: &[Vec<Point>]) -> Result<(), Error> {
    lines
        .iter()
        .enumerate()
        .try_for_each(|(l, line)| check_finite(l, line))
}

fn check_triangulation(lines: &[Vec<Point>], tri: &LineTriangulation) -> Result<(), Error> {
    let mismatch = |reason: String| Err(Error::TriangulationMismatch { reason });
    let tri_lines = tri.offsets.len().saturating_sub(1);
    if tri_lines != lines.len() {
        return mismatch(format!(
            "it has {tri_lines} lines, the input {}",
            lines.len()
        ));
    }
    if tri.offsets.first().is_some_and(|&o| o != 0) {
        return mismatch(format!("its first offset is {}, not 0", tri.offsets[0]));
    }
    for (l, line) in lines.iter().enumerate() {
        let found = tri.offsets[l + 1].checked_sub(tri.offsets[l]);
        if found != Some(line.len()) {
            return mismatch(format!(
                "line {l} has {} vertices, the triangulation's offsets {} to {}",
                line.len(),
                tri.offsets[l],
                tri.offsets[l + 1]
            ));
        }
    }
    let n = tri.offsets[lines.len()];
    if let Some(&(a, b)) = tri
        .cross_edges
        .iter()
        .find(|&&(a, b)| a.max(b) as usize >= n)
    {
        return mismatch(format!(
            "cross edge ({a}, {b}) refers to a vertex beyond the {n} vertices"
        ));
    }
    Ok(())
}

/// Union-find with path halving and union by size.
struct UnionFind {
    parent: Vec<u32>,
    size: Vec<u32>,
    sets: usize,
}

impl UnionFind {
    fn new(n: usize) -> UnionFind {
        UnionFind {
            parent: (0..n as u32).collect(),
            size: vec![1; n],
            sets: n,
        }
    }

    fn find(&mut self, mut v: u32) -> u32 {
        while self.parent[v as usize] != v {
            let g = self.parent[self.parent[v as usize] as usize];
            self.parent[v as usize] = g;
            v = g;
        }
        v
    }

    /// Merges the sets of `a` and `b`; false when they were one set already.
    fn union(&mut self, a: u32, b: u32) -> bool {
        let (mut ra, mut rb) = (self.find(a), self.find(b));
        if ra == rb {
            return false;
        }
        if self.size[ra as usize] < self.size[rb as usize]
            || (self.size[ra as usize] == self.size[rb as usize] && rb < ra)
        {
            std::mem::swap(&mut ra, &mut rb);
        }
        self.parent[rb as usize] = ra;
        self.size[ra as usize] += self.size[rb as usize];
        self.sets -= 1;
        true
    }
}
