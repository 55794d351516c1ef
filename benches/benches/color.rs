//! Benches of colour: tone extraction on a 1-megapixel region (with the default bilateral
//! filter and without it), the exact pair search over a 1,000-thread catalogue, and the
//! design-level thread budget.

use criterion::{Criterion, criterion_group, criterion_main};
use embroider_benches::Rng;
use embroider_color::{
    BudgetParams, Catalogue, Color, MatchParams, Matcher, RegionColors, RgbImage, Thread,
    ThreadSource, ToneParams, assign_threads, extract_tone,
};
use embroider_core::{Point, Region, pt};
use std::f64::consts::TAU;
use std::hint::black_box;

/// A 1200 x 1200 image holding a pink-to-white blend with mild noise, and a disc of
/// 1,000,000 pixels in it.
fn one_megapixel() -> (RgbImage, Region) {
    let mut rng = Rng::new(5);
    let (a, b) = (
        Color::from_srgb8([230, 120, 150]),
        Color::from_srgb8([250, 250, 245]),
    );
    let mut raw = Vec::with_capacity(1200 * 1200 * 3);
    for y in 0..1200 {
        for x in 0..1200 {
            let t = ((f64::from(x) + 0.7 * f64::from(y)) / 2040.0).clamp(0.0, 1.0);
            let lin = [0, 1, 2].map(|k| (1.0 - t) * a.linear[k] + t * b.linear[k]);
            let s = Color::from_linear(lin).srgb();
            raw.extend(
                s.map(|v| (v * 255.0 + rng.range(-2.0, 2.0)).round().clamp(0.0, 255.0) as u8),
            );
        }
    }
    let img = RgbImage::from_raw(1200, 1200, raw).expect("the buffer holds 1200 x 1200 pixels");
    let r = (1.0e6 / std::f64::consts::PI).sqrt();
    let outline: Vec<Point> = (0..256)
        .map(|k| {
            let t = f64::from(k) / 256.0 * TAU;
            pt(600.0 + r * t.cos(), 600.0 + r * t.sin())
        })
        .collect();
    (img, Region::new(outline).expect("the disc is simple"))
}

fn random_catalogue(n: usize, seed: u64) -> Catalogue {
    let mut rng = Rng::new(seed);
    let threads = (0..n)
        .map(|i| Thread {
            brand: "bench".to_string(),
            code: i.to_string(),
            name: format!("thread {i}"),
            rgb: [0, 1, 2].map(|_| (rng.next_u64() % 256) as u8),
        })
        .collect();
    Catalogue::new("bench", threads)
}

fn color(c: &mut Criterion) {
    let mut g = c.benchmark_group("color");
    g.sample_size(20);
    let (img, region) = one_megapixel();
    let params = ToneParams::default();
    g.bench_function("tone/1mpx", |b| {
        b.iter(|| extract_tone(black_box(&img), black_box(&region), &params).unwrap())
    });
    let plain = ToneParams::DEFAULT.with_bilateral(None);
    g.bench_function("tone/1mpx-no-bilateral", |b| {
        b.iter(|| extract_tone(black_box(&img), black_box(&region), &plain).unwrap())
    });

    let cat = random_catalogue(1000, 9);
    let (s1, s2) = (
        Color::from_srgb8([200, 60, 80]),
        Color::from_srgb8([245, 235, 220]),
    );
    let mp = MatchParams::default();
    g.bench_function("match/1000-threads", |b| {
        b.iter(|| {
            let m = Matcher::new(black_box(&cat)).unwrap();
            m.best_pair(black_box(s1), black_box(s2), &mp).unwrap()
        })
    });
    let matcher = Matcher::new(&cat).unwrap();
    g.bench_function("match/1000-threads-prepared", |b| {
        b.iter(|| {
            matcher
                .best_pair(black_box(s1), black_box(s2), &mp)
                .unwrap()
        })
    });

    let mut rng = Rng::new(13);
    let regions: Vec<RegionColors> = (0..30)
        .map(|k| RegionColors {
            s1: Color::from_srgb8([0, 1, 2].map(|_| (rng.next_u64() % 256) as u8)),
            s2: (k % 3 != 0)
                .then(|| Color::from_srgb8([0, 1, 2].map(|_| (rng.next_u64() % 256) as u8))),
            weight: 1.0,
        })
        .collect();
    let brother = Catalogue::brother_pec();
    let bp = BudgetParams::default();
    g.bench_function("budget/30-regions/brother/10-threads", |b| {
        b.iter(|| {
            assign_threads(black_box(&regions), ThreadSource::Catalogue(&brother), &bp).unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, color);
criterion_main!(benches);
