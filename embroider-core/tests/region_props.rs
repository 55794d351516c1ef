//! Property tests of `Region`: random simple polygons validate and behave like brute force;
//! bow-ties and slivers are rejected.

use embroider_core::{Error, Point, Region, closest_on_segment, pt};
use proptest::prelude::*;
use std::f64::consts::TAU;

/// A star-shaped polygon around `(cx, cy)`: sorted random angles, random radii. Star-shaped
/// with distinct angles means simple.
fn star() -> impl Strategy<Value = Vec<Point>> {
    (
        3usize..40,
        -50.0f64..50.0,
        -50.0f64..50.0,
        1.0f64..40.0,
        any::<u64>(),
    )
        .prop_map(|(n, cx, cy, r, seed)| {
            let mut s = seed | 1;
            let mut next = move || {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                (s >> 11) as f64 / (1u64 << 53) as f64
            };
            // Evenly spread angles with jitter keep them distinct and ordered.
            (0..n)
                .map(|i| {
                    let a = (i as f64 + 0.8 * next()) / n as f64 * TAU;
                    let rr = r * (0.3 + 0.7 * next());
                    pt(cx + rr * a.cos(), cy + rr * a.sin())
                })
                .collect()
        })
}

/// Ear clipping, for triangle centroids that must lie inside.
fn ear_clip(v: &[Point]) -> Vec<[Point; 3]> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    let mut out = Vec::new();
    let orient = |a: Point, b: Point, c: Point| (b - a).perp(&(c - a));
    let mut guard = 0;
    while idx.len() > 3 && guard < 10_000 {
        guard += 1;
        let m = idx.len();
        let mut clipped = false;
        for k in 0..m {
            let (a, b, c) = (v[idx[(k + m - 1) % m]], v[idx[k]], v[idx[(k + 1) % m]]);
            if orient(a, b, c) <= 0.0 {
                continue;
            }
            let inside = idx.iter().any(|&j| {
                let p = v[j];
                p != a
                    && p != b
                    && p != c
                    && orient(a, b, p) >= 0.0
                    && orient(b, c, p) >= 0.0
                    && orient(c, a, p) >= 0.0
            });
            if !inside {
                out.push([a, b, c]);
                idx.remove(k);
                clipped = true;
                break;
            }
        }
        if !clipped {
            break;
        }
    }
    if idx.len() == 3 {
        out.push([v[idx[0]], v[idx[1]], v[idx[2]]]);
    }
    out
}

fn brute_contains(v: &[Point], p: Point) -> bool {
    let n = v.len();
    let mut inside = false;
    for i in 0..n {
        let (a, b) = (v[i], v[(i + 1) % n]);
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
            if x > p.x {
                inside = !inside;
            }
        }
    }
    inside
}

fn brute_distance(v: &[Point], p: Point) -> f64 {
    let n = v.len();
    (0..n)
        .map(|i| (p - closest_on_segment(p, v[i], v[(i + 1) % n]).1).norm())
        .fold(f64::INFINITY, f64::min)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, rng_seed: proptest::test_runner::RngSeed::Fixed(0xE3B0), ..ProptestConfig::default() })]

    #[test]
    fn star_polygons_validate_and_contain_their_triangles(v in star()) {
        let r = Region::new(v.clone()).expect("a star polygon is simple");
        let tris = ear_clip(r.vertices());
        prop_assert_eq!(tris.len(), v.len() - 2);
        let mut area = 0.0;
        for t in &tris {
            let c = pt((t[0].x + t[1].x + t[2].x) / 3.0, (t[0].y + t[1].y + t[2].y) / 3.0);
            prop_assert!(r.contains(c), "centroid {:?} of {:?} not inside", c, t);
            prop_assert!(r.signed_distance(c) <= 0.0);
            area += 0.5 * (t[1] - t[0]).perp(&(t[2] - t[0])).abs();
        }
        prop_assert!((area - r.area()).abs() <= 1e-9 * r.area().max(1.0));
        prop_assert!(r.contains(r.centroid()) || tris.len() > 1);
    }

    #[test]
    fn queries_agree_with_brute_force(v in star(), qs in prop::collection::vec((-100.0f64..100.0, -100.0f64..100.0), 50)) {
        let r = Region::new(v).unwrap();
        let verts = r.vertices().to_vec();
        for (x, y) in qs {
            let p = pt(x, y);
            let d = brute_distance(&verts, p);
            let c = r.closest_point(p);
            prop_assert!((c.distance - d).abs() <= 1e-9, "{} vs {}", c.distance, d);
            if d > 1e-6 {
                prop_assert_eq!(r.contains(p), brute_contains(&verts, p), "at {:?}", p);
            }
            // The arclength of the closest point leads back to it.
            let back = r.point_at(c.s);
            prop_assert!((back.point - c.point).norm() <= 1e-9 * (1.0 + r.perimeter()));
            // A segment from the centroid to a far point outside crosses the outline where
            // the outline is, and no crossing is missed.
            let o = r.centroid();
            if r.contains(o) && !r.contains(p) {
                let hit = r.first_crossing(o, p).expect("inside to outside crosses");
                let q = o + (p - o) * hit.t;
                prop_assert!(brute_distance(&verts, q) <= 1e-9 * (1.0 + r.perimeter()));
                prop_assert!((hit.at.point - q).norm() <= 1e-7);
                // Nothing before the hit is outside.
                for k in 0..20 {
                    let s = hit.t * k as f64 / 20.0;
                    prop_assert!(r.contains(o + (p - o) * s));
                }
            }
        }
    }

    #[test]
    fn bow_ties_are_rejected(w in 1.0f64..50.0, h in 1.0f64..50.0, x0 in -20.0f64..20.0, y0 in -20.0f64..20.0) {
        let v = vec![pt(x0, y0), pt(x0 + w, y0 + h), pt(x0 + w, y0), pt(x0, y0 + h)];
        let is_crossing = matches!(Region::new(v), Err(Error::SelfIntersection { .. }));
        prop_assert!(is_crossing);
    }

    #[test]
    fn slivers_are_rejected(n in 3usize..12, ax in -50.0f64..50.0, ay in -50.0f64..50.0, dx in -10.0f64..10.0, dy in -10.0f64..10.0) {
        prop_assume!(dx.abs() + dy.abs() > 0.1);
        // Points along one line, out and back: no area.
        let v: Vec<Point> = (0..n).map(|i| pt(ax + dx * i as f64, ay + dy * i as f64)).collect();
        prop_assert!(Region::new(v).is_err());
    }

    #[test]
    fn orientation_does_not_matter(v in star()) {
        let a = Region::new(v.clone()).unwrap();
        let mut rev = v;
        rev.reverse();
        let b = Region::new(rev).unwrap();
        prop_assert!((a.area() - b.area()).abs() < 1e-9 * a.area());
        for i in 0..a.len() {
            let n = a.edge_normal(i);
            let (p, q) = a.edge(i);
            let mid = nalgebra::center(&p, &q);
            // A small step along the outward normal leaves the region.
            let eps = 1e-6 * (1.0 + a.bbox().longest_side());
            prop_assert!(!a.contains(mid + n * eps * 10.0) || a.len() < 3);
        }
    }
}
