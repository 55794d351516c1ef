//! Property tests of the stroke-interpolated direction field: unit length, continuity,
//! reproduction of the strokes, and definition over the whole region.

use embroider_core::{DirectionField, Point, Region, Vector, pt};
use embroider_fields::{Stroke, StrokeField, StrokeFieldParams};
use proptest::prelude::*;
use std::f64::consts::TAU;

/// A star-shaped region of size about `2 r` and a smooth random flow `angle(p)` over it,
/// sampled by `k` short strokes at random interior points.
#[derive(Debug, Clone)]
struct Case {
    region: Region,
    strokes: Vec<Stroke>,
}

fn case() -> impl Strategy<Value = Case> {
    (5usize..30, 10.0f64..80.0, any::<u64>(), 1usize..25).prop_map(|(n, r, seed, k)| {
        let mut s = seed | 1;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let pts: Vec<Point> = (0..n)
            .map(|i| {
                let a = (i as f64 + 0.8 * next()) / n as f64 * TAU;
                let rr = r * (0.5 + 0.5 * next());
                pt(rr * a.cos(), rr * a.sin())
            })
            .collect();
        let region = Region::new(pts).unwrap();
        // A flow turning by at most ~90 degrees across the region.
        let (a0, gx, gy) = (next() * TAU, (next() - 0.5) / r, (next() - 0.5) / r);
        let angle = |p: Point| a0 + gx * p.x + gy * p.y;
        let b = region.bbox();
        let mut strokes = Vec::new();
        let mut tries = 0;
        while strokes.len() < k && tries < 10_000 {
            tries += 1;
            let p = pt(b.min.x + next() * b.width(), b.min.y + next() * b.height());
            let len = 0.08 * r;
            if region.signed_distance(p) > -len {
                continue;
            }
            // Keep strokes apart so they do not contradict each other at close range.
            if strokes
                .iter()
                .any(|s: &Stroke| (s.start - p).norm() < 0.25 * r)
            {
                continue;
            }
            let d = Vector::new(angle(p).cos(), angle(p).sin()) * len;
            strokes.push(Stroke::new(p - d * 0.5, p + d * 0.5));
        }
        if strokes.is_empty() {
            let c = region.centroid();
            strokes.push(Stroke::new(c, c + Vector::new(0.01, 0.0)));
        }
        Case { region, strokes }
    })
}

fn angle_deg(a: Vector, b: Vector) -> f64 {
    a.dot(&b).clamp(-1.0, 1.0).acos().to_degrees()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, rng_seed: proptest::test_runner::RngSeed::Fixed(0x5713), ..ProptestConfig::default() })]

    #[test]
    fn field_is_unit_continuous_and_matches_strokes(c in case()) {
        let f = StrokeField::build(&c.region, &c.strokes, &StrokeFieldParams::default()).unwrap();
        let rep = f.report().clone();
        prop_assert!(rep.max_stroke_error_deg < 2.0, "stroke error {}", rep.max_stroke_error_deg);
        // Along every stroke, the field follows it within 2 degrees.
        for s in &c.strokes {
            let d = s.direction().unwrap();
            for k in 0..=10 {
                let p = s.start + (s.end - s.start) * (k as f64 / 10.0);
                let v = f.direction(p).unwrap();
                prop_assert!(angle_deg(v, d) < 2.0);
            }
        }
        // Unit length and defined on the whole region, border included.
        let b = c.region.bbox();
        let h = 1e-3 * b.longest_side();
        let mut checked = 0;
        for i in 0..40 {
            for j in 0..40 {
                let p = pt(b.min.x + b.width() * i as f64 / 39.0, b.min.y + b.height() * j as f64 / 39.0);
                if !c.region.contains(p) {
                    continue;
                }
                let Some(v) = f.direction(p) else {
                    // Undefined only where strokes cancel out, which the report must say.
                    prop_assert!(rep.degenerate_nodes > 0);
                    continue;
                };
                prop_assert!((v.norm() - 1.0).abs() < 1e-12);
                // Continuity: a step of 1/1000 of the region turns the field by little.
                if let Some(w) = f.direction(p + Vector::new(h, h * 0.5)) {
                    prop_assert!(angle_deg(v, w) < 3.0, "jump {} at {:?}", angle_deg(v, w), p);
                }
                checked += 1;
            }
        }
        prop_assert!(checked > 100);
        for (a, _) in c.region.edges() {
            prop_assert!(f.direction(a).is_some() || rep.degenerate_nodes > 0, "vertex {:?}", a);
        }
    }
}
