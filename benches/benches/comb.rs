//! Comb outlines (issue 12): the whole pipeline on one comb-shaped region with 10 to 400
//! teeth (`embroider_benches::comb_document`, 100 mm, default options). Joining the teeth's
//! short lines was quadratic and point-in-outline tests scanned every tooth edge; the time
//! should now grow about linearly with the teeth (figures in docs/benchmarks.md).

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use embroider_benches::comb_document;
use embroider_cli::{PipelineParams, convert};
use std::hint::black_box;

fn comb(c: &mut Criterion) {
    let mut g = c.benchmark_group("comb");
    g.sample_size(10);
    let params = PipelineParams::default();
    for teeth in [10, 25, 50, 100, 200, 400] {
        let doc = comb_document(teeth);
        g.bench_function(BenchmarkId::new("convert", format!("{teeth}-teeth")), |b| {
            b.iter(|| convert(black_box(&doc), &params, &mut |_| {}).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, comb);
criterion_main!(benches);
