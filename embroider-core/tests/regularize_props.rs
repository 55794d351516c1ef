//! Property and behaviour tests of the regulariser (paper section 3.4).

mod common;

use common::{angle_deg, case};
use embroider_core::{
    DirectionField, EngineParams, Point, Region, RegularizeParams, Regularizer, Vector, Weights,
    pt, streamlines,
};
use proptest::prelude::*;

fn lines_of(region: &Region, flow: &common::Flow) -> Vec<Vec<Point>> {
    traced(region, flow, flow)
}

/// The engine's streamlines (default parameters) as point lists.
fn traced<V, A>(region: &Region, v: &V, a: &A) -> Vec<Vec<Point>>
where
    V: DirectionField + ?Sized,
    A: embroider_core::DensityField + ?Sized,
{
    streamlines(region, v, a, &EngineParams::default())
        .unwrap()
        .lines
        .into_iter()
        .map(|l| l.points)
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, rng_seed: proptest::test_runner::RngSeed::Fixed(0x4E6), ..ProptestConfig::default() })]

    #[test]
    fn never_worse_inside_and_deterministic((region, flow) in case(), t in 0.0f64..1.0) {
        let lines = lines_of(&region, &flow);
        prop_assume!(!lines.is_empty());
        let params = RegularizeParams::DEFAULT.with_weights(Weights::from_trade_off(t));
        let reg = Regularizer::new(&region, &lines, &flow, &flow, &params).unwrap();
        let out = reg.solve();
        // The solve itself, before any clipping or fallback to the input, must lower the
        // energy: the unmoved lines are one of the positions it minimises over.
        let rest: Vec<Point> = reg.rest_lines().iter().flatten().copied().collect();
        let e_rest = reg.energy(&rest).total;
        let e_min = reg.energy(&reg.minimiser()).total;
        prop_assert!(e_min <= e_rest * (1.0 + 1e-9) + 1e-12,
            "the minimiser's energy {} is above the rest lines' {}", e_min, e_rest);
        prop_assert!(out.after.total <= out.before.total * (1.0 + 1e-12) + 1e-12,
            "energy rose from {} to {}", out.before.total, out.after.total);
        for l in &out.lines {
            for &p in l {
                prop_assert!(region.contains(p), "{:?} outside", p);
            }
        }
        let again = Regularizer::new(&region, &lines, &flow, &flow, &params).unwrap().solve();
        prop_assert_eq!(&out.lines, &again.lines);
        // The factorisation runs on the rayon pool: the same bits with one thread or four.
        for threads in [1, 4] {
            let other = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| Regularizer::new(&region, &lines, &flow, &flow, &params).unwrap().solve());
            prop_assert_eq!(&out.lines, &other.lines);
        }
    }

    /// With free motion (two unknowns per vertex), the minimiser is stationary: moving any
    /// interior vertex a little either way does not lower Eq. (2).
    #[test]
    fn the_minimiser_is_a_minimum((region, flow) in case(), t in 0.0f64..1.0, pick in 0usize..1000, angle in 0.0f64..6.3) {
        let lines = lines_of(&region, &flow);
        prop_assume!(!lines.is_empty());
        let params = RegularizeParams::DEFAULT
            .with_weights(Weights::from_trade_off(t))
            .with_across_only(false);
        let reg = Regularizer::new(&region, &lines, &flow, &flow, &params).unwrap();
        let x = reg.minimiser();
        let e = reg.energy(&x).total;
        let mut interior = Vec::new();
        let mut start = 0;
        for l in reg.rest_lines() {
            interior.extend(start + 1..start + l.len().saturating_sub(1));
            start += l.len();
        }
        prop_assume!(!interior.is_empty());
        let dir = Vector::new(angle.cos(), angle.sin()) * 1e-4;
        for k in 0..8.min(interior.len()) {
            let v = interior[(pick + k * 7919) % interior.len()];
            for sign in [1.0, -1.0] {
                let mut y = x.clone();
                y[v] += dir * sign;
                let ey = reg.energy(&y).total;
                prop_assert!(ey >= e - 1e-9 * e.max(1.0),
                    "moving vertex {} by {:?} lowers the energy {} to {}", v, dir * sign, e, ey);
            }
        }
    }

    #[test]
    fn no_density_weight_no_motion((region, flow) in case()) {
        let lines = lines_of(&region, &flow);
        prop_assume!(!lines.is_empty());
        let params = RegularizeParams::DEFAULT.with_weights(Weights { den: 0.0, ..Weights::DEFAULT });
        let reg = Regularizer::new(&region, &lines, &flow, &flow, &params).unwrap();
        let out = reg.solve();
        for (moved, rest) in out.lines.iter().zip(reg.rest_lines()) {
            for (p, q) in moved.iter().zip(rest) {
                prop_assert!((p - q).norm() <= 1e-6, "moved by {}", (p - q).norm());
            }
        }
    }
}

/// Mean relative spacing error over the density edges, and length-weighted mean angle
/// (degrees) between segments and the field.
fn errors(reg: &Regularizer, lines: &[Vec<Point>], field: &dyn DirectionField) -> (f64, f64) {
    let flat: Vec<Point> = lines.iter().flatten().copied().collect();
    let edges = reg.density_edges();
    let spacing = edges
        .iter()
        .map(|e| (e.alpha * (flat[e.b as usize] - flat[e.a as usize]).dot(&e.vperp) - 1.0).abs())
        .sum::<f64>()
        / edges.len() as f64;
    let (mut ang, mut len) = (0.0, 0.0);
    for l in lines {
        for w in l.windows(2) {
            let d = w[1] - w[0];
            if d.norm() == 0.0 {
                continue;
            }
            let v = field.direction(nalgebra::center(&w[0], &w[1])).unwrap();
            ang += angle_deg(d, v) * d.norm();
            len += d.norm();
        }
    }
    (spacing, ang / len)
}

/// The 60 x 30 mm rectangle of the behaviour tests.
fn rect_60x30() -> Region {
    Region::new(vec![
        pt(0.0, 0.0),
        pt(60.0, 0.0),
        pt(60.0, 30.0),
        pt(0.0, 30.0),
    ])
    .unwrap()
}

#[test]
fn the_slider_trades_density_against_direction() {
    // Horizontal flow, density rising along it: new lines start in the middle of the
    // region and their neighbours must bend around them to even the spacing.
    let region = rect_60x30();
    let v = |_: Point| Some(Vector::new(1.0, 0.0));
    let a = |p: Point| Some(0.4 + 0.03 * p.x);
    let lines = traced(&region, &v, &a);
    let mut reg = Regularizer::new(&region, &lines, &v, &a, &RegularizeParams::default()).unwrap();
    let (s_rest, d_rest) = errors(&reg, reg.rest_lines(), &v);
    let mut last: Option<(f64, f64)> = None;
    for t in [0.0, 1.0 / 6.0, 0.5, 5.0 / 6.0] {
        reg.set_weights(&Weights::from_trade_off(t)).unwrap();
        let out = reg.solve();
        let (s, d) = errors(&reg, &out.lines, &v);
        println!(
            "trade_off {t:.3}: spacing error {s:.4} (rest {s_rest:.4}), direction error {d:.3} deg (rest {d_rest:.3}), clipped {}",
            out.clipped
        );
        assert!(
            s <= s_rest + 1e-12 && d >= d_rest - 1e-12,
            "t {t}: {s} {d} vs rest {s_rest} {d_rest}"
        );
        if let Some((ps, pd)) = last {
            assert!(s < ps, "t {t}: spacing error {s} not below {ps}");
            assert!(d > pd, "t {t}: direction error {d} not above {pd}");
        }
        last = Some((s, d));
    }
    let (s, d) = last.unwrap();
    // Favouring density really evens the spacing, at a visible cost in direction.
    assert!(s < 0.5 * s_rest, "{s} vs {s_rest}");
    assert!(d > 1.0, "{d}");
}

#[test]
fn moving_across_only_changes_little() {
    // The default lets vertices move only across their line; the full two-unknown problem
    // must give nearly the same lines and energy (E_stretch at weight 100 already keeps
    // vertices from sliding along their line).
    let region = rect_60x30();
    let v = |p: Point| Some(Vector::new(1.0, 0.1 * (p.x * 0.1).sin()).normalize());
    let a = |p: Point| Some(0.4 + 0.03 * p.x);
    let lines = traced(&region, &v, &a);
    for t in [1.0 / 6.0, 0.5, 5.0 / 6.0] {
        let base = RegularizeParams::DEFAULT.with_weights(Weights::from_trade_off(t));
        let across = Regularizer::new(&region, &lines, &v, &a, &base)
            .unwrap()
            .solve();
        let free = Regularizer::new(
            &region,
            &lines,
            &v,
            &a,
            &base.clone().with_across_only(false),
        )
        .unwrap()
        .solve();
        assert!(free.after.total <= across.after.total * (1.0 + 1e-9));
        let rel = (across.after.total - free.after.total) / (free.before.total - free.after.total);
        let mut worst: f64 = 0.0;
        for (la, lf) in across.lines.iter().zip(&free.lines) {
            for (p, q) in la.iter().zip(lf) {
                worst = worst.max((p - q).norm());
            }
        }
        println!(
            "trade_off {t:.3}: energy gap {rel:.2e} of the improvement, largest offset {worst:.4} mm"
        );
        // What docs/algorithm.md states: all but 2e-6 of the improvement, lines within
        // 0.015 mm.
        assert!(
            rel < 2e-6,
            "t {t}: across-only loses {rel} of the improvement"
        );
        assert!(worst < 0.015, "t {t}: {worst} mm");
    }
}
