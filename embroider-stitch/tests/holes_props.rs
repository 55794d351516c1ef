//! Regions with holes through the whole layer (fixed seeds): random star regions with one
//! to three random holes, a random field, through the engine (paper section 3.3), the
//! regulariser (3.4), joining (3.5), stitch planning and the layer's design. No needle and
//! no thread segment, connectors and jumps included, goes into a hole beyond half a thread
//! width.

use embroider_core::{
    DEFAULT_THREAD_WIDTH_MM, EngineParams, Point, Region, RegularizeParams, Thread, Vector, pt,
    regularize, streamlines,
};
use embroider_stitch::{
    Command, Design, JoinParams, LayerParams, PlanParams, add_layer, join_lines, plan_stitches,
};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// The region's centre, in mm.
const C: Point = Point::new(20.0, 20.0);

/// `radii.len()` points round `c` at the given radii, from angle `phase`.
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

/// A hole in its third of the turn: centre 6-8 mm from `C`, 3-7 vertices at 0.6-1 times
/// 1.5-3 mm, so holes stay apart (centres at least 10 mm apart) and inside an outline of
/// radius 12 mm or more.
fn hole(slot: usize) -> impl Strategy<Value = Vec<Point>> {
    (
        6.0..8.0f64,
        -0.3..0.3f64,
        0.0..1.0f64,
        1.5..3.0f64,
        prop::collection::vec(0.6..1.0f64, 3..8),
    )
        .prop_map(move |(d, jitter, phase, size, radii)| {
            let th = std::f64::consts::TAU * slot as f64 / 3.0 + jitter;
            let c = pt(C.x + d * th.cos(), C.y + d * th.sin());
            let radii: Vec<f64> = radii.into_iter().map(|r| r * size).collect();
            star(c, phase, &radii)
        })
}

/// The outline's radii (12-16 mm, 5-10 vertices) and one to three holes.
fn region() -> impl Strategy<Value = (Vec<f64>, Vec<Vec<Point>>)> {
    (
        prop::collection::vec(12.0..16.0f64, 5..11),
        1usize..4,
        hole(0),
        hole(1),
        hole(2),
    )
        .prop_map(|(radii, count, a, b, c)| (radii, [a, b, c][..count].to_vec()))
}

/// How far `p` lies inside the deepest hole (0 outside them all).
fn depth(holes: &[Region], p: Point) -> f64 {
    holes
        .iter()
        .map(|h| -h.signed_distance(p))
        .fold(0.0, f64::max)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, rng_seed: RngSeed::Fixed(0x4013), ..ProptestConfig::default() })]

    #[test]
    fn no_stitch_goes_into_a_hole(
        (radii, holes) in region(),
        angle in 0.0..std::f64::consts::PI,
        turn in -0.08..0.08f64,
        round in any::<bool>(),
        spacing in 0.8..1.6f64,
    ) {
        let region = Region::with_holes(star(C, 0.0, &radii), holes.clone()).unwrap();
        let hole_regions: Vec<Region> =
            holes.iter().map(|h| Region::new(h.clone()).unwrap()).collect();
        // A turning parallel field, or a whirl round the centre (closed orbits round the
        // holes).
        let v = move |p: Point| {
            let d = p - C;
            let t = if round {
                d.y.atan2(d.x) + std::f64::consts::FRAC_PI_2
            } else {
                angle + turn * d.x
            };
            Some(Vector::new(t.cos(), t.sin()))
        };
        let a = move |_: Point| Some(spacing);
        let s = streamlines(&region, &v, &a, &EngineParams::default()).unwrap();
        let lines: Vec<Vec<Point>> = s.lines.iter().map(|l| l.points.clone()).collect();
        prop_assume!(!lines.is_empty());
        let r = regularize(&region, &lines, &v, &a, &RegularizeParams::default()).unwrap();
        let j = join_lines(&region, &r.lines, &a, &JoinParams::default()).unwrap();
        let needles = plan_stitches(&j.points, &PlanParams::default()).unwrap();
        let mut d = Design::new("holes", vec![]);
        let thread = Thread {
            brand: "custom".into(),
            code: String::new(),
            name: "blue".into(),
            rgb: [40, 90, 160],
        };
        add_layer(&mut d, &needles, &thread, &LayerParams::default()).unwrap();
        d.end();
        d.validate().unwrap();

        let tolerance = DEFAULT_THREAD_WIDTH_MM / 2.0;
        let moves: Vec<Point> = d
            .stitches
            .iter()
            .filter(|s| matches!(s.command, Command::Stitch | Command::Jump))
            .map(|s| s.pos())
            .collect();
        for (k, &p) in moves.iter().enumerate() {
            prop_assert!(depth(&hole_regions, p) <= tolerance, "move {k} at {p:?} in a hole");
        }
        for (k, w) in moves.windows(2).enumerate() {
            let n = ((w[1] - w[0]).norm() / 0.05).ceil().max(1.0) as usize;
            for i in 1..n {
                let q = w[0] + (w[1] - w[0]) * (i as f64 / n as f64);
                prop_assert!(
                    depth(&hole_regions, q) <= tolerance,
                    "segment {k} {:?} -> {:?} crosses a hole at {q:?}", w[0], w[1]
                );
            }
        }
    }
}
