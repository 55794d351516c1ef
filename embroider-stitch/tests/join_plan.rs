//! Properties of joining (paper section 3.5), stitch planning, layers and previews, on
//! generated inputs (fixed seeds).

use std::collections::HashMap;

use embroider_core::Thread;
use embroider_core::{Point, Region, pt, triangulate_lines};
use embroider_stitch::internals::admissible;
use embroider_stitch::{
    Command, Design, Format, JoinEdgeKind, JoinParams, JoinedPath, LayerParams, PlanParams,
    PreviewParams, add_layer, join_lines, join_lines_with, plan_stitches, render_png, render_svg,
    render_svg_with_connectors, write_png,
};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// A star-shaped (possibly concave) region around (20, 20).
fn star(radii: &[f64]) -> Region {
    let n = radii.len();
    let v = radii
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let t = i as f64 / n as f64 * std::f64::consts::TAU;
            pt(20.0 + r * t.cos(), 20.0 + r * t.sin())
        })
        .collect();
    Region::new(v).expect("a star polygon is simple")
}

/// Wavy near-horizontal lines across the region's box, `spacing` apart, vertices every
/// `step` mm, cut into the runs that stay inside the region.
fn lines_in(region: &Region, spacing: f64, step: f64, wave: f64, phase: f64) -> Vec<Vec<Point>> {
    let b = region.bbox();
    let mut out = Vec::new();
    let mut y = b.min.y + spacing / 2.0;
    while y < b.max.y {
        let mut run: Vec<Point> = Vec::new();
        let mut x = b.min.x;
        while x <= b.max.x {
            let p = pt(x, y + wave * (0.3 * x + phase + y).sin());
            let ok = region.signed_distance(p) < -0.05
                && run
                    .last()
                    .is_none_or(|&q| region.first_crossing(q, p).is_none());
            if ok {
                run.push(p);
            } else if !run.is_empty() {
                out.push(std::mem::take(&mut run));
            }
            x += step;
        }
        if !run.is_empty() {
            out.push(run);
        }
        y += spacing;
    }
    out
}

/// Checks a joined path; `closed` when every tree edge must be walked out and back
/// ([`JoinParams::single_route`] off), `max_connector_mm` the cut (0 for none).
fn check_joined(
    region: &Region,
    lines: &[Vec<Point>],
    j: &JoinedPath,
    closed: bool,
    max_connector_mm: f64,
) {
    let n: usize = lines.iter().map(Vec::len).sum();
    let flat: Vec<Point> = lines.iter().flatten().copied().collect();
    let mut line_of = Vec::new();
    for (l, line) in lines.iter().enumerate() {
        line_of.extend(std::iter::repeat_n(l, line.len()));
    }
    // Every vertex visited; points and vertices agree.
    assert_eq!(j.points.len(), j.vertices.len());
    let mut seen = vec![false; n];
    for (p, &v) in j.points.iter().zip(&j.vertices) {
        assert_eq!(*p, flat[v as usize]);
        seen[v as usize] = true;
    }
    assert!(seen.iter().all(|&s| s), "a vertex is not visited");
    // The tree spans every line: all segments in it, and its components are the path's runs.
    let segments: usize = lines.iter().map(|l| l.len().saturating_sub(1)).sum();
    let line_edges = j
        .tree
        .iter()
        .filter(|e| e.kind == JoinEdgeKind::Line)
        .count();
    assert_eq!(line_edges, segments);
    assert_eq!(
        j.tree.len() + 1 + j.jumps,
        n,
        "the tree is a spanning forest"
    );
    assert_eq!(j.jumps, j.jumps_before.len());
    // Every move is a streamline segment or an admissible connector, and every tree edge is
    // walked twice, out and back, or once on the single route of its component.
    let mut walked: HashMap<(u32, u32), usize> = HashMap::new();
    let mut moved = 0.0;
    for i in 1..j.points.len() {
        if j.jumps_before.contains(&i) {
            continue;
        }
        let (a, b) = (j.vertices[i - 1], j.vertices[i]);
        *walked.entry((a.min(b), a.max(b))).or_default() += 1;
        moved += (j.points[i] - j.points[i - 1]).norm();
        let same_line = line_of[a as usize] == line_of[b as usize] && a.abs_diff(b) == 1;
        assert!(
            same_line || sampled_inside(region, j.points[i - 1], j.points[i]),
            "move {i} {:?} -> {:?} leaves the region",
            j.points[i - 1],
            j.points[i]
        );
    }
    assert_eq!(walked.len(), j.tree.len());
    let mut once_degree: HashMap<u32, usize> = HashMap::new();
    for e in &j.tree {
        let w = walked.get(&(e.a, e.b)).copied();
        if closed {
            assert_eq!(w, Some(2), "{e:?}");
        } else {
            assert!(matches!(w, Some(1 | 2)), "{e:?} walked {w:?}");
        }
        if w == Some(1) {
            *once_degree.entry(e.a).or_default() += 1;
            *once_degree.entry(e.b).or_default() += 1;
        }
    }
    // The edges walked once are simple routes, one per run at most.
    assert!(once_degree.values().all(|&d| d <= 2));
    let route_ends = once_degree.values().filter(|&&d| d == 1).count();
    assert!(route_ends <= 2 * (j.jumps + 1));
    assert!((j.line_length_mm + j.connector_length_mm - moved).abs() < 1e-6 * (1.0 + moved));
    let line_len: f64 = lines
        .iter()
        .flat_map(|l| l.windows(2).map(|w| (w[1] - w[0]).norm()))
        .sum();
    if closed {
        assert!((j.line_length_mm - 2.0 * line_len).abs() < 1e-6 * (1.0 + line_len));
    } else {
        assert!(j.line_length_mm >= line_len - 1e-6 * (1.0 + line_len));
        assert!(j.line_length_mm <= 2.0 * line_len + 1e-6 * (1.0 + line_len));
    }
    // Connectors: counted, the longest measured, none over the cut.
    let conn: Vec<f64> = j
        .tree
        .iter()
        .filter(|e| e.kind != JoinEdgeKind::Line)
        .map(|e| (flat[e.b as usize] - flat[e.a as usize]).norm())
        .collect();
    assert_eq!(conn.len(), j.connectors);
    let longest = conn.iter().copied().fold(0.0, f64::max);
    assert!((longest - j.longest_connector_mm).abs() < 1e-12);
    if max_connector_mm > 0.0 {
        assert!(longest <= max_connector_mm);
    }
}

/// Whether 255 points evenly inside `a`-`b` lie in the region and its ends within the
/// micrometre [`admissible`] leaves to vertices on the outline: a check of connectors
/// independent of its shortcuts.
fn sampled_inside(region: &Region, a: Point, b: Point) -> bool {
    region.signed_distance(a) <= 1e-3
        && region.signed_distance(b) <= 1e-3
        && (1..256).all(|k| region.contains(a + (b - a) * (k as f64 / 256.0)))
}

fn alpha(p: Point) -> Option<f64> {
    Some(1.5 + 0.05 * p.x)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, rng_seed: RngSeed::Fixed(0x501E), ..ProptestConfig::default() })]

    #[test]
    fn joined_paths_are_continuous_and_stay_inside(
        radii in prop::collection::vec(6.0f64..18.0, 5..12),
        spacing in 0.4f64..1.5,
        step in 0.3f64..1.2,
        wave in 0.0f64..0.3,
        phase in 0.0f64..6.0,
    ) {
        let region = star(&radii);
        let lines = lines_in(&region, spacing, step, wave, phase);
        prop_assume!(!lines.is_empty());
        let params = JoinParams::DEFAULT.with_entry(Some(pt(0.0, 0.0)));
        let j = join_lines(&region, &lines, &alpha, &params).unwrap();
        check_joined(&region, &lines, &j, false, 0.0);
        // The paper's closed walk, and a cut at the lines' spacing.
        let closed = params.clone().with_single_route(false);
        let c = join_lines(&region, &lines, &alpha, &closed).unwrap();
        check_joined(&region, &lines, &c, true, 0.0);
        prop_assert_eq!(&c.tree, &j.tree);
        let max = spacing * 1.2;
        let cut = params.clone().with_max_connector_mm(max);
        let k = join_lines(&region, &lines, &alpha, &cut).unwrap();
        check_joined(&region, &lines, &k, false, max);
        prop_assert!(k.jumps >= j.jumps);
        // Deterministic, and the same with a triangulation computed beforehand.
        let again = join_lines(&region, &lines, &alpha, &params).unwrap();
        prop_assert_eq!(&again, &j);
        let tri = triangulate_lines(&lines, params.merge_tolerance_mm).unwrap();
        let with = join_lines_with(&region, &lines, &tri, &alpha, &params).unwrap();
        prop_assert_eq!(&with, &j);
    }

    /// `admissible` is sound: a connector it accepts, short (its fast paths) or long, has
    /// every sampled point inside, even in concave stars.
    #[test]
    fn admissible_connectors_are_inside(
        radii in prop::collection::vec(6.0f64..18.0, 5..12),
        ends in prop::collection::vec((2.0f64..38.0, 2.0f64..38.0, -3.0f64..3.0, -3.0f64..3.0), 64),
    ) {
        let region = star(&radii);
        let mut accepted = 0;
        for (x, y, dx, dy) in ends {
            let (a, b) = (pt(x, y), pt(x + dx, y + dy));
            if admissible(&region, a, b) {
                accepted += 1;
                prop_assert!(sampled_inside(&region, a, b), "{a:?} -> {b:?}");
            }
        }
        prop_assert!(accepted > 0);
    }

    #[test]
    fn a_rectangle_is_one_path_without_jumps(
        w in 5.0f64..40.0,
        h in 3.0f64..20.0,
        spacing in 0.3f64..1.0,
        step in 0.3f64..1.0,
        wave in 0.0f64..0.2,
    ) {
        let region = Region::new(vec![pt(0.0, 0.0), pt(w, 0.0), pt(w, h), pt(0.0, h)]).unwrap();
        let lines = lines_in(&region, spacing, step, wave, 0.0);
        prop_assume!(!lines.is_empty());
        // With no cut (max connector 0, the default) the layer is one path.
        let j = join_lines(&region, &lines, &alpha, &JoinParams::default()).unwrap();
        check_joined(&region, &lines, &j, false, 0.0);
        prop_assert_eq!(j.jumps, 0);
        prop_assert_eq!(j.components, 1);
        prop_assert_eq!(j.runs().count(), 1);
        let closed = JoinParams::DEFAULT.with_single_route(false);
        let c = join_lines(&region, &lines, &alpha, &closed).unwrap();
        check_joined(&region, &lines, &c, true, 0.0);
        prop_assert_eq!(c.points.first(), c.points.last());
    }
}

/// Wavy near-vertical lines `spacing` apart across the rectangle `[0, w] x [0, h]`, each from
/// the bottom edge to the top one (its ends on the outline), vertices every `step` mm.
fn outline_to_outline(w: f64, h: f64, spacing: f64, step: f64, wave: f64) -> Vec<Vec<Point>> {
    let mut out = Vec::new();
    let mut x = spacing;
    while x < w - spacing {
        let n = (h / step).ceil().max(2.0) as usize;
        out.push(
            (0..=n)
                .map(|i| {
                    let y = h * i as f64 / n as f64;
                    pt(x + wave * (0.4 * y + x).sin(), y)
                })
                .collect(),
        );
        x += spacing;
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, rng_seed: RngSeed::Fixed(0x7E12), ..ProptestConfig::default() })]

    /// Lines from outline to outline turn into each other at the outline: one path that
    /// stays inside and visits every vertex, most lines sewn once, the same as the walk
    /// without turns where turns are off.
    #[test]
    fn lines_ending_on_the_outline_turn_there(
        w in 5.0f64..30.0,
        h in 15.0f64..30.0,
        spacing in 0.3f64..0.5,
        step in 0.3f64..1.0,
        wave in 0.0f64..0.1,
    ) {
        let region = Region::new(vec![pt(0.0, 0.0), pt(w, 0.0), pt(w, h), pt(0.0, h)]).unwrap();
        let lines = outline_to_outline(w, h, spacing, step, wave);
        prop_assume!(lines.len() >= 2);
        let j = join_lines(&region, &lines, &alpha, &JoinParams::default()).unwrap();
        check_joined(&region, &lines, &j, false, 0.0);
        prop_assert_eq!(j.jumps, 0);
        prop_assert!(j.turns >= 1 && j.turns < lines.len(), "{} turns", j.turns);
        let line_len: f64 = lines
            .iter()
            .flat_map(|l| l.windows(2).map(|w| (w[1] - w[0]).norm()))
            .sum();
        prop_assert!(j.line_length_mm <= 1.2 * line_len, "{} of {line_len}", j.line_length_mm);
        let off = JoinParams::default().with_turn_reach_mm(0.0);
        let k = join_lines(&region, &lines, &alpha, &off).unwrap();
        check_joined(&region, &lines, &k, false, 0.0);
        prop_assert_eq!(k.turns, 0);
        prop_assert!(j.line_length_mm + j.connector_length_mm
            < k.line_length_mm + k.connector_length_mm);
        let again = join_lines(&region, &lines, &alpha, &JoinParams::default()).unwrap();
        prop_assert_eq!(&again, &j);
    }
}

/// A path of gentle bends (at most 0.15 rad per vertex, a radius above 2 mm) with occasional
/// sharp corners and turn-arounds; every segment at least the corner minimum (0.45 mm), below
/// which corners are cut (docs/stitching.md).
fn wiggly_path() -> impl Strategy<Value = Vec<Point>> {
    prop::collection::vec((0.45f64..2.5, -1.0f64..1.0, 0u8..10), 2..60).prop_map(|steps| {
        let mut p = pt(0.0, 0.0);
        let mut heading: f64 = 0.0;
        let mut out = vec![p];
        for (len, turn, kind) in steps {
            heading += match kind {
                0 => std::f64::consts::PI,
                1 => 1.2 + turn.abs(),
                _ => turn * 0.15,
            };
            p += embroider_core::Vector::new(heading.cos(), heading.sin()) * len;
            out.push(p);
        }
        out
    })
}

/// Whether path vertex `i` is a sharp corner (turn above 60 degrees).
fn corner_points(path: &[Point]) -> Vec<Point> {
    (1..path.len().saturating_sub(1))
        .filter(|&i| {
            let (u, v) = (path[i] - path[i - 1], path[i + 1] - path[i]);
            u.dot(&v) / (u.norm() * v.norm()) < 0.5
        })
        .map(|i| path[i])
        .collect()
}

/// Locates each needle point on the path, walking forward: the segment index and the
/// point's arclength.
fn locate(path: &[Point], needles: &[Point]) -> Vec<(usize, f64)> {
    let mut cum = vec![0.0];
    for w in path.windows(2) {
        cum.push(cum[cum.len() - 1] + (w[1] - w[0]).norm());
    }
    let mut seg = 0;
    let mut last_s = 0.0f64;
    let mut out = Vec::new();
    for &q in needles {
        let mut found = None;
        for k in seg..path.len() - 1 {
            let (t, c) = embroider_core::closest_on_segment(q, path[k], path[k + 1]);
            let s = cum[k] + t * (path[k + 1] - path[k]).norm();
            if (c - q).norm() < 1e-7 && s >= last_s - 1e-9 {
                found = Some((k, s));
                break;
            }
        }
        let (k, s) = found.expect("every needle point lies on the path, in order");
        seg = k;
        last_s = s;
        out.push((k, s));
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, rng_seed: RngSeed::Fixed(0x57C4), ..ProptestConfig::default() })]

    #[test]
    fn stitches_respect_lengths_and_tolerance(path in wiggly_path()) {
        let params = PlanParams::DEFAULT.with_tie_stitches(0);
        let s = plan_stitches(&path, &params).unwrap();
        prop_assert_eq!(s.first(), path.first());
        prop_assert_eq!(s.last(), path.last());
        let corners = corner_points(&path);
        for w in s.windows(2) {
            let l = (w[1] - w[0]).norm();
            prop_assert!(l <= params.max_stitch_mm + 1e-9, "stitch of {l} mm");
            prop_assert!(l >= params.min_corner_stitch_mm - 1e-9, "stitch of {l} mm");
            if l < params.min_stitch_mm - 1e-9 {
                // Only into or out of a kept sharp corner.
                let at_corner = corners.iter().any(|c| *c == w[0] || *c == w[1]);
                prop_assert!(at_corner, "short stitch of {l} mm away from corners");
            }
        }
        // Chords within the tolerance of the path they replace.
        let at = locate(&path, &s);
        for k in 1..at.len() {
            let (a, b) = (s[k - 1], s[k]);
            for v in &path[at[k - 1].0 + 1..=at[k].0] {
                let (_, c) = embroider_core::closest_on_segment(*v, a, b);
                prop_assert!((v - c).norm() <= params.tolerance_mm + 1e-9,
                    "vertex {v:?} is {} mm from stitch {a:?} -> {b:?}", (v - c).norm());
            }
        }
        prop_assert_eq!(plan_stitches(&path, &params).unwrap(), s);
    }

    #[test]
    fn locks_are_short_and_layers_have_no_jumps(path in wiggly_path()) {
        let params = PlanParams::default();
        let s = plan_stitches(&path, &params).unwrap();
        let total: f64 = path.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        // Locks are sewn when the path is long enough and their chords clear the corner
        // minimum (a sharp bend in the first or last lock length drops them).
        let along = |from_end: bool| {
            let mut acc = 0.0;
            let pts: Vec<Point> = if from_end { path.iter().rev().copied().collect() } else { path.clone() };
            for w in pts.windows(2) {
                let l = (w[1] - w[0]).norm();
                if acc + l >= params.tie_stitch_mm {
                    let q = w[0] + (w[1] - w[0]) * ((params.tie_stitch_mm - acc) / l);
                    return (q - pts[0]).norm();
                }
                acc += l;
            }
            0.0
        };
        let locks = along(false) >= params.min_corner_stitch_mm && along(true) >= params.min_corner_stitch_mm;
        if total >= 4.0 * params.tie_stitch_mm && locks {
            // 3 locks at each end, each at most the lock length.
            for w in s[..4].windows(2).chain(s[s.len() - 4..].windows(2)) {
                prop_assert!((w[1] - w[0]).norm() <= params.tie_stitch_mm + 1e-9);
            }
            prop_assert_eq!(s[0], s[2]);
            prop_assert_eq!(s[s.len() - 1], s[s.len() - 3]);
        }
        let mut d = Design::new("p", vec![]);
        add_layer(&mut d, &s, &thread([10, 20, 30]), &LayerParams::default()).unwrap();
        let c = d.counts();
        prop_assert_eq!(c.jumps, 1);
        prop_assert_eq!(c.stitches, s.len());
        prop_assert_eq!(d.stitches[0].command, Command::Jump);
        prop_assert!(d.stitches[1..].iter().all(|r| r.command == Command::Stitch));
    }
}

/// A short path (at most about 2 mm): steps of 0 to 0.6 mm in any direction, so it may
/// double back, close on itself or never get a stitch's length from its start; offset
/// off the files' 0.1 mm grid.
fn short_path() -> impl Strategy<Value = Vec<Point>> {
    (
        (-20.0f64..20.0, -20.0f64..20.0),
        prop::collection::vec((0.0f64..0.6, -3.2f64..3.2), 1..5),
    )
        .prop_map(|((x, y), steps)| {
            let mut p = pt(x, y);
            let mut out = vec![p];
            for (len, heading) in steps {
                p += embroider_core::Vector::new(heading.cos(), heading.sin()) * len;
                out.push(p);
            }
            out
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, rng_seed: RngSeed::Fixed(0x5407), ..ProptestConfig::default() })]

    /// Short runs (what a join leaves between two jumps, docs/stitching.md) never give a
    /// stitch under the corner minimum, locks or not: too short for one, they give none.
    /// Sewn one after another into a design and written out, no stitch in any file is
    /// under 0.3 mm.
    #[test]
    fn short_runs_never_give_short_stitches(
        paths in prop::collection::vec(short_path(), 1..12),
        ties in 0usize..4,
    ) {
        let params = PlanParams::DEFAULT.with_tie_stitches(ties);
        let floor = params.min_corner_stitch_mm;
        let mut d = Design::new("short", vec![]);
        for path in &paths {
            let s = plan_stitches(path, &params).unwrap();
            for w in s.windows(2) {
                let l = (w[1] - w[0]).norm();
                prop_assert!(l >= floor - 1e-9 && l <= params.max_stitch_mm + 1e-9,
                    "stitch of {l} mm in {s:?} from {path:?}");
            }
            let (first, last) = (path[0], path[path.len() - 1]);
            if (last - first).norm() >= floor {
                prop_assert_eq!((s.first(), s.last()), (Some(&first), Some(&last)));
            } else if let (Some(a), Some(b)) = (s.first(), s.last()) {
                prop_assert_eq!((*a, *b), (first, last));
            }
            add_layer(&mut d, &s, &thread([10, 20, 30]), &LayerParams::default()).unwrap();
        }
        d.end();
        if let Some(l) = d.stitch_lengths() {
            prop_assert!(l.min >= floor - 1e-9, "{l:?}");
        }
        for f in Format::ALL {
            let mut bytes = Vec::new();
            f.write(&d, &mut bytes).unwrap();
            if let Some(l) = f.read(&bytes[..]).unwrap().stitch_lengths() {
                prop_assert!(l.min >= 0.3, "{}: {l:?}", f.name());
            }
        }
    }
}

fn thread(rgb: [u8; 3]) -> Thread {
    Thread {
        brand: "custom".into(),
        code: String::new(),
        name: format!("{rgb:?}"),
        rgb,
    }
}

/// Region -> lines -> joined path -> needle points -> design -> file and previews.
fn sample_design() -> Design {
    let region = star(&[12.0, 9.0, 14.0, 8.0, 13.0, 10.0, 11.0]);
    let lines = lines_in(&region, 0.5, 0.4, 0.1, 0.0);
    let j = join_lines(&region, &lines, &alpha, &JoinParams::default()).unwrap();
    let plan = PlanParams::default();
    let mut d = Design::new("sample", vec![]);
    let lp = LayerParams::default();
    for run in j.runs() {
        add_layer(
            &mut d,
            &plan_stitches(run, &plan).unwrap(),
            &thread([180, 30, 40]),
            &lp,
        )
        .unwrap();
    }
    let b = embroider_core::BBox::from_points(&j.points).unwrap();
    let under = plan_stitches(&[b.min, pt(b.max.x, b.min.y)], &plan).unwrap();
    add_layer(&mut d, &under, &thread([20, 40, 160]), &lp).unwrap();
    d.end();
    d
}

#[test]
fn a_joined_layer_becomes_a_valid_design() {
    let d = sample_design();
    d.validate().unwrap();
    let c = d.counts();
    assert_eq!(c.color_changes, 1);
    assert!(c.stitches > 400, "{c:?}");
    let lengths = d.stitch_lengths().unwrap();
    assert!(lengths.min >= 0.3 - 1e-9, "{lengths:?}");
    assert!(lengths.max <= 3.0 + 1e-9, "{lengths:?}");
    let mut bytes = Vec::new();
    Format::Dst.write(&d, &mut bytes).unwrap();
    let read = Format::Dst.read(&bytes[..]).unwrap();
    assert_eq!(read.counts().color_changes, 1);
}

#[test]
fn svg_preview_is_well_formed() {
    let d = sample_design();
    let mut out = Vec::new();
    render_svg(&d, &PreviewParams::default(), &mut out).unwrap();
    let svg = String::from_utf8(out.clone()).unwrap();
    assert!(svg.starts_with("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg "));
    assert!(svg.ends_with("</svg>\n"));
    assert_eq!(svg.matches("<svg").count(), 1);
    assert_eq!(svg.matches("<g ").count(), svg.matches("</g>").count());
    assert!(svg.contains("stroke=\"#b41e28\"") && svg.contains("stroke=\"#1428a0\""));
    assert!(svg.contains("stroke-width=\"0.400\""));
    for tag in svg.split('<').skip(1) {
        let closed = tag.starts_with('/') || tag.starts_with('?') || tag.contains("/>");
        let opens = tag.starts_with("svg") || tag.starts_with("g ");
        assert!(closed || opens, "unclosed tag <{tag}");
    }
    assert_eq!(
        svg.matches("<polyline").count(),
        svg.matches("/>").count() - 1 - svg.matches("<line").count()
    );
    // Deterministic bytes.
    let mut again = Vec::new();
    render_svg(&d, &PreviewParams::default(), &mut again).unwrap();
    assert_eq!(again, out);
    assert!(!svg.contains("id=\"connectors\""));
    // Connectors in a group of their own, after the stitches.
    let mut with = Vec::new();
    let conn = [[pt(1.0, 1.0), pt(1.0, 2.0)], [pt(2.0, 1.0), pt(2.5, 2.0)]];
    render_svg_with_connectors(&d, &conn, &PreviewParams::default(), &mut with).unwrap();
    let with = String::from_utf8(with).unwrap();
    let group = with
        .split("<g id=\"connectors\"")
        .nth(1)
        .expect("a connectors group");
    let group = &group[..group.find("</g>").unwrap()];
    assert_eq!(group.matches("<line").count(), 2);
    assert!(group.contains("x1=\"2.000\" y1=\"1.000\" x2=\"2.500\" y2=\"2.000\""));
    assert_eq!(with.matches("<g ").count(), with.matches("</g>").count());
    let nan = [[pt(f64::NAN, 1.0), pt(1.0, 2.0)]];
    assert!(render_svg_with_connectors(&d, &nan, &PreviewParams::default(), Vec::new()).is_err());
}

#[test]
fn png_preview_shows_the_stitches() {
    let d = sample_design();
    let p = PreviewParams::default();
    let img = render_png(&d, &p).unwrap();
    let b = d.bounds().unwrap();
    let origin = b.min - embroider_core::Vector::new(1.0, 1.0) * (p.margin_mm + 0.2);
    // Every stitch position is drawn in a thread colour, not the fabric.
    for s in d.stitches.iter().filter(|s| s.command == Command::Stitch) {
        let x = ((s.x - origin.x) * p.px_per_mm) as u32;
        let y = ((s.y - origin.y) * p.px_per_mm) as u32;
        assert_ne!(img.get_pixel(x, y).0, p.fabric, "({}, {})", s.x, s.y);
    }
    // The corners of the margin stay fabric.
    assert_eq!(img.get_pixel(0, 0).0, p.fabric);
    let mut png = Vec::new();
    write_png(&d, &p, &mut png).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let decoded = image::load_from_memory(&png).unwrap().to_rgb8();
    assert_eq!(decoded, img);
    let mut again = Vec::new();
    write_png(&d, &p, &mut again).unwrap();
    assert_eq!(again, png);
    let huge = PreviewParams::DEFAULT.with_px_per_mm(1e4);
    assert!(render_png(&d, &huge).is_err());
}

/// The whole layer on the engine's own output: streamlines of a turning field in a
/// concave region, regularised, joined, planned and added to a design.
#[test]
fn engine_streamlines_join_into_one_layer() {
    use embroider_core::{EngineParams, RegularizeParams, Vector, regularize, streamlines};
    let region = star(&[12.0, 8.0, 13.0, 9.0, 12.5, 8.5]);
    let v = |p: Point| {
        let t = 0.3 + 0.04 * (p.x - 20.0);
        Some(Vector::new(t.cos(), t.sin()))
    };
    let a = |p: Point| Some(1.2 + 0.03 * (p.y - 8.0).max(0.0));
    let s = streamlines(&region, &v, &a, &EngineParams::default()).unwrap();
    let lines: Vec<Vec<Point>> = s.lines.iter().map(|l| l.points.clone()).collect();
    assert!(lines.len() > 20, "{} lines", lines.len());
    let r = regularize(&region, &lines, &v, &a, &RegularizeParams::default()).unwrap();
    let j = join_lines(&region, &r.lines, &a, &JoinParams::default()).unwrap();
    check_joined(&region, &r.lines, &j, false, 0.0);
    assert_eq!(
        j.jumps, 0,
        "{} components, {} bridges",
        j.components, j.bridges
    );
    let plan = PlanParams::default();
    let needles = plan_stitches(&j.points, &plan).unwrap();
    let mut d = Design::new("engine", vec![]);
    add_layer(
        &mut d,
        &needles,
        &thread([90, 20, 60]),
        &LayerParams::default(),
    )
    .unwrap();
    d.end();
    d.validate().unwrap();
    assert_eq!(d.counts().jumps, 1);
    let l = d.stitch_lengths().unwrap();
    assert!(l.min >= 0.3 - 1e-9 && l.max <= 3.0 + 1e-9, "{l:?}");
}
