//! The PNG preview on the built-in demo design at 100 mm (the feather's size): rasterising
//! alone (`render_png`) and rasterising plus PNG encoding (`write_png`, what `--preview`
//! writes). The pipeline runs once, outside the timed loops.

use criterion::{Criterion, criterion_group, criterion_main};
use embroider_cli::{PipelineParams, convert, demo_document};
use embroider_stitch::{PreviewParams, render_png, write_png};
use std::hint::black_box;

fn preview(c: &mut Criterion) {
    let demo = demo_document().expect("the demo design builds");
    let params = PipelineParams::default().with_size_mm(100.0);
    let design = convert(&demo, &params, &mut |_| {})
        .expect("the demo design converts")
        .design;
    let preview = PreviewParams::DEFAULT.with_thread_width_mm(params.thread_mm);
    let mut g = c.benchmark_group("preview");
    g.sample_size(10);
    g.bench_function("demo-100mm/render_png", |b| {
        b.iter(|| render_png(black_box(&design), &preview).unwrap())
    });
    g.bench_function("demo-100mm/write_png", |b| {
        b.iter(|| {
            let mut png = Vec::new();
            write_png(black_box(&design), &preview, &mut png).unwrap();
            black_box(png)
        })
    });
    g.finish();
}

criterion_group!(benches, preview);
criterion_main!(benches);
