//! Property tests (fixed seeds) of `hole-N` polygons: random star regions with one to three
//! random holes inside validate, keep the holes' area out and their centres outside; a hole
//! pushed across the outline, or across another hole, is rejected naming the right shapes.

use embroider_core::{Point, pt};
use embroider_fields::{DesignOptions, Error, HoleProblem, LabelmeDocument};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

fn config(seed: u64) -> ProptestConfig {
    ProptestConfig {
        cases: 96,
        rng_seed: RngSeed::Fixed(seed),
        ..ProptestConfig::default()
    }
}

/// The region's centre, in px.
const C: Point = Point::new(100.0, 100.0);

/// A star polygon round `c`: vertex k at angle `phase + 2 pi k / n` and radius `radii[k]`.
fn star(c: Point, phase: f64, radii: &[f64]) -> Vec<Point> {
    let n = radii.len() as f64;
    radii
        .iter()
        .enumerate()
        .map(|(k, &r)| {
            let th = phase + std::f64::consts::TAU * k as f64 / n;
            pt(c.x + r * th.cos(), c.y + r * th.sin())
        })
        .collect()
}

/// A random hole: centre at distance 25-35 px from `C` in its own third of the turn (so
/// holes never meet: centres are at least 43 px apart, holes at most 12 px in radius), 3-8
/// vertices at 0.6-1 times a radius of 5-12 px.
#[derive(Debug, Clone)]
struct Hole {
    centre: Point,
    phase: f64,
    radii: Vec<f64>,
}

impl Hole {
    fn points(&self) -> Vec<Point> {
        star(self.centre, self.phase, &self.radii)
    }

    /// Its nearest vertex's distance from its centre.
    fn inner(&self) -> f64 {
        self.radii.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// Scaled about its centre so its farthest vertex lies `outer` from it.
    fn scale_to(&mut self, outer: f64) {
        let now = self.radii.iter().copied().fold(0.0, f64::max);
        for r in &mut self.radii {
            *r *= outer / now;
        }
    }
}

fn hole(slot: usize) -> impl Strategy<Value = Hole> {
    (
        25.0..35.0f64,
        -0.4..0.4f64,
        0.0..1.0f64,
        5.0..12.0f64,
        prop::collection::vec(0.6..1.0f64, 3..9),
    )
        .prop_map(move |(d, jitter, phase, size, radii)| {
            let th = std::f64::consts::TAU * slot as f64 / 3.0 + jitter;
            Hole {
                centre: pt(C.x + d * th.cos(), C.y + d * th.sin()),
                phase,
                radii: radii.into_iter().map(|r| r * size).collect(),
            }
        })
}

/// A star outline of 8-12 vertices at 60-90 px from `C` (its edges keep 55 px from `C`),
/// and one to three holes inside (within 47 px of `C`).
fn design() -> impl Strategy<Value = (Vec<f64>, Vec<Hole>)> {
    (
        prop::collection::vec(60.0..90.0f64, 8..13),
        1usize..4,
        hole(0),
        hole(1),
        hole(2),
    )
        .prop_map(|(radii, count, a, b, c)| (radii, [a, b, c][..count].to_vec()))
}

/// The document: shape 0 the outline, shapes 1.. the holes, then one stroke.
fn document(radii: &[f64], holes: &[Hole]) -> LabelmeDocument {
    let mut b = LabelmeDocument::builder()
        .image_size(200, 200)
        .region(1, star(C, 0.0, radii));
    for h in holes {
        b = b.hole(1, h.points());
    }
    b.line(1, pt(C.x - 50.0, C.y), pt(C.x + 50.0, C.y))
        .build()
        .with_source_name("star.json")
}

/// The error of a document that must not validate, and its message.
fn rejected(radii: &[f64], holes: &[Hole]) -> (Error, String) {
    let e = document(radii, holes)
        .to_design(&DesignOptions::default())
        .expect_err("the design is invalid");
    let msg = e.to_string();
    (e, msg)
}

fn shoelace(p: &[Point]) -> f64 {
    let n = p.len();
    (0..n)
        .map(|i| p[i].x * p[(i + 1) % n].y - p[(i + 1) % n].x * p[i].y)
        .sum::<f64>()
        .abs()
        / 2.0
}

proptest! {
    #![proptest_config(config(0x401e5))]

    #[test]
    fn holes_inside_validate((radii, holes) in design()) {
        let design = document(&radii, &holes)
            .to_design(&DesignOptions::default())
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        let r = &design.regions[0].region;
        prop_assert_eq!(r.hole_count(), holes.len());
        let t = design.transform;
        let mm2 = t.mm_per_px * t.mm_per_px;
        let expected = shoelace(&star(C, 0.0, &radii))
            - holes.iter().map(|h| shoelace(&h.points())).sum::<f64>();
        prop_assert!((r.area() - expected * mm2).abs() < 1e-6 * expected * mm2);
        for h in &holes {
            prop_assert!(!r.contains(t.to_mm(h.centre)));
        }
        prop_assert!(r.contains(t.to_mm(pt(C.x - 50.0, C.y))));
    }

    #[test]
    fn a_hole_across_the_outline_is_rejected(
        (radii, mut holes) in design(),
        pick in 0usize..3,
        vertex in 0usize..12,
    ) {
        // The hole's centre on an outline vertex: the outline runs through the hole.
        let j = pick % holes.len();
        let outline = star(C, 0.0, &radii);
        holes[j].centre = outline[vertex % outline.len()];
        let (e, msg) = rejected(&radii, &holes);
        prop_assert!(
            matches!(
                &e,
                Error::HoleFit { index, problem: HoleProblem::CrossesOutline { .. }, .. }
                    if *index == 1 + j
            ),
            "{}", msg
        );
        let prefix = format!("star.json: shape {} (hole-1): hole crosses the outline of region-1 at (", 1 + j);
        prop_assert!(msg.starts_with(&prefix), "{}", msg);
    }

    #[test]
    fn holes_across_each_other_are_rejected(
        (radii, mut holes) in design().prop_filter("two holes", |(_, h)| h.len() >= 2),
        vertex in 0usize..8,
    ) {
        // Hole 1's centre on a vertex of hole 0, hole 1 smaller than hole 0's nearest
        // vertex: each holds a point outside the other (hole 0 its centre), so their
        // outlines cross.
        let ring = holes[0].points();
        holes[1].centre = ring[vertex % ring.len()];
        let inner = holes[0].inner();
        holes[1].scale_to(0.9 * inner);
        let (e, msg) = rejected(&radii, &holes);
        prop_assert!(
            matches!(
                &e,
                Error::HoleFit { index: 1, problem: HoleProblem::CrossesHole { other: 2, .. }, .. }
            ),
            "{}", msg
        );
        prop_assert!(
            msg.starts_with("star.json: shape 1 (hole-1): hole crosses shape 2 (hole-1) at ("),
            "{}", msg
        );
    }

    #[test]
    fn a_hole_in_another_is_rejected(
        (radii, mut holes) in design().prop_filter("two holes", |(_, h)| h.len() >= 2),
    ) {
        // Hole 1 moved to hole 0's centre and shrunk to a fifth of hole 0's nearest vertex
        // (a star's edges keep at least half that distance from its centre): inside, apart.
        holes[1].centre = holes[0].centre;
        let inner = holes[0].inner();
        holes[1].scale_to(0.2 * inner);
        prop_assert_eq!(
            rejected(&radii, &holes).1,
            "star.json: shape 2 (hole-1): hole lies inside shape 1 (hole-1)"
        );
    }
}
