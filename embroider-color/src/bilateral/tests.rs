//! Unit tests of the bilateral filter against a direct reference implementation.

use super::*;
use embroider_core::{Region, pt};

/// A seeded random image and a star-shaped region (concave, several spans per row)
/// that leaves the image on the left.
fn random_case(w: u32, h: u32, seed: u32) -> (RgbImage, PixelMask) {
    let mut state = seed;
    let img = RgbImage::from_fn(w, h, |_, _| {
        image::Rgb([0, 1, 2].map(|_| {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (state >> 24) as u8
        }))
    });
    let (cx, cy) = (f64::from(w) * 0.3, f64::from(h) * 0.5);
    let star: Vec<_> = (0..14)
        .map(|k| {
            let a = f64::from(k) * std::f64::consts::TAU / 14.0;
            let rad = if k % 2 == 0 { 0.6 } else { 0.25 } * f64::from(w.min(h));
            pt(cx + rad * a.cos(), cy + rad * a.sin())
        })
        .collect();
    let region = Region::new(star).unwrap();
    (img, PixelMask::rasterize(&region, w, h).unwrap())
}

/// The filter as the formula reads, one pixel at a time on zero-padded planes: every
/// tap computes its own range weight.
fn reference(image: &RgbImage, mask: &PixelMask, params: &BilateralParams) -> Vec<[u8; 3]> {
    let (w, h) = (mask.width() as usize, mask.height() as usize);
    let r = (2.0 * params.sigma_spatial).ceil() as usize;
    let (pw, ph) = (w + 2 * r, h + 2 * r);
    let s255 = params.sigma_range * 255.0;
    let k = (1.0 / (2.0 * s255 * s255 * 256.0)) as f32;
    let range = |dd: f32| {
        let mut t = (1.0 - dd * k).max(0.0);
        for _ in 0..8 {
            t *= t;
        }
        t
    };
    let spatial: Vec<f32> = (0..=2 * r)
        .map(|i| {
            let d = i as f64 - r as f64;
            (-(d * d) / (2.0 * params.sigma_spatial * params.sigma_spatial)).exp() as f32
        })
        .collect();
    let mut src = vec![[0.0f32; 3]; pw * ph];
    let mut m = vec![0.0f32; pw * ph];
    let mut out = vec![[0u8; 3]; w * h];
    for y in 0..h {
        for x in 0..w {
            let p = image
                .get_pixel(mask.x0() + x as u32, mask.y0() + y as u32)
                .0;
            src[(y + r) * pw + x + r] = p.map(f32::from);
            m[(y + r) * pw + x + r] = f32::from(u8::from(mask.inside()[y * w + x]));
            out[y * w + x] = p;
        }
    }
    let pass = |src: &[[f32; 3]], step: usize, at: usize| -> [f32; 3] {
        let cc = src[at];
        let (mut a, mut ws) = ([0.0f32; 3], 0.0f32);
        for (o, &s) in spatial.iter().enumerate() {
            let t = at + o * step - r * step;
            let v = src[t];
            let d = [v[0] - cc[0], v[1] - cc[1], v[2] - cc[2]];
            let wgt = s * m[t] * range(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
            for ch in 0..3 {
                a[ch] += wgt * v[ch];
            }
            ws += wgt;
        }
        if ws >= f32::MIN_POSITIVE {
            let inv = 1.0 / ws;
            a.map(|v| v * inv)
        } else {
            cc
        }
    };
    let mut mid = vec![[0.0f32; 3]; pw * ph];
    for y in r..r + h {
        for x in r..r + w {
            mid[y * pw + x] = pass(&src, 1, y * pw + x);
        }
    }
    for y in 0..h {
        for x in 0..w {
            if mask.inside()[y * w + x] {
                let c = pass(&mid, pw, (y + r) * pw + x + r);
                out[y * w + x] = c.map(|v| (v + 0.5) as u8);
            }
        }
    }
    out
}

#[test]
fn matches_the_direct_formula_whatever_the_threads() {
    let (img, mask) = random_case(97, 61, 7);
    for params in [
        BilateralParams::default(),
        BilateralParams {
            sigma_spatial: 0.4,
            sigma_range: 0.5,
        },
        BilateralParams {
            sigma_spatial: 3.3,
            sigma_range: 0.05,
        },
    ] {
        let want = reference(&img, &mask, &params);
        // One thread, as many as there are rows, more than that, and a few between.
        for threads in [1, 2, 3, 7, 61, 100] {
            let got = filter(&img, &mask, &params, threads);
            assert!(got == want, "{params:?} on {threads} threads");
        }
    }
}

#[test]
fn parallel_output_is_bit_identical_to_one_thread() {
    let (img, mask) = random_case(400, 300, 11);
    let params = BilateralParams::default();
    let one = filter(&img, &mask, &params, 1);
    for threads in [2, 3, 4, 16] {
        assert!(
            filter(&img, &mask, &params, threads) == one,
            "{threads} threads"
        );
    }
}

#[test]
fn keeps_edges_and_smooths_noise() {
    let (w, h) = (40u32, 20u32);
    let mut img = RgbImage::new(w, h);
    let mut state = 12345u32;
    for y in 0..h {
        for x in 0..w {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            let noise = ((state >> 24) % 9) as i32 - 4;
            let base = if x < 20 { 60 } else { 200 };
            let v = (base + noise) as u8;
            img.put_pixel(x, y, image::Rgb([v, v, v]));
        }
    }
    let region = Region::new(vec![
        pt(0.0, 0.0),
        pt(40.0, 0.0),
        pt(40.0, 20.0),
        pt(0.0, 20.0),
    ])
    .unwrap();
    let mask = PixelMask::rasterize(&region, w, h).unwrap();
    let out = filter(&img, &mask, &BilateralParams::default(), 1);
    let spread = |lo: usize, hi: usize, v: &dyn Fn(usize) -> f64| {
        let vals: Vec<f64> = (0..h as usize)
            .flat_map(|y| (lo..hi).map(move |x| y * w as usize + x))
            .map(v)
            .collect();
        let m = vals.iter().sum::<f64>() / vals.len() as f64;
        (
            m,
            (vals.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / vals.len() as f64).sqrt(),
        )
    };
    let (m0, s0) = spread(2, 18, &|k| f64::from(img.as_raw()[3 * k]));
    let (m1, s1) = spread(2, 18, &|k| f64::from(out[k][0]));
    assert!(
        (m0 - m1).abs() < 1.0 && s1 < 0.6 * s0,
        "{m0} {s0} {m1} {s1}"
    );
    // The edge survives: the pixels next to it keep their side's level.
    assert!(out[19][0] < 70 && out[20][0] > 190);
    assert!(
        BilateralParams {
            sigma_spatial: 0.0,
            ..Default::default()
        }
        .validate()
        .is_err()
    );
    assert!(
        BilateralParams {
            sigma_range: f64::NAN,
            ..Default::default()
        }
        .validate()
        .is_err()
    );
}
