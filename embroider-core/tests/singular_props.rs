//! Property tests of the singular-point search (issue 16): analytic vortices, sources and
//! saddles at random places in random discs and rectangles are found once, within 0.5 mm,
//! with the right index; fields without singular points give none.

use embroider_core::{
    DirectionField, Point, Region, SingularKind, SingularParams, Vector, pt, singular_points,
};
use proptest::prelude::*;
use std::f64::consts::{PI, TAU};

/// A disc or a rotated rectangle, a point well inside it, a grid spacing and an angle.
#[derive(Debug, Clone)]
struct Case {
    region: Region,
    centre: Point,
    spacing: f64,
    angle: f64,
}

fn case() -> impl Strategy<Value = Case> {
    (
        0u8..2,
        3.0f64..60.0,
        0.3f64..1.0,
        0.0f64..TAU,
        0.0f64..1.0,
        0.0f64..1.0,
        (-50.0f64..50.0, -50.0f64..50.0),
        0.2f64..1.0,
    )
        .prop_map(|(shape, size, aspect, angle, u, v, (ox, oy), spacing)| {
            let o = pt(ox, oy);
            // Keep the centre 1.5 mm (and at least 3 cells) from the outline.
            let margin = (1.5f64).max(3.0 * spacing);
            let rot = Vector::new(angle.cos(), angle.sin());
            let place =
                |x: f64, y: f64| pt(o.x + x * rot.x - y * rot.y, o.y + x * rot.y + y * rot.x);
            let (region, centre) = if shape == 0 {
                let r = size + margin;
                let n = 48;
                let vs = (0..n)
                    .map(|k| {
                        let a = TAU * k as f64 / n as f64;
                        place(r * a.cos(), r * a.sin())
                    })
                    .collect();
                let (rr, a) = ((r - margin) * u.sqrt(), TAU * v);
                (Region::new(vs).unwrap(), place(rr * a.cos(), rr * a.sin()))
            } else {
                let (w, h) = (size + 2.0 * margin, size * aspect + 2.0 * margin);
                let vs = vec![place(0.0, 0.0), place(w, 0.0), place(w, h), place(0.0, h)];
                let c = place(
                    margin + u * (w - 2.0 * margin),
                    margin + v * (h - 2.0 * margin),
                );
                (Region::new(vs).unwrap(), c)
            };
            Case {
                region,
                centre,
                spacing,
                angle,
            }
        })
}

fn unit(v: Vector) -> Option<Vector> {
    let n = v.norm();
    (n > 1e-12).then(|| v / n)
}

fn check(f: &dyn DirectionField, c: &Case, index: i32, kind: SingularKind) {
    let p = SingularParams::DEFAULT.with_spacing_mm(c.spacing);
    let found = singular_points(f, &c.region, &p).unwrap();
    assert_eq!(found.len(), 1, "{found:?}");
    assert_eq!(found[0].index, index);
    assert_eq!(found[0].kind, kind);
    let d = (found[0].position - c.centre).norm();
    assert!(d < 0.5, "found {found:?}, {d:.3} mm from {:?}", c.centre);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, rng_seed: proptest::test_runner::RngSeed::Fixed(0x516), ..ProptestConfig::default() })]

    #[test]
    fn analytic_singular_points_are_found(c in case()) {
        let o = c.centre;
        let vortex = |q: Point| unit(Vector::new(-(q.y - o.y), q.x - o.x));
        let source = |q: Point| unit(q - o);
        let saddle = |q: Point| unit(Vector::new(q.x - o.x, -(q.y - o.y)));
        check(&vortex, &c, 1, SingularKind::Vortex);
        check(&source, &c, 1, SingularKind::Source);
        check(&saddle, &c, -1, SingularKind::Saddle);
    }

    #[test]
    fn smooth_fields_have_none(c in case(), turn in 0.0f64..0.97) {
        let p = SingularParams::DEFAULT.with_spacing_mm(c.spacing);
        let a = c.angle;
        let uniform = move |_: Point| Some(Vector::new(a.cos(), a.sin()));
        prop_assert!(singular_points(&uniform, &c.region, &p).unwrap().is_empty());
        // The angle grows along a random axis by `turn` half turns across the region.
        let b = c.region.bbox();
        let span = (b.max - b.min).norm();
        let axis = Vector::new((3.0 * a).cos(), (3.0 * a).sin());
        let rate = turn * PI / span;
        let base = b.min;
        let gradient = move |q: Point| {
            let t = a + rate * (q - base).dot(&axis);
            Some(Vector::new(t.cos(), t.sin()))
        };
        prop_assert!(singular_points(&gradient, &c.region, &p).unwrap().is_empty());
    }
}
