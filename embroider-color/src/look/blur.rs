//! The Gaussian blur restricted to a region's mask, at the scale the eye mixes threads
//! ([`LookParams::blur_px`](super::LookParams::blur_px)).

use crate::mask::PixelMask;

/// A Gaussian blur of `colors` (the mask's box) restricted to the mask: only mask pixels
/// enter the averages, and each is divided by the blurred mask weight, so colours never
/// leak across the outline. Three passes of a box filter in each direction (running sums,
/// linear time whatever the radius) approximate the Gaussian of standard deviation
/// `sigma`: for a box of width `2r + 1`, three passes have variance `((2r + 1)^2 - 1) / 4`.
pub(super) fn masked_blur(colors: &[[f32; 3]], mask: &PixelMask, sigma: f64) -> Vec<[f32; 3]> {
    let (w, h) = (mask.width() as usize, mask.height() as usize);
    let r = (((4.0 * sigma * sigma + 1.0).sqrt() - 1.0) / 2.0).round() as usize;
    if r == 0 {
        return colors.to_vec();
    }
    let inside = mask.inside();
    let mut acc: Vec<[f64; 4]> = colors
        .iter()
        .zip(inside)
        .map(|(c, &s)| {
            if s {
                [f64::from(c[0]), f64::from(c[1]), f64::from(c[2]), 1.0]
            } else {
                [0.0; 4]
            }
        })
        .collect();
    let mut line: Vec<[f64; 4]> = Vec::new();
    for _ in 0..3 {
        for y in 0..h {
            box_pass(&mut acc[y * w..(y + 1) * w], 1, w, r, &mut line);
        }
        for x in 0..w {
            box_pass(&mut acc[x..], w, h, r, &mut line);
        }
    }
    acc.iter()
        .zip(colors)
        .zip(inside)
        .map(|((a, c), &s)| {
            if s && a[3] > 1e-12 {
                [
                    (a[0] / a[3]) as f32,
                    (a[1] / a[3]) as f32,
                    (a[2] / a[3]) as f32,
                ]
            } else {
                *c
            }
        })
        .collect()
}

/// One box-filter pass (window `2r + 1`, zero outside) over `n` entries `stride` apart.
fn box_pass(data: &mut [[f64; 4]], stride: usize, n: usize, r: usize, line: &mut Vec<[f64; 4]>) {
    line.clear();
    line.extend((0..n).map(|i| data[i * stride]));
    let mut sum = [0.0f64; 4];
    for v in line.iter().take(r.min(n)) {
        for k in 0..4 {
            sum[k] += v[k];
        }
    }
    for i in 0..n {
        if i + r < n {
            for k in 0..4 {
                sum[k] += line[i + r][k];
            }
        }
        if i > r {
            for k in 0..4 {
                sum[k] -= line[i - r - 1][k];
            }
        }
        data[i * stride] = sum;
    }
}
