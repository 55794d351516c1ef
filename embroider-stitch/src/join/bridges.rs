//! Whether a connector stays inside the region, and bridges between components the
//! triangulation leaves apart (a fallback the paper does not need).

use super::{JoinEdge, JoinEdgeKind, JoinParams, UnionFind};
use embroider_core::{BBox, Point, Region};

use super::grid::VertexGrid;

/// Connectors up to this length (mm) skip [`admissible`]'s point tests: typical connectors
/// are under a millimetre, and for them the exact crossing test is as cheap as the tests.
pub(super) const SHORT_CONNECTOR_MM: f64 = 2.0;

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
pub(super) fn nearest(pos: &[Point], p: Point, keep: impl Fn(usize) -> bool) -> Option<u32> {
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
pub(super) fn bridge_components(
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
pub(super) fn near_bridges(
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
pub(super) fn near_grid(pos: &[Point]) -> VertexGrid {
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
pub(super) fn pass_candidates(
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
pub(super) fn shortest_admissible(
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
pub(super) const NEAR_BRIDGES_PER_VERTEX: usize = 8;

/// Passes of [`near_bridges`], each looking twice as far (2 to 64 cells).
pub(super) const NEAR_BRIDGE_PASSES: usize = 6;

/// The first pass of [`near_bridges`] (16 cells) that keeps per vertex the nearest
/// admissible partner rather than the nearest few.
pub(super) const NEAR_BRIDGE_VISIBLE_PASS: usize = 3;
