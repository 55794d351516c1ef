//! Unit tests of joining: paths, trees, bridges and walks on small hand-made layers.

use super::bridges::*;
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
    let edges: std::collections::HashSet<(u32, u32)> = j.tree.iter().map(|e| (e.a, e.b)).collect();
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

/// Vertical lines across a 10 mm square, `n` of them `spacing` apart, each from the top
/// edge to the bottom one in 0.5 mm steps.
fn outline_to_outline(n: usize, spacing: f64) -> Vec<Vec<Point>> {
    (0..n)
        .map(|k| {
            let x = 1.0 + k as f64 * spacing;
            (0..=20).map(|i| pt(x, 0.5 * i as f64)).collect()
        })
        .collect()
}

#[test]
fn lines_from_outline_to_outline_turn_at_it_and_are_sewn_once() {
    let region = square(10.0);
    let lines = outline_to_outline(8, 1.0);
    let alpha = |_: Point| Some(1.0);
    let j = join_lines(&region, &lines, &alpha, &JoinParams::default()).unwrap();
    assert_eq!(j.jumps, 0);
    // Each of the 7 connectors is a turn one vertex in from the ends, alternating top and
    // bottom: every line is sewn once.
    assert_eq!(j.turns, 7);
    assert_eq!(j.connectors, 7);
    // Each line once, less the stubs at its ends that are sewn out and back: at most one
    // 0.5 mm stub at each end of each line.
    assert!(
        j.line_length_mm >= 80.0 && j.line_length_mm <= 80.0 + 8.0 * 2.0 * 0.5 + 1e-9,
        "{}",
        j.line_length_mm
    );
    for w in j.points.windows(2) {
        assert!(admissible(&region, w[0], w[1]), "{w:?}");
    }
    let mut seen = [false; 8 * 21];
    for &v in &j.vertices {
        seen[v as usize] = true;
    }
    assert!(seen.iter().all(|&s| s), "every vertex is sewn");

    // Without turns the rungs the tree picks make most lines excursions, out and back.
    let no_turns = JoinParams::default().with_turn_reach_mm(0.0);
    let k = join_lines(&region, &lines, &alpha, &no_turns).unwrap();
    assert_eq!(k.turns, 0);
    assert!(
        k.line_length_mm > 1.5 * j.line_length_mm,
        "{}",
        k.line_length_mm
    );
}

#[test]
fn turns_are_not_taken_when_they_cost_more_than_they_save() {
    // Two short lines 2.5 mm apart: a turn saves little doubled thread and lays 2.5 mm
    // across the flow; the walk without it is kept.
    let region = square(10.0);
    let lines = vec![
        (0..=4)
            .map(|i| pt(1.0, 0.25 * i as f64))
            .collect::<Vec<_>>(),
        (0..=4).map(|i| pt(3.5, 0.25 * i as f64)).collect(),
    ];
    let alpha = |_: Point| Some(0.4);
    let j = join_lines(&region, &lines, &alpha, &JoinParams::default()).unwrap();
    assert_eq!(j.turns, 0);
    assert_eq!(j.jumps, 0);
}

#[test]
fn turn_reach_is_validated() {
    for bad in [-1.0, f64::NAN, 1e9] {
        let p = JoinParams::default().with_turn_reach_mm(bad);
        assert!(p.validate().is_err(), "{bad}");
    }
}
