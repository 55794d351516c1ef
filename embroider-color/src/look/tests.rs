//! Tests of the predicted look, the menu, the tone and the colour maths.

use super::*;
use crate::color::delta_e2000;
use embroider_core::pt;
use image::Rgb;

fn square(x0: f64, y0: f64, x1: f64, y1: f64) -> Region {
    Region::new(vec![pt(x0, y0), pt(x1, y0), pt(x1, y1), pt(x0, y1)]).unwrap()
}

/// A linear-light blend of two colours along x.
fn blend(c1: [u8; 3], c2: [u8; 3], w: u32, h: u32) -> (RgbImage, Vec<f64>) {
    let (a, b) = (Color::from_srgb8(c1), Color::from_srgb8(c2));
    let ts: Vec<f64> = (0..w).map(|x| f64::from(x) / f64::from(w - 1)).collect();
    let img = RgbImage::from_fn(w, h, |x, _| {
        let t = ts[x as usize];
        let c = Color::from_linear(std::array::from_fn(|k| {
            (1.0 - t) * a.linear[k] + t * b.linear[k]
        }));
        Rgb(c.srgb8())
    });
    (img, ts)
}

/// The look of a [`blend`] of `c1` and `c2` over a 64 x 24 px square, default settings.
fn blend_look(c1: [u8; 3], c2: [u8; 3]) -> RegionLook {
    let (img, _) = blend(c1, c2, 64, 24);
    RegionLook::new(
        &img,
        &square(0.0, 0.0, 64.0, 24.0),
        &ToneParams::default(),
        &LookParams::default(),
    )
    .unwrap()
}

#[test]
fn lab_and_ciede2000_match_palette() {
    let mut state = 7u64;
    let mut next = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1);
        ((state >> 33) as f64) / f64::from(1u32 << 31)
    };
    for _ in 0..2000 {
        let a = Color::from_linear([next(), next(), next()]);
        let b = Color::from_linear([next(), next(), next()]);
        let (la, lb) = (lab(a.linear), lab(b.linear));
        let pl = a.lab();
        assert!(
            (la[0] - pl.l).abs() < 1e-3 && (la[1] - pl.a).abs() < 1e-3,
            "{la:?} {pl:?}"
        );
        let ours = ciede2000(&la, &lb);
        let theirs = delta_e2000(a, b);
        assert!((ours - theirs).abs() < 1e-3, "{ours} {theirs}");
    }
    // Sharma et al. (2005), pairs 1 and 17.
    assert!((ciede2000(&[50.0, 2.6772, -79.7751], &[50.0, 0.0, -82.7485]) - 2.0425).abs() < 1e-4);
    assert!((ciede2000(&[50.0, 2.5, 0.0], &[73.0, 25.0, -18.0]) - 27.1492).abs() < 1e-4);
}

#[test]
fn exact_pair_recovers_a_two_colour_blend() {
    // Without the bilateral filter, which near the outline averages towards the
    // region's inside and so pulls the end colours in (by about 2 dE00 here).
    let (img, _) = blend([20, 40, 120], [250, 230, 200], 80, 20);
    let look = RegionLook::new(
        &img,
        &square(0.0, 0.0, 80.0, 20.0),
        &ToneParams {
            bilateral: None,
            ..ToneParams::default()
        },
        &LookParams::default().with_coverage_noise(0.0),
    )
    .unwrap();
    let (b, f) = look.exact_pair();
    let (lo, hi) = if b.luminance() < f.luminance() {
        (b, f)
    } else {
        (f, b)
    };
    let d_lo = delta_e2000(lo, Color::from_srgb8([20, 40, 120]));
    let d_hi = delta_e2000(hi, Color::from_srgb8([250, 230, 200]));
    assert!(
        d_lo < 1.5 && d_hi < 1.5,
        "{} {d_lo} {} {d_hi}",
        lo.hex(),
        hi.hex()
    );
    assert!(look.predict(b, Some(f)).mean < 1.0);
}

#[test]
fn tone_is_the_coverage_of_the_chosen_threads() {
    let (c1, c2) = ([200, 30, 40], [245, 245, 240]);
    let (img, ts) = blend(c1, c2, 60, 10);
    let look = RegionLook::new(
        &img,
        &square(0.0, 0.0, 60.0, 10.0),
        &ToneParams {
            bilateral: None,
            ..ToneParams::default()
        },
        &LookParams::default(),
    )
    .unwrap();
    let (a, b) = (Color::from_srgb8(c1), Color::from_srgb8(c2));
    let grid = look.tone(a, b);
    let share = look.predict(a, Some(b)).foreground_share;
    for (x, &t) in ts.iter().enumerate() {
        let v = grid.sample(pt(x as f64 + 0.5, 5.5)).unwrap();
        assert!((v - t).abs() < 0.02, "x {x}: {v} vs {t}");
    }
    assert!((share - 0.5).abs() < 0.02);
    // Swapping the threads gives 1 - t.
    let swapped = look.tone(b, a);
    let p = pt(10.5, 5.5);
    assert!((swapped.sample(p).unwrap() + grid.sample(p).unwrap() - 1.0).abs() < 1e-6);
}

#[test]
fn menu_finds_the_exhaustive_best_pair() {
    // Noisy three-colour mixtures on the Brother chart: the shortlist and refinement
    // must find a pair within 0.05 of the exhaustive search on the same samples.
    let cat = Catalogue::brother_pec();
    let pal = PreparedPalette::new(&cat);
    for (k, (c1, c2)) in [
        ([230u8, 170, 190], [200u8, 40, 120]),
        ([40, 60, 140], [230, 230, 220]),
        ([250, 220, 60], [120, 80, 30]),
        ([90, 150, 90], [20, 40, 20]),
    ]
    .into_iter()
    .enumerate()
    {
        let look = blend_look(c1, c2);
        let menu = look.menu(&pal, 4);
        let best = menu.pairs[0];
        let mut exhaustive = f64::INFINITY;
        for i in 0..pal.len() {
            for j in i + 1..pal.len() {
                exhaustive = exhaustive.min(look.fine.pair_error(&pal.lin[i], &pal.lin[j]));
            }
        }
        assert!(
            best.error <= exhaustive + 0.05,
            "case {k}: {} vs {exhaustive}",
            best.error
        );
        assert!(menu.singles[0].error >= best.error, "case {k}");
    }
}

#[test]
fn masked_blur_keeps_flat_colours_and_stays_inside() {
    // Red inside a disc-like square region, bright green outside: blurring must not
    // mix the outside in.
    let img = RgbImage::from_fn(40, 40, |x, y| {
        if (10..30).contains(&x) && (10..30).contains(&y) {
            Rgb([200, 20, 20])
        } else {
            Rgb([0, 255, 0])
        }
    });
    let look = RegionLook::new(
        &img,
        &square(10.0, 10.0, 30.0, 30.0),
        &ToneParams::default(),
        &LookParams::default().with_blur_px(4.0),
    )
    .unwrap();
    let m = look.mean_color();
    assert!(
        delta_e2000(m, Color::from_srgb8([200, 20, 20])) < 0.5,
        "{}",
        m.hex()
    );
    assert_eq!(look.fine.len(), 1);
}

#[test]
fn pruned_pair_errors_are_the_full_ones() {
    // `pair_error_within` is `pair_error` bit for bit, or `None` when that is above the
    // bound; the pruned shortlist is the best of the full one, in the same order.
    let cat = Catalogue::brother_pec();
    let pal = PreparedPalette::new(&cat);
    let look = blend_look([230, 170, 190], [60, 40, 120]);
    let f = &pal.lin[3];
    let mut cut = 0;
    for c in &pal.lin {
        // The full sum, sample by sample in order, as `pair_error_within` adds it.
        let mut full = 0.0;
        look.refine
            .each_pair_error(f, c, |k, _, e| full += look.refine.w[k] * e);
        for bound in [0.0, 2.0, 5.0, 10.0, f64::INFINITY] {
            match look.refine.pair_error_within(f, c, bound) {
                Some(e) => assert_eq!(e.to_bits(), full.to_bits()),
                None => {
                    assert!(full > bound);
                    cut += 1;
                }
            }
        }
    }
    assert!(cut > 0);
    let by_single: Vec<usize> = (0..pal.len()).collect();
    let short = look.shortlist(&pal, &by_single);
    let mut all: Vec<(f64, usize, usize)> = Vec::new();
    for (a, &i) in short.iter().enumerate() {
        for &j in &short[a + 1..] {
            all.push((look.search.pair_error(&pal.lin[i], &pal.lin[j]), i, j));
        }
    }
    all.sort_by(|a, b| a.0.total_cmp(&b.0).then((a.1, a.2).cmp(&(b.1, b.2))));
    all.truncate(12);
    assert_eq!(look.scored_shortlist(&pal, &by_single), all);
}

/// A deterministic stream of numbers in `[0, 1)`.
fn unit_stream(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1);
        ((state >> 33) as f64) / f64::from(1u32 << 31)
    }
}

#[test]
fn nearest_coverage_is_the_perceptual_minimum() {
    // Random pairs, and colours near their blend (a random coverage moved off the line by
    // up to 0.15 per channel): never worse than the least-squares coverage, and within
    // 0.02 dE00 of the best of 1001 coverages.
    let mut next = unit_stream(11);
    let (mut worse_than_grid, mut better_than_projection) = (0, 0);
    for _ in 0..500 {
        let (b, f) = ([next(), next(), next()], [next(), next(), next()]);
        let t0 = next();
        let c: [f64; 3] = std::array::from_fn(|k| {
            (b[k] + t0 * (f[k] - b[k]) + 0.3 * (next() - 0.5)).clamp(0.0, 1.0)
        });
        let c_lab = lab(c);
        let table = BlendTable::new(&b, &f);
        let mix = |t: f64| lab(std::array::from_fn(|k| b[k] + t * (f[k] - b[k])));
        let t = table.nearest(&c, &c_lab);
        assert!((0.0..=1.0).contains(&t));
        let e = ciede2000(&c_lab, &mix(t));
        let e_ls = ciede2000(&c_lab, &mix(table.projection(&c).clamp(0.0, 1.0)));
        assert!(e <= e_ls + 1e-6, "{e} > {e_ls}");
        better_than_projection += usize::from(e < e_ls - 0.1);
        let grid = (0..=1000)
            .map(|i| ciede2000(&c_lab, &mix(f64::from(i) / 1000.0)))
            .fold(f64::INFINITY, f64::min);
        worse_than_grid += usize::from(e > grid + 0.02);
    }
    assert!(
        worse_than_grid <= 5,
        "{worse_than_grid} of 500 off the minimum"
    );
    // The point of it: off the line between the threads, it often looks nearer.
    assert!(better_than_projection >= 100, "{better_than_projection}");
}

#[test]
fn tone_is_the_nearest_coverage_by_the_eye() {
    // A smooth image whose colours lie off the line between the two threads: every pixel's
    // tone is the nearest coverage of its own colour (interpolated from the corners of
    // colour cells), and many differ from the least-squares coverage.
    let (w, h) = (48u32, 32u32);
    let img = RgbImage::from_fn(w, h, |x, y| {
        let u = f64::from(x) / f64::from(w - 1);
        let v = f64::from(y) / f64::from(h - 1);
        Rgb([
            (20.0 + 200.0 * u) as u8,
            (10.0 + 60.0 * v + 40.0 * u) as u8,
            (60.0 + 120.0 * u * v) as u8,
        ])
    });
    let region = square(0.0, 0.0, f64::from(w), f64::from(h));
    let tone = ToneParams {
        bilateral: None,
        ..ToneParams::default()
    };
    let look = RegionLook::new(
        &img,
        &region,
        &tone,
        &LookParams::default().with_blur_px(0.0),
    )
    .unwrap();
    let (bg, fg) = (
        Color::from_srgb8([30, 20, 40]),
        Color::from_srgb8([230, 120, 150]),
    );
    let grid = look.tone(bg, fg);
    let table = BlendTable::new(&bg.linear, &fg.linear);
    let (mut max_diff, mut moved, mut off) = (0.0f64, 0, 0);
    for y in 0..h {
        for x in 0..w {
            let c = look.colors[(y * w + x) as usize].map(f64::from);
            let want = table.nearest(&c, &lab(c));
            let got = grid
                .sample(pt(f64::from(x) + 0.5, f64::from(y) + 0.5))
                .unwrap();
            max_diff = max_diff.max((got - want).abs());
            off += usize::from((got - want).abs() > 0.005);
            moved += usize::from((want - table.projection(&c).clamp(0.0, 1.0)).abs() > 0.02);
        }
    }
    // Where the nearest coverage meets 0 or 1 it has a kink, which the interpolation
    // rounds off: a handful of pixels, by less than 0.03.
    assert!(max_diff < 0.03, "{max_diff}");
    assert!(
        off * 100 <= (w * h) as usize,
        "{off} pixels off by more than 0.005"
    );
    assert!(moved > 100, "{moved}");
}
