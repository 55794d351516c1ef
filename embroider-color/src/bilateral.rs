//! The optional edge-preserving denoiser of section 4.3 ("we provide the option to denoise
//! the image using a bilateral filter [TM98]").
//!
//! Tomasi and Manduchi's filter: each pixel becomes the average of its neighbours weighted
//! by a spatial Gaussian and a Gaussian of the colour difference, so noise is smoothed while
//! edges, where the colour jumps, are kept. Here the neighbourhood is restricted to the
//! region's own pixels, so colours from across the outline never leak in, and the colour
//! difference is measured in gamma-encoded sRGB, which is closer to perceptual spacing than
//! linear light.

use crate::mask::PixelMask;
use embroider_core::{Error as CoreError, require_positive, require_range};
use image::RgbImage;

/// Parameters of the bilateral filter. The paper gives none; the defaults are chosen on the
/// synthetic noise tests described in `docs/color.md`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BilateralParams {
    /// Standard deviation of the spatial Gaussian, in pixels; the window reaches
    /// `ceil(2 sigma)` pixels to each side. Default: 2.0 px. Range `(0, 8]`.
    pub sigma_spatial: f64,
    /// Standard deviation of the range Gaussian, as a Euclidean distance of 8-bit sRGB
    /// triples divided by 255 (so 0.1 is about 25 codes). Default: 0.1. Range `(0, 2]`.
    pub sigma_range: f64,
}

impl Default for BilateralParams {
    fn default() -> Self {
        BilateralParams {
            sigma_spatial: 2.0,
            sigma_range: 0.1,
        }
    }
}

impl BilateralParams {
    /// Rejects NaN, non-positive and oversized values.
    pub fn validate(&self) -> Result<(), CoreError> {
        require_positive("sigma_spatial", self.sigma_spatial)?;
        require_range("sigma_spatial", self.sigma_spatial, 0.0, 8.0)?;
        require_positive("sigma_range", self.sigma_range)?;
        require_range("sigma_range", self.sigma_range, 0.0, 2.0)
    }
}

/// Filters the mask's pixels; returns their filtered colours in the mask's box layout
/// (entries outside the mask hold the unfiltered pixel, and are not used).
///
/// The filter runs separably, a horizontal pass and then a vertical one, each with the
/// range weight taken against the pass's own centre colour (the separable approximation of
/// Pham and van Vliet, ICME 2005): `2 (2r + 1)` taps per pixel instead of `(2r + 1)^2`,
/// with the same edge-preserving behaviour on the evaluation of `docs/color.md`.
///
/// For speed the colour planes are stored separately and each pass loops over pixels for
/// one tap offset at a time, so the compiler vectorises the loops; the range Gaussian
/// `exp(-x)` is evaluated as `(1 - x / 256)^256` (eight squarings, within 3 % of the
/// exponential wherever the weight exceeds 0.02, exactly 1 at `x = 0`, and 0 beyond
/// `x = 256`). No floating-point reassociation is involved, so the output is deterministic. Rows are split
/// over the available cores; every pixel's result depends only on the input, so the output
/// is the same whatever the number of threads.
pub(crate) fn filter(image: &RgbImage, mask: &PixelMask, params: &BilateralParams) -> Vec<[u8; 3]> {
    let (w, h) = (mask.width() as usize, mask.height() as usize);
    let r = (2.0 * params.sigma_spatial).ceil() as usize;
    let (pw, ph) = (w + 2 * r, h + 2 * r);
    let raw = image.as_raw();
    let iw = image.width() as usize;
    // Padded planes: r rows and columns of padding on every side, outside the mask.
    let mut src = [
        vec![0.0f32; pw * ph],
        vec![0.0f32; pw * ph],
        vec![0.0f32; pw * ph],
    ];
    let mut m = vec![0.0f32; pw * ph];
    let mut out = vec![[0u8; 3]; w * h];
    for y in 0..h {
        let o = 3 * ((y + mask.y0() as usize) * iw + mask.x0() as usize);
        let row_in = &mask.inside()[y * w..(y + 1) * w];
        let at = (y + r) * pw + r;
        let pix = &raw[o..o + 3 * w];
        for (x, (c, &inside)) in pix.chunks_exact(3).zip(row_in).enumerate() {
            src[0][at + x] = f32::from(c[0]);
            src[1][at + x] = f32::from(c[1]);
            src[2][at + x] = f32::from(c[2]);
            m[at + x] = f32::from(u8::from(inside));
        }
        // Pixels outside the mask keep their colour.
        for (d, c) in out[y * w..(y + 1) * w].iter_mut().zip(pix.chunks_exact(3)) {
            *d = [c[0], c[1], c[2]];
        }
    }
    let spatial: Vec<f32> = (0..=2 * r)
        .map(|i| {
            let d = i as f64 - r as f64;
            (-(d * d) / (2.0 * params.sigma_spatial * params.sigma_spatial)).exp() as f32
        })
        .collect();
    let s255 = params.sigma_range * 255.0;
    let kernel = Kernel {
        w,
        h,
        r,
        m: &m,
        spatial: &spatial,
        k: (1.0 / (2.0 * s255 * s255 * 256.0)) as f32,
    };
    let mut mid = [
        vec![0.0f32; pw * ph],
        vec![0.0f32; pw * ph],
        vec![0.0f32; pw * ph],
    ];
    kernel.horizontal(&src, &mut mid);
    kernel.vertical(&mid, &mut out, mask.inside());
    out
}

/// Splits `0..h` rows into one band per core.
fn rows_per_thread(h: usize) -> usize {
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .clamp(1, h.max(1));
    h.div_ceil(threads).max(1)
}

struct Kernel<'a> {
    w: usize,
    h: usize,
    r: usize,
    /// The padded mask plane: 1 inside, 0 outside; it multiplies the weights so the loops
    /// do not branch.
    m: &'a [f32],
    spatial: &'a [f32],
    /// `1 / (2 sigma_range^2 256)`, sigma in 8-bit codes.
    k: f32,
}

/// Lanes processed together; the per-lane arithmetic is the scalar one, so chunking does
/// not change results.
const LANES: usize = 8;

/// One tap of a pass over a row: the three colour planes and the mask, aligned with the
/// output row, and the spatial weight.
type Tap<'a> = ([&'a [f32]; 3], &'a [f32], f32);

/// Where a filtered row goes.
enum Dst<'a> {
    /// Float planes (the horizontal pass).
    Planes([&'a mut [f32]; 3]),
    /// Final 8-bit colours, written only inside the mask (the vertical pass).
    Bytes(&'a mut [[u8; 3]], &'a [bool]),
}

impl Kernel<'_> {
    /// Horizontal pass: padded planes to padded planes (rows r..r + h written).
    fn horizontal(&self, src: &[Vec<f32>; 3], dst: &mut [Vec<f32>; 3]) {
        let (w, h, r) = (self.w, self.h, self.r);
        let pw = w + 2 * r;
        let per = rows_per_thread(h);
        let [d0, d1, d2] = dst;
        let bands: Vec<(usize, [&mut [f32]; 3])> = d0[r * pw..(r + h) * pw]
            .chunks_mut(per * pw)
            .zip(d1[r * pw..(r + h) * pw].chunks_mut(per * pw))
            .zip(d2[r * pw..(r + h) * pw].chunks_mut(per * pw))
            .enumerate()
            .map(|(i, ((a, b), c))| (i * per, [a, b, c]))
            .collect();
        std::thread::scope(|s| {
            for (y0, [o0, o1, o2]) in bands {
                s.spawn(move || {
                    let mut taps: Vec<Tap<'_>> = Vec::with_capacity(2 * r + 1);
                    for ly in 0..o0.len() / pw {
                        let y = y0 + ly;
                        let centre = (y + r) * pw + r;
                        taps.clear();
                        for (o, &s) in self.spatial.iter().enumerate() {
                            let at = (y + r) * pw + o;
                            taps.push((planes_at(src, at, w), seg(self.m, at, w), s));
                        }
                        let row = ly * pw + r..ly * pw + r + w;
                        let dst =
                            Dst::Planes([&mut o0[row.clone()], &mut o1[row.clone()], &mut o2[row]]);
                        self.row(
                            planes_at(src, centre, w),
                            seg(self.m, centre, w),
                            &taps,
                            dst,
                        );
                    }
                });
            }
        });
    }

    /// Vertical pass: padded planes to the final 8-bit box.
    fn vertical(&self, src: &[Vec<f32>; 3], out: &mut [[u8; 3]], inside: &[bool]) {
        let (w, h, r) = (self.w, self.h, self.r);
        let pw = w + 2 * r;
        let per = rows_per_thread(h);
        std::thread::scope(|s| {
            for (i, band) in out.chunks_mut(per * w).enumerate() {
                let y0 = i * per;
                s.spawn(move || {
                    let mut taps: Vec<Tap<'_>> = Vec::with_capacity(2 * r + 1);
                    for (ly, row_out) in band.chunks_mut(w).enumerate() {
                        let y = y0 + ly;
                        let centre = (y + r) * pw + r;
                        taps.clear();
                        for (o, &s) in self.spatial.iter().enumerate() {
                            let at = (y + o) * pw + r;
                            taps.push((planes_at(src, at, w), seg(self.m, at, w), s));
                        }
                        let dst = Dst::Bytes(row_out, &inside[y * w..(y + 1) * w]);
                        self.row(
                            planes_at(src, centre, w),
                            seg(self.m, centre, w),
                            &taps,
                            dst,
                        );
                    }
                });
            }
        });
    }

    /// `exp(-dd / (2 sigma^2))` as `(1 - dd k)^256`.
    #[inline(always)]
    fn range(&self, dd: f32) -> f32 {
        let mut t = (1.0 - dd * self.k).max(0.0);
        for _ in 0..8 {
            t *= t;
        }
        t
    }

    /// Filters one row: `LANES` pixels at a time with register accumulators, then the
    /// remaining pixels one by one (with the same per-pixel arithmetic).
    /// Chunks whose pixels all lie outside the mask are skipped: their output is never
    /// read (the next pass gives them weight 0, and the final pass writes mask pixels only).
    fn row(&self, c: [&[f32]; 3], centre_m: &[f32], taps: &[Tap<'_>], mut dst: Dst<'_>) {
        let n = c[0].len();
        let mut x = 0;
        while x + LANES <= n {
            if centre_m[x..x + LANES].iter().any(|&m| m != 0.0) {
                self.chunk::<LANES>(x, c, taps, &mut dst);
            }
            x += LANES;
        }
        while x < n {
            if centre_m[x] != 0.0 {
                self.chunk::<1>(x, c, taps, &mut dst);
            }
            x += 1;
        }
    }

    #[inline(always)]
    fn chunk<const L: usize>(&self, x: usize, c: [&[f32]; 3], taps: &[Tap<'_>], dst: &mut Dst<'_>) {
        let cc: [&[f32]; 3] = [&c[0][x..x + L], &c[1][x..x + L], &c[2][x..x + L]];
        let mut a0 = [0.0f32; L];
        let mut a1 = [0.0f32; L];
        let mut a2 = [0.0f32; L];
        let mut ws = [0.0f32; L];
        for (v, m, s) in taps {
            let (v0, v1, v2, m) = (
                &v[0][x..x + L],
                &v[1][x..x + L],
                &v[2][x..x + L],
                &m[x..x + L],
            );
            for i in 0..L {
                let d0 = v0[i] - cc[0][i];
                let d1 = v1[i] - cc[1][i];
                let d2 = v2[i] - cc[2][i];
                let wgt = s * m[i] * self.range(d0 * d0 + d1 * d1 + d2 * d2);
                a0[i] += wgt * v0[i];
                a1[i] += wgt * v1[i];
                a2[i] += wgt * v2[i];
                ws[i] += wgt;
            }
        }
        // Pixels without weight (outside the mask) keep their value.
        let mut res = [[0.0f32; L]; 3];
        for i in 0..L {
            let inv = if ws[i] > 0.0 { 1.0 / ws[i] } else { 0.0 };
            let keep = ws[i] <= 0.0;
            res[0][i] = if keep { cc[0][i] } else { a0[i] * inv };
            res[1][i] = if keep { cc[1][i] } else { a1[i] * inv };
            res[2][i] = if keep { cc[2][i] } else { a2[i] * inv };
        }
        match dst {
            Dst::Planes([o0, o1, o2]) => {
                o0[x..x + L].copy_from_slice(&res[0]);
                o1[x..x + L].copy_from_slice(&res[1]);
                o2[x..x + L].copy_from_slice(&res[2]);
            }
            Dst::Bytes(out, inside) => {
                for i in 0..L {
                    if inside[x + i] {
                        // Values lie in [0, 255]: adding 0.5 and truncating rounds.
                        out[x + i] = [0, 1, 2].map(|ch| (res[ch][i] + 0.5) as u8);
                    }
                }
            }
        }
    }
}

/// The three planes' `n` values from `at`.
#[inline(always)]
fn planes_at(p: &[Vec<f32>; 3], at: usize, n: usize) -> [&[f32]; 3] {
    [seg(&p[0], at, n), seg(&p[1], at, n), seg(&p[2], at, n)]
}

/// `n` values of `p` from `at`.
#[inline(always)]
fn seg(p: &[f32], at: usize, n: usize) -> &[f32] {
    &p[at..at + n]
}

#[cfg(test)]
mod tests {
    use super::*;
    use embroider_core::{Region, pt};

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
        let out = filter(&img, &mask, &BilateralParams::default());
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
}
