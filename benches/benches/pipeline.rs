//! End-to-end benches: the whole pipeline on the built-in demo design and, when the shared
//! fixtures sit beside the checkout, on the feather at 99 mm (the target: 4 formats
//! and a preview within 1.0 s), with the four writers and the PNG preview; the size series
//! from 100 to 400 mm (issue 17).

use criterion::{Criterion, criterion_group, criterion_main};
use embroider_cli::{
    DiscFlow, LiveDesign, PipelineParams, convert, demo_document, flow_disc_document, ring_document,
};
use embroider_stitch::{Format, PreviewParams, write_png};
use std::hint::black_box;

fn pipeline(c: &mut Criterion) {
    let mut g = c.benchmark_group("pipeline");
    g.sample_size(10);
    let demo = demo_document().expect("the demo design builds");
    let params = PipelineParams::default();
    g.bench_function("demo/convert", |b| {
        b.iter(|| convert(black_box(&demo), &params, &mut |_| {}).unwrap())
    });
    // Issue 16: a hole with its laps, and the discs round singular points with their dots.
    let at_50 = PipelineParams::default().with_size_mm(50.0);
    for (name, doc) in [
        ("ring-round-50mm/convert", ring_document(true)),
        ("whirl-50mm/convert", flow_disc_document(DiscFlow::Whirl)),
        ("flower-50mm/convert", flow_disc_document(DiscFlow::Radial)),
    ] {
        let doc = doc.expect("the generated design builds");
        g.bench_function(name, |b| {
            b.iter(|| convert(black_box(&doc), &at_50, &mut |_| {}).unwrap())
        });
    }
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/fixtures/feather/feather.json");
    if let Ok(doc) = embroider_fields::LabelmeDocument::from_path(&path) {
        let params = PipelineParams::default().with_size_mm(99.0);
        g.bench_function("feather-99mm/convert", |b| {
            b.iter(|| convert(black_box(&doc), &params, &mut |_| {}).unwrap())
        });
        g.bench_function("feather-99mm/convert+4-formats+png", |b| {
            b.iter(|| {
                let out = convert(black_box(&doc), &params, &mut |_| {}).unwrap();
                let design = out.design.centered();
                for f in [Format::Dst, Format::Exp, Format::Pes, Format::Jef] {
                    let mut buf = Vec::new();
                    f.write(&design, &mut buf).unwrap();
                    black_box(buf);
                }
                let mut png = Vec::new();
                write_png(&out.design, &PreviewParams::default(), &mut png).unwrap();
                black_box(png)
            })
        });
    }
    g.finish();
}

/// `LiveDesign`, what `embroider serve` runs on each change: a slider move (every layer
/// re-solved from its cached lines) and a stroke edit (its region traced again), each
/// alternating between two states so that every iteration is a real change.
fn live(c: &mut Criterion) {
    let mut g = c.benchmark_group("live");
    g.sample_size(10);
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/fixtures/feather/feather.json");
    let (name, doc, params) = match embroider_fields::LabelmeDocument::from_path(&path) {
        Ok(doc) => (
            "feather-99mm",
            doc,
            PipelineParams::default().with_size_mm(99.0),
        ),
        Err(_) => (
            "demo",
            demo_document().expect("the demo design builds"),
            PipelineParams::default(),
        ),
    };
    let mut live = LiveDesign::new(doc.clone(), params.clone()).expect("the design converts");
    let mut flip = false;
    g.bench_function(format!("{name}/slider"), |b| {
        b.iter(|| {
            flip = !flip;
            let t = if flip { 0.3 } else { 0.5 };
            live.set_params(params.clone().with_trade_off(t)).unwrap()
        })
    });
    // The first stroke's end moved by 2 % of the image's width and back.
    let stroke = doc
        .shapes
        .iter()
        .position(|s| s.label.starts_with("direction-"))
        .expect("the design has a stroke");
    let mut moved = doc.clone();
    let dx = 0.02 * f64::from(doc.image_width.unwrap_or(500));
    moved.shapes[stroke].points[0][0] += dx;
    g.bench_function(format!("{name}/stroke-edit"), |b| {
        b.iter(|| {
            flip = !flip;
            let d = if flip { &moved } else { &doc };
            live.set_document(d.clone()).unwrap()
        })
    });
    g.finish();
}

/// Issue 17: the feather (the demo where the shared fixtures are absent) at 100, 200, 300 and
/// 400 mm, the DST alone at 100 mm; time per stitch should stay flat (the stitch counts and
/// peak memory are in docs/benchmarks.md).
fn sizes(c: &mut Criterion) {
    let mut g = c.benchmark_group("sizes");
    g.sample_size(10);
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/fixtures/feather/feather.json");
    let (name, doc) = match embroider_fields::LabelmeDocument::from_path(&path) {
        Ok(doc) => ("feather", doc),
        Err(_) => ("demo", demo_document().expect("the demo design builds")),
    };
    for mm in [100.0, 200.0, 300.0, 400.0] {
        let params = PipelineParams::default().with_size_mm(mm);
        g.bench_function(format!("{name}-{mm}mm/convert"), |b| {
            b.iter(|| convert(black_box(&doc), &params, &mut |_| {}).unwrap())
        });
    }
    let params = PipelineParams::default().with_size_mm(100.0);
    g.bench_function(format!("{name}-100mm/convert+dst"), |b| {
        b.iter(|| {
            let out = convert(black_box(&doc), &params, &mut |_| {}).unwrap();
            let mut buf = Vec::new();
            Format::Dst.write(&out.design.centered(), &mut buf).unwrap();
            black_box(buf)
        })
    });
    g.finish();
}

criterion_group!(benches, pipeline, live, sizes);
criterion_main!(benches);
