//! Benches of the machine-format writers and readers on a million-stitch design (target:
//! at most 100 ms per format and direction on the reference machine).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use embroider_benches::Rng;
use embroider_core::pt;
use embroider_stitch::{Design, Format, placeholder_thread};
use std::hint::black_box;

/// A fill-like design of `n` stitches in a 100 mm square around the origin: rows of
/// 2.5 mm stitches with a little jitter, a trim and jump every 10,000 stitches, and a
/// colour change every 200,000.
fn million_stitch_design(n: usize, seed: u64) -> Design {
    let mut rng = Rng::new(seed);
    let blocks = n.div_ceil(200_000).max(1);
    let threads = (0..blocks).map(placeholder_thread).collect();
    let mut d = Design::new("bench", threads);
    d.stitches.reserve(n + n / 5000 + 16);
    let (mut x, mut y, mut dir) = (-50.0, -50.0, 1.0);
    d.jump_to(pt(x, y));
    for k in 0..n {
        if k > 0 && k % 200_000 == 0 {
            d.trim();
            d.color_change();
        } else if k > 0 && k % 10_000 == 0 {
            d.trim();
            x = rng.range(-50.0, 50.0);
            y = rng.range(-50.0, 50.0);
            d.jump_to(pt(x, y));
        }
        x += dir * 2.5 + rng.range(-0.2, 0.2);
        if !(-50.0..=50.0).contains(&x) {
            dir = -dir;
            x = x.clamp(-50.0, 50.0);
            y = if y >= 50.0 { -50.0 } else { y + 0.4 };
        }
        d.stitch_to(pt(x, y));
    }
    d.trim();
    d.end();
    d
}

fn formats(c: &mut Criterion) {
    let design = million_stitch_design(1_000_000, 17);
    let mut g = c.benchmark_group("formats");
    g.sample_size(20);
    g.throughput(Throughput::Elements(1_000_000));
    for f in Format::ALL {
        let ext = f.extension();
        let mut bytes = Vec::new();
        f.write(&design, &mut bytes).unwrap();
        let mut out = Vec::with_capacity(bytes.len());
        g.bench_function(format!("write/{ext}/1M"), |b| {
            b.iter(|| {
                out.clear();
                f.write(black_box(&design), &mut out).unwrap();
            })
        });
        g.bench_function(format!("read/{ext}/1M"), |b| {
            b.iter(|| f.read(black_box(&bytes[..])).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, formats);
criterion_main!(benches);
