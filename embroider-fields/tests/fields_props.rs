//! Property tests (fixed seeds): Labelme documents survive JSON unchanged, labels match
//! their region numbers exactly, raster densities interpolate within their nodes, and the
//! analytic divergences agree with finite differences.

use std::collections::BTreeSet;

use embroider_core::{DensityField, DirectionField, GridSpec, Point, ScalarGrid, Vector, pt};
use embroider_fields::{
    AnalyticDensity, AnalyticDirection, AnalyticFlow, DesignOptions, Error, LabelmeDocument,
    RasterDensity, Shape,
};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use serde_json::{Map, Value};

fn config(seed: u64) -> ProptestConfig {
    ProptestConfig {
        cases: 64,
        rng_seed: RngSeed::Fixed(seed),
        ..ProptestConfig::default()
    }
}

// ---------------------------------------------------------------------------------------
// Labelme documents

fn coordinate() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1e4..1e4f64,
        prop::num::f64::NORMAL,
        Just(0.0),
        Just(-0.0),
        (-1000i32..1000).prop_map(f64::from),
    ]
}

fn json_value() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::Bool),
        any::<i64>().prop_map(Value::from),
        any::<u64>().prop_map(Value::from),
        coordinate().prop_map(Value::from),
        "[ -~]{0,8}".prop_map(Value::String),
        "\\PC{0,4}".prop_map(Value::String),
    ];
    leaf.prop_recursive(2, 12, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..4).prop_map(Value::Array),
            prop::collection::btree_map("[a-z]{1,5}", inner, 0..4)
                .prop_map(|m| Value::Object(m.into_iter().collect())),
        ]
    })
}

/// A map whose keys cannot collide with the named fields (they start with `x_`).
fn extras() -> impl Strategy<Value = Map<String, Value>> {
    prop::collection::btree_map("x_[a-zA-Z]{1,6}", json_value(), 0..3)
        .prop_map(|m| m.into_iter().collect())
}

fn flags() -> impl Strategy<Value = Map<String, Value>> {
    prop::collection::btree_map("[a-z ]{1,6}", any::<bool>().prop_map(Value::Bool), 0..3)
        .prop_map(|m| m.into_iter().collect())
}

fn label() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<u32>().prop_map(|n| format!("region-{n}")),
        (0u32..30).prop_map(|n| format!("direction-{n}")),
        "[ -~]{0,12}",
        "\\PC{0,6}",
    ]
}

fn shape() -> impl Strategy<Value = Shape> {
    (
        label(),
        prop::collection::vec((coordinate(), coordinate()).prop_map(|(x, y)| [x, y]), 0..6),
        prop::option::of(any::<i64>()),
        prop::option::of("[ -~]{0,10}"),
        prop::sample::select(vec!["polygon", "line", "linestrip", "rectangle", "point"]),
        flags(),
        extras(),
    )
        .prop_map(
            |(label, points, group_id, description, shape_type, flags, extra)| Shape {
                label,
                points,
                group_id,
                description,
                shape_type: shape_type.to_owned(),
                flags,
                extra,
            },
        )
}

fn document() -> impl Strategy<Value = LabelmeDocument> {
    (
        "[0-9.]{0,6}",
        flags(),
        prop::collection::vec(shape(), 0..6),
        "[ -~]{0,12}",
        prop::option::of("[A-Za-z0-9+/]{0,8}"),
        prop::option::of(0u32..=1_000_000), // imageWidth, imageHeight: at most 1e6 px
        prop::option::of(0u32..=1_000_000),
        extras(),
    )
        .prop_map(
            |(version, flags, shapes, image_path, image_data, height, width, extra)| {
                let mut doc = LabelmeDocument::default();
                doc.version = version;
                doc.flags = flags;
                doc.shapes = shapes;
                doc.image_path = image_path;
                doc.image_data = image_data;
                doc.image_height = height;
                doc.image_width = width;
                doc.extra = extra;
                doc
            },
        )
}

proptest! {
    #![proptest_config(config(0x1abe_1e00))]

    #[test]
    fn document_json_document_is_identity(doc in document()) {
        let text = doc.to_json_string().unwrap();
        let back: LabelmeDocument = text.parse().unwrap();
        prop_assert_eq!(&back, &doc);
        // And the text itself is reproduced byte for byte.
        prop_assert_eq!(back.to_json_string().unwrap(), text);
    }
}

/// Region numbers that share digits (1, 10, 11, 100, ...) as well as arbitrary ones.
fn region_numbers() -> impl Strategy<Value = Vec<u32>> {
    let number = prop_oneof![
        prop::sample::select(vec![0u32, 1, 2, 10, 11, 12, 100, 101, 110, 111, 1000]),
        any::<u32>(),
    ];
    prop::collection::btree_set(number, 1..6).prop_map(|s| s.into_iter().collect())
}

proptest! {
    #![proptest_config(config(0x1abe_1e01))]

    #[test]
    fn strokes_go_to_the_region_with_exactly_their_number(
        numbers in region_numbers(),
        picks in prop::collection::vec(any::<prop::sample::Index>(), 0..12),
        order_seed in any::<u64>(),
    ) {
        // Region k is a 100 x 100 px square at x = 200 k; every region gets one stroke of
        // its own, and the picked regions get more.
        let mut shapes = Vec::new();
        let mut expected = vec![0usize; numbers.len()];
        for (k, &n) in numbers.iter().enumerate() {
            let x = 200.0 * k as f64;
            shapes.push(Shape::polygon(
                format!("region-{n}"),
                [pt(x, 0.0), pt(x + 100.0, 0.0), pt(x + 100.0, 100.0), pt(x, 100.0)],
            ));
        }
        let targets = (0..numbers.len()).chain(picks.iter().map(|i| i.index(numbers.len())));
        for (s, k) in targets.enumerate() {
            let x = 200.0 * k as f64;
            let y = 5.0 + (s % 90) as f64;
            shapes.push(Shape::line(
                format!("direction-{}", numbers[k]),
                pt(x + 10.0, y),
                pt(x + 90.0, y),
            ));
            expected[k] += 1;
        }
        // Shuffle deterministically (a fixed permutation per case).
        let mut state = order_seed | 1;
        for i in (1..shapes.len()).rev() {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            shapes.swap(i, (state % (i as u64 + 1)) as usize);
        }
        let mut builder = LabelmeDocument::builder();
        for s in &shapes {
            builder = builder.shape(s.clone());
        }
        let doc = builder.build();
        let design = doc.to_design(&DesignOptions::default()).unwrap();
        let got: Vec<u32> = design.regions.iter().map(|r| r.number).collect();
        prop_assert_eq!(&got, &numbers);
        for (k, r) in design.regions.iter().enumerate() {
            prop_assert_eq!(r.strokes.len(), expected[k], "region-{}", r.number);
            for s in &r.strokes {
                prop_assert!(r.region.contains(nalgebra_mid(s.start, s.end)));
            }
        }
        prop_assert!(design.ignored.is_empty());

        // A stroke whose number extends one of ours by a digit (or is one more than the
        // largest) names a missing region and must not attach to a neighbour.
        let present: BTreeSet<u32> = numbers.iter().copied().collect();
        let missing = numbers
            .iter()
            .flat_map(|&n| (0..10).filter_map(move |d| n.checked_mul(10)?.checked_add(d)))
            .chain(numbers.last().and_then(|n| n.checked_add(1)))
            .find(|m| !present.contains(m));
        if let Some(m) = missing {
            let mut shapes = doc.shapes.clone();
            shapes.push(Shape::line(format!("direction-{m}"), pt(10.0, 50.0), pt(90.0, 50.0)));
            let mut bad = doc.clone();
            bad.shapes = shapes;
            match bad.to_design(&DesignOptions::default()) {
                Err(Error::MissingRegion { region, index, .. }) => {
                    prop_assert_eq!(region, m);
                    prop_assert_eq!(index, bad.shapes.len() - 1);
                }
                other => prop_assert!(false, "expected a missing region, got {:?}", other.map(|d| d.regions.len())),
            }
        }
    }
}

fn nalgebra_mid(a: Point, b: Point) -> Point {
    nalgebra::center(&a, &b)
}

// ---------------------------------------------------------------------------------------
// Raster densities

fn grid_with(spec: GridSpec, f: impl Fn(usize, usize, Point) -> f64) -> ScalarGrid {
    let mut g = ScalarGrid::filled(spec, 0.0);
    for j in 0..spec.ny {
        for i in 0..spec.nx {
            g.values[spec.index(i, j)] = f(i, j, spec.node(i, j));
        }
    }
    g
}

fn spec() -> impl Strategy<Value = GridSpec> {
    (
        -5.0..5.0f64,
        -5.0..5.0f64,
        0.1..2.0f64,
        2usize..8,
        2usize..8,
    )
        .prop_map(|(x, y, spacing, nx, ny)| GridSpec {
            origin: pt(x, y),
            spacing,
            nx,
            ny,
        })
}

proptest! {
    #![proptest_config(config(0x1abe_1e02))]

    #[test]
    fn raster_reproduces_affine_densities(
        spec in spec(),
        (a, b, c) in (0.0..1.0f64, -0.1..0.1f64, -0.1..0.1f64),
        (u, v) in (0.0..=1.0f64, 0.0..=1.0f64),
    ) {
        // Between 1.2 and 9.8 on every grid drawn here, so f / 10 is a valid tone.
        let f = |p: Point| 5.0 + a + b * p.x + c * p.y;
        let d = RasterDensity::new(grid_with(spec, |_, _, p| f(p))).unwrap();
        let bb = spec.bbox();
        let p = pt(bb.min.x + u * bb.width(), bb.min.y + v * bb.height());
        let got = d.density(p).unwrap();
        prop_assert!((got - f(p)).abs() < 1e-9, "{} vs {}", got, f(p));
        let tone = RasterDensity::from_tone(grid_with(spec, |_, _, p| f(p) / 10.0), 0.25).unwrap();
        prop_assert!((tone.density(p).unwrap() - f(p) / 10.0 / 0.25).abs() < 1e-9);
    }

    #[test]
    fn raster_stays_within_the_defined_nodes(
        spec in spec(),
        values in prop::collection::vec(prop_oneof![3 => 0.0..5.0f64, 1 => Just(f64::NAN)], 64),
        (u, v) in (0.0..=1.0f64, 0.0..=1.0f64),
    ) {
        let g = grid_with(spec, |i, j, _| values[(j * 8 + i) % 64]);
        let d = RasterDensity::new(g.clone()).unwrap();
        let bb = spec.bbox();
        let p = pt(bb.min.x + u * bb.width(), bb.min.y + v * bb.height());
        let stencil = spec.stencil(p).unwrap();
        let defined: Vec<(f64, f64)> = stencil
            .iter()
            .map(|&(k, w)| (g.values[k], w))
            .filter(|(value, w)| !value.is_nan() && *w > 0.0)
            .collect();
        match d.density(p) {
            Some(x) => {
                prop_assert!(!defined.is_empty());
                let lo = defined.iter().map(|d| d.0).fold(f64::INFINITY, f64::min);
                let hi = defined.iter().map(|d| d.0).fold(f64::NEG_INFINITY, f64::max);
                prop_assert!(x >= lo - 1e-12 && x <= hi + 1e-12, "{} not in [{}, {}]", x, lo, hi);
                // Where the core's plain bilinear lookup is defined, both agree.
                if let Some(plain) = g.sample(p) {
                    prop_assert!((plain - x).abs() < 1e-12);
                }
            }
            None => prop_assert!(defined.is_empty()),
        }
    }
}

// ---------------------------------------------------------------------------------------
// Analytic fields

fn direction() -> impl Strategy<Value = AnalyticDirection> {
    let v = || (-2.0..2.0f64, -2.0..2.0f64).prop_map(|(x, y)| Vector::new(x, y));
    prop_oneof![
        (-4.0..4.0f64).prop_map(AnalyticDirection::constant),
        Just(AnalyticDirection::radial(pt(0.0, 0.0))),
        Just(AnalyticDirection::circular(pt(0.0, 0.0))),
        (-4.0..4.0f64, -2.0..2.0f64, v()).prop_map(|(base_angle, amplitude, wavevector)| {
            AnalyticDirection::Wave {
                base_angle,
                amplitude,
                wavevector,
            }
        }),
    ]
}

fn density() -> impl Strategy<Value = AnalyticDensity> {
    prop_oneof![
        (0.1..5.0f64).prop_map(AnalyticDensity::constant),
        (0.5..5.0f64, -0.2..0.2f64, -0.2..0.2f64).prop_map(|(a, gx, gy)| {
            AnalyticDensity::ramp(a, pt(1.0, -1.0), Vector::new(gx, gy))
        }),
    ]
}

proptest! {
    #![proptest_config(config(0x1abe_1e03))]

    #[test]
    fn analytic_divergence_matches_central_differences(
        dir in direction(),
        den in density(),
        (r, theta) in (0.5..6.0f64, 0.0..std::f64::consts::TAU),
    ) {
        let flow = AnalyticFlow::new(dir, den);
        let p = pt(r * theta.cos(), r * theta.sin());
        // Stay off the ramp's kink, where the divergence jumps.
        if let AnalyticDensity::Ramp { value, origin, gradient, min } = den {
            let ramp = value + gradient.dot(&(p - origin));
            prop_assume!((ramp - min).abs() > 1e-3);
        }
        let h = 1e-5;
        let z = |q: Point| flow.z(q).unwrap();
        let fd = (z(pt(p.x + h, p.y)).x - z(pt(p.x - h, p.y)).x) / (2.0 * h)
            + (z(pt(p.x, p.y + h)).y - z(pt(p.x, p.y - h)).y) / (2.0 * h);
        let exact = flow.div_z(p).unwrap();
        prop_assert!((exact - fd).abs() < 1e-5 * (1.0 + exact.abs()), "exact {} fd {}", exact, fd);
        let v = flow.direction(p).unwrap();
        prop_assert!((v.norm() - 1.0).abs() < 1e-12);
        prop_assert!(flow.density(p).unwrap() > 0.0);
    }
}
