//! Turns at the outline (`JoinParams::turn_reach_mm`): where lines end on the outline,
//! the single route may turn from one line's end into its neighbour's, so that both lines
//! are sewn once instead of out and back, as a fill turns at its border.
//!
//! The walk of a tree sews once only the route from its start to its end (`walk.rs`): a line
//! hanging off the route is sewn out and back. Lines that run from outline to outline side
//! by side can all lie on one route when each is joined to the next at alternate ends, which
//! the minimum spanning tree never asks for (a rung across the middle costs as little). So
//! the turns are offered first, each line end taking at most one, and only those the route
//! then takes are kept; the join is walked with and without them and the cheaper walk kept
//! ([`walk_cost`]).

use super::bridges::admissible;
use super::grid::VertexGrid;
use super::{JoinedPath, spanning_tree};
use embroider_core::{Point, Region, Vector};

/// Within this distance (mm) of the outline a line's end counts as on it (the regulariser
/// projects ends onto the outline; traced ends stop on it).
const ON_OUTLINE_MM: f64 = 1e-3;

/// The turn candidates `(length, a, b)`, shortest first: between the turning vertices of
/// two lines' ends on the outline at most `reach` mm apart, when the connector stays inside.
/// A line's turning vertex is the one next to its end (0.4 mm in at the default spacing)
/// when it has four or more, else the end itself: a connector between two ends on the
/// outline would run along it, which [`admissible`] refuses.
pub(super) fn turn_candidates(
    region: &Region,
    lines: &[Vec<Point>],
    reach: f64,
) -> Vec<(f64, u32, u32)> {
    let mut slots: Vec<u32> = Vec::new();
    let mut slot_line: Vec<u32> = Vec::new();
    let mut slot_pos: Vec<Point> = Vec::new();
    let mut start = 0u32;
    for (l, line) in lines.iter().enumerate() {
        let m = line.len();
        if m >= 2 {
            let k = usize::from(m >= 4);
            for (end, turn) in [(line[0], k), (line[m - 1], m - 1 - k)] {
                if (region.closest_point(end).point - end).norm() <= ON_OUTLINE_MM {
                    slots.push(start + turn as u32);
                    slot_line.push(l as u32);
                    slot_pos.push(line[turn]);
                }
            }
        }
        start += m as u32;
    }
    if slots.len() < 2 {
        return Vec::new();
    }
    let grid = VertexGrid::new(&slot_pos, reach);
    let mut out = Vec::new();
    for (i, &p) in slot_pos.iter().enumerate() {
        let (cx, cy) = grid.cell_of(p);
        for y in cy.saturating_sub(1)..=(cy + 1).min(grid.ny - 1) {
            for x in cx.saturating_sub(1)..=(cx + 1).min(grid.nx - 1) {
                for &j in grid.cell(x, y) {
                    let j = j as usize;
                    if j <= i || slot_line[j] == slot_line[i] {
                        continue;
                    }
                    let len = (slot_pos[j] - p).norm();
                    if len > reach || !admissible(region, p, slot_pos[j]) {
                        continue;
                    }
                    let (a, b) = (slots[i].min(slots[j]), slots[i].max(slots[j]));
                    out.push((len, a, b));
                }
            }
        }
    }
    // Lengths are finite and non-negative: their bits sort like the values.
    out.sort_unstable_by_key(|&(len, a, b)| (len.to_bits(), a, b));
    out
}

/// The turns of `turns` that the walk's route takes when they are offered before the other
/// `candidates` (see [`spanning_tree`]); the rest would only be sewn out and back.
pub(super) fn turns_on_route(
    lines: &[Vec<Point>],
    pos: &[Point],
    candidates: &[(f64, u32, u32)],
    turns: &[(f64, u32, u32)],
    root: u32,
    free_start: bool,
) -> Vec<(f64, u32, u32)> {
    let n = pos.len();
    let (tree, _, _) = spanning_tree(lines, n, candidates, turns);
    let adj = super::walk::tree_adjacency(n, &tree);
    let (mut parent, mut weight, mut order) = (vec![u32::MAX; n], vec![0.0; n], Vec::new());
    let mut route_next = vec![u32::MAX; n];
    super::walk::mark_route(
        pos,
        &adj,
        root,
        free_start,
        &mut parent,
        &mut weight,
        &mut order,
        &mut route_next,
    );
    turns
        .iter()
        .copied()
        .filter(|&(_, a, b)| route_next[a as usize] == b || route_next[b as usize] == a)
        .collect()
}

/// What a walk costs: all its thread, plus `across_weight` times the thread its connector
/// steps lay across the lines (each step's length times the sine of its angle to the
/// tangents at its two ends, averaged): doubled thread hides in the line, thread across the
/// flow shows (`TURN_ACROSS_WEIGHT`).
pub(super) fn walk_cost(
    path: &JoinedPath,
    tangent: &[Vector],
    line_of: &[u32],
    across_weight: f64,
) -> f64 {
    let mut across = 0.0;
    let mut next_jump = path.jumps_before.iter().peekable();
    for i in 1..path.vertices.len() {
        if next_jump.peek() == Some(&&i) {
            next_jump.next();
            continue;
        }
        let (u, w) = (path.vertices[i - 1] as usize, path.vertices[i] as usize);
        if line_of[u] == line_of[w] {
            continue;
        }
        let d = path.points[i] - path.points[i - 1];
        across += 0.5 * (d.perp(&tangent[u]).abs() + d.perp(&tangent[w]).abs());
    }
    path.line_length_mm + path.connector_length_mm + across_weight * across
}
