//! Threads chosen for how the sewn region will look.
//!
//! The paper (section 4.3) matches threads to the two end colours of the PCA axis, one at a
//! time, and measures the tone `t` between those end colours. The sewn region, though, is
//! a mix of the two *threads*: where the foreground covers a share `t` of the cloth, it
//! looks like `(1 - t) bg + t fg` in linear light. So this module predicts that look
//! directly and chooses by it:
//!
//! 1. the region's pixels ([`PixelMask`]), denoised as for the tone ([`ToneParams`]), in
//!    linear light, blurred at the scale the eye mixes threads ([`LookParams::blur_px`];
//!    the pipeline uses 1 mm), summarised as weighted colour bins ([`Samples`]);
//! 2. the predicted error of a pair: every sample reproduced by the coverage `t` in
//!    `[0, 1]` that the two threads need (the least-squares projection in linear light,
//!    cheap enough for the search), scored in CIEDE2000, averaged with the pixel weights;
//! 3. the search over a palette ([`RegionLook::menu`]): single threads, an all-pairs
//!    search over a shortlist, then alternating refinement over the whole palette;
//! 4. the tone for the chosen pair ([`RegionLook::tone`]): per pixel, the coverage whose
//!    blend looks nearest in CIEDE2000, so `alpha = t / b` sews the amount of each thread
//!    that comes closest to the picture.
//!
//! Details, measurements and the defaults' evidence: `docs/color.md`.

use std::collections::HashMap;

use crate::color::{Color, srgb_to_linear_lut};
use crate::error::Error;
use crate::mask::PixelMask;
use crate::par;
use crate::pca::{ToneParams, region_rgb, statistics_pixels, tone_grid};
use crate::threads::Catalogue;
use crate::threads::ThreadColor;
use embroider_core::internals::require_range;
use embroider_core::{Region, ScalarGrid};
use image::RgbImage;

mod blur;
mod cielab;
mod menu;
mod samples;
#[cfg(test)]
mod tests;

use blur::masked_blur;
use cielab::{ciede2000, lab};
use samples::{
    BlendTable, FINE_LEVELS, MAX_REFINE_SAMPLES, MAX_SEARCH_SAMPLES, SEARCH_LEVELS, Samples,
    coverage, dot3, sub3,
};

/// Parameters of the look-based thread choice.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct LookParams {
    /// Standard deviation, in image pixels, of the blur that stands for the eye mixing
    /// neighbouring threads (the colour statistics and the tone are taken on the blurred
    /// pixels). Default: 0 (none); the pipeline passes 1 mm in pixels, the scale at which
    /// `../shared/tools/score.py` compares a design with its image.
    pub blur_px: f64,
    /// A second thread is used only when it lowers the region's mean predicted CIEDE2000
    /// by more than this. Default: 0.5 (a quarter of the usual just-noticeable difference
    /// of about 2: a foreground layer costs a colour change and sewing time, so it must
    /// show; at 1.0 the eagle's white head, shaded grey, was sewn in one flat grey: 3.5
    /// `dE00_lin` against 2.3 with its two threads).
    pub two_thread_margin: f64,
    /// Threads in the all-pairs shortlist of [`RegionLook::menu`]. Default: 40.
    pub shortlist: usize,
    /// How far the sewn coverage misses the coverage asked for, where the foreground
    /// covers half the cloth (less towards 0 and 1: `noise * 2 sqrt(t (1 - t))`). The
    /// predicted error of a pixel is the mean at `t` minus and plus that much, so pairs
    /// whose coverage errors show less (lower contrast, denser lines) win. Default: 0.08,
    /// the mean coverage error measured on the feather, the eagle and the generated
    /// gradients (`cov_mae_img` 0.06 to 0.09, `docs/color.md`); 0 predicts exact coverage.
    pub coverage_noise: f64,
}

impl LookParams {
    /// The defaults written on each field.
    pub const DEFAULT: LookParams = LookParams {
        blur_px: 0.0,
        two_thread_margin: 0.5,
        shortlist: 40,
        coverage_noise: 0.08,
    };

    /// Rejects NaN, negative and absurd values.
    pub fn validate(&self) -> Result<(), Error> {
        require_range("blur_px", self.blur_px, 0.0, 10_000.0)?;
        require_range("two_thread_margin", self.two_thread_margin, 0.0, 100.0)?;
        require_range("shortlist", self.shortlist as f64, 2.0, 4096.0)?;
        require_range("coverage_noise", self.coverage_noise, 0.0, 0.5)?;
        Ok(())
    }
}

impl Default for LookParams {
    fn default() -> Self {
        LookParams::DEFAULT
    }
}

embroider_core::setters!(LookParams {
    with_blur_px => blur_px: f64,
    with_two_thread_margin => two_thread_margin: f64,
    with_shortlist => shortlist: usize,
    with_coverage_noise => coverage_noise: f64,
});

/// What a region is predicted to look like with given threads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    /// Mean CIEDE2000 between the (blurred) pixels and the thread mix, over the region.
    pub mean: f64,
    /// 90th percentile of the same, over the region's pixels.
    pub p90: f64,
    /// Mean coverage `t` of the foreground (0 with one thread).
    pub foreground_share: f64,
}

/// A pair or single thread from a palette with its predicted error on a region.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LookOption {
    /// Background thread (catalogue index).
    pub background: usize,
    /// Foreground thread, or `None` for one thread.
    pub foreground: Option<usize>,
    /// Mean predicted CIEDE2000.
    pub error: f64,
}

/// The best options of one region in a palette, from [`RegionLook::menu`].
#[derive(Debug, Clone, PartialEq)]
pub struct Menu {
    /// The best pairs, best first (unordered: `background < foreground` here; the
    /// orientation is chosen once the pair is final).
    pub pairs: Vec<LookOption>,
    /// The best single threads, best first.
    pub singles: Vec<LookOption>,
}

/// One region's colours, ready for choosing threads and computing the tone.
#[derive(Debug, Clone)]
pub struct RegionLook {
    mask: PixelMask,
    /// Denoised and blurred linear-light colour of every box pixel (meaningful inside the
    /// mask).
    colors: Vec<[f32; 3]>,
    /// Fine samples of the statistics pixels (blurred), for final scores.
    fine: Samples,
    /// Search samples: coarser bins, the heaviest [`MAX_SEARCH_SAMPLES`].
    search: Samples,
    /// Refinement samples: the heaviest [`MAX_REFINE_SAMPLES`] of the search samples.
    refine: Samples,
    params: LookParams,
}

impl RegionLook {
    /// The pixels of `outline` (pixel coordinates, Labelme convention) in `image`,
    /// denoised with `tone.bilateral`, the statistics taken away from the outline by
    /// `tone.border_px` as for the tone, and blurred by `look.blur_px`.
    pub fn new(
        image: &RgbImage,
        outline: &Region,
        tone: &ToneParams,
        look: &LookParams,
    ) -> Result<RegionLook, Error> {
        tone.validate()?;
        look.validate()?;
        let mask = PixelMask::rasterize(outline, image.width(), image.height())?;
        let threads = par::threads_for(mask.width() as usize * mask.height() as usize);
        let rgb = region_rgb(image, &mask, tone.bilateral.as_ref(), threads);
        let lut = srgb_to_linear_lut();
        let colors: Vec<[f32; 3]> = rgb
            .iter()
            .map(|c| c.map(|v| lut[usize::from(v)] as f32))
            .collect();
        let (stats, _) = statistics_pixels(&mask, mask.count(), tone.border_px);
        // The tone, too, comes from the blurred colours: thread lines 0.4 to 4 mm apart
        // cannot sew finer detail, and following it only adds sinks and connectors
        // (measured in docs/color.md).
        let colors = if look.blur_px > 0.0 {
            masked_blur(&colors, &mask, look.blur_px)
        } else {
            colors
        };
        let taken = || {
            colors
                .iter()
                .zip(stats.inside())
                .filter(|(_, s)| **s)
                .map(|(c, _)| c)
        };
        let fine = Samples::binned(taken(), FINE_LEVELS, look.coverage_noise);
        let search = Samples::binned(taken(), SEARCH_LEVELS, look.coverage_noise)
            .heaviest(MAX_SEARCH_SAMPLES);
        let refine = search.heaviest(MAX_REFINE_SAMPLES);
        Ok(RegionLook {
            mask,
            colors,
            fine,
            search,
            refine,
            params: *look,
        })
    }

    /// Pixels of the region.
    pub fn pixels(&self) -> usize {
        self.mask.count()
    }

    /// The parameters it was built with.
    pub fn params(&self) -> &LookParams {
        &self.params
    }

    /// The predicted look with background `bg` and, optionally, foreground `fg`.
    pub fn predict(&self, bg: Color, fg: Option<Color>) -> Prediction {
        let s = &self.fine;
        let mut errs: Vec<(f64, f64)> = Vec::with_capacity(s.len());
        let mut share = 0.0;
        match fg {
            None => {
                let l = lab(bg.linear);
                errs.extend(s.lab.iter().zip(&s.w).map(|(c, &w)| (ciede2000(c, &l), w)));
            }
            Some(fg) => s.each_pair_error(&bg.linear, &fg.linear, |k, t, e| {
                errs.push((e, s.w[k]));
                share += s.w[k] * t;
            }),
        }
        let mean = errs.iter().map(|(e, w)| e * w).sum();
        errs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut acc = 0.0;
        let mut p90 = errs.last().map_or(0.0, |e| e.0);
        for &(e, w) in &errs {
            acc += w;
            if acc >= 0.9 - 1e-12 {
                p90 = e;
                break;
            }
        }
        Prediction {
            mean,
            p90,
            foreground_share: share,
        }
    }

    /// Mean predicted error of threads `bg` and `fg` (one thread when `fg` is `None`) on
    /// the search samples: what the thread budget compares.
    pub(crate) fn quick_error(&self, bg: &[f64; 3], fg: Option<&[f64; 3]>) -> f64 {
        match fg {
            None => self.search.single_error(&lab(*bg)),
            Some(f) => self.search.pair_error(bg, f),
        }
    }

    /// Two end colours from the pixels themselves, for palettes made of the extracted
    /// colours (`--palette exact`): the robust extremes (2 % and 98 % of the weight) of
    /// the main axis in linear light, then alternating least squares (coverage by
    /// projection, then both ends by linear regression, kept inside the RGB cube) so that
    /// the segment fits the pixels.
    pub fn exact_pair(&self) -> (Color, Color) {
        let s = &self.fine;
        let (mean, axis, order) = s.axis_order();
        let proj = |c: &[f64; 3]| dot3(&sub3(c, &mean), &axis);
        let at_weight = |q: f64| {
            s.weighted_quantile(&order, q)
                .map_or(0.0, |k| proj(&s.lin[k]))
        };
        let (p_lo, p_hi) = (at_weight(0.02), at_weight(0.98));
        let point = |p: f64| -> [f64; 3] {
            std::array::from_fn(|k| (mean[k] + p * axis[k]).clamp(0.0, 1.0))
        };
        let (mut b, mut f) = (point(p_lo), point(p_hi));
        for _ in 0..100 {
            // Normal equations of c = (1 - t) b + t f over the samples.
            let (mut aa, mut ab, mut bb) = (0.0, 0.0, 0.0);
            let mut rb = [0.0f64; 3];
            let mut rf = [0.0f64; 3];
            let d = sub3(&f, &b);
            let dd = dot3(&d, &d);
            for (c, &w) in s.lin.iter().zip(&s.w) {
                let t = coverage(c, &b, &d, dd);
                let u = 1.0 - t;
                aa += w * u * u;
                ab += w * u * t;
                bb += w * t * t;
                for k in 0..3 {
                    rb[k] += w * u * c[k];
                    rf[k] += w * t * c[k];
                }
            }
            let det = aa * bb - ab * ab;
            if det.abs() <= 1e-12 * (aa * bb).max(1e-300) {
                break;
            }
            let nb: [f64; 3] =
                std::array::from_fn(|k| ((bb * rb[k] - ab * rf[k]) / det).clamp(0.0, 1.0));
            let nf: [f64; 3] =
                std::array::from_fn(|k| ((aa * rf[k] - ab * rb[k]) / det).clamp(0.0, 1.0));
            let moved = (0..3)
                .map(|k| (nb[k] - b[k]).abs() + (nf[k] - f[k]).abs())
                .sum::<f64>();
            (b, f) = (nb, nf);
            if moved < 1e-7 {
                break;
            }
        }
        (Color::from_linear(b), Color::from_linear(f))
    }

    /// The mean colour of the (blurred) statistics pixels.
    pub fn mean_color(&self) -> Color {
        let s = &self.fine;
        Color::from_linear(std::array::from_fn(|c| {
            s.lin.iter().zip(&s.w).map(|(l, w)| w * l[c]).sum()
        }))
    }

    /// The share `t` of `fg` over `bg` at every pixel: the coverage in `[0, 1]` whose
    /// blend of the two threads, mixed in linear light, looks nearest the pixel's
    /// (denoised, blurred) colour in CIEDE2000. Pixels on the line between the threads get
    /// the coverage that reproduces them; for the others, the least-squares coverage in
    /// linear light would weigh a dark shortfall as nearly nothing, and the eye does not
    /// (docs/color.md, "Coverage by the eye"). The grid has the layout of
    /// [`RegionTone::tone`](crate::RegionTone::tone) (pixel units, the region's box plus
    /// 2 nodes on every side, a ring of neighbour means, NaN beyond). Its mean is close to
    /// [`Prediction::foreground_share`], which the thread search predicts with the
    /// least-squares coverage (within 0.03 on the evaluation designs).
    pub fn tone(&self, bg: Color, fg: Color) -> ScalarGrid {
        let table = BlendTable::new(&bg.linear, &fg.linear);
        // The nearest coverage is a smooth function of the colour: found once at each
        // corner of the colour cells the region's pixels fall in, as its departure from
        // the least-squares coverage, interpolated trilinearly for each pixel and finished
        // by a short descent from there (every step a function of the pixel alone).
        let inside = self.colors.iter().zip(self.mask.inside());
        let mut corners: Vec<u32> = inside
            .filter(|(_, s)| **s)
            .flat_map(|(c, _)| ToneCell::of(c).corners())
            .collect();
        corners.sort_unstable();
        corners.dedup();
        let shift: HashMap<u32, f64> = corners
            .iter()
            .map(|&k| {
                let c = ToneCell::vertex(k);
                (k, table.nearest(&c, &lab(c)) - table.projection(&c))
            })
            .collect();
        let tone_of = |c: &[f32; 3]| {
            let cell = ToneCell::of(c);
            // Every corner of a mask pixel's cell is in `shift`.
            let dt = cell.interpolate(|k| shift.get(&k).copied().unwrap_or(0.0));
            let lin = c.map(f64::from);
            // The interpolation misses by up to 0.03 where the nearest coverage meets 0 or
            // 1 (a kink): a few table steps, which the short descent takes back.
            table.nearest_from(&lab(lin), table.projection(&lin) + dt)
        };
        let threads = par::threads_for(self.mask.width() as usize * self.mask.height() as usize);
        tone_grid(&self.mask, threads, |k| tone_of(&self.colors[k]))
    }
}

/// Cells per channel of [`RegionLook::tone`]'s interpolation, on the square root of
/// linear light (cells about 0.5 to 1.5 CIEDE2000 wide).
const TONE_CELLS: u32 = 64;

/// The colour cell a pixel falls in and its place inside it, for [`RegionLook::tone`].
struct ToneCell {
    /// Lower corner, per channel, in `0..TONE_CELLS`.
    q: [u32; 3],
    /// Place inside the cell, per channel, in `[0, 1]`.
    f: [f64; 3],
}

impl ToneCell {
    fn of(c: &[f32; 3]) -> ToneCell {
        let n = f64::from(TONE_CELLS);
        let mut q = [0u32; 3];
        let mut f = [0.0f64; 3];
        for k in 0..3 {
            let s = (f64::from(c[k]).max(0.0).sqrt() * n).min(n);
            let lo = (s as u32).min(TONE_CELLS - 1);
            q[k] = lo;
            f[k] = s - f64::from(lo);
        }
        ToneCell { q, f }
    }

    /// The key of vertex `(a, b, c)` of the grid.
    fn key(a: u32, b: u32, c: u32) -> u32 {
        let m = TONE_CELLS + 1;
        (a * m + b) * m + c
    }

    /// The keys of the cell's eight corners.
    fn corners(&self) -> impl Iterator<Item = u32> + use<> {
        let q = self.q;
        (0..8u32).map(move |i| Self::key(q[0] + (i & 1), q[1] + (i >> 1 & 1), q[2] + (i >> 2)))
    }

    /// The colour (linear light) of vertex `key`.
    fn vertex(key: u32) -> [f64; 3] {
        let m = TONE_CELLS + 1;
        let v = |q: u32| (f64::from(q) / f64::from(TONE_CELLS)).powi(2);
        [v(key / (m * m)), v(key / m % m), v(key % m)]
    }

    /// The trilinear interpolation of `value` at the corners.
    fn interpolate(&self, value: impl Fn(u32) -> f64) -> f64 {
        let (q, f) = (self.q, self.f);
        let mut sum = 0.0;
        for i in 0..8u32 {
            let bit = |k: u32| (i >> k) & 1;
            let w: f64 = (0..3)
                .map(|k| if bit(k as u32) == 1 { f[k] } else { 1.0 - f[k] })
                .product();
            sum += w * value(Self::key(q[0] + bit(0), q[1] + bit(1), q[2] + bit(2)));
        }
        sum
    }
}

/// A palette's colours in linear light and CIE L\*a\*b\*, computed once.
#[derive(Debug, Clone, PartialEq)]
pub struct PreparedPalette {
    lin: Vec<[f64; 3]>,
    lab: Vec<[f64; 3]>,
}

impl PreparedPalette {
    /// Prepares `catalogue`.
    pub fn new(catalogue: &Catalogue) -> PreparedPalette {
        let lin: Vec<[f64; 3]> = catalogue.threads.iter().map(|t| t.color().linear).collect();
        let lab = lin.iter().map(|&c| lab(c)).collect();
        PreparedPalette { lin, lab }
    }

    /// Number of threads.
    pub fn len(&self) -> usize {
        self.lin.len()
    }

    /// Whether the palette is empty.
    pub fn is_empty(&self) -> bool {
        self.lin.is_empty()
    }

    /// Linear-light colour of thread `i`.
    pub(crate) fn linear(&self, i: usize) -> &[f64; 3] {
        &self.lin[i]
    }
}
