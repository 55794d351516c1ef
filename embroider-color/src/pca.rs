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
use crate::par::{self, BLOCK_ROWS};
use embroider_core::internals::{require_positive, require_range};
use embroider_core::{GridSpec, Region, ScalarGrid, pt};
use image::RgbImage;
use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use std::borrow::Cow;
use std::ops::Range;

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

/// Step 3's mean and covariance in CMY of the `sample_pixels` pixels that `sample`
/// holds, accumulated around a shift (the first sample pixel) so that nearly flat regions
/// do not lose their variance to cancellation.
fn moments(
    px: &BoxPixels<'_>,
    sample: &[bool],
    sample_pixels: usize,
    cmy: &[f64; 256],
) -> (Vector3<f64>, Matrix3<f64>) {
    let first = (0..px.w * px.h).find(|&k| sample[k]).unwrap_or(0);
    let shift = px.rgb[first].map(|v| cmy[usize::from(v)]);
    let mut shifted = [[0.0f64; 256]; 3];
    for k in 0..3 {
        for v in 0..256 {
            shifted[k][v] = cmy[v] - shift[k];
        }
    }
    let mut m = [0.0f64; 9];
    let parts = par::map_blocks(px.h, BLOCK_ROWS, px.threads, |rows| {
        let mut m = [0.0f64; 9];
        for c in px.selected(sample, rows) {
            let (x, y, z) = (
                shifted[0][usize::from(c[0])],
                shifted[1][usize::from(c[1])],
                shifted[2][usize::from(c[2])],
            );
            m[0] += x;
            m[1] += y;
            m[2] += z;
            m[3] += x * x;
            m[4] += x * y;
            m[5] += x * z;
            m[6] += y * y;
            m[7] += y * z;
            m[8] += z * z;
        }
        m
    });
    for part in &parts {
        for (a, b) in m.iter_mut().zip(part) {
            *a += b;
        }
    }
    let n = sample_pixels as f64;
    let mean_d = Vector3::new(m[0], m[1], m[2]) / n;
    let second = Matrix3::new(m[3], m[4], m[5], m[4], m[6], m[7], m[5], m[7], m[8]) / n;
    let cov = second - mean_d * mean_d.transpose();
    (Vector3::from(shift) + mean_d, cov)
}

/// Step 3's first principal axis of `cov` (a unit vector, its largest component
/// positive so that the sign is deterministic) and the share of the variance along it.
fn principal_axis(cov: &Matrix3<f64>) -> (Vector3<f64>, f64) {
    let eig = SymmetricEigen::new(*cov);
    let (imax, &lmax) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1).then(b.0.cmp(&a.0)))
        .unwrap_or((0, &0.0));
    let trace: f64 = eig.eigenvalues.iter().map(|l| l.max(0.0)).sum();
    let explained_variance = if trace > 0.0 {
        (lmax.max(0.0) / trace).min(1.0)
    } else {
        0.0
    };
    let mut axis: Vector3<f64> = eig.eigenvectors.column(imax).into_owned();
    if !(axis.norm() > 0.5) {
        axis = Vector3::new(1.0, 1.0, 1.0);
    }
    axis = axis.normalize();
    // Deterministic sign: the largest component positive.
    let big = (0..3).max_by(|&a, &b| axis[a].abs().total_cmp(&axis[b].abs()).then(b.cmp(&a)));
    if axis[big.unwrap_or(0)] < 0.0 {
        axis = -axis;
    }
    (axis, explained_variance)
}

/// Step 4's projections `p = (c - mean) . axis` of 8-bit colours, by per-channel tables.
struct Projection {
    lut: [[f64; 256]; 3],
}

impl Projection {
    fn new(axis: &Vector3<f64>, mean: &Vector3<f64>, cmy: &[f64; 256]) -> Projection {
        let mut lut = [[0.0f64; 256]; 3];
        for k in 0..3 {
            for v in 0..256 {
                lut[k][v] = axis[k] * (cmy[v] - mean[k]);
            }
        }
        Projection { lut }
    }

    fn at(&self, c: &[u8; 3]) -> f64 {
        self.lut[0][usize::from(c[0])]
            + self.lut[1][usize::from(c[1])]
            + self.lut[2][usize::from(c[2])]
    }

    /// The a-priori range of the projections: the sums of the tables' extremes.
    fn range(&self) -> (f64, f64) {
        (0..3).fold((0.0, 0.0), |(lo, hi), k| {
            let (mn, mx) = self.lut[k]
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                    (a.min(v), b.max(v))
                });
            (lo + mn, hi + mx)
        })
    }
}

/// Step 4's end points: projections `p_lo <= p_hi` and their colours, and the number of
/// statistics pixels rejected as outliers.
struct Ends {
    p_lo: f64,
    p_hi: f64,
    lo: Color,
    hi: Color,
    outliers: usize,
}

/// Step 4: the extreme inlier projections of the statistics pixels, clipped so that the
/// end colours on the line `mean + p axis` stay inside the RGB cube.
fn end_points(
    px: &BoxPixels<'_>,
    sample: &[bool],
    sample_pixels: usize,
    proj: &Projection,
    (mean, axis): (&Vector3<f64>, &Vector3<f64>),
    params: &ToneParams,
) -> Ends {
    let (f_lo, f_hi) = fences(px, sample, sample_pixels, proj, params);
    let (p_lo, p_hi, outliers) = inlier_range(px, sample, proj, f_lo, f_hi);
    let (p_lo, p_hi) = clip_to_cube(p_lo, p_hi, mean, axis);
    Ends {
        p_lo,
        p_hi,
        lo: cmy_to_color(mean + axis * p_lo, params.space),
        hi: cmy_to_color(mean + axis * p_hi, params.space),
        outliers,
    }
}

/// Bins of the histogram of the projections.
const BINS: usize = 1 << 16;

/// Step 4's outlier fences: the core between the `q` and `1 - q` quantiles of the
/// projections, widened by `m` core widths on each side. The quantiles come from a fine
/// histogram of the projections ([`BINS`] bins over their a-priori range, about 3e-5
/// wide in CMY units); the end points themselves are exact projections of pixels.
fn fences(
    px: &BoxPixels<'_>,
    sample: &[bool],
    sample_pixels: usize,
    proj: &Projection,
    params: &ToneParams,
) -> (f64, f64) {
    let (lo_b, hi_b) = proj.range();
    let scale = if hi_b > lo_b {
        (BINS - 1) as f64 / (hi_b - lo_b)
    } else {
        0.0
    };
    let hist = histogram(px, sample, |c| {
        (((proj.at(c) - lo_b) * scale) as usize).min(BINS - 1)
    });
    let last = sample_pixels - 1;
    let lo_rank = ((params.outlier_quantile * last as f64).floor() as usize).min(last);
    let hi_rank =
        (((1.0 - params.outlier_quantile) * last as f64).ceil() as usize).clamp(lo_rank, last);
    let edge = |b: usize| lo_b + b as f64 / scale.max(f64::MIN_POSITIVE);
    let (q_lo, q_hi) = if scale > 0.0 {
        (
            edge(quantile_bin(&hist, lo_rank)),
            edge(quantile_bin(&hist, hi_rank) + 1),
        )
    } else {
        (0.0, 0.0)
    };
    let width = q_hi - q_lo;
    (
        q_lo - params.outlier_margin * width,
        q_hi + params.outlier_margin * width,
    )
}

/// The counts of the statistics pixels per bin (`bin_of` their colour).
fn histogram(
    px: &BoxPixels<'_>,
    sample: &[bool],
    bin_of: impl Fn(&[u8; 3]) -> usize + Sync,
) -> Vec<u32> {
    let mut hist = vec![0u32; BINS];
    for part in par::map_blocks(px.h, px.exact_band(), px.threads, |rows| {
        let mut hist = vec![0u32; BINS];
        for c in px.selected(sample, rows) {
            hist[bin_of(c)] += 1;
        }
        hist
    }) {
        for (a, b) in hist.iter_mut().zip(part) {
            *a += b;
        }
    }
    hist
}

/// The bin of `hist` that holds the value of rank `rank` (from 0).
fn quantile_bin(hist: &[u32], rank: usize) -> usize {
    let mut acc = 0usize;
    for (b, &c) in hist.iter().enumerate() {
        acc += c as usize;
        if acc > rank {
            return b;
        }
    }
    BINS - 1
}

/// The extreme projections of the statistics pixels within the fences `f_lo..=f_hi`
/// (both 0 when none is), and the number outside.
fn inlier_range(
    px: &BoxPixels<'_>,
    sample: &[bool],
    proj: &Projection,
    f_lo: f64,
    f_hi: f64,
) -> (f64, f64, usize) {
    let (mut p_lo, mut p_hi, mut outliers) = (f64::INFINITY, f64::NEG_INFINITY, 0usize);
    for (lo, hi, out) in par::map_blocks(px.h, px.exact_band(), px.threads, |rows| {
        let (mut lo, mut hi, mut out) = (f64::INFINITY, f64::NEG_INFINITY, 0usize);
        for c in px.selected(sample, rows) {
            let p = proj.at(c);
            if p < f_lo || p > f_hi {
                out += 1;
            } else {
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        (lo, hi, out)
    }) {
        p_lo = p_lo.min(lo);
        p_hi = p_hi.max(hi);
        outliers += out;
    }
    if p_lo > p_hi {
        (p_lo, p_hi) = (0.0, 0.0);
    }
    (p_lo, p_hi, outliers)
}

/// Keeps the end colours inside the RGB cube: clips the parameter range to where the line
/// `mean + p axis` stays in `[0, 1]^3` (the mean is inside, so the range holds 0).
fn clip_to_cube(
    mut p_lo: f64,
    mut p_hi: f64,
    mean: &Vector3<f64>,
    axis: &Vector3<f64>,
) -> (f64, f64) {
    for k in 0..3 {
        if axis[k].abs() > 1e-12 {
            let (a, b) = ((0.0 - mean[k]) / axis[k], (1.0 - mean[k]) / axis[k]);
            p_lo = p_lo.max(a.min(b));
            p_hi = p_hi.min(a.max(b));
        }
    }
    if p_hi < p_lo {
        p_lo = 0.0;
        p_hi = 0.0;
    }
    (p_lo, p_hi)
}

/// How a pixel's tone `t` follows from its projection `p`.
#[derive(Debug, Clone, Copy)]
enum ToneRule {
    /// A flat region: `t = 0`.
    Flat,
    /// `t = (p - p_lo) / (p_hi - p_lo)`, exactly 0 at the pixels that define `p_lo`;
    /// `inv` is `1 / (p_hi - p_lo)`.
    FromLo { p_lo: f64, inv: f64 },
    /// `t = (p_hi - p) / (p_hi - p_lo)`, when the far end is the background.
    FromHi { p_hi: f64, inv: f64 },
}

impl ToneRule {
    /// `t` of the pixel of colour `c`, clamped to `[0, 1]`.
    fn t(&self, proj: &Projection, c: &[u8; 3]) -> f64 {
        match *self {
            ToneRule::Flat => 0.0,
            ToneRule::FromLo { p_lo, inv } => ((proj.at(c) - p_lo) * inv).clamp(0.0, 1.0),
            ToneRule::FromHi { p_hi, inv } => ((p_hi - proj.at(c)) * inv).clamp(0.0, 1.0),
        }
    }
}

/// Steps 5 and 6's outcome: the background, the foreground (none for a flat region),
/// the mean `t` over the region and its rule.
struct Layers {
    s1: Color,
    s2: Option<Color>,
    foreground_share: f64,
    rule: ToneRule,
}

impl Layers {
    /// Step 5: a flat region is one colour, its mean, with `t = 0`.
    fn flat(mean: Color) -> Layers {
        Layers {
            s1: mean,
            s2: None,
            foreground_share: 0.0,
            rule: ToneRule::Flat,
        }
    }
}

/// Step 6: the end whose colour dominates the region's `pixels` pixels (those `inside`
/// holds; mean `t <= 0.5`) is the background `s1`, the other the foreground `s2`.
fn two_layers(
    px: &BoxPixels<'_>,
    inside: &[bool],
    pixels: usize,
    proj: &Projection,
    ends: &Ends,
) -> Layers {
    let inv = 1.0 / (ends.p_hi - ends.p_lo);
    let rising = ToneRule::FromLo {
        p_lo: ends.p_lo,
        inv,
    };
    let parts = par::map_blocks(px.h, BLOCK_ROWS, px.threads, |rows| {
        px.selected(inside, rows)
            .map(|c| rising.t(proj, c))
            .sum::<f64>()
    });
    let share = parts.iter().sum::<f64>() / pixels as f64;
    if share > 0.5 {
        // The far end dominates: it becomes the background s1 and t flips, computed
        // from that end so that its pixels get exactly 0.
        Layers {
            s1: ends.hi,
            s2: Some(ends.lo),
            foreground_share: 1.0 - share,
            rule: ToneRule::FromHi {
                p_hi: ends.p_hi,
                inv,
            },
        }
    } else {
        Layers {
            s1: ends.lo,
            s2: Some(ends.hi),
            foreground_share: share,
            rule: rising,
        }
    }
}

/// The tone grid of `mask` (see [`RegionTone::tone`]): the box plus 2 nodes on every
/// side, node `(i, j)` at the centre of box pixel `(i - 2, j - 2)`, the mask's nodes
/// holding `tone(k)` of box pixel `k` (row-major) and the ring around them the mean of
/// their neighbours ([`tone_row`]).
pub(crate) fn tone_grid(
    mask: &PixelMask,
    threads: usize,
    tone: impl Fn(usize) -> f64 + Sync,
) -> ScalarGrid {
    let (w, h) = (mask.width() as usize, mask.height() as usize);
    let (gw, gh) = (w + 4, h + 4);
    // Every node is written here, so the grid starts as zeros (untouched pages, filled by
    // the threads that write them).
    let mut values = vec![0.0f64; gw * gh];
    // The mask padded by 2 on every side, in grid layout.
    let mut pad = vec![false; gw * gh];
    for (y, row) in mask.inside().chunks_exact(w).enumerate() {
        pad[(y + 2) * gw + 2..(y + 2) * gw + 2 + w].copy_from_slice(row);
    }
    par::map_blocks_mut(&mut values, gw, gh, BLOCK_ROWS, threads, |rows, g| {
        for (gy, g) in rows.zip(g.chunks_exact_mut(gw)) {
            tone_row(g, gy, &pad, gw, |gx, gy| tone((gy - 2) * w + gx - 2));
        }
    });
    let spec = GridSpec {
        origin: pt(f64::from(mask.x0()) - 1.5, f64::from(mask.y0()) - 1.5),
        spacing: 1.0,
        nx: gw,
        ny: gh,
    };
    ScalarGrid { spec, values }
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

/// Grid row `gy` of the tone (node `(gx, gy)` is box pixel `(gx - 2, gy - 2)`; `pad` is
/// the mask in grid layout, false on the 2-node margin): mask nodes hold `t` of their
/// pixel (`tone(gx, gy)`), the ring of nodes just outside the mask the mean of their
/// 8-neighbours in the mask (so bilinear lookups reach the outline), every other node NaN.
/// The neighbours are summed in a fixed order, so every node is a function of the input
/// alone.
fn tone_row(g: &mut [f64], gy: usize, pad: &[bool], gw: usize, tone: impl Fn(usize, usize) -> f64) {
    let gh = pad.len() / gw;
    // The outermost rows and columns have no mask neighbour (the margin is 2 nodes wide).
    if gy == 0 || gy + 1 >= gh {
        g.fill(f64::NAN);
        return;
    }
    let (up, row, down) = (
        &pad[(gy - 1) * gw..gy * gw],
        &pad[gy * gw..(gy + 1) * gw],
        &pad[(gy + 1) * gw..(gy + 2) * gw],
    );
    for (gx, o) in g.iter_mut().enumerate() {
        if row[gx] {
            *o = tone(gx, gy);
            continue;
        }
        *o = f64::NAN;
        if gx == 0 || gx + 1 >= gw {
            continue;
        }
        let near = [
            (up[gx - 1], gx - 1, gy - 1),
            (up[gx], gx, gy - 1),
            (up[gx + 1], gx + 1, gy - 1),
            (row[gx - 1], gx - 1, gy),
            (row[gx + 1], gx + 1, gy),
            (down[gx - 1], gx - 1, gy + 1),
            (down[gx], gx, gy + 1),
            (down[gx + 1], gx + 1, gy + 1),
        ];
        if near.iter().any(|n| n.0) {
            let (mut s, mut c) = (0.0, 0u32);
            for &(inside, nx, ny) in &near {
                if inside {
                    s += tone(nx, ny);
                    c += 1;
                }
            }
            *o = s / f64::from(c);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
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
            let bits = |t: &RegionTone| -> Vec<u64> {
                t.tone.values.iter().map(|v| v.to_bits()).collect()
            };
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
            let bits = |t: &RegionTone| -> Vec<u64> {
                t.tone.values.iter().map(|v| v.to_bits()).collect()
            };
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
}
