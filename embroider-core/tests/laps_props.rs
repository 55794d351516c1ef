//! Property tests of the laps round holes (issue 16): a whirl round a hole gets as many closed
//! lines as the narrowest gap between the hole and the outline holds, and every line stays in
//! the region.

use embroider_core::{EndReason, EngineParams, Point, Region, SourceKind, Vector, pt, streamlines};
use proptest::prelude::*;

fn circle(c: Point, r: f64, n: usize) -> Vec<Point> {
    (0..n)
        .map(|k| {
            let t = std::f64::consts::TAU * k as f64 / n as f64;
            c + Vector::new(t.cos(), t.sin()) * r
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, rng_seed: proptest::test_runner::RngSeed::Fixed(0x1A95), ..ProptestConfig::default() })]

    #[test]
    fn a_whirl_round_a_hole_is_sewn_in_laps(
        outer in 10.0f64..20.0,
        hole in 1.0f64..4.0,
        off in 0.0f64..0.3,
        angle in 0.0f64..std::f64::consts::TAU,
        alpha in 0.8f64..2.5,
        clockwise in any::<bool>(),
    ) {
        let o = pt(25.0, 25.0);
        let gap = outer - hole;
        let hc = o + Vector::new(angle.cos(), angle.sin()) * (off * gap);
        let region = Region::with_holes(circle(o, outer, 128), vec![circle(hc, hole, 48)]).unwrap();
        let sign = if clockwise { -1.0 } else { 1.0 };
        let dir = move |p: Point| {
            let r = p - hc;
            (r.norm() > 1e-9).then(|| Vector::new(-r.y, r.x) * (sign / r.norm()))
        };
        let den = move |_: Point| Some(alpha);
        let s = streamlines(&region, &dir, &den, &EngineParams::DEFAULT).unwrap();
        for l in &s.lines {
            for &p in &l.points {
                prop_assert!(region.contains(p), "{:?} outside", p);
            }
        }
        let laps: Vec<_> = s.lines.iter().filter(|l| l.source == SourceKind::Lap).collect();
        prop_assert_eq!(laps.len(), s.stats.lap_lines);
        // Circles round the hole's centre that clear the outline: the narrowest gap's worth,
        // give or take the 16 cuts' aim and the polygons' flats.
        let narrowest = outer - (hc - o).norm() - hole;
        let want = alpha * narrowest;
        let n = laps.len() as f64;
        prop_assert!(n >= 0.85 * want - 1.5 && n <= 1.05 * want + 1.0, "{} laps for {:.1}", n, want);
        for l in &laps {
            prop_assert_eq!(l.end, EndReason::Loop);
            let (a, b) = (l.points[0], *l.points.last().unwrap());
            prop_assert!((a - b).norm() < 0.3, "a lap closes: {:?} {:?}", a, b);
        }
    }
}
