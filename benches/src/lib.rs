//! Seeded input generators for embroider's criterion benches.
//!
//! Everything here is deterministic: the same seed gives the same region and strokes, so
//! bench numbers compare across runs and machines. [`baselines`] holds the solvers the
//! sparse bench measures ours against.

pub mod baselines;

use embroider_core::{Point, Region, pt};
use embroider_fields::Stroke;
use std::f64::consts::TAU;

/// A small deterministic generator (SplitMix64), enough for bench inputs.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Rng {
        Rng(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A feather-vane-like region: a smooth, elongated blob `length_mm` long and half as wide,
/// with `vertices` outline vertices (the feather's region-2 has 174 at 99 mm).
pub fn vane_region(vertices: usize, length_mm: f64, seed: u64) -> Region {
    let mut rng = Rng::new(seed);
    let harmonics: Vec<(f64, f64)> = (0..4)
        .map(|_| (rng.range(-0.06, 0.06), rng.range(0.0, TAU)))
        .collect();
    let pts: Vec<Point> = (0..vertices)
        .map(|i| {
            let t = i as f64 / vertices as f64 * TAU;
            let mut r = 1.0;
            for (k, &(a, ph)) in harmonics.iter().enumerate() {
                r += a * ((k as f64 + 2.0) * t + ph).sin();
            }
            pt(
                0.25 * length_mm * (1.0 + r * t.cos()),
                0.5 * length_mm * (1.0 + r * t.sin()),
            )
        })
        .collect();
    Region::new(pts).expect("the generated outline is simple")
}

/// `count` strokes inside `region`, each 3 mm long, following a gently turning flow (like the
/// barbs of a feather: diagonal, turning along the length).
pub fn flow_strokes(region: &Region, count: usize, seed: u64) -> Vec<Stroke> {
    let mut rng = Rng::new(seed);
    let b = region.bbox();
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        let p = pt(rng.range(b.min.x, b.max.x), rng.range(b.min.y, b.max.y));
        if region.signed_distance(p) > -2.0 {
            continue;
        }
        let angle = 0.6 + 0.8 * (p.y - b.min.y) / b.height() + rng.range(-0.1, 0.1);
        let d = embroider_core::Vector::new(angle.cos(), angle.sin()) * 3.0;
        out.push(Stroke::new(p - d * 0.5, p + d * 0.5));
    }
    out
}

/// The feather design of the paper's authors, scaled to `size_mm`, when the shared fixtures
/// sit beside the checkout (`../shared/fixtures/feather/feather.json`); `None` otherwise.
pub fn feather(size_mm: f64) -> Option<embroider_fields::LabelmeDesign> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/fixtures/feather/feather.json");
    let doc = embroider_fields::LabelmeDocument::from_path(&path).ok()?;
    doc.to_design(&embroider_fields::DesignOptions::DEFAULT.with_size_mm(size_mm))
        .ok()
}

/// The regulariser of the feather's largest layer at `size_mm` (when the shared fixtures
/// are there): each region's background layer built as the pipeline builds it (its stroke
/// field turned by the background angle, density `1 / b`, the pipeline's trade-off), the
/// one with the most unknowns, with its region number.
pub fn feather_largest_layer(size_mm: f64) -> Option<(u32, embroider_core::Regularizer)> {
    use embroider_cli::PipelineParams;
    use embroider_core::{
        EngineParams, RegularizeParams, Regularizer, Rotated, Weights, streamlines,
    };
    use embroider_fields::StrokeField;
    let design = feather(size_mm)?;
    let params = PipelineParams::default().with_size_mm(size_mm);
    let b = params.thread_mm;
    let mut best: Option<(u32, Regularizer)> = None;
    for r in &design.regions {
        let field = StrokeField::build(&r.region, &r.strokes, &params.field).ok()?;
        let dir = Rotated::new(
            |p: Point| embroider_core::DirectionField::direction(&field, p),
            params.background_angle_deg.to_radians(),
        );
        let den = |_: Point| Some(1.0 / b);
        let engine = EngineParams::DEFAULT.with_thread_width_mm(b);
        let traced = streamlines(&r.region, &dir, &den, &engine).ok()?.lines;
        let lines: Vec<Vec<Point>> = traced
            .into_iter()
            .map(|l| l.points)
            .filter(|p| p.len() >= 2)
            .collect();
        let reg_params = RegularizeParams::DEFAULT
            .with_thread_width_mm(b)
            .with_weights(Weights::from_trade_off(params.trade_off));
        let reg = Regularizer::new(&r.region, &lines, &dir, &den, &reg_params).ok()?;
        if best
            .as_ref()
            .is_none_or(|(_, old)| reg.unknowns() > old.unknowns())
        {
            best = Some((r.number, reg));
        }
    }
    best
}

/// A smooth flow for engine benches: the direction turns gently along the region (about
/// 23 degrees over `length_mm` in y); the density swings between `a0` and `a1` lines per mm
/// as a sine of x with period `period_mm`, so lines start and end throughout.
#[derive(Debug, Clone, Copy)]
pub struct BenchFlow {
    /// Lowest density.
    pub a0: f64,
    /// Highest density.
    pub a1: f64,
    /// The region's size, mm.
    pub length_mm: f64,
    /// Period of the density wave along x, mm.
    pub period_mm: f64,
}

impl embroider_core::DirectionField for BenchFlow {
    fn direction(&self, p: Point) -> Option<embroider_core::Vector> {
        let t = 0.3 + 0.4 * (p.y / self.length_mm);
        Some(embroider_core::Vector::new(t.cos(), t.sin()))
    }
}

impl embroider_core::DensityField for BenchFlow {
    fn density(&self, p: Point) -> Option<f64> {
        let w = (std::f64::consts::TAU * p.x / self.period_mm).sin();
        Some(self.a0 + (self.a1 - self.a0) * 0.5 * (1.0 + w))
    }
}

/// `n` random polylines (horizontal-ish, 20 vertices over 10 mm) in a square sized so the
/// lines keep a thread-like spacing, and `n` sinks each within 0.5 mm of a random line's
/// vertex (as the engine's sinks are: where lines must end): an assignment instance.
pub fn assignment_instance(n: usize, seed: u64) -> (Vec<Vec<Point>>, Vec<Point>) {
    let mut rng = Rng::new(seed);
    let side = (n as f64).sqrt() * 2.0;
    let lines: Vec<Vec<Point>> = (0..n)
        .map(|_| {
            let (x, y) = (rng.range(0.0, side), rng.range(0.0, side));
            let slope = rng.range(-0.2, 0.2);
            (0..20)
                .map(|k| pt(x + 0.5 * k as f64, y + slope * 0.5 * k as f64))
                .collect()
        })
        .collect();
    let sinks = (0..n)
        .map(|_| {
            let l = &lines[(rng.next_u64() % n as u64) as usize];
            let p = l[(rng.next_u64() % l.len() as u64) as usize];
            pt(p.x + rng.range(-0.5, 0.5), p.y + rng.range(-0.5, 0.5))
        })
        .collect();
    (lines, sinks)
}

/// The same lines with `n` sinks uniformly at random over the square: a stress case, with
/// sinks far from every line that stay unassigned.
pub fn assignment_instance_uniform(n: usize, seed: u64) -> (Vec<Vec<Point>>, Vec<Point>) {
    let (lines, _) = assignment_instance(n, seed);
    let mut rng = Rng::new(seed ^ 0xA5A5);
    let side = (n as f64).sqrt() * 2.0;
    let sinks = (0..n)
        .map(|_| pt(rng.range(0.0, side), rng.range(0.0, side)))
        .collect();
    (lines, sinks)
}

/// A regulariser instance with about `vertices` vertices at 0.4 mm spacing: wavy, roughly
/// horizontal lines 0.5 mm apart (jittered so the density term has work to do) filling a
/// rectangle with a 2:1 aspect ratio. Returns the region and the lines.
pub fn regularizer_instance(vertices: usize, seed: u64) -> (Region, Vec<Vec<Point>>) {
    let mut rng = Rng::new(seed);
    // n lines of m vertices, m = 2 n * (0.5 / 0.4) so the box is twice as wide as tall.
    let n = ((vertices as f64) / 2.5).sqrt().max(2.0) as usize;
    let m = (vertices / n).max(2);
    let (w, h) = ((m - 1) as f64 * 0.4, (n + 1) as f64 * 0.5);
    let region = Region::new(vec![pt(0.0, 0.0), pt(w, 0.0), pt(w, h), pt(0.0, h)])
        .expect("a rectangle is simple");
    let lines = (0..n)
        .map(|k| {
            let y0 = (k + 1) as f64 * 0.5 + rng.range(-0.15, 0.15);
            let phase = rng.range(0.0, TAU);
            (0..m)
                .map(|i| {
                    let x = i as f64 * 0.4;
                    pt(x, y0 + 0.05 * (x * 0.3 + phase).sin())
                })
                .collect()
        })
        .collect();
    (region, lines)
}

/// The outline of a comb in a `size` x `size` px image: `teeth` sawtooth teeth
/// from y = `size` / 2 up to y = 0, each `size / teeth` px wide at the base, over a solid
/// spine down to y = `size`; `2 teeth + 3` vertices. The same shape as
/// `benches/scripts/comb.py`.
pub fn comb_outline(teeth: usize, size: f64) -> Vec<Point> {
    let pitch = size / teeth as f64;
    let mut v = Vec::with_capacity(2 * teeth + 3);
    for i in 0..teeth {
        v.push(pt(i as f64 * pitch, size / 2.0));
        v.push(pt((i as f64 + 0.5) * pitch, 0.0));
    }
    v.extend([pt(size, size / 2.0), pt(size, size), pt(0.0, size)]);
    v
}

/// A Labelme document with one comb region `region-1` ([`comb_outline`], 400 px), a
/// horizontal stroke `direction-1` across its spine and an embedded 400 x 400 px gradient
/// image: the design whose joining was once quadratic in the teeth.
pub fn comb_document(teeth: usize) -> embroider_fields::LabelmeDocument {
    use image::ImageEncoder as _;
    let n = 400u32;
    let img = image::RgbImage::from_fn(n, n, |x, y| {
        image::Rgb([(40 + x * 200 / n) as u8, (60 + y * 180 / n) as u8, 120])
    });
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(img.as_raw(), n, n, image::ExtendedColorType::Rgb8)
        .expect("encoding a PNG into memory does not fail");
    embroider_fields::LabelmeDocument::builder()
        .image_path("comb.png")
        .image_data(&png)
        .image_size(n, n)
        .region(1, comb_outline(teeth, f64::from(n)))
        .line(1, pt(50.0, 300.0), pt(350.0, 300.0))
        .build()
}
