//! Tests of the tone extraction.

use super::*;
use embroider_core::pt;
use image::Rgb;

fn square(x0: f64, y0: f64, x1: f64, y1: f64) -> Region {
    Region::new(vec![pt(x0, y0), pt(x1, y0), pt(x1, y1), pt(x0, y1)]).unwrap()
}

#[test]
fn grid_nodes_are_pixel_centres() {
    let img = RgbImage::from_fn(30, 20, |x, _| {
        if x < 15 {
            Rgb([200, 30, 30])
        } else {
            Rgb([250, 250, 250])
        }
    });
    let t = extract_tone(&img, &square(5.0, 4.0, 25.0, 16.0), &ToneParams::default()).unwrap();
    let spec = t.tone.spec;
    assert_eq!(spec.origin, pt(3.5, 2.5));
    assert_eq!((spec.nx, spec.ny), (24, 16));
    // Red dominates 10 of 20 columns each: tie goes to the first end; check values.
    let red_side = t.tone.sample(pt(8.5, 10.5)).unwrap();
    let white_side = t.tone.sample(pt(22.5, 10.5)).unwrap();
    assert!((red_side - white_side).abs() > 0.99);
    // Lookups reach the outline through the filled ring, and NaN lies beyond it.
    assert!(t.tone.sample(pt(5.0, 4.0)).is_some());
    assert!(t.tone.sample(pt(25.0, 16.0)).is_some());
    assert!(t.tone.sample(pt(3.6, 2.6)).is_none());
    assert_eq!(t.stats.pixels, 240);
}

#[test]
fn background_is_the_dominant_colour() {
    // 3/4 blue, 1/4 yellow.
    let img = RgbImage::from_fn(40, 10, |x, _| {
        if x < 30 {
            Rgb([20, 40, 200])
        } else {
            Rgb([250, 230, 20])
        }
    });
    let t = extract_tone(&img, &square(0.0, 0.0, 40.0, 10.0), &ToneParams::default()).unwrap();
    assert_eq!(t.s1.srgb8(), [20, 40, 200]);
    assert_eq!(t.s2.unwrap().srgb8(), [250, 230, 20]);
    assert!((t.stats.foreground_share - 0.25).abs() < 1e-9);
    assert_eq!(t.tone.sample(pt(10.5, 5.5)), Some(0.0));
    assert!((t.tone.sample(pt(35.5, 5.5)).unwrap() - 1.0).abs() < 1e-12);
}

#[test]
fn flat_region_has_no_foreground() {
    let img = RgbImage::from_fn(20, 20, |x, y| Rgb([120 + ((x + y) % 2) as u8, 80, 60]));
    let t = extract_tone(&img, &square(0.0, 0.0, 20.0, 20.0), &ToneParams::default()).unwrap();
    assert!(t.is_flat());
    assert_eq!(t.stats.foreground_share, 0.0);
    assert!(t.tone.values.iter().all(|v| v.is_nan() || *v == 0.0));
    let [r, g, b] = t.s1.srgb8();
    assert!((120..=121).contains(&r) && g == 80 && b == 60);
}

#[test]
fn outliers_are_rejected_and_ends_stay_in_the_cube() {
    // A grey ramp from 80 to 179 with 0.5 % black and white specks beyond its ends.
    let img = RgbImage::from_fn(100, 50, |x, y| {
        let k = x * 7 + y * 13;
        if k % 199 == 0 {
            if k % 2 == 0 {
                Rgb([0, 0, 0])
            } else {
                Rgb([255, 255, 255])
            }
        } else {
            let v = (80 + x) as u8;
            Rgb([v, v, v])
        }
    });
    let t = extract_tone(&img, &square(0.0, 0.0, 100.0, 50.0), &ToneParams::default()).unwrap();
    assert!(t.stats.outliers > 0);
    let (a, b) = (t.s1.srgb8(), t.s2.unwrap().srgb8());
    let (lo, hi) = if a[0] < b[0] { (a, b) } else { (b, a) };
    // The ramp's ends (the border columns are not sampled), not black and white.
    assert!(
        (79..=84).contains(&lo[0]) && (175..=180).contains(&hi[0]),
        "{lo:?} {hi:?}"
    );
    for c in [t.s1, t.s2.unwrap()] {
        assert!(c.linear.iter().all(|v| (0.0..=1.0).contains(v)));
    }
}

#[test]
fn result_does_not_depend_on_the_thread_count() {
    // A noisy blend between two colours dominated once by each end, so that one of the
    // two takes the flipped branch (with the same axis, the other end becomes s1), over
    // a disc so that the grid has a ring and NaN corners; 150 rows make several blocks.
    let mut backgrounds = Vec::new();
    for skew in [false, true] {
        let mut state = 3u32;
        let img = RgbImage::from_fn(170, 150, |x, _| {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            let noise = (state >> 28) as u8;
            let u = f64::from(x) / 170.0;
            let t = if skew {
                1.0 - (1.0 - u).powi(3)
            } else {
                u.powi(3)
            };
            let t = (t * 255.0) as u8;
            Rgb([255 - t / 2 - noise, 200 - t / 3, 40 + t / 2 + noise])
        });
        let disc: Vec<_> = (0..64)
            .map(|k| {
                let a = f64::from(k) * std::f64::consts::TAU / 64.0;
                pt(85.0 + 80.0 * a.cos(), 75.0 + 70.0 * a.sin())
            })
            .collect();
        let mask = PixelMask::rasterize(&Region::new(disc).unwrap(), 170, 150).unwrap();
        let params = ToneParams::default();
        let one = extract_with_threads(&img, &mask, &params, 1).unwrap();
        assert!(!one.is_flat());
        assert!(one.tone.sample(pt(10.0, 75.0)).is_some());
        assert!(one.tone.values[0].is_nan());
        backgrounds.push(one.s1.srgb8());
        let bits =
            |t: &RegionTone| -> Vec<u64> { t.tone.values.iter().map(|v| v.to_bits()).collect() };
        for threads in [2, 3, 5, 16] {
            let many = extract_with_threads(&img, &mask, &params, threads).unwrap();
            assert_eq!(bits(&many), bits(&one), "{threads} threads");
            assert_eq!(format!("{many:?}"), format!("{one:?}"), "{threads} threads");
        }
    }
    // The two backgrounds are the two opposite ends.
    let (a, b) = (backgrounds[0], backgrounds[1]);
    assert!(a[0].abs_diff(b[0]) > 80, "{a:?} {b:?}");
}

/// The public entry point on rayon pools of several sizes (as a caller, or
/// `RAYON_NUM_THREADS`, would size them), on a box large enough to run in parallel.
#[test]
fn the_same_bits_on_any_pool() {
    let img = RgbImage::from_fn(400, 300, |x, y| {
        let t = ((x + y) % 256) as u8;
        Rgb([
            255 - t / 2,
            200 - t / 3,
            40 + t / 2 + ((x * 7 + y * 13) % 5) as u8,
        ])
    });
    let mask = PixelMask::rasterize(&square(2.0, 2.0, 398.0, 298.0), 400, 300).unwrap();
    assert!(par::threads_for(400 * 300) >= 1);
    let params = ToneParams::default();
    let runs: Vec<RegionTone> = [1, 2, 3]
        .iter()
        .map(|&n| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .unwrap();
            assert_eq!(pool.install(|| par::threads_for(400 * 300)), n);
            pool.install(|| extract_tone_masked(&img, &mask, &params))
                .unwrap()
        })
        .collect();
    for r in &runs[1..] {
        let bits =
            |t: &RegionTone| -> Vec<u64> { t.tone.values.iter().map(|v| v.to_bits()).collect() };
        assert_eq!(bits(r), bits(&runs[0]));
        assert_eq!(format!("{r:?}"), format!("{:?}", runs[0]));
    }
}

#[test]
fn invalid_parameters_are_rejected() {
    let img = RgbImage::new(4, 4);
    let r = square(0.0, 0.0, 4.0, 4.0);
    for p in [
        ToneParams {
            outlier_quantile: f64::NAN,
            ..Default::default()
        },
        ToneParams {
            outlier_quantile: 0.5,
            ..Default::default()
        },
        ToneParams {
            flat_delta_e: 0.0,
            ..Default::default()
        },
        ToneParams {
            outlier_margin: -1.0,
            ..Default::default()
        },
    ] {
        assert!(matches!(
            extract_tone(&img, &r, &p),
            Err(Error::Parameter(_))
        ));
    }
}
