//! End-to-end benches: the whole pipeline on the built-in demo design and, when the shared
//! fixtures sit beside the checkout, on the feather at 99 mm (the target: 4 formats
//! and a preview within 1.0 s), with the four writers and the PNG preview.

use criterion::{Criterion, criterion_group, criterion_main};
use embroider_cli::{PipelineParams, convert, demo_document};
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

criterion_group!(benches, pipeline);
criterion_main!(benches);
