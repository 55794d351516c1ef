//! Joining the streamlines of a layer into one continuous path (paper section 3.5).
//!
//! The nodes of the graph are the line vertices; its edges are every streamline segment,
//! forced into the tree, and the cross edges of the constrained Delaunay triangulation
//! (paper Figure 8) with the cost `w = |p_j^l - p_i^k| / alpha(m)` of paper section 3.5,
//! `m` the connector's midpoint. Connectors that would leave the region are not candidates.
//! A minimum spanning tree (Kruskal, deterministic tie-breaking) is walked depth first, so
//! every tree edge is sewn twice, out and back, as the paper says.

use embroider_core::csr::{Csr, CsrCounter};
use embroider_core::{
    BBox, DensityField, LineTriangulation, Point, Region, require_positive, require_range,
    triangulate_lines,
};

use crate::Error;
use crate::error::check_finite;
use embroider_core::pt;

/// Parameters of [`join_lines`].
#[derive(Debug, Clone, PartialEq)]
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
}

/// The default [`JoinParams::across_factor`]: 5, measured on the feather and the eagle
/// (`docs/stitching.md`; 3 and 10 do worse).
pub const ACROSS_FACTOR: f64 = 5.0;

/// The default [`JoinParams::across_weight`], measured on the feather and the eagle
/// (`docs/stitching.md`).
pub const ACROSS_WEIGHT: f64 = 0.0;

impl Default for JoinParams {
    fn default() -> JoinParams {
        JoinParams {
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
        }
    }
}

impl JoinParams {
    /// Rejects NaN, zero and negative values.
    pub fn validate(&self) -> Result<(), Error> {
        require_positive("min_density", self.min_density)?;
        require_positive("merge_tolerance_mm", self.merge_tolerance_mm)?;
        require_positive("max_bridge_candidates", self.max_bridge_candidates as f64)?;
        require_range("across_weight", self.across_weight, 0.0, 1000.0)?;
        require_range("max_connector_mm", self.max_connector_mm, 0.0, 1e6)?;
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
    let (mut tree, mut uf) = spanning_tree(lines, n, &candidates);
    let components = uf.sets;
    let bridges = bridge_components(region, &pos, &mut uf, &mut tree, params);

    if params.max_connector_mm > 0.0 {
        tree.retain(|e| {
            e.kind == JoinEdgeKind::Line
                || (pos[e.b as usize] - pos[e.a as usize]).norm() <= params.max_connector_mm
        });
    }
    let root = match params.entry {
        Some(e) => nearest(&pos, e, |_| true).unwrap_or(0),
        None => 0,
    };
    let mut path = traverse(
        &pos,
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
    path.tree = tree;
    path.components = components;
    path.bridges = bridges;
    path.rejected_connectors = rejected;
    Ok(path)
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
/// connectors in cost order; returns the tree (a forest when the candidates do not connect
/// every line) and its union-find.
fn spanning_tree(
    lines: &[Vec<Point>],
    n: usize,
    candidates: &[(f64, u32, u32)],
) -> (Vec<JoinEdge>, UnionFind) {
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
    for &(_, a, b) in candidates {
        if uf.union(a, b) {
            tree.push(JoinEdge {
                a,
                b,
                kind: JoinEdgeKind::Connector,
            });
        }
    }
    (tree, uf)
}

/// Connectors along the lines, candidates the triangulation does not offer: from
/// each end of each line, forward within [`JoinParams::along_cone_deg`] of the line's last
/// segment and [`JoinParams::along_reach_mm`], to the nearest vertex of each of the
/// [`ALONG_LINES`] nearest other lines there, when admissible; cost `|e| / alpha(m)` (the
/// triangulation's cross edges cost [`JoinParams::across_factor`] times as much).
fn along_candidates<A: DensityField + ?Sized>(
    region: &Region,
    lines: &[Vec<Point>],
    pos: &[Point],
    line_of: &[u32],
    density: &A,
    params: &JoinParams,
    out: &mut Vec<(f64, u32, u32)>,
) {
    let reach = params.along_reach_mm;
    let cos_max = params.along_cone_deg.to_radians().cos();
    let (reach2, cos2_max) = (reach * reach, cos_max * cos_max);
    let grid = VertexGrid::new(pos, reach / 4.0);
    let mut start = 0usize;
    let mut best: Vec<(f64, u32)> = Vec::new();
    for line in lines {
        let m = line.len();
        if m >= 2 {
            for (u, dir) in [
                (start, line[0] - line[1]),
                (start + m - 1, line[m - 1] - line[m - 2]),
            ] {
                let dn = dir.norm();
                if dn == 0.0 {
                    continue;
                }
                let t = dir / dn;
                let p = pos[u];
                let (blo, bhi) = cone_box(p, t, reach, params.along_cone_deg);
                let ((x0, y0), (x1, y1)) = (grid.cell_of(blo), grid.cell_of(bhi));
                best.clear();
                for y in y0..=y1 {
                    for x in x0..=x1 {
                        for &v in grid.cell(x, y) {
                            let d = pos[v as usize] - p;
                            let along = d.dot(&t);
                            if along <= 0.0 || line_of[v as usize] == line_of[u] {
                                continue;
                            }
                            // Squared comparisons (along > 0): the root only for those kept.
                            let len2 = d.norm_squared();
                            if len2 > reach2 || along * along < cos2_max * len2 {
                                continue;
                            }
                            best.push((len2.sqrt(), v));
                        }
                    }
                }
                best.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                let mut lines_seen: Vec<u32> = Vec::new();
                for &(len, v) in &best {
                    let l = line_of[v as usize];
                    if lines_seen.contains(&l) {
                        continue;
                    }
                    lines_seen.push(l);
                    if lines_seen.len() > ALONG_LINES {
                        break;
                    }
                    if !admissible(region, p, pos[v as usize]) {
                        continue;
                    }
                    let mid = p + (pos[v as usize] - p) * 0.5;
                    let alpha = density
                        .density(mid)
                        .filter(|d| d.is_finite())
                        .unwrap_or(0.0)
                        .max(params.min_density);
                    let (a, b) = ((u as u32).min(v), (u as u32).max(v));
                    out.push((len / alpha, a, b));
                }
            }
        }
        start += m;
    }
}

/// Line vertices bucketed in square cells (counting sort), for the along candidates'
/// cone scans and the near bridges.
struct VertexGrid {
    lo: Point,
    cell: f64,
    nx: usize,
    ny: usize,
    /// The vertices of each cell (`nx * ny` rows), in index order.
    ids: Csr<u32, u32>,
}

impl VertexGrid {
    /// Cells `cell` mm wide over the vertices' box (at most 4096 per axis).
    fn new(pos: &[Point], cell: f64) -> VertexGrid {
        let b = BBox::from_points(pos).expect("the join has vertices");
        let (lo, hi) = (b.min, b.max);
        let nx = (((hi.x - lo.x) / cell) as usize + 1).min(4096);
        let ny = (((hi.y - lo.y) / cell) as usize + 1).min(4096);
        VertexGrid::with_cells(pos, lo, cell, nx, ny)
    }

    /// `nx` by `ny` cells `cell` mm wide from `lo`; vertices beyond them go to the nearest
    /// border cell.
    fn with_cells(pos: &[Point], lo: Point, cell: f64, nx: usize, ny: usize) -> VertexGrid {
        let mut g = VertexGrid {
            lo,
            cell,
            nx,
            ny,
            ids: Csr::default(),
        };
        let mut counter = CsrCounter::new(nx * ny);
        for &p in pos {
            counter.count(g.index_of(p));
        }
        let mut filler = counter.filler(0);
        for (v, &p) in pos.iter().enumerate() {
            filler.put(g.index_of(p), v as u32);
        }
        g.ids = filler.finish();
        g
    }

    /// The index of the cell holding `p` (see [`VertexGrid::cell_of`]).
    fn index_of(&self, p: Point) -> usize {
        let (cx, cy) = self.cell_of(p);
        cy * self.nx + cx
    }

    /// The cell holding `p`, clamped to the grid.
    fn cell_of(&self, p: Point) -> (usize, usize) {
        (
            (((p.x - self.lo.x) / self.cell).max(0.0) as usize).min(self.nx - 1),
            (((p.y - self.lo.y) / self.cell).max(0.0) as usize).min(self.ny - 1),
        )
    }

    /// The vertices in cell `(x, y)`.
    fn cell(&self, x: usize, y: usize) -> &[u32] {
        self.ids.row(y * self.nx + x)
    }
}

/// The box of the cone from `p` along the unit `t`, `reach` long and `cone_deg` wide on
/// each side: its apex, the ends of its two sides and of its axis, and the arc's bulge
/// beyond them (at most `reach (1 - cos c)`); the whole square for wide cones.
fn cone_box(p: Point, t: embroider_core::Vector, reach: f64, cone_deg: f64) -> (Point, Point) {
    if cone_deg > 45.0 {
        return (pt(p.x - reach, p.y - reach), pt(p.x + reach, p.y + reach));
    }
    let (sin_c, cos_c) = cone_deg.to_radians().sin_cos();
    let r = |sgn: f64| {
        p + embroider_core::Vector::new(
            t.x * cos_c - sgn * t.y * sin_c,
            sgn * t.x * sin_c + t.y * cos_c,
        ) * reach
    };
    let pts = [p, r(1.0), r(-1.0), p + t * reach];
    let pad = reach * (1.0 - cos_c);
    let b = BBox::from_points(&pts).expect("four points").inflate(pad);
    (b.min, b.max)
}

/// Other lines [`along_candidates`] tries from a line's end (the nearest first); our
/// choice: 3 gives the same figures as 1 or more on the feather (`docs/stitching.md`).
const ALONG_LINES: usize = 3;

/// The unit tangent of every line vertex (flat, line by line): the direction of the chord
/// between its neighbours on the line (its one neighbour at an end); zero on a line of one
/// point or repeated points.
fn tangents(lines: &[Vec<Point>]) -> Vec<embroider_core::Vector> {
    let mut out = Vec::with_capacity(lines.iter().map(Vec::len).sum());
    for line in lines {
        for i in 0..line.len() {
            let (p, q) = (line[i.saturating_sub(1)], line[(i + 1).min(line.len() - 1)]);
            let d = q - p;
            let n = d.norm();
            out.push(if n > 0.0 { d / n } else { d * 0.0 });
        }
    }
    out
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

/// Connectors up to this length (mm) skip [`admissible`]'s point tests: typical connectors
/// are under a millimetre, and for them the exact crossing test is as cheap as the tests.
const SHORT_CONNECTOR_MM: f64 = 2.0;

/// Whether the straight connector `a`-`b` stays in the region. An endpoint on the outline
/// is fine (streamlines end there); touching or crossing the outline anywhere else is not,
/// so a connector never runs outside the region or along its outline.
pub fn admissible(region: &Region, a: Point, b: Point) -> bool {
    // Most connectors are short: both ends in one cell no edge touches decides at once.
    if let Some(inside) = region.same_clear_cell(a, b) {
        return inside;
    }
    let d = b - a;
    let len = d.norm();
    if len == 0.0 {
        return region.contains(a);
    }
    // Leave out 1 micrometre at each end, where a line vertex may lie on the outline.
    let t = (1e-3 / len).min(0.25);
    if len <= SHORT_CONNECTOR_MM {
        // Short: the exact crossing test is cheap (few cells), and without a crossing the
        // midpoint decides the side of the whole connector.
        return region.contains(a + d * 0.5)
            && region
                .first_crossing(a + d * t, a + d * (1.0 - t))
                .is_none();
    }
    // Every interior point of an admissible connector is inside: a few point tests reject
    // most connectors across a gap of the outline before the exact crossing test.
    if [0.5, 0.25, 0.75, 0.125, 0.375, 0.625, 0.875]
        .iter()
        .any(|&t| !region.contains(a + d * t))
    {
        return false;
    }
    region
        .first_crossing(a + d * t, a + d * (1.0 - t))
        .is_none()
}

/// The index of the point nearest to `p` among those `keep` accepts (smallest index on ties).
fn nearest(pos: &[Point], p: Point, keep: impl Fn(usize) -> bool) -> Option<u32> {
    let mut best: Option<(f64, usize)> = None;
    for (i, q) in pos.iter().enumerate() {
        if !keep(i) {
            continue;
        }
        let d = (q - p).norm_squared();
        if best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, i));
        }
    }
    best.map(|(_, i)| i as u32)
}

/// Connects the components left by Kruskal with the shortest admissible connector between
/// the smallest component and the rest, repeatedly. A component with no admissible
/// connector at all stays apart (the traversal reaches it by a jump). Returns the number of
/// bridges added.
fn bridge_components(
    region: &Region,
    pos: &[Point],
    uf: &mut UnionFind,
    tree: &mut Vec<JoinEdge>,
    params: &JoinParams,
) -> usize {
    let n = pos.len();
    let mut bridges = near_bridges(region, pos, uf, tree);
    let mut stuck = vec![false; n];
    // Each round either merges two components or marks one stuck, so at most twice as many
    // rounds as components; the bound only makes that explicit.
    let mut rounds = 2 * uf.sets;
    while uf.sets > 1 && rounds > 0 {
        rounds -= 1;
        // Members per root, in vertex order (deterministic).
        let mut members: Vec<Vec<u32>> = vec![Vec::new(); n];
        for v in 0..n as u32 {
            let r = uf.find(v);
            members[r as usize].push(v);
        }
        let Some(root) = (0..n)
            .filter(|&r| !members[r].is_empty() && !stuck[r])
            .min_by_key(|&r| (members[r].len(), members[r][0]))
        else {
            break;
        };
        let inside = &members[root];
        let others: Vec<u32> = (0..n as u32)
            .filter(|&v| uf.find(v) as usize != root)
            .collect();
        // Subsample both sides evenly so at most `max_bridge_candidates` pairs are examined.
        let pairs = inside.len() as f64 * others.len() as f64;
        let ratio = (pairs / params.max_bridge_candidates as f64)
            .sqrt()
            .max(1.0);
        let (si, so) = (ratio.ceil() as usize, ratio.ceil() as usize);
        let mut cand: Vec<(f64, u32, u32)> = Vec::new();
        for &u in inside.iter().step_by(si) {
            for &v in others.iter().step_by(so) {
                cand.push(((pos[v as usize] - pos[u as usize]).norm_squared(), u, v));
            }
        }
        let found = shortest_admissible(&mut cand, |u, v| {
            admissible(region, pos[u as usize], pos[v as usize])
        });
        match found {
            Some((_, u, v)) => {
                uf.union(u, v);
                let r = uf.find(u) as usize;
                stuck[r] = false;
                tree.push(JoinEdge {
                    a: u.min(v),
                    b: u.max(v),
                    kind: JoinEdgeKind::Bridge,
                });
                bridges += 1;
            }
            None => stuck[root] = true,
        }
    }
    bridges
}

/// Bridges between components from near neighbours in a uniform grid over the vertices
/// (cells about two mean spacings wide), in passes that look twice as far each (see the
/// loop): the candidates of a pass are taken shortest first, each when it joins two
/// components and stays in the region. The first pass is linear in the vertices (at most
/// [`NEAR_BRIDGES_PER_VERTEX`] candidates each), later ones visit only the vertices
/// outside the largest component. What is left, usually nothing, goes to the exhaustive
/// search of [`bridge_components`], which runs once per component over up to
/// `max_bridge_candidates` pairs: a comb-shaped region, whose teeth the triangulation's
/// admissible connectors do not reach, made that quadratic in the teeth.
fn near_bridges(
    region: &Region,
    pos: &[Point],
    uf: &mut UnionFind,
    tree: &mut Vec<JoinEdge>,
) -> usize {
    let n = pos.len();
    if uf.sets <= 1 || n < 2 {
        return 0;
    }
    let grid = near_grid(pos);
    let mut bridges = 0;
    // Pass k looks 2^(k+1) cells around each vertex (after the first pass, only those outside
    // the largest component) and keeps its 8 * 2^k nearest in other components, from pass 3
    // its nearest admissible one: the wide passes reach the components the narrow ones left,
    // and visit only the vertices still apart.
    for pass in 0..NEAR_BRIDGE_PASSES {
        if uf.sets <= 1 {
            break;
        }
        let roots: Vec<u32> = (0..n as u32).map(|v| uf.find(v)).collect();
        let largest = (0..n as u32)
            .max_by_key(|&r| {
                (
                    uf.size[r as usize] * u32::from(roots[r as usize] == r),
                    u32::MAX - r,
                )
            })
            .unwrap_or(0);
        let mut cand = pass_candidates(region, pos, &grid, &roots, largest, pass);
        cand.sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2)));
        cand.dedup();
        for &(_, u, v) in &cand {
            if uf.sets <= 1 {
                break;
            }
            if uf.find(u) != uf.find(v) && admissible(region, pos[u as usize], pos[v as usize]) {
                uf.union(u, v);
                tree.push(JoinEdge {
                    a: u,
                    b: v,
                    kind: JoinEdgeKind::Bridge,
                });
                bridges += 1;
            }
        }
    }
    bridges
}

/// The grid of [`near_bridges`]: cells about two mean spacings wide over the vertices' box
/// (at least 1/4096 of its longer side).
fn near_grid(pos: &[Point]) -> VertexGrid {
    let n = pos.len();
    let b = BBox::from_points(pos).expect("the join has vertices");
    let (w, h) = (b.width().max(1e-9), b.height().max(1e-9));
    let cell = (2.0 * (w * h / n as f64).sqrt()).max(w.max(h) / 4096.0);
    let nx = (w / cell).floor() as usize + 1;
    let ny = (h / cell).floor() as usize + 1;
    VertexGrid::with_cells(pos, b.min, cell, nx, ny)
}

/// The bridge candidates of pass `pass` of [`near_bridges`], as `(squared length, a, b)`
/// with `a < b`: from each vertex (from the second pass on, each outside the `largest`
/// component), the vertices of other components (`roots`) within `2^(pass+1)` cells,
/// its nearest few of them or, from [`NEAR_BRIDGE_VISIBLE_PASS`], its nearest admissible
/// one.
fn pass_candidates(
    region: &Region,
    pos: &[Point],
    grid: &VertexGrid,
    roots: &[u32],
    largest: u32,
    pass: usize,
) -> Vec<(f64, u32, u32)> {
    let reach = 2usize << pass;
    let per_vertex = NEAR_BRIDGES_PER_VERTEX << pass;
    let mut near: Vec<(f64, u32, u32)> = Vec::new();
    let mut cand: Vec<(f64, u32, u32)> = Vec::new();
    for (u, &p) in pos.iter().enumerate() {
        // The first pass looks from every vertex; later ones only from those apart from
        // the largest component (their candidates include the ones into it).
        if pass > 0 && roots[u] == largest {
            continue;
        }
        let (cx, cy) = grid.cell_of(p);
        near.clear();
        for y in cy.saturating_sub(reach)..(cy + reach + 1).min(grid.ny) {
            for x in cx.saturating_sub(reach)..(cx + reach + 1).min(grid.nx) {
                for &v in grid.cell(x, y) {
                    if roots[v as usize] != roots[u] && (pass > 0 || v as usize > u) {
                        let (a, b) = (u.min(v as usize) as u32, u.max(v as usize) as u32);
                        near.push(((pos[v as usize] - p).norm_squared(), a, b));
                    }
                }
            }
        }
        if pass >= NEAR_BRIDGE_VISIBLE_PASS {
            // The widest passes keep, per vertex, its nearest admissible partner: the
            // nearest by distance may all lie across the outline (the next teeth of a
            // comb), where the k-nearest passes only found more of them.
            if let Some(c) = shortest_admissible(&mut near, |a, b| {
                admissible(region, pos[a as usize], pos[b as usize])
            }) {
                cand.push(c);
            }
            continue;
        }
        let keep = per_vertex.min(near.len());
        if keep < near.len() {
            near.select_nth_unstable_by(keep, |x, y| {
                x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2))
            });
        }
        cand.extend_from_slice(&near[..keep]);
    }
    cand
}

/// The shortest pair of `cand` that `ok` accepts (ties by vertex indices), as a full sort
/// would find it, but sorting only the shortest few (256, then doubling) until one is
/// accepted: usually one of the first is.
fn shortest_admissible(
    cand: &mut [(f64, u32, u32)],
    ok: impl Fn(u32, u32) -> bool,
) -> Option<(f64, u32, u32)> {
    let by_len = |x: &(f64, u32, u32), y: &(f64, u32, u32)| {
        x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2))
    };
    let mut rest = cand;
    let mut chunk = 256;
    while !rest.is_empty() {
        let k = chunk.min(rest.len());
        if k < rest.len() {
            rest.select_nth_unstable_by(k - 1, by_len);
        }
        let (head, tail) = rest.split_at_mut(k);
        head.sort_unstable_by(by_len);
        if let Some(&c) = head.iter().find(|&&(_, u, v)| ok(u, v)) {
            return Some(c);
        }
        rest = tail;
        chunk *= 2;
    }
    None
}

/// Most bridge candidates kept per vertex by [`near_bridges`] (its nearest in other
/// components); our choice, enough for the comb and feather designs.
const NEAR_BRIDGES_PER_VERTEX: usize = 8;

/// Passes of [`near_bridges`], each looking twice as far (2 to 64 cells).
const NEAR_BRIDGE_PASSES: usize = 6;

/// The first pass of [`near_bridges`] (16 cells) that keeps per vertex the nearest
/// admissible partner rather than the nearest few.
const NEAR_BRIDGE_VISIBLE_PASS: usize = 3;

/// Depth-first walk of the spanning forest from `root`. Every tree edge is traversed out
/// and back (paper section 3.5) except those on the route from the root to the walk's end,
/// which are sewn once: the end is the vertex whose route from the root holds the most
/// connector length (a connector sewn once shows half as much), and at each vertex
/// of that route the excursions come first and the step along the route last. Elsewhere the
/// next vertex of the same line comes first, so the outward pass sews each line in one run
/// and the excursions to neighbouring lines happen on the way back. Components the forest
/// does not connect are reached by a jump, starting at their vertex nearest to the current
/// position.
fn traverse(
    pos: &[Point],
    tree: &[JoinEdge],
    root: u32,
    single_route: bool,
    free_start: bool,
) -> JoinedPath {
    let n = pos.len();
    let adj = tree_adjacency(n, tree);
    let mut walk = Walk {
        pos,
        adj: &adj,
        out: JoinedPath {
            points: Vec::with_capacity(2 * n),
            vertices: Vec::with_capacity(2 * n),
            ..JoinedPath::default()
        },
        visited: vec![false; n],
        route_next: vec![u32::MAX; n],
        stack: Vec::new(),
    };
    let mut parent = vec![u32::MAX; n];
    let mut weight = vec![0.0f64; n];
    let mut order: Vec<u32> = Vec::new();
    let mut next_root = Some(root);
    while let Some(r) = next_root {
        if !walk.out.points.is_empty() {
            walk.out.jumps_before.push(walk.out.points.len());
        }
        let r = if single_route {
            mark_route(
                pos,
                &adj,
                r,
                free_start,
                &mut parent,
                &mut weight,
                &mut order,
                &mut walk.route_next,
            )
        } else {
            r
        };
        walk.sew_tree(r);
        let here = *walk.out.points.last().unwrap_or(&pos[r as usize]);
        next_root = nearest(pos, here, |i| !walk.visited[i]);
    }
    let mut out = walk.out;
    out.jumps = out.jumps_before.len();
    out
}

/// The spanning forest's adjacency, each vertex's neighbours ordered by (kind, neighbour).
fn tree_adjacency(n: usize, tree: &[JoinEdge]) -> Csr<(JoinEdgeKind, u32), u32> {
    let mut counter = CsrCounter::new(n);
    for e in tree {
        counter.count(e.a as usize);
        counter.count(e.b as usize);
    }
    let mut filler = counter.filler((JoinEdgeKind::Line, 0));
    for e in tree {
        filler.put(e.a as usize, (e.kind, e.b));
        filler.put(e.b as usize, (e.kind, e.a));
    }
    let mut adj = filler.finish();
    for v in 0..n {
        adj.row_mut(v).sort_unstable();
    }
    adj
}

/// The depth-first walk of [`traverse`] in progress.
struct Walk<'a> {
    pos: &'a [Point],
    adj: &'a Csr<(JoinEdgeKind, u32), u32>,
    out: JoinedPath,
    visited: Vec<bool>,
    /// The step along the route to the walk's end, per vertex (u32::MAX off the route).
    route_next: Vec<u32>,
    /// (vertex, next index into its neighbours, kind of the edge that led here, route step
    /// taken)
    stack: Vec<(u32, u32, JoinEdgeKind, bool)>,
}

impl Walk<'_> {
    /// Sews the tree of `r`, from `r`: out and back along every edge, except the route
    /// marked in `route_next`, sewn once and last at each of its vertices.
    fn sew_tree(&mut self, r: u32) {
        let adj = self.adj;
        self.visited[r as usize] = true;
        self.out.points.push(self.pos[r as usize]);
        self.out.vertices.push(r);
        self.stack.push((r, 0, JoinEdgeKind::Line, false));
        while let Some(top) = self.stack.last_mut() {
            let v = top.0;
            let next = adj.row(v as usize);
            if (top.1 as usize) < next.len() {
                let (kind, w) = next[top.1 as usize];
                top.1 += 1;
                if self.visited[w as usize] || w == self.route_next[v as usize] {
                    continue;
                }
                self.step(v, w, kind);
            } else if !top.3 && self.route_next[v as usize] != u32::MAX {
                // The excursions are done: step along the route, never to come back.
                top.3 = true;
                let w = self.route_next[v as usize];
                let kind = next
                    .iter()
                    .find(|&&(_, x)| x == w)
                    .map_or(JoinEdgeKind::Line, |&(k, _)| k);
                self.step(v, w, kind);
            } else {
                let kind = top.2;
                self.stack.pop();
                if let Some(&(p, _, _, on_route)) = self.stack.last()
                    && !on_route
                {
                    self.out
                        .add_length(kind, (self.pos[p as usize] - self.pos[v as usize]).norm());
                    self.out.points.push(self.pos[p as usize]);
                    self.out.vertices.push(p);
                } else if !self.stack.is_empty() {
                    // Reached along the route: the rest of the route is sewn, the walk
                    // ends here.
                    self.stack.clear();
                }
            }
        }
    }

    /// Sews the edge `v`-`w` of `kind` forward and continues from `w`.
    fn step(&mut self, v: u32, w: u32, kind: JoinEdgeKind) {
        self.visited[w as usize] = true;
        self.out
            .add_length(kind, (self.pos[w as usize] - self.pos[v as usize]).norm());
        self.out.points.push(self.pos[w as usize]);
        self.out.vertices.push(w);
        self.stack.push((w, 0, kind, false));
    }
}

/// The vertex of `root`'s tree whose path from `root` holds the most connector length (ties:
/// the most line length, then the first found), leaving in `parent` that tree's paths to
/// `root` and in `order` its vertices. `parent` is `u32::MAX` off the trees searched.
fn farthest(
    pos: &[Point],
    adj: &Csr<(JoinEdgeKind, u32), u32>,
    root: u32,
    parent: &mut [u32],
    weight: &mut [f64],
    order: &mut Vec<u32>,
) -> u32 {
    // Connector length counts fully, line length a little: of two routes with the same
    // connectors the longer one saves more thread.
    const LINE_WEIGHT: f64 = 1e-3;
    order.clear();
    order.push(root);
    parent[root as usize] = root;
    weight[root as usize] = 0.0;
    let mut k = 0;
    while k < order.len() {
        let v = order[k];
        k += 1;
        for &(kind, w) in adj.row(v as usize) {
            if parent[w as usize] != u32::MAX {
                continue;
            }
            let len = (pos[w as usize] - pos[v as usize]).norm();
            let step = match kind {
                JoinEdgeKind::Line => LINE_WEIGHT * len,
                JoinEdgeKind::Connector | JoinEdgeKind::Bridge => len,
            };
            parent[w as usize] = v;
            weight[w as usize] = weight[v as usize] + step;
            order.push(w);
        }
    }
    let mut end = root;
    for &v in order.iter() {
        if weight[v as usize] > weight[end as usize] {
            end = v;
        }
    }
    end
}

/// Marks in `route_next` the route through `root`'s tree that the walk sews once, and
/// returns where the walk starts: from `root` to its [`farthest`] vertex, or, with
/// `free_start`, between the two ends of the tree's longest route (two sweeps, exact on a
/// tree: the far end of the far end). `parent`, `weight` and `order` are scratch space.
#[allow(clippy::too_many_arguments)]
fn mark_route(
    pos: &[Point],
    adj: &Csr<(JoinEdgeKind, u32), u32>,
    root: u32,
    free_start: bool,
    parent: &mut [u32],
    weight: &mut [f64],
    order: &mut Vec<u32>,
    route_next: &mut [u32],
) -> u32 {
    let mut start = root;
    let mut end = farthest(pos, adj, start, parent, weight, order);
    if free_start {
        for &v in order.iter() {
            parent[v as usize] = u32::MAX;
        }
        start = end;
        end = farthest(pos, adj, start, parent, weight, order);
    }
    let mut v = end;
    while v != start {
        let p = parent[v as usize];
        route_next[p as usize] = v;
        v = p;
    }
    start
}

impl JoinedPath {
    fn add_length(&mut self, kind: JoinEdgeKind, len: f64) {
        match kind {
            JoinEdgeKind::Line => self.line_length_mm += len,
            JoinEdgeKind::Connector | JoinEdgeKind::Bridge => self.connector_length_mm += len,
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use embroider_core::pt;

    fn square(s: f64) -> Region {
        Region::new(vec![pt(0.0, 0.0), pt(s, 0.0), pt(s, s), pt(0.0, s)]).unwrap()
    }

    #[test]
    fn parallel_lines_make_one_doubled_path() {
        let region = square(10.0);
        let lines: Vec<Vec<Point>> = (0..4)
            .map(|k| (0..6).map(|i| pt(1.0 + i as f64, 1.0 + k as f64)).collect())
            .collect();
        let alpha = |_: Point| Some(1.0);
        let closed = JoinParams {
            single_route: false,
            ..JoinParams::default()
        };
        let j = join_lines(&region, &lines, &alpha, &closed).unwrap();
        assert_eq!(j.components, 1);
        assert_eq!(j.jumps, 0);
        assert_eq!(j.connectors, 3);
        assert!((j.longest_connector_mm - 1.0).abs() < 1e-9);
        // 4 lines x 5 segments + 3 connectors; every edge walked twice.
        assert_eq!(j.tree.len(), 23);
        assert_eq!(j.points.len(), 2 * 23 + 1);
        assert_eq!(j.points.first(), j.points.last());
        assert!((j.line_length_mm - 40.0).abs() < 1e-9);
        // The three connectors are the unit-length rungs between neighbouring lines.
        assert!((j.connector_length_mm - 6.0).abs() < 1e-9);
        // The outward pass sews line 0 in one run.
        assert_eq!(&j.vertices[..6], &[0, 1, 2, 3, 4, 5]);
    }

    #[test]
    fn connectors_never_leave_a_concave_region() {
        // A U shape: two arms joined at the bottom; lines in each arm.
        let region = Region::new(vec![
            pt(0.0, 0.0),
            pt(3.0, 0.0),
            pt(3.0, 7.0),
            pt(7.0, 7.0),
            pt(7.0, 0.0),
            pt(10.0, 0.0),
            pt(10.0, 10.0),
            pt(0.0, 10.0),
        ])
        .unwrap();
        let lines = vec![
            vec![pt(1.5, 1.0), pt(1.5, 5.0), pt(1.5, 8.5)],
            vec![pt(8.5, 1.0), pt(8.5, 5.0), pt(8.5, 8.5)],
        ];
        let alpha = |_: Point| Some(2.0);
        let j = join_lines(&region, &lines, &alpha, &JoinParams::default()).unwrap();
        assert_eq!(j.jumps, 0);
        assert!(j.rejected_connectors > 0);
        for w in j.points.windows(2) {
            assert!(admissible(&region, w[0], w[1]), "{w:?}");
        }
    }

    #[test]
    fn unreachable_components_become_jumps() {
        // Two lobes joined by a thin neck; no straight connector between the lines fits.
        let region = Region::new(vec![
            pt(0.0, 0.0),
            pt(4.0, 0.0),
            pt(4.0, 4.0),
            pt(6.0, 4.0),
            pt(6.0, 0.0),
            pt(10.0, 0.0),
            pt(10.0, 10.0),
            pt(6.0, 10.0),
            pt(6.0, 4.5),
            pt(4.0, 4.5),
            pt(4.0, 10.0),
            pt(0.0, 10.0),
        ])
        .unwrap();
        let lines = vec![
            vec![pt(2.0, 8.0), pt(2.0, 9.0)],
            vec![pt(8.0, 8.0), pt(8.0, 9.0)],
        ];
        let alpha = |_: Point| Some(2.0);
        let closed = JoinParams {
            single_route: false,
            ..JoinParams::default()
        };
        let j = join_lines(&region, &lines, &alpha, &closed).unwrap();
        assert_eq!(j.components, 2);
        assert_eq!(j.bridges, 0);
        assert_eq!(j.jumps, 1);
        assert_eq!(j.runs().count(), 2);
        assert_eq!(j.points.len(), 6);
        // Each component's own route is sewn once.
        let j = join_lines(&region, &lines, &alpha, &JoinParams::default()).unwrap();
        assert_eq!(j.jumps, 1);
        assert_eq!(j.points.len(), 4);
    }

    #[test]
    fn the_single_route_sews_its_connectors_once() {
        // Parallel lines joined end to end: the tree is a path, every connector is on the
        // route from the start to the far end, and each is sewn once.
        let region = square(10.0);
        let lines: Vec<Vec<Point>> = (0..4)
            .map(|k| (0..6).map(|i| pt(1.0 + i as f64, 1.0 + k as f64)).collect())
            .collect();
        let alpha = |_: Point| Some(1.0);
        let j = join_lines(&region, &lines, &alpha, &JoinParams::default()).unwrap();
        assert_eq!(j.connectors, 3);
        assert!((j.connector_length_mm - 3.0).abs() < 1e-9, "{j:?}");
        // Every vertex is visited, every step of the path is a tree edge.
        let mut seen = [false; 24];
        for &v in &j.vertices {
            seen[v as usize] = true;
        }
        assert!(seen.iter().all(|&s| s));
        let edges: std::collections::HashSet<(u32, u32)> =
            j.tree.iter().map(|e| (e.a, e.b)).collect();
        for w in j.vertices.windows(2) {
            assert!(edges.contains(&(w[0].min(w[1]), w[0].max(w[1]))), "{w:?}");
        }
        assert_ne!(j.points.first(), j.points.last());
    }

    #[test]
    fn a_line_ending_between_two_joins_along_them() {
        // Two long lines 2 mm apart and a short one between them that ends half-way: its
        // end joins a long line with a shallow connector forward along it, not with the
        // perpendicular rung the paper's cost picks.
        let region = square(20.0);
        let lines = vec![
            (0..=36)
                .map(|i| pt(1.0 + 0.5 * i as f64, 4.0))
                .collect::<Vec<_>>(),
            (0..=36).map(|i| pt(1.0 + 0.5 * i as f64, 6.0)).collect(),
            (0..=16).map(|i| pt(1.0 + 0.5 * i as f64, 5.0)).collect(),
        ];
        let alpha = |_: Point| Some(1.0);
        let paper = JoinParams {
            across_factor: 1.0,
            ..JoinParams::default()
        };
        let p = join_lines(&region, &lines, &alpha, &paper).unwrap();
        let a = join_lines(&region, &lines, &alpha, &JoinParams::default()).unwrap();
        assert_eq!((p.connectors, a.connectors), (2, 2));
        // The paper's tree has only rungs (90 degrees); ours has a connector within 25
        // degrees of the lines.
        let flat: Vec<Point> = lines.iter().flatten().copied().collect();
        let angles = |j: &JoinedPath| -> Vec<f64> {
            j.tree
                .iter()
                .filter(|e| e.kind == JoinEdgeKind::Connector)
                .map(|e| {
                    let d = flat[e.b as usize] - flat[e.a as usize];
                    (d.y.abs() / d.norm()).asin().to_degrees()
                })
                .collect()
        };
        assert!(angles(&p).iter().all(|&t| t > 60.0), "{:?}", angles(&p));
        assert!(angles(&a).iter().any(|&t| t <= 25.0), "{:?}", angles(&a));
        for w in a.points.windows(2) {
            assert!(admissible(&region, w[0], w[1]));
        }
    }

    #[test]
    fn long_connectors_are_cut() {
        // Two groups of lines 4 mm apart: with the cut at 2 mm they become two runs.
        let region = square(20.0);
        let lines: Vec<Vec<Point>> = [1.0, 2.0, 6.0, 7.0]
            .iter()
            .map(|&y| (0..6).map(|i| pt(1.0 + i as f64, y)).collect())
            .collect();
        let alpha = |_: Point| Some(1.0);
        let j = join_lines(&region, &lines, &alpha, &JoinParams::default()).unwrap();
        assert_eq!((j.jumps, j.connectors), (0, 3));
        assert!((j.longest_connector_mm - 4.0).abs() < 1e-9);
        let cut = JoinParams {
            max_connector_mm: 2.0,
            ..JoinParams::default()
        };
        let j = join_lines(&region, &lines, &alpha, &cut).unwrap();
        assert_eq!((j.jumps, j.connectors), (1, 2));
        assert_eq!(j.runs().count(), 2);
        assert!((j.longest_connector_mm - 1.0).abs() < 1e-9);
    }

    #[test]
    fn the_delaunay_shortcut_equals_the_constrained_triangulation() {
        // Parallel lines: every segment is a Delaunay edge, the shortcut applies.
        let lines: Vec<Vec<Point>> = (0..5)
            .map(|k| {
                (0..20)
                    .map(|i| pt(i as f64 * 0.4, k as f64 * 0.5 + 0.03 * (i as f64).sin()))
                    .collect()
            })
            .collect();
        assert_eq!(
            triangulate_lines(&lines, 1e-6).unwrap(),
            triangulate_lines(&lines, 1e-6).unwrap()
        );
        // Long segments between close lines are not Delaunay edges: the fallback.
        let lines = vec![
            vec![pt(0.0, 0.0), pt(10.0, 0.0)],
            (0..11).map(|i| pt(i as f64, 0.3)).collect(),
        ];
        assert_eq!(
            triangulate_lines(&lines, 1e-6).unwrap(),
            triangulate_lines(&lines, 1e-6).unwrap()
        );
    }

    #[test]
    fn entry_and_mismatch() {
        let region = square(10.0);
        let lines = vec![
            vec![pt(1.0, 1.0), pt(5.0, 1.0)],
            vec![pt(1.0, 2.0), pt(5.0, 2.0)],
        ];
        let alpha = |_: Point| None;
        let p = JoinParams {
            entry: Some(pt(6.0, 2.5)),
            ..JoinParams::default()
        };
        let j = join_lines(&region, &lines, &alpha, &p).unwrap();
        assert_eq!(j.points[0], pt(5.0, 2.0));
        let tri = triangulate_lines(&lines[..1], 1e-6).unwrap();
        let e = join_lines_with(&region, &lines, &tri, &alpha, &p).unwrap_err();
        assert_eq!(
            e.to_string(),
            "triangulation does not match the lines: it has 1 lines, the input 2"
        );
        let bad = JoinParams {
            min_density: f64::NAN,
            ..JoinParams::default()
        };
        assert!(join_lines(&region, &lines, &alpha, &bad).is_err());
        let empty = join_lines(&region, &[], &alpha, &JoinParams::default()).unwrap();
        assert!(empty.points.is_empty());
    }
}
