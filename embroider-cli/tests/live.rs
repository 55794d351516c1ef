//! `LiveDesign`: every change re-runs only what it must, and the output is always the same,
//! bit for bit, as a one-shot `convert` of the same document and options.

use embroider_cli::embroider_core::{Point, pt};
use embroider_cli::embroider_fields::{LabelmeDocument, Shape};
use embroider_cli::{LiveDesign, Palette, PipelineParams, Rerun, convert, demo_document};
use proptest::prelude::*;

fn params() -> PipelineParams {
    PipelineParams::default().with_size_mm(24.0)
}

/// The report as JSON without its timings (wall times differ between runs).
fn report_json(r: &embroider_cli::Report) -> serde_json::Value {
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(m) => {
                m.retain(|k, _| k != "timings" && !k.ends_with("_ms"));
                m.values_mut().for_each(strip);
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    let mut v = serde_json::to_value(r).unwrap();
    strip(&mut v);
    v
}

/// The live output equals a fresh conversion of the live document and options.
fn assert_fresh(live: &LiveDesign) {
    let fresh = convert(live.document(), live.params(), &mut |_| {}).unwrap();
    let out = live.output();
    assert!(
        out.design == fresh.design,
        "the live design differs from convert's"
    );
    assert_eq!(out.connectors, fresh.connectors);
    assert_eq!(out.shift, fresh.shift);
    assert_eq!(report_json(&out.report), report_json(&fresh.report));
}

/// The demo with point `k` of shape `shape` moved to `to` (pixels).
fn moved(doc: &LabelmeDocument, shape: usize, k: usize, to: Point) -> LabelmeDocument {
    let mut doc = doc.clone();
    doc.shapes[shape].points[k] = [to.x, to.y];
    doc
}

/// Index of the shape labelled `label`.
fn shape(doc: &LabelmeDocument, label: &str, nth: usize) -> usize {
    doc.shapes
        .iter()
        .enumerate()
        .filter(|(_, s)| s.label == label)
        .nth(nth)
        .unwrap()
        .0
}

#[test]
fn the_slider_resolves_every_layer_without_tracing() {
    let mut live = LiveDesign::new(demo_document().unwrap(), params()).unwrap();
    let layers: usize = live
        .output()
        .report
        .regions
        .iter()
        .map(|r| r.layers.len())
        .sum();
    let before = live.output().design.clone();
    let rerun = live.set_params(params().with_trade_off(0.1)).unwrap();
    assert!(rerun.traced.is_empty(), "{rerun:?}");
    assert_eq!(rerun.traced_layers, 0);
    assert_eq!(rerun.resolved, layers, "{rerun:?}");
    assert!(live.output().design != before, "the slider changed nothing");
    assert_fresh(&live);
    // And back: the first design again, bit for bit.
    live.set_params(params()).unwrap();
    assert!(live.output().design == before);
}

#[test]
fn a_stroke_edit_retraces_only_its_region() {
    let doc = demo_document().unwrap();
    let mut live = LiveDesign::new(doc.clone(), params()).unwrap();
    let s = shape(&doc, "direction-2", 0);
    let rerun = live
        .set_document(moved(&doc, s, 1, pt(205.0, 55.0)))
        .unwrap();
    assert_eq!(rerun.traced, vec![2], "{rerun:?}");
    assert_eq!(rerun.resolved, 0);
    assert_fresh(&live);
    assert_eq!(live.document().shapes[s].points[1], [205.0, 55.0]);
}

#[test]
fn an_unchanged_document_reruns_nothing() {
    let doc = demo_document().unwrap();
    let mut live = LiveDesign::new(doc.clone(), params()).unwrap();
    let rerun = live.set_document(doc).unwrap();
    assert_eq!(
        (rerun.traced.len(), rerun.traced_layers, rerun.resolved),
        (0, 0, 0)
    );
    assert_fresh(&live);
}

#[test]
fn an_outline_edit_retraces_its_region() {
    let doc = demo_document().unwrap();
    let mut live = LiveDesign::new(doc.clone(), params()).unwrap();
    let s = shape(&doc, "region-1", 0);
    // Pull one vertex of the leaf inwards (the bounding box stays).
    let p = doc.shapes[s].points[10];
    let rerun = live
        .set_document(moved(&doc, s, 10, pt(p[0] * 0.9 + 7.5, p[1] * 0.9 + 8.0)))
        .unwrap();
    assert!(rerun.traced.contains(&1), "{rerun:?}");
    assert_fresh(&live);
}

#[test]
fn options_rerun_what_they_touch() {
    let doc = demo_document().unwrap();
    let mut live = LiveDesign::new(doc, params()).unwrap();
    let rerun = live
        .set_params(params().with_background_angle_deg(45.0))
        .unwrap();
    assert_eq!(rerun.traced, vec![1, 2], "{rerun:?}");
    assert_eq!(rerun.traced_layers, 2, "only the backgrounds: {rerun:?}");
    assert_fresh(&live);
    let p = live.params().clone().with_palette(Palette::Exact);
    live.set_params(p).unwrap();
    assert_fresh(&live);
    let p = live.params().clone().with_max_threads(2);
    live.set_params(p).unwrap();
    assert_fresh(&live);
    let p = live.params().clone().with_thread_mm(0.5);
    let rerun = live.set_params(p).unwrap();
    assert_eq!(rerun.traced, vec![1, 2]);
    assert_fresh(&live);
}

#[test]
fn a_region_can_be_added_and_removed() {
    let doc = demo_document().unwrap();
    let mut live = LiveDesign::new(doc.clone(), params()).unwrap();
    let mut added = doc.clone();
    added.shapes.push(Shape::polygon(
        "region-3",
        [
            pt(10.0, 130.0),
            pt(60.0, 130.0),
            pt(60.0, 155.0),
            pt(10.0, 155.0),
        ],
    ));
    added
        .shapes
        .push(Shape::line("direction-3", pt(15.0, 140.0), pt(55.0, 140.0)));
    let rerun = live.set_document(added).unwrap();
    // The bounding box grew, so every region moved in mm.
    assert_eq!(rerun.traced, vec![1, 2, 3], "{rerun:?}");
    assert_fresh(&live);
    let rerun = live.set_document(doc).unwrap();
    assert_eq!(rerun.traced, vec![1, 2]);
    assert_fresh(&live);
}

/// A refused change leaves the document, the options and the output as they were.
#[test]
fn a_refused_change_loses_nothing() {
    let doc = demo_document().unwrap();
    let mut live = LiveDesign::new(doc.clone(), params()).unwrap();
    let design = live.output().design.clone();
    let s = shape(&doc, "region-2", 0);
    // A vertex dragged across the disc: the outline crosses itself.
    let crossing = moved(&doc, s, 0, pt(100.0, 80.0));
    let err = live.set_document(crossing).unwrap_err().to_string();
    assert!(err.contains("region-2"), "{err}");
    let mut nan = doc.clone();
    let st = shape(&doc, "direction-1", 0);
    nan.shapes[st].points[0] = [f64::NAN, 3.0];
    assert!(live.set_document(nan).is_err());
    assert!(live.set_params(params().with_trade_off(f64::NAN)).is_err());
    assert!(live.set_params(params().with_size_mm(-1.0)).is_err());
    assert!(
        live.set_params(params().with_palette(Palette::Builtin("nope".into())))
            .is_err()
    );
    assert!(live.output().design == design);
    assert_eq!(live.document().shapes, doc.shapes);
    assert_eq!(live.params(), &params());
    assert_fresh(&live);
}

#[derive(Debug, Clone)]
enum Change {
    TradeOff(f64),
    Angle(f64),
    /// Move the end of the n-th stroke of region 2 by (dx, dy) pixels.
    Stroke(usize, f64, f64),
}

fn change() -> impl Strategy<Value = Change> {
    prop_oneof![
        (0.0..=1.0f64).prop_map(Change::TradeOff),
        (-90.0..90.0f64).prop_map(Change::Angle),
        (0..4usize, -15.0..15.0f64, -15.0..15.0f64).prop_map(|(n, x, y)| Change::Stroke(n, x, y)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, ..ProptestConfig::default() })]

    /// Any sequence of changes ends where a one-shot conversion of the result is.
    #[test]
    fn any_sequence_matches_a_fresh_conversion(changes in prop::collection::vec(change(), 1..4)) {
        let doc = demo_document().unwrap();
        let mut live = LiveDesign::new(doc, params().with_size_mm(16.0)).unwrap();
        for c in changes {
            let r: Result<Rerun, _> = match c {
                Change::TradeOff(t) => live.set_params(live.params().clone().with_trade_off(t)),
                Change::Angle(a) => {
                    live.set_params(live.params().clone().with_background_angle_deg(a))
                }
                Change::Stroke(n, dx, dy) => {
                    let d = live.document();
                    let s = shape(d, "direction-2", n);
                    let p = d.shapes[s].points[1];
                    live.set_document(moved(d, s, 1, pt(p[0] + dx, p[1] + dy)))
                }
            };
            r.unwrap();
        }
        assert_fresh(&live);
    }
}
