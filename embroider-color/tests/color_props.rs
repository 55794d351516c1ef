//! Property tests of tone extraction, thread matching and the thread budget (fixed seeds).

use embroider_color::{
    BudgetParams, Catalogue, Color, MatchParams, Matcher, RegionColors, RgbImage, Thread,
    ThreadColor, ThreadSource, ToneParams, assign_threads, contrast_ratio, delta_e2000,
    extract_tone,
};
use embroider_core::{Point, Region, pt};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use std::f64::consts::TAU;

const SIZE: u32 = 80;

fn disc(cx: f64, cy: f64, r: f64, n: usize) -> Region {
    let pts: Vec<Point> = (0..n)
        .map(|k| {
            let a = k as f64 / n as f64 * TAU;
            pt(cx + r * a.cos(), cy + r * a.sin())
        })
        .collect();
    Region::new(pts).unwrap()
}

/// An exact blend `(1 - t) c1 + t c2` in linear light, quantised to 8-bit sRGB.
fn blend_image(c1: Color, c2: Color, t: &dyn Fn(f64, f64) -> f64) -> RgbImage {
    let mut raw = Vec::with_capacity((SIZE * SIZE * 3) as usize);
    for y in 0..SIZE {
        for x in 0..SIZE {
            let tt = t(f64::from(x) + 0.5, f64::from(y) + 0.5);
            let lin = [0, 1, 2].map(|k| (1.0 - tt) * c1.linear[k] + tt * c2.linear[k]);
            raw.extend(Color::from_linear(lin).srgb8());
        }
    }
    RgbImage::from_raw(SIZE, SIZE, raw).unwrap()
}

fn rgb() -> impl Strategy<Value = [u8; 3]> {
    prop::array::uniform3(any::<u8>())
}

fn catalogue(colors: &[[u8; 3]]) -> Catalogue {
    Catalogue::new(
        "random",
        colors
            .iter()
            .enumerate()
            .map(|(i, &rgb)| Thread {
                brand: "test".into(),
                code: i.to_string(),
                name: format!("t{i}"),
                rgb,
            })
            .collect(),
    )
}

/// The paper's loss by its definition, straight from the public colour functions.
fn energy(s1: Color, s2: Color, t1: &Thread, t2: &Thread, w: f64) -> f64 {
    let (c1, c2) = (t1.color(), t2.color());
    delta_e2000(s1, c1)
        + delta_e2000(s2, c2)
        + w * (contrast_ratio(s1, s2) - contrast_ratio(c1, c2)).max(0.0)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, rng_seed: RngSeed::Fixed(0xC010), ..ProptestConfig::default() })]

    /// A clean blend of two colours: the end points come back within dE00 1 and t within
    /// 0.02 at every pixel of the region, with the dominant colour as background.
    #[test]
    fn blend_end_points_and_tone_come_back(a in rgb(), b in rgb(), angle in 0.0..TAU, r in 22.0..38.0f64) {
        let (c1, c2) = (Color::from_srgb8(a), Color::from_srgb8(b));
        prop_assume!(delta_e2000(c1, c2) >= 15.0);
        // 8-bit input resolves t only to half a code over the colours' largest channel
        // difference: ask for 48 codes, so quantisation alone stays near 0.01.
        let codes = (0..3).map(|k| a[k].abs_diff(b[k])).max().unwrap_or(0);
        prop_assume!(codes >= 48);
        let (dx, dy) = (angle.cos(), angle.sin());
        // A clamped ramp with plateaus at both ends inside the disc; t = s^2 keeps c1
        // dominant (mean t about 1/3).
        let span = 1.6 * r;
        let truth = move |x: f64, y: f64| {
            let s = (((x - 40.0) * dx + (y - 40.0) * dy) / span + 0.5).clamp(0.0, 1.0);
            s * s
        };
        let img = blend_image(c1, c2, &truth);
        let region = disc(40.0, 40.0, r, 48);
        // Without denoising t must match the blend to 0.02 at every pixel. The default
        // bilateral filter smooths (in gamma-encoded sRGB, and one-sidedly next to the
        // outline, where it sees only the region's own pixels), so for it the mean error
        // is bounded instead.
        let plain = ToneParams::DEFAULT.with_bilateral(None);
        for (params, denoised) in [(plain, false), (ToneParams::default(), true)] {
            let tone = extract_tone(&img, &region, &params).unwrap();
            let s2 = tone.s2.expect("a two-colour blend is not flat");
            prop_assert!(delta_e2000(tone.s1, c1) < 1.0, "s1 {:?} vs {:?}", tone.s1.srgb8(), a);
            prop_assert!(delta_e2000(s2, c2) < 1.0, "s2 {:?} vs {:?}", s2.srgb8(), b);
            prop_assert!(tone.stats.foreground_share <= 0.5);
            let (mut n, mut sum) = (0usize, 0.0);
            for y in 0..SIZE {
                for x in 0..SIZE {
                    let p = pt(f64::from(x) + 0.5, f64::from(y) + 0.5);
                    if region.contains(p) {
                        let t = tone.tone.sample(p).expect("defined at the region's pixel centres");
                        let err = (t - truth(p.x, p.y)).abs();
                        prop_assert!(denoised || err < 0.02, "t {} vs {} at {:?}", t, truth(p.x, p.y), p);
                        sum += err;
                        n += 1;
                    }
                }
            }
            prop_assert!(n > 1000);
            prop_assert!(sum / (n as f64) < 0.02, "mean t error {}", sum / n as f64);
        }
    }

    /// A flat region, exact or with mild noise, gives one colour and t = 0.
    #[test]
    fn flat_region_gives_one_colour(c in rgb(), noise in 0u8..3, seed in any::<u64>()) {
        let mut s = seed;
        let mut raw = Vec::with_capacity((SIZE * SIZE * 3) as usize);
        for _ in 0..SIZE * SIZE {
            for ck in c {
                s = s.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
                let n = i32::from(noise);
                let d = if n == 0 { 0 } else { ((s >> 33) % (2 * n as u64 + 1)) as i32 - n };
                raw.push((i32::from(ck) + d).clamp(0, 255) as u8);
            }
        }
        let img = RgbImage::from_raw(SIZE, SIZE, raw).unwrap();
        let tone = extract_tone(&img, &disc(40.0, 40.0, 30.0, 40), &ToneParams::default()).unwrap();
        prop_assert!(tone.is_flat(), "end dE00 {}", tone.stats.end_delta_e);
        prop_assert!(delta_e2000(tone.s1, Color::from_srgb8(c)) < 1.5);
        prop_assert!(tone.tone.values.iter().all(|v| v.is_nan() || *v == 0.0));
    }

    /// The pair search returns the plain double loop's optimum (ties to the smallest pair).
    #[test]
    fn matching_is_the_brute_force_optimum(
        colors in prop::collection::vec(rgb(), 2..40),
        a in rgb(),
        b in rgb(),
        w in prop_oneof![Just(0.0), Just(10.0), 0.0..50.0f64],
    ) {
        let cat = catalogue(&colors);
        let (s1, s2) = (Color::from_srgb8(a), Color::from_srgb8(b));
        let params = MatchParams::DEFAULT.with_contrast_weight(w);
        let got = Matcher::new(&cat).unwrap().best_pair(s1, s2, &params).unwrap();
        let mut best = (usize::MAX, usize::MAX, f64::INFINITY);
        for i in 0..cat.threads.len() {
            for j in 0..cat.threads.len() {
                if i != j {
                    let e = energy(s1, s2, &cat.threads[i], &cat.threads[j], w);
                    if e < best.2 {
                        best = (i, j, e);
                    }
                }
            }
        }
        prop_assert!((got.energy - best.2).abs() <= 1e-9 * (1.0 + best.2), "{} vs {}", got.energy, best.2);
        let e_got = energy(s1, s2, &cat.threads[got.background], &cat.threads[got.foreground], w);
        prop_assert!((e_got - got.energy).abs() <= 1e-9 * (1.0 + e_got));
        prop_assert_ne!(got.background, got.foreground);
        if cat.threads[got.background].rgb != cat.threads[best.0].rgb
            || cat.threads[got.foreground].rgb != cat.threads[best.1].rgb
        {
            // Only an exact tie between different colours may pick another pair.
            prop_assert!((got.energy - best.2).abs() <= 1e-12);
        }
    }

    /// The design-level budget is respected and reported consistently.
    #[test]
    fn budget_is_respected(
        colors in prop::collection::vec(rgb(), 2..30),
        regions in prop::collection::vec((rgb(), prop::option::of(rgb()), 0.5..3.0f64), 1..12),
        k in 2usize..8,
    ) {
        let cat = catalogue(&colors);
        let regs: Vec<RegionColors> = regions
            .iter()
            .map(|&(a, b, wgt)| RegionColors { s1: Color::from_srgb8(a), s2: b.map(Color::from_srgb8), weight: wgt })
            .collect();
        let params = BudgetParams::DEFAULT.with_max_threads(k);
        let got = assign_threads(&regs, ThreadSource::Catalogue(&cat), &params).unwrap();
        prop_assert!(got.threads.len() <= k);
        prop_assert!(got.energy + 1e-9 >= got.unconstrained_energy);
        let mut total = 0.0;
        let mut used = Vec::new();
        for (g, r) in regs.iter().zip(&got.regions) {
            let e = match (g.s2, r.foreground) {
                (None, None) => delta_e2000(g.s1, cat.threads[r.background].color()),
                (Some(s2), Some(f)) => {
                    prop_assert_ne!(r.background, f);
                    energy(g.s1, s2, &cat.threads[r.background], &cat.threads[f], 10.0)
                }
                _ => return Err(TestCaseError::fail("flat regions get one thread, others two")),
            };
            prop_assert!((e - r.energy).abs() <= 1e-9 * (1.0 + e));
            prop_assert!(r.energy + 1e-9 >= r.unconstrained_energy);
            total += g.weight * e;
            for t in std::iter::once(r.background).chain(r.foreground) {
                if !used.contains(&t) {
                    used.push(t);
                }
            }
        }
        prop_assert!((total - got.energy).abs() <= 1e-9 * (1.0 + total));
        used.sort_unstable();
        let mut listed = got.threads.clone();
        listed.sort_unstable();
        prop_assert_eq!(used, listed);
        // A budget that does not bind costs nothing.
        let loose = BudgetParams::DEFAULT.with_max_threads(2 * regs.len() + 1);
        let free = assign_threads(&regs, ThreadSource::Catalogue(&cat), &loose).unwrap();
        prop_assert!(free.loss() == 0.0);
        prop_assert!((free.energy - got.unconstrained_energy).abs() <= 1e-9 * (1.0 + free.energy));
    }
}

/// Same input, same output, bit for bit (the bilateral filter runs on several threads).
#[test]
fn extraction_is_deterministic() {
    let c1 = Color::from_srgb8([200, 40, 90]);
    let c2 = Color::from_srgb8([240, 230, 200]);
    let img = blend_image(c1, c2, &|x, y| ((x + 0.3 * y) / 100.0).clamp(0.0, 1.0));
    let region = disc(40.0, 40.0, 35.0, 64);
    let a = extract_tone(&img, &region, &ToneParams::default()).unwrap();
    let b = extract_tone(&img, &region, &ToneParams::default()).unwrap();
    assert_eq!(a.s1, b.s1);
    assert_eq!(a.s2, b.s2);
    assert_eq!(a.stats, b.stats);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.tone.values), bits(&b.tone.values));
}

/// On tiny instances the budget heuristic is compared with the exhaustive optimum over all
/// thread subsets: never better (it cannot be), and on these cases equal.
#[test]
fn budget_matches_exhaustive_search_on_small_cases() {
    let mut state = 0x5eed_u64;
    let mut next = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 33) as u8
    };
    let mut worse = 0;
    for _case in 0..30 {
        let colors: Vec<[u8; 3]> = (0..7).map(|_| [next(), next(), next()]).collect();
        let cat = catalogue(&colors);
        let regs: Vec<RegionColors> = (0..4)
            .map(|i| RegionColors {
                s1: Color::from_srgb8([next(), next(), next()]),
                s2: (i % 2 == 0).then(|| Color::from_srgb8([next(), next(), next()])),
                weight: 1.0,
            })
            .collect();
        let k = 3;
        let got = assign_threads(
            &regs,
            ThreadSource::Catalogue(&cat),
            &BudgetParams::DEFAULT.with_max_threads(k),
        )
        .unwrap();
        let n = cat.threads.len();
        let mut best = f64::INFINITY;
        for subset in 0u32..(1 << n) {
            if subset.count_ones() as usize != k {
                continue;
            }
            let set: Vec<usize> = (0..n).filter(|i| subset & (1 << i) != 0).collect();
            let mut total = 0.0;
            for g in &regs {
                let mut e = f64::INFINITY;
                for &i in &set {
                    match g.s2 {
                        None => e = e.min(delta_e2000(g.s1, cat.threads[i].color())),
                        Some(s2) => {
                            for &j in &set {
                                if i != j {
                                    e = e.min(energy(
                                        g.s1,
                                        s2,
                                        &cat.threads[i],
                                        &cat.threads[j],
                                        10.0,
                                    ));
                                }
                            }
                        }
                    }
                }
                total += e;
            }
            best = best.min(total);
        }
        assert!(got.energy + 1e-9 >= best);
        if got.energy > best + 1e-9 {
            worse += 1;
        }
    }
    assert_eq!(
        worse, 0,
        "the heuristic missed the optimum in {worse} of 30 cases"
    );
}
