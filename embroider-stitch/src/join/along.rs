//! Connectors from a line's end forward along the flow, which the triangulation rarely
//! offers (`JoinParams::along_cone_deg`, `along_reach_mm`; docs/stitching.md).

use super::JoinParams;
use super::bridges::admissible;
use embroider_core::{BBox, DensityField, Point, Region};

use super::grid::VertexGrid;
use embroider_core::pt;

/// Connectors along the lines, candidates the triangulation does not offer: from
/// each end of each line, forward within [`JoinParams::along_cone_deg`] of the line's last
/// segment and [`JoinParams::along_reach_mm`], to the nearest vertex of each of the
/// [`ALONG_LINES`] nearest other lines there, when admissible; cost `|e| / alpha(m)` (the
/// triangulation's cross edges cost [`JoinParams::across_factor`] times as much).
pub(super) fn along_candidates<A: DensityField + ?Sized>(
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

/// The box of the cone from `p` along the unit `t`, `reach` long and `cone_deg` wide on
/// each side: its apex, the ends of its two sides and of its axis, and the arc's bulge
/// beyond them (at most `reach (1 - cos c)`); the whole square for wide cones.
pub(super) fn cone_box(
    p: Point,
    t: embroider_core::Vector,
    reach: f64,
    cone_deg: f64,
) -> (Point, Point) {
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
pub(super) const ALONG_LINES: usize = 3;

/// The unit tangent of every line vertex (flat, line by line): the direction of the chord
/// between its neighbours on the line (its one neighbour at an end); zero on a line of one
/// point or repeated points.
pub(super) fn tangents(lines: &[Vec<Point>]) -> Vec<embroider_core::Vector> {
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
