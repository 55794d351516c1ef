//! Goldens of the whole pipeline on the built-in demo design, so that a change in any stage
//! (fields, tone, threads, tracing, regulariser, joining, planning, the DST writer, the
//! preview) shows: the DST that `embroider demo` writes, by its digest, and a small PNG
//! preview, with a pixel tolerance. `tests/fixtures/golden/README.md` says how they were
//! made; `EMBROIDER_BLESS=1` rewrites them.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use embroider_cli::{PipelineParams, convert, demo_document};
use embroider_stitch::{Design, Format, PreviewParams, encode_png, render_png};
use image::RgbImage;

/// How to regenerate the goldens, for the failure messages.
const BLESS: &str = "EMBROIDER_BLESS=1 cargo test -p embroider-cli --test golden";

/// A pixel "differs" when one of its channels moved by more than this many levels...
const LEVELS: u8 = 8;
/// ...and the preview matches while at most this share of its pixels differ (anti-aliasing
/// may vary a little with the rasteriser's version; a changed stage moves far more).
const MAX_DIFFERING: f64 = 0.005;

fn golden(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/golden")
        .join(name)
}

fn bless() -> bool {
    std::env::var_os("EMBROIDER_BLESS").is_some_and(|v| v == "1")
}

/// Where a test leaves what it made when it differs from its golden, for a look.
fn actual(name: &str) -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("golden-actual-{name}"))
}

/// The demo design through the pipeline at `size_mm`, as `embroider demo --size-mm` runs it.
fn demo(size_mm: f64) -> Design {
    let params = PipelineParams::default().with_size_mm(size_mm);
    let doc = demo_document().unwrap();
    convert(&doc, &params, &mut |_| {}).unwrap().design
}

/// The demo at 30 mm, converted once for the tests that draw it.
fn demo_30mm() -> &'static Design {
    static DESIGN: OnceLock<Design> = OnceLock::new();
    DESIGN.get_or_init(|| demo(30.0))
}

/// The preview `embroider demo` draws (threads as wide as the design was planned for).
fn preview() -> PreviewParams {
    PreviewParams::DEFAULT.with_thread_width_mm(PipelineParams::default().thread_mm)
}

/// 64-bit FNV-1a: a small digest that needs no dependency.
fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The SIMD level the floating-point kernels (faer, pulp) dispatch to on this CPU: the
/// pipeline gives the same bits for any thread count, but a CPU with other vector units
/// may round differently, so the exact digest is only compared on the level it was
/// blessed on.
fn simd_level() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        // pulp and faer use AVX2 and FMA where present (AVX-512 only on nightly builds).
        if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
            return "x86_64-avx2";
        }
        "x86_64"
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        std::env::consts::ARCH
    }
}

/// The value of `key` among `pairs`.
fn get<'a>(pairs: &[(&'a str, &'a str)], key: &str) -> Option<&'a str> {
    pairs.iter().find(|(k, _)| *k == key).map(|&(_, v)| v)
}

/// The `key value` pairs of a digest line.
fn fields(line: &str) -> Vec<(&str, &str)> {
    let words: Vec<&str> = line.split_whitespace().collect();
    words
        .chunks(2)
        .filter(|c| c.len() == 2)
        .map(|c| (c[0], c[1]))
        .collect()
}

#[test]
fn demo_dst_matches_its_digest() {
    let design = demo(100.0);
    let mut dst = Vec::new();
    Format::Dst.write(&design, &mut dst).unwrap();
    let counts = design.counts();
    let line = format!(
        "fnv1a64 {:016x} bytes {} stitches {} colour-changes {} simd {}\n",
        fnv1a64(&dst),
        dst.len(),
        counts.stitches,
        counts.color_changes,
        simd_level()
    );
    let path = golden("demo-100mm.dst.digest");
    if bless() {
        std::fs::write(&path, &line).unwrap();
        return;
    }
    let want = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (create it with {BLESS})", path.display()));
    let (w, n) = (fields(&want), fields(&line));
    if get(&w, "simd") != get(&n, "simd") {
        // Another CPU: the same design up to rounding, so the same colour changes and
        // nearly the same stitch count.
        eprintln!(
            "golden: blessed on {:?}, this CPU is {}: comparing counts, not bytes",
            get(&w, "simd"),
            simd_level()
        );
        assert_eq!(get(&w, "colour-changes"), get(&n, "colour-changes"));
        let stitches = |f: &[(&str, &str)]| -> f64 {
            get(f, "stitches")
                .and_then(|v| v.parse().ok())
                .unwrap_or(0.0)
        };
        let (a, b) = (stitches(&w), stitches(&n));
        assert!(
            (a - b).abs() <= 0.01 * a,
            "the demo's stitch count moved from {a} to {b}: {BLESS} if intended"
        );
        return;
    }
    if want != line {
        let out = actual("demo-100mm.dst");
        std::fs::write(&out, &dst).unwrap();
        panic!(
            "the demo's DST changed:\n  golden {}: {}  now: {}the new file is {} \
             (`embroider inspect` it, or look at the preview). If the change is intended, \
             regenerate the goldens with\n  {BLESS}\nand commit them with the change.",
            path.display(),
            want,
            line,
            out.display()
        );
    }
}

/// Pixels of `a` and `b` (of the same size) with a channel more than [`LEVELS`] apart.
fn differing(a: &RgbImage, b: &RgbImage) -> usize {
    a.pixels()
        .zip(b.pixels())
        .filter(|(p, q)| p.0.iter().zip(&q.0).any(|(x, y)| x.abs_diff(*y) > LEVELS))
        .count()
}

#[test]
fn demo_preview_matches_its_golden() {
    let img = render_png(demo_30mm(), &preview()).unwrap();
    let path = golden("demo-30mm-preview.png");
    if bless() {
        let mut png = Vec::new();
        encode_png(&img, &mut png).unwrap();
        std::fs::write(&path, &png).unwrap();
        return;
    }
    let want = image::open(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (create it with {BLESS})", path.display()))
        .to_rgb8();
    let out = actual("demo-30mm-preview.png");
    let hint = format!(
        "the new preview is {}. If the change is intended, regenerate the goldens with\n  \
         {BLESS}\nand commit them with the change.",
        out.display()
    );
    let save = || img.save(&out).unwrap();
    if want.dimensions() != img.dimensions() {
        save();
        panic!(
            "the demo's preview is {:?} pixels, its golden {} {:?}: {hint}",
            img.dimensions(),
            path.display(),
            want.dimensions()
        );
    }
    let n = differing(&want, &img);
    let total = (img.width() * img.height()) as usize;
    // On a CPU of another SIMD level than the goldens' (see `simd_level`) the design may
    // move by rounding: a looser bound there, still far below what a changed stage moves.
    let digest = std::fs::read_to_string(golden("demo-100mm.dst.digest")).unwrap_or_default();
    let max = if get(&fields(&digest), "simd") == Some(simd_level()) {
        MAX_DIFFERING
    } else {
        eprintln!("golden: another SIMD level than the goldens': preview bound 3 %");
        0.03
    };
    if n as f64 > max * total as f64 {
        save();
        panic!(
            "the demo's preview differs from {}: {n} of {total} pixels by more than {LEVELS} \
             levels (at most {:.1} % may): {hint}",
            path.display(),
            max * 100.0
        );
    }
}

#[test]
fn the_tolerance_sees_a_changed_stage() {
    // A preview whose threads moved (here: drawn half as wide) fails the comparison.
    let p = preview();
    let thin = p.clone().with_thread_width_mm(p.thread_width_mm / 2.0);
    let a = render_png(demo_30mm(), &p).unwrap();
    let b = render_png(demo_30mm(), &thin).unwrap();
    assert!(differing(&a, &b) as f64 > MAX_DIFFERING * f64::from(a.width() * a.height()));
    assert_eq!(differing(&a, &a), 0);
}
