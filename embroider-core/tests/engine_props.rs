//! Property tests of the streamline engine (paper sections 3.1 to 3.3) on random analytic
//! fields and regions.

mod common;

use common::{angle_deg, case};
use embroider_core::internals::solve_sparse_assignment;
use embroider_core::{
    DirectionField, Divergence, EndReason, EngineParams, Point, sample_boundary, sample_interior,
    streamlines,
};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig { cases: 40, rng_seed: proptest::test_runner::RngSeed::Fixed(0xD1CE), ..ProptestConfig::default() })]

    #[test]
    fn sampling_is_exact((region, flow) in case()) {
        let div = Divergence::compute(&region, &flow, &flow, 0.4).unwrap();
        let (pos, neg) = div.integrals();
        let sources = sample_interior(&div, &region, 1.0);
        let sinks = sample_interior(&div, &region, -1.0);
        prop_assert_eq!(sources.points.len() as f64, pos.round());
        prop_assert_eq!(sinks.points.len() as f64, neg.round());
        let h = div.spec().spacing;
        let cell_div = |p: Point| div.div_at(div.nearest_node(p));
        for (samples, sign) in [(&sources, 1.0), (&sinks, -1.0)] {
            for leaf in &samples.leaves {
                prop_assert!((leaf.mass - 1.0).abs() < 1e-9, "leaf mass {}", leaf.mass);
                prop_assert!(region.contains(leaf.point));
                // In Omega+ (sources) or Omega- (sinks): the dual cell holding the point has
                // divergence of that sign.
                prop_assert!(sign * cell_div(leaf.point) > 0.0, "{:?}", leaf.point);
            }
        }
        let _ = h;
        // Boundary sources: the rounded inflow, all on the outline where the flow enters.
        let b = sample_boundary(&region, &flow, &flow, 0.4);
        prop_assert_eq!(b.points.len() as f64, b.inflow.round());
        for p in &b.points {
            prop_assert!(p.distance == 0.0 && region.closest_point(p.point).distance < 1e-9);
            // Inflow is measured per piece (0.4 mm here), so where it changes sign within a
            // piece a source may sit where the flow is a hair past tangent.
            let z = flow.direction(p.point).unwrap();
            prop_assert!(p.t > 0.0 && p.t < 1.0);
            prop_assert!(region.edge_normal(p.edge).dot(&z) < 0.02);
        }
    }

    #[test]
    fn divergence_theorem_holds((region, flow) in case()) {
        let div = Divergence::compute(&region, &flow, &flow, 0.2).unwrap();
        let (pos, neg) = div.integrals();
        let b = sample_boundary(&region, &flow, &flow, 0.05);
        let gross = b.inflow + b.outflow;
        prop_assert!(
            ((pos - neg) - (b.outflow - b.inflow)).abs() <= 0.01 * gross,
            "interior {} vs flux {} (gross {})", pos - neg, b.outflow - b.inflow, gross
        );
    }

    #[test]
    fn streamlines_stay_inside_and_follow_the_field((region, flow) in case()) {
        let s = streamlines(&region, &flow, &flow, &EngineParams::default()).unwrap();
        let trimmed = s.lines.iter().filter(|l| l.end == EndReason::Sink).count();
        prop_assert_eq!(trimmed, s.stats.assigned_sinks, "each assigned sink trims exactly one line");
        for l in &s.lines {
            prop_assert!(l.points.len() >= 2);
            for &p in &l.points {
                prop_assert!(region.contains(p), "vertex {:?} outside", p);
            }
            for w in l.points.windows(2) {
                let seg = w[1] - w[0];
                if seg.norm() < 1e-9 {
                    continue;
                }
                let mid = nalgebra::center(&w[0], &w[1]);
                let v = flow.direction(mid).unwrap();
                prop_assert!(angle_deg(seg, v) < 1.0, "segment off the field by {}", angle_deg(seg, v));
            }
        }
    }

    #[test]
    fn assignment_is_optimal(
        costs in prop::collection::vec(prop::collection::vec(prop::option::of(0.0f64..10.0), 1..7), 1..7),
        reach in 1.0f64..12.0,
    ) {
        // Rows: sinks; columns: lines; None = not a candidate.
        let n_cols = costs.iter().map(|r| r.len()).max().unwrap();
        let rows: Vec<Vec<(usize, f64)>> = costs
            .iter()
            .map(|r| r.iter().enumerate().filter_map(|(c, x)| x.filter(|&x| x <= reach).map(|x| (c, x))).collect())
            .collect();
        let sparse = solve_sparse_assignment(n_cols, &rows, reach);
        let best = brute_force(&rows, n_cols, reach);
        prop_assert!((sparse.cost - best).abs() < 1e-9, "sparse {} vs exact {}", sparse.cost, best);
        // A valid assignment: distinct columns, candidates only.
        let mut used = vec![false; n_cols];
        for (r, c) in sparse.col_of_row.iter().enumerate() {
            if let Some(c) = c {
                prop_assert!(!used[*c]);
                used[*c] = true;
                prop_assert!(rows[r].iter().any(|e| e.0 == *c));
            }
        }
    }
}

/// Exhaustive search over all assignments (rows to distinct candidate columns, or none).
fn brute_force(rows: &[Vec<(usize, f64)>], n_cols: usize, unassigned: f64) -> f64 {
    fn go(r: usize, rows: &[Vec<(usize, f64)>], used: &mut Vec<bool>, unassigned: f64) -> f64 {
        if r == rows.len() {
            return 0.0;
        }
        let mut best = unassigned + go(r + 1, rows, used, unassigned);
        for &(c, x) in &rows[r] {
            if !used[c] {
                used[c] = true;
                best = best.min(x + go(r + 1, rows, used, unassigned));
                used[c] = false;
            }
        }
        best
    }
    go(0, rows, &mut vec![false; n_cols], unassigned)
}
