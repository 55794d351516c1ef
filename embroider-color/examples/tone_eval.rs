//! The evaluation behind the tone-extraction defaults in `docs/color.md`: synthetic
//! two-colour blends and flat regions under Gaussian noise, JPEG compression and
//! anti-aliased outlines, with and without the bilateral filter.
//!
//! Run with `cargo run --release -p embroider-color --example tone_eval`. Deterministic.

use embroider_color::{
    BilateralParams, BudgetParams, Catalogue, Color, RegionColors, RgbImage, ThreadSource,
    ToneParams, assign_threads, decode_image, delta_e2000, extract_tone,
};
use embroider_core::{Point, Region, ScalarGrid, pt};
use image::Rgb;
use std::f64::consts::TAU;

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn gauss(&mut self) -> f64 {
        let (u, v) = (self.unit().max(1e-300), self.unit());
        (-2.0 * u.ln()).sqrt() * (TAU * v).cos()
    }
    fn color(&mut self) -> [u8; 3] {
        [0, 1, 2].map(|_| (self.next() % 256) as u8)
    }
}

fn disc(cx: f64, cy: f64, r: f64) -> Vec<Point> {
    (0..64)
        .map(|k| {
            let a = k as f64 / 64.0 * TAU;
            pt(cx + r * a.cos(), cy + r * a.sin())
        })
        .collect()
}

/// Blend in linear light, add noise in 8-bit codes, optional JPEG.
fn render(
    size: u32,
    c1: [u8; 3],
    c2: [u8; 3],
    t: &dyn Fn(f64, f64) -> f64,
    noise: f64,
    jpeg: Option<u8>,
    rng: &mut Rng,
) -> RgbImage {
    let (a, b) = (Color::from_srgb8(c1), Color::from_srgb8(c2));
    let mut img = RgbImage::from_fn(size, size, |x, y| {
        let tt = t(f64::from(x) + 0.5, f64::from(y) + 0.5);
        let lin = [0, 1, 2].map(|k| (1.0 - tt) * a.linear[k] + tt * b.linear[k]);
        let s = Color::from_linear(lin).srgb();
        Rgb(s.map(|v| (v * 255.0).round().clamp(0.0, 255.0) as u8))
    });
    if noise > 0.0 {
        for p in img.pixels_mut() {
            for k in 0..3 {
                p.0[k] = (f64::from(p.0[k]) + noise * rng.gauss())
                    .round()
                    .clamp(0.0, 255.0) as u8;
            }
        }
    }
    if let Some(q) = jpeg {
        let mut buf = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut buf, q)
            .encode_image(&img)
            .expect("in-memory JPEG encoding");
        img = decode_image(&buf).expect("our own JPEG decodes");
    }
    img
}

#[derive(Default)]
struct Tally {
    n: usize,
    flat: usize,
    end_err: Vec<f64>,
    t_rms: Vec<f64>,
    flat_end_de: Vec<f64>,
}

fn pct(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// The filters compared: off, and the bilateral filter at three spatial widths.
fn filters() -> Vec<(&'static str, Option<BilateralParams>)> {
    vec![
        ("off", None),
        (
            "bilateral 1px/0.1",
            Some(
                BilateralParams::DEFAULT
                    .with_sigma_spatial(1.0)
                    .with_sigma_range(0.1),
            ),
        ),
        (
            "bilateral 1.5px/0.1",
            Some(
                BilateralParams::DEFAULT
                    .with_sigma_spatial(1.5)
                    .with_sigma_range(0.1),
            ),
        ),
        (
            "bilateral 2px/0.1 (default)",
            Some(BilateralParams::default()),
        ),
    ]
}

/// The inputs: name, Gaussian noise in 8-bit codes, JPEG quality.
const DEGRADATIONS: [(&str, f64, Option<u8>); 6] = [
    ("clean", 0.0, None),
    ("noise 2", 2.0, None),
    ("noise 5", 5.0, None),
    ("noise 10", 10.0, None),
    ("jpeg 90", 0.0, Some(90)),
    ("jpeg 75", 1.0, Some(75)),
];

/// Side of the test images, in pixels.
const SIZE: u32 = 96;

fn main() {
    let filters = filters();
    let outline = Region::new(disc(48.0, 48.0, 40.0)).expect("disc");
    blends_table(&filters, &outline);
    println!();
    flat_table(&filters, &outline);
    println!();
    edge_table();
    println!();
    budget_table();
}

/// Two-colour blends: how often they are taken for flat, and the errors of the end
/// colours and of `t`.
fn blends_table(filters: &[(&str, Option<BilateralParams>)], outline: &Region) {
    println!("## Two-colour blends (40 random pairs, dE00 >= 15, 96 px disc)");
    println!(
        "| filter | input | flat (wrong) | end dE00 p50 | end dE00 p90 | t RMS p50 | t RMS p90 |"
    );
    println!("|---|---|---|---|---|---|---|");
    for (cname, bil) in filters {
        for (dname, noise, jpeg) in &DEGRADATIONS {
            let mut tally = blends_tally(*bil, *noise, *jpeg, outline);
            println!(
                "| {cname} | {dname} | {} | {:.2} | {:.2} | {:.3} | {:.3} |",
                tally.flat,
                pct(&mut tally.end_err, 0.5),
                pct(&mut tally.end_err, 0.9),
                pct(&mut tally.t_rms, 0.5),
                pct(&mut tally.t_rms, 0.9),
            );
        }
    }
}

/// 40 random blends (seed 7) of colour pairs at least 15 dE00 apart, with filter `bil`
/// and the given degradation.
fn blends_tally(
    bil: Option<BilateralParams>,
    noise: f64,
    jpeg: Option<u8>,
    outline: &Region,
) -> Tally {
    let mut rng = Rng(7);
    let mut tally = Tally::default();
    while tally.n < 40 {
        let (c1, c2) = (rng.color(), rng.color());
        if delta_e2000(Color::from_srgb8(c1), Color::from_srgb8(c2)) < 15.0 {
            continue;
        }
        let ang = rng.unit() * TAU;
        let (dx, dy) = (ang.cos(), ang.sin());
        // A ramp with mean share about 1/3: (s)^2 over the disc's extent.
        let tf = move |x: f64, y: f64| {
            let s = (((x - 48.0) * dx + (y - 48.0) * dy) / 70.0 + 0.5).clamp(0.0, 1.0);
            s * s
        };
        let img = render(SIZE, c1, c2, &tf, noise, jpeg, &mut rng);
        let params = ToneParams::DEFAULT.with_bilateral(bil);
        let tone = extract_tone(&img, outline, &params).expect("disc inside image");
        tally.n += 1;
        let Some(s2) = tone.s2 else {
            tally.flat += 1;
            continue;
        };
        let (t1, t2) = (Color::from_srgb8(c1), Color::from_srgb8(c2));
        let e = delta_e2000(tone.s1, t1).max(delta_e2000(s2, t2));
        tally.end_err.push(e);
        tally.t_rms.push(t_rms(&tone.tone, outline, &tf));
    }
    tally
}

/// The RMS difference between `tone` and the true share `tf` over the pixel centres
/// more than 1 px inside `outline`.
fn t_rms(tone: &ScalarGrid, outline: &Region, tf: &dyn Fn(f64, f64) -> f64) -> f64 {
    let mut se = 0.0;
    let mut cnt = 0.0;
    for y in 0..SIZE {
        for x in 0..SIZE {
            let p = pt(f64::from(x) + 0.5, f64::from(y) + 0.5);
            if let Some(v) = tone.sample(p)
                && outline.signed_distance(p) < -1.0
            {
                let d = v - tf(p.x, p.y);
                se += d * d;
                cnt += 1.0;
            }
        }
    }
    (se / cnt).sqrt()
}

/// Flat regions: how often they are found flat, and their end points' distance.
fn flat_table(filters: &[(&str, Option<BilateralParams>)], outline: &Region) {
    println!("## Flat regions (40 random colours, 96 px disc)");
    println!("| filter | input | flat (right) | end dE00 p50 | end dE00 p90 |");
    println!("|---|---|---|---|---|");
    for (cname, bil) in filters {
        for (dname, noise, jpeg) in &DEGRADATIONS {
            let mut rng = Rng(11);
            let mut tally = Tally::default();
            for _ in 0..40 {
                let c = rng.color();
                let img = render(SIZE, c, c, &|_, _| 0.0, *noise, *jpeg, &mut rng);
                let params = ToneParams::DEFAULT.with_bilateral(*bil);
                let tone = extract_tone(&img, outline, &params).expect("disc inside image");
                tally.n += 1;
                tally.flat += usize::from(tone.is_flat());
                tally.flat_end_de.push(tone.stats.end_delta_e);
            }
            println!(
                "| {cname} | {dname} | {}/40 | {:.2} | {:.2} |",
                tally.flat,
                pct(&mut tally.flat_end_de, 0.5),
                pct(&mut tally.flat_end_de, 0.9),
            );
        }
    }
}

/// A flat disc next to a contrasting neighbour: what the border erosion buys.
fn edge_table() {
    println!("## Flat disc next to a contrasting neighbour, anti-aliased edge (4x4 supersampled)");
    println!("| radius px | outline offset px | border_px | flat | end dE00 | s1 dE00 to truth |");
    println!("|---|---|---|---|---|---|");
    for radius in [6.0, 12.0, 30.0] {
        for offset in [0.0, 0.7] {
            for border in [0u32, 1, 2] {
                let (inner, outer) = ([200u8, 40, 60], [30u8, 60, 160]);
                let (ci, co) = (Color::from_srgb8(inner), Color::from_srgb8(outer));
                let img = anti_aliased_disc(radius, ci, co);
                let out = Region::new(disc(48.0, 48.0, radius + offset)).expect("disc");
                let params = ToneParams::DEFAULT.with_border_px(border);
                let tone = extract_tone(&img, &out, &params).expect("disc inside image");
                println!(
                    "| {radius} | {offset} | {border} | {} | {:.2} | {:.2} |",
                    tone.is_flat(),
                    tone.stats.end_delta_e,
                    delta_e2000(tone.s1, ci),
                );
            }
        }
    }
}

/// A disc of colour `ci` and the given radius on `co`, centred in the image, its edge
/// anti-aliased by 4 x 4 supersampling (mixed in linear light).
fn anti_aliased_disc(radius: f64, ci: Color, co: Color) -> RgbImage {
    RgbImage::from_fn(SIZE, SIZE, |x, y| {
        let mut cov = 0.0;
        for sy in 0..4 {
            for sx in 0..4 {
                let px = f64::from(x) + (f64::from(sx) + 0.5) / 4.0 - 48.0;
                let py = f64::from(y) + (f64::from(sy) + 0.5) / 4.0 - 48.0;
                if px.hypot(py) < radius {
                    cov += 1.0 / 16.0;
                }
            }
        }
        let lin = [0, 1, 2].map(|k| cov * ci.linear[k] + (1.0 - cov) * co.linear[k]);
        Rgb(Color::from_linear(lin).srgb8())
    })
}

/// The thread budget on random designs: the loss it costs per region.
fn budget_table() {
    println!("## Thread budget: random designs on the Brother PEC chart (2/3 two-colour regions)");
    println!(
        "| regions | max_threads | threads without budget | total E without | total E with | loss per region |"
    );
    println!("|---|---|---|---|---|---|");
    let brother = Catalogue::brother_pec();
    for (n, seed) in [(8usize, 1u64), (16, 2), (30, 3)] {
        let mut rng = Rng(seed);
        let regions: Vec<RegionColors> = (0..n)
            .map(|k| RegionColors {
                s1: Color::from_srgb8(rng.color()),
                s2: (k % 3 != 0).then(|| Color::from_srgb8(rng.color())),
                weight: 1.0,
            })
            .collect();
        let loose = BudgetParams::DEFAULT.with_max_threads(2 * n);
        let free = assign_threads(&regions, ThreadSource::Catalogue(&brother), &loose)
            .expect("valid regions");
        for k in [4usize, 6, 10] {
            let params = BudgetParams::DEFAULT.with_max_threads(k);
            let a = assign_threads(&regions, ThreadSource::Catalogue(&brother), &params)
                .expect("valid regions");
            println!(
                "| {n} | {k} | {} | {:.1} | {:.1} | {:.2} |",
                free.threads.len(),
                a.unconstrained_energy,
                a.energy,
                a.loss() / n as f64
            );
        }
    }
}
