//! Tone extraction (paper section 4.3, "Colors and Density"): the two colours `s1`, `s2`
//! that best represent a region as convex combinations `(1 - t) s1 + t s2`, and the share
//! `t` of every pixel.
//!
//! Steps, each a documented decision (see `docs/color.md`):
//! 1. the region's pixels: centres inside the outline ([`PixelMask`]); the colour statistics
//!    use the mask eroded by [`ToneParams::border_px`], away from the mixed border pixels;
//! 2. optional bilateral denoising ([`ToneParams::bilateral`]);
//! 3. PCA in CMY = 1 - RGB over all statistics pixels (no sampling, so deterministic) and
//!    the first principal axis;
//! 4. projection of every pixel on the axis; robust end points: the projections between the
//!    `q` and `1 - q` quantiles form the core, points farther than `m` core widths beyond it
//!    are outliers, and the extreme inliers are the end points, clipped so that the end
//!    colours stay inside the RGB cube;
//! 5. a region whose end points differ by less than [`ToneParams::flat_delta_e`] (CIEDE2000)
//!    is flat: one colour, the mean, and `t = 0`;
//! 6. otherwise `s1` is the end colour that dominates the region (mean `t <= 0.5`), sewn as
//!    the uniform background, and `s2` the foreground sewn on top with `alpha = t / b`.

use crate::bilateral::{self, BilateralParams};
use crate::color::{Color, delta_e2000, srgb_to_linear_lut};
use crate::error::Error;
use crate::mask::PixelMask;
use crate::par;
use embroider_core::internals::{require_positive, require_range};
use embroider_core::{Region, ScalarGrid};
use image::RgbImage;
use nalgebra::Vector3;
use std::borrow::Cow;
use std::ops::Range;

mod axis;
mod layers;
#[cfg(test)]
mod tests;

use axis::{Projection, end_points, moments, principal_axis};
pub(crate) use layers::tone_grid;
use layers::{Layers, two_layers};

/// The space in which colours are blended and the PCA runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum ToneSpace {
    /// CMY = 1 - linear-light RGB. Half-toning mixes light linearly, so `t` is then the
    /// share of cloth covered by `s2`, which is what `alpha = t / b` assumes. Default.
    #[default]
    LinearLight,
    /// CMY = 1 - gamma-encoded sRGB, the raw pixel values (what the authors' prototype
    /// used).
    Encoded,
}

/// Parameters of tone extraction.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct ToneParams {
    /// Bilateral denoising before the PCA, or `None` to skip it (paper section 4.3 offers it
    /// as an option). Default: on, [`BilateralParams::default`]: on noisy input it cuts the
    /// end-colour error by a factor of 3 to 6 and keeps flat regions flat, at no cost on
    /// clean input (evidence in `docs/color.md`).
    pub bilateral: Option<BilateralParams>,
    /// Blend space. Default: [`ToneSpace::LinearLight`].
    pub space: ToneSpace,
    /// Pixels eroded off the outline before the colour statistics (the tone is still given
    /// on every pixel of the region). Default: 1 px. When erosion would keep less than a
    /// quarter of the region, all its pixels are used.
    pub border_px: u32,
    /// The quantile `q` bounding the core of the projections. Default: 0.01.
    /// Range `[0, 0.25]`.
    pub outlier_quantile: f64,
    /// Projections more than `m` core widths beyond the core are outliers. Default: 0.1.
    /// Range `[0, 10]`.
    pub outlier_margin: f64,
    /// Regions whose end colours differ by less than this CIEDE2000 distance are flat: one
    /// thread, no foreground. Default: 3.0 (about the just-noticeable difference of
    /// neighbouring patches; evidence in `docs/color.md`).
    pub flat_delta_e: f64,
}

impl Default for ToneParams {
    fn default() -> ToneParams {
        ToneParams::DEFAULT
    }
}

embroider_core::setters!(ToneParams {
    with_bilateral => bilateral: Option<BilateralParams>,
    with_space => space: ToneSpace,
    with_border_px => border_px: u32,
    with_outlier_quantile => outlier_quantile: f64,
    with_outlier_margin => outlier_margin: f64,
    with_flat_delta_e => flat_delta_e: f64,
});

impl ToneParams {
    /// The defaults written on each field.
    pub const DEFAULT: ToneParams = ToneParams {
        bilateral: Some(BilateralParams::DEFAULT),
        space: ToneSpace::LinearLight,
        border_px: 1,
        outlier_quantile: 0.01,
        outlier_margin: 0.1,
        flat_delta_e: 3.0,
    };

    /// Rejects NaN, negative and out-of-range values.
    pub fn validate(&self) -> Result<(), Error> {
        if let Some(b) = &self.bilateral {
            b.validate()?;
        }
        require_range("outlier_quantile", self.outlier_quantile, 0.0, 0.25)?;
        require_range("outlier_margin", self.outlier_margin, 0.0, 10.0)?;
        require_positive("flat_delta_e", self.flat_delta_e)?;
        Ok(())
    }
}

/// Statistics of one region's tone extraction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToneStats {
    /// Pixels of the region (centres inside the outline).
    pub pixels: usize,
    /// Pixels the PCA and the end points were computed on (after erosion).
    pub sample_pixels: usize,
    /// Statistics pixels rejected as outliers by the quantile rule.
    pub outliers: usize,
    /// Share of the total CMY variance along the first principal axis, in `[0, 1]` (1 for
    /// an exact two-colour blend; 0 when there is no variance at all).
    pub explained_variance: f64,
    /// The first principal axis (unit vector in CMY of the blend space).
    pub axis: [f64; 3],
    /// The mean colour of the statistics pixels.
    pub mean: Color,
    /// CIEDE2000 distance between the two end points (compared with
    /// [`ToneParams::flat_delta_e`]).
    pub end_delta_e: f64,
    /// Mean `t` over the region: the share of foreground (0 for a flat region).
    pub foreground_share: f64,
}

/// The tone of one region: background and foreground colours and the share `t` of the
/// foreground at every pixel.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionTone {
    /// The background colour `s1`, sewn uniformly over the region; the colour that
    /// dominates (for a flat region, its mean colour).
    pub s1: Color,
    /// The foreground colour `s2`, sewn on top at density `alpha = t / b`; `None` for a
    /// flat region.
    pub s2: Option<Color>,
    /// `t` in `[0, 1]` in pixel units: node `(i, j)` is the centre of image pixel
    /// `(x0 + i, y0 + j)`, so `spec.origin = (x0 + 0.5, y0 + 0.5)` and `spec.spacing = 1`.
    /// The grid spans the region's pixels plus 2 pixels on every side. Nodes of the region
    /// hold `t` (0 everywhere for a flat region); the ring of nodes just outside the region
    /// holds the mean of their neighbours inside, so bilinear lookups work up to the
    /// outline; every other node is NaN. To use millimetres, scale `origin` and `spacing`.
    pub tone: ScalarGrid,
    /// Statistics.
    pub stats: ToneStats,
}

impl RegionTone {
    /// Whether the region is flat (one colour, no foreground layer).
    pub fn is_flat(&self) -> bool {
        self.s2.is_none()
    }
}

/// Extracts the tone of the region `outline` (pixel coordinates, Labelme convention) from
/// `image`.
///
/// ```
/// use embroider_color::{ToneParams, extract_tone};
/// use embroider_core::{Region, pt};
/// use image::{Rgb, RgbImage};
///
/// // A left-to-right blend from red to white over a 40 x 10 image.
/// let img = RgbImage::from_fn(40, 10, |x, _| {
///     let v = (x * 255 / 39) as u8;
///     Rgb([255, v, v])
/// });
/// let outline = Region::new(vec![pt(0.0, 0.0), pt(40.0, 0.0), pt(40.0, 10.0), pt(0.0, 10.0)])?;
/// let tone = extract_tone(&img, &outline, &ToneParams::default())?;
/// assert!(!tone.is_flat());
/// assert!(tone.stats.foreground_share <= 0.5);
/// assert!(tone.tone.sample(pt(20.5, 5.5)).is_some());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn extract_tone(
    image: &RgbImage,
    outline: &Region,
    params: &ToneParams,
) -> Result<RegionTone, Error> {
    params.validate()?;
    let mask = PixelMask::rasterize(outline, image.width(), image.height())?;
    extract_tone_masked(image, &mask, params)
}

/// [`extract_tone`] on a mask already built (for callers that reuse it).
pub fn extract_tone_masked(
    image: &RgbImage,
    mask: &PixelMask,
    params: &ToneParams,
) -> Result<RegionTone, Error> {
    let threads = par::threads_for(mask.width() as usize * mask.height() as usize);
    extract_with_threads(image, mask, params, threads)
}

/// [`extract_tone_masked`] on at most `threads` threads. The result does not depend on
/// `threads`: sums run over fixed blocks of rows in row order ([`par`]), and counts and
/// extremes merge exactly.
fn extract_with_threads(
    image: &RgbImage,
    mask: &PixelMask,
    params: &ToneParams,
    threads: usize,
) -> Result<RegionTone, Error> {
    params.validate()?;
    check_mask_size(image, mask)?;
    let pixels = mask.count();

    // Steps 1 and 2: the region's box, denoised or not, and the statistics pixels.
    let rgb = region_rgb(image, mask, params.bilateral.as_ref(), threads);
    let px = BoxPixels {
        rgb: &rgb,
        w: mask.width() as usize,
        h: mask.height() as usize,
        threads,
    };
    let (stats_mask, sample_pixels) = statistics_pixels(mask, pixels, params.border_px);
    let sample = stats_mask.inside();

    // Step 3: PCA in CMY of the blend space.
    let cmy = cmy_table(params.space);
    let (mean, cov) = moments(&px, sample, sample_pixels, &cmy);
    let (axis, explained_variance) = principal_axis(&cov);

    // Step 4: robust end points on the axis.
    let proj = Projection::new(&axis, &mean, &cmy);
    let ends = end_points(&px, sample, sample_pixels, &proj, (&mean, &axis), params);
    let end_delta_e = delta_e2000(ends.lo, ends.hi);
    let mean_color = cmy_to_color(mean, params.space);

    // Steps 5 and 6: one colour, or the dominant end as the background.
    let layers = if end_delta_e < params.flat_delta_e || ends.p_hi <= ends.p_lo {
        Layers::flat(mean_color)
    } else {
        two_layers(&px, mask.inside(), pixels, &proj, &ends)
    };
    let tone = tone_grid(mask, threads, |k| layers.rule.t(&proj, &rgb[k]));
    Ok(RegionTone {
        s1: layers.s1,
        s2: layers.s2,
        tone,
        stats: ToneStats {
            pixels,
            sample_pixels,
            outliers: ends.outliers,
            explained_variance,
            axis: [axis[0], axis[1], axis[2]],
            mean: mean_color,
            end_delta_e,
            foreground_share: layers.foreground_share,
        },
    })
}

/// Fails unless `mask` was built for an image of `image`'s size.
fn check_mask_size(image: &RgbImage, mask: &PixelMask) -> Result<(), Error> {
    if mask.image_size() != (image.width(), image.height()) {
        return Err(Error::MaskMismatch {
            mask: mask.image_size(),
            image: (image.width(), image.height()),
        });
    }
    Ok(())
}

/// The 8-bit colours of a region's box (row-major, `w` per row) and the threads to
/// reduce over them with.
struct BoxPixels<'a> {
    rgb: &'a [[u8; 3]],
    w: usize,
    h: usize,
    threads: usize,
}

impl BoxPixels<'_> {
    /// The colours of the pixels of `rows` that `selected` holds, in row order.
    fn selected<'s>(
        &'s self,
        selected: &'s [bool],
        rows: Range<usize>,
    ) -> impl Iterator<Item = &'s [u8; 3]> + 's {
        let at = rows.start * self.w..rows.end * self.w;
        self.rgb[at.clone()]
            .iter()
            .zip(&selected[at])
            .filter(|(_, s)| **s)
            .map(|(c, _)| c)
    }

    /// Rows per block for the reductions that merge exactly (counts and extremes), which
    /// may therefore depend on the number of threads: four blocks per thread, few
    /// histograms but enough blocks to share.
    fn exact_band(&self) -> usize {
        self.h.div_ceil(4 * self.threads.max(1))
    }
}

/// Step 1's statistics pixels: the mask eroded away from the outline unless that leaves
/// fewer than a quarter of its `pixels`, and their number. The mask holds at least one
/// pixel (`PixelMask::rasterize` guarantees it), so neither is empty.
pub(crate) fn statistics_pixels(
    mask: &PixelMask,
    pixels: usize,
    border_px: u32,
) -> (Cow<'_, PixelMask>, usize) {
    let eroded = mask.eroded(border_px);
    let eroded_count = eroded.count();
    if border_px > 0 && 4 * eroded_count >= pixels {
        (Cow::Owned(eroded), eroded_count)
    } else {
        (Cow::Borrowed(mask), pixels)
    }
}

/// CMY of each 8-bit code in the blend space.
fn cmy_table(space: ToneSpace) -> [f64; 256] {
    let lin = srgb_to_linear_lut();
    let mut cmy = [0.0f64; 256];
    for (v, c) in cmy.iter_mut().enumerate() {
        *c = match space {
            ToneSpace::LinearLight => 1.0 - lin[v],
            ToneSpace::Encoded => 1.0 - v as f64 / 255.0,
        };
    }
    cmy
}

/// The colour of CMY `c` of the blend space, clamped into the RGB cube.
fn cmy_to_color(c: Vector3<f64>, space: ToneSpace) -> Color {
    let rgb = [1.0 - c[0], 1.0 - c[1], 1.0 - c[2]].map(|v| v.clamp(0.0, 1.0));
    match space {
        ToneSpace::LinearLight => Color::from_linear(rgb),
        ToneSpace::Encoded => Color::from_srgb(rgb),
    }
}

/// The 8-bit colours of the mask's box, row by row, denoised by the bilateral filter when
/// `bilateral` is given (only the mask's pixels are meaningful then).
pub(crate) fn region_rgb(
    image: &RgbImage,
    mask: &PixelMask,
    bilateral: Option<&BilateralParams>,
    threads: usize,
) -> Vec<[u8; 3]> {
    let (w, h) = (mask.width() as usize, mask.height() as usize);
    match bilateral {
        Some(b) => bilateral::filter(image, mask, b, threads),
        None => {
            let raw = image.as_raw();
            let iw = image.width() as usize;
            let mut v = Vec::with_capacity(w * h);
            for y in 0..h {
                let o = 3 * ((y + mask.y0() as usize) * iw + mask.x0() as usize);
                v.extend(
                    raw[o..o + 3 * w]
                        .chunks_exact(3)
                        .map(|c| [c[0], c[1], c[2]]),
                );
            }
            v
        }
    }
}
