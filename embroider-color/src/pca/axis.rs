//! Steps 3 and 4 of the tone extraction: the PCA's mean, covariance and first principal
//! axis, the projections on it, and the robust end points (histogram quantiles, outlier
//! fences, clipping to the RGB cube).

use super::{BoxPixels, ToneParams, cmy_to_color};
use crate::color::Color;
use crate::par::{self, BLOCK_ROWS};
use nalgebra::{Matrix3, SymmetricEigen, Vector3};

/// Step 3's mean and covariance in CMY of the `sample_pixels` pixels that `sample`
/// holds, accumulated around a shift (the first sample pixel) so that nearly flat regions
/// do not lose their variance to cancellation.
pub(super) fn moments(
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
pub(super) fn principal_axis(cov: &Matrix3<f64>) -> (Vector3<f64>, f64) {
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
pub(super) struct Projection {
    lut: [[f64; 256]; 3],
}

impl Projection {
    pub(super) fn new(axis: &Vector3<f64>, mean: &Vector3<f64>, cmy: &[f64; 256]) -> Projection {
        let mut lut = [[0.0f64; 256]; 3];
        for k in 0..3 {
            for v in 0..256 {
                lut[k][v] = axis[k] * (cmy[v] - mean[k]);
            }
        }
        Projection { lut }
    }

    pub(super) fn at(&self, c: &[u8; 3]) -> f64 {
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
pub(super) struct Ends {
    pub(super) p_lo: f64,
    pub(super) p_hi: f64,
    pub(super) lo: Color,
    pub(super) hi: Color,
    pub(super) outliers: usize,
}

/// Step 4: the extreme inlier projections of the statistics pixels, clipped so that the
/// end colours on the line `mean + p axis` stay inside the RGB cube.
pub(super) fn end_points(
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
