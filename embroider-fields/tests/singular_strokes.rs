//! The singular-point search (issue 16) on fields interpolated from strokes: strokes going
//! round a disc (the demo design's region 2) make a vortex at its centre; parallel strokes
//! and a gentle arc make none.

use embroider_core::{Point, Region, SingularKind, SingularParams, pt, singular_points};
use embroider_fields::{Stroke, StrokeField, StrokeFieldParams};
use std::f64::consts::TAU;

fn disc(c: Point, r: f64) -> Region {
    let n = 48;
    Region::new(
        (0..n)
            .map(|k| {
                let a = TAU * k as f64 / n as f64;
                pt(c.x + r * a.cos(), c.y + r * a.sin())
            })
            .collect(),
    )
    .unwrap()
}

fn found(region: &Region, strokes: &[Stroke]) -> Vec<embroider_core::SingularPoint> {
    let field = StrokeField::build(region, strokes, &StrokeFieldParams::DEFAULT).unwrap();
    singular_points(&field, region, &SingularParams::DEFAULT).unwrap()
}

/// The demo's region 2 at half scale (a 50 mm disc), moved off the origin so that the
/// centre falls at no special place of the grids.
#[test]
fn strokes_round_a_disc_make_one_vortex_at_the_centre() {
    let c = pt(41.3, 37.9);
    let region = disc(c, 24.5);
    let at = |x: f64, y: f64| pt(c.x + x, c.y + y);
    let strokes = [
        Stroke::new(at(-15.0, -17.5), at(15.0, -17.5)),
        Stroke::new(at(17.5, 0.0), at(17.5, 1.0)),
        Stroke::new(at(15.0, 17.5), at(-15.0, 17.5)),
        Stroke::new(at(-17.5, 0.0), at(-17.5, -1.0)),
    ];
    let s = found(&region, &strokes);
    assert_eq!(s.len(), 1, "{s:?}");
    assert_eq!(s[0].index, 1);
    assert_eq!(s[0].kind, SingularKind::Vortex);
    let d = (s[0].position - c).norm();
    assert!(d < 2.0, "{s:?}: {d:.2} mm from the centre");
    // Turned the other way round: still a vortex of index +1.
    let reversed: Vec<Stroke> = strokes
        .iter()
        .map(|s| Stroke::new(s.end, s.start))
        .collect();
    let s = found(&region, &reversed);
    assert_eq!(s.len(), 1, "{s:?}");
    assert_eq!(s[0].index, 1);
}

#[test]
fn parallel_strokes_and_a_gentle_arc_make_none() {
    let c = pt(30.0, 30.0);
    let region = disc(c, 25.0);
    let parallel: Vec<Stroke> = (-2..=2)
        .map(|k| {
            let y = c.y + 8.0 * f64::from(k);
            Stroke::new(pt(c.x - 15.0, y + 1.0), pt(c.x + 15.0, y - 1.0))
        })
        .collect();
    assert!(found(&region, &parallel).is_empty());
    // Three strokes along an arc turning by 90 degrees.
    let arc: Vec<Stroke> = (0..3)
        .map(|k| {
            let a = 0.25 * TAU * (f64::from(k) / 2.0 - 0.5);
            let (r, o) = (40.0, pt(c.x, c.y + 40.0));
            let p = |t: f64| pt(o.x + r * t.sin(), o.y - r * t.cos());
            Stroke::new(p(a - 0.1), p(a + 0.1))
        })
        .collect();
    assert!(found(&region, &arc).is_empty());
}
