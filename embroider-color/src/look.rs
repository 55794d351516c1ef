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
//!    which is what is sewn), scored in CIEDE2000, averaged with the pixel weights;
//! 3. the search over a palette ([`RegionLook::menu`]): single threads, an all-pairs
//!    search over a shortlist, then alternating refinement over the whole palette;
//! 4. the tone for the chosen pair ([`RegionLook::tone`]), so `alpha = t / b` sews the
//!    amount of each thread that reproduces the picture.
//!
//! Details, measurements and the defaults' evidence: `docs/color.md`.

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

/// Weighted colour samples of a region: bin means in linear light and CIE L\*a\*b\*.
#[derive(Debug, Clone, PartialEq)]
struct Samples {
    lin: Vec<[f64; 3]>,
    lab: Vec<[f64; 3]>,
    /// Weights summing to 1.
    w: Vec<f64>,
    /// [`LookParams::coverage_noise`].
    noise: f64,
}

/// Bins per channel of the fine samples (on the square root of linear light, which is
/// close to perceptually even: bins about 1 to 3 CIEDE2000 wide).
const FINE_LEVELS: usize = 32;
/// Bins per channel of the search samples.
const SEARCH_LEVELS: usize = 16;
/// Most search samples (the heaviest bins); the fine samples score the finalists.
const MAX_SEARCH_SAMPLES: usize = 96;
/// Samples of the refinement passes over the whole palette.
const MAX_REFINE_SAMPLES: usize = 32;

impl Samples {
    /// Bins `colors` (linear light; `None` for pixels not taken) at `levels` per channel.
    fn binned<'a>(
        colors: impl Iterator<Item = &'a [f32; 3]>,
        levels: usize,
        noise: f64,
    ) -> Samples {
        let mut sums = vec![[0.0f64; 4]; levels * levels * levels];
        let q = |v: f32| ((f64::from(v).max(0.0).sqrt() * levels as f64) as usize).min(levels - 1);
        let mut total = 0.0;
        for c in colors {
            let k = (q(c[0]) * levels + q(c[1])) * levels + q(c[2]);
            let s = &mut sums[k];
            s[0] += f64::from(c[0]);
            s[1] += f64::from(c[1]);
            s[2] += f64::from(c[2]);
            s[3] += 1.0;
            total += 1.0;
        }
        let mut out = Samples {
            lin: Vec::new(),
            lab: Vec::new(),
            w: Vec::new(),
            noise,
        };
        for s in sums.iter().filter(|s| s[3] > 0.0) {
            let lin = [s[0] / s[3], s[1] / s[3], s[2] / s[3]];
            out.lin.push(lin);
            out.lab.push(lab(lin));
            out.w.push(s[3] / total);
        }
        out
    }

    /// The `n` heaviest samples (ties by bin order), weights renormalised.
    fn heaviest(&self, n: usize) -> Samples {
        if self.w.len() <= n {
            return self.clone();
        }
        let mut order: Vec<usize> = (0..self.w.len()).collect();
        order.sort_by(|&a, &b| self.w[b].total_cmp(&self.w[a]).then(a.cmp(&b)));
        order.truncate(n);
        order.sort_unstable();
        let total: f64 = order.iter().map(|&k| self.w[k]).sum();
        Samples {
            lin: order.iter().map(|&k| self.lin[k]).collect(),
            lab: order.iter().map(|&k| self.lab[k]).collect(),
            w: order.iter().map(|&k| self.w[k] / total).collect(),
            noise: self.noise,
        }
    }

    fn len(&self) -> usize {
        self.w.len()
    }

    /// The weighted mean and main axis (unit vector; power iteration on the covariance) of
    /// the samples in linear light.
    fn main_axis(&self) -> ([f64; 3], [f64; 3]) {
        let mean: [f64; 3] =
            std::array::from_fn(|c| self.lin.iter().zip(&self.w).map(|(l, w)| w * l[c]).sum());
        let mut cov = [[0.0f64; 3]; 3];
        for (l, w) in self.lin.iter().zip(&self.w) {
            for a in 0..3 {
                for b in 0..3 {
                    cov[a][b] += w * (l[a] - mean[a]) * (l[b] - mean[b]);
                }
            }
        }
        let mut axis = [1.0f64, 1.0, 1.0];
        for _ in 0..100 {
            let v: [f64; 3] = std::array::from_fn(|a| dot3(&cov[a], &axis));
            let n = dot3(&v, &v).sqrt();
            if n <= 1e-15 {
                break;
            }
            axis = v.map(|x| x / n);
        }
        (mean, axis)
    }

    /// The weighted mean and main axis ([`Samples::main_axis`]) and the samples' indices
    /// sorted by their projection on that axis (ties: the smaller index).
    fn axis_order(&self) -> ([f64; 3], [f64; 3], Vec<usize>) {
        let (mean, axis) = self.main_axis();
        let proj = |c: &[f64; 3]| dot3(&sub3(c, &mean), &axis);
        let mut order: Vec<usize> = (0..self.len()).collect();
        order.sort_by(|&a, &b| {
            proj(&self.lin[a])
                .total_cmp(&proj(&self.lin[b]))
                .then(a.cmp(&b))
        });
        (mean, axis, order)
    }

    /// The first sample of `order` at which the cumulative weight reaches `q`, or the
    /// last one (`None` without samples).
    fn weighted_quantile(&self, order: &[usize], q: f64) -> Option<usize> {
        let mut acc = 0.0;
        for &k in order {
            acc += self.w[k];
            if acc >= q {
                return Some(k);
            }
        }
        order.last().copied()
    }

    /// Mean predicted error of one colour.
    fn single_error(&self, c_lab: &[f64; 3]) -> f64 {
        self.lab
            .iter()
            .zip(&self.w)
            .map(|(l, w)| w * ciede2000(l, c_lab))
            .sum()
    }

    /// Per-sample predicted error of a pair and its coverage, through `f(k, t, error)`.
    fn each_pair_error(&self, b: &[f64; 3], f: &[f64; 3], mut out: impl FnMut(usize, f64, f64)) {
        let d = sub3(f, b);
        let dd = dot3(&d, &d);
        let mix = |t: f64| lab([b[0] + t * d[0], b[1] + t * d[1], b[2] + t * d[2]]);
        for (k, c) in self.lin.iter().enumerate() {
            let t = coverage(c, b, &d, dd);
            let e = if self.noise > 0.0 && t > 0.0 && t < 1.0 {
                // The sewn coverage misses `t` by about `noise` (most where the lines are
                // half the cloth, none at 0 and 1): the mean error at `t -+ delta`.
                let delta = self.noise * 2.0 * (t * (1.0 - t)).sqrt();
                0.5 * (ciede2000(&self.lab[k], &mix((t - delta).max(0.0)))
                    + ciede2000(&self.lab[k], &mix((t + delta).min(1.0))))
            } else {
                ciede2000(&self.lab[k], &mix(t))
            };
            out(k, t, e);
        }
    }

    /// Mean predicted error of a pair (symmetric in `b` and `f`).
    fn pair_error(&self, b: &[f64; 3], f: &[f64; 3]) -> f64 {
        let mut e = 0.0;
        self.each_pair_error(b, f, |k, _, d| e += self.w[k] * d);
        e
    }
}

/// The coverage `t` in `[0, 1]` of `b + t d` that comes closest to `c` in linear light.
#[inline]
fn coverage(c: &[f64; 3], b: &[f64; 3], d: &[f64; 3], dd: f64) -> f64 {
    if dd <= 1e-12 {
        return 0.0;
    }
    (dot3(&sub3(c, b), d) / dd).clamp(0.0, 1.0)
}

/// `a - b`.
#[inline]
fn sub3(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `a . b`, summed in component order.
#[inline]
fn dot3(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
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

    /// The best single threads and pairs of `palette` for this region.
    ///
    /// Singles: every thread, on the search samples. Pairs: every pair of a shortlist
    /// (the best singles, the threads nearest to colours spread along the region's main
    /// colour axis, and threads beyond the axis' ends in its direction, since a thread
    /// more saturated than any pixel can reproduce them at partial cover), then
    /// alternating refinement from the best pairs over the whole palette (the best
    /// partner of one thread, then of the other, until neither changes), and the
    /// finalists scored on the fine samples. Pairs are unordered.
    pub fn menu(&self, palette: &PreparedPalette, keep: usize) -> Menu {
        let keep = keep.max(1);
        if palette.is_empty() {
            return Menu {
                pairs: Vec::new(),
                singles: Vec::new(),
            };
        }
        let (by_single, singles) = self.best_singles(palette, keep);
        if palette.len() < 2 {
            return Menu {
                pairs: Vec::new(),
                singles,
            };
        }
        let scored = self.scored_shortlist(palette, &by_single);
        let mut pairs: Vec<LookOption> = self
            .finalists(palette, &scored)
            .into_iter()
            .filter(|(i, j)| i != j)
            .map(|(i, j)| LookOption {
                background: i,
                foreground: Some(j),
                error: self.fine.pair_error(&palette.lin[i], &palette.lin[j]),
            })
            .collect();
        sort_options(&mut pairs);
        pairs.truncate(keep);
        Menu { pairs, singles }
    }

    /// Every thread of `palette` ranked by its error on the search samples (ties: the
    /// smaller index), and the best `keep` singles on the fine samples (chosen among the
    /// best `max(keep, 4)` of that ranking).
    fn best_singles(
        &self,
        palette: &PreparedPalette,
        keep: usize,
    ) -> (Vec<usize>, Vec<LookOption>) {
        let singles: Vec<f64> = palette
            .lab
            .iter()
            .map(|l| self.search.single_error(l))
            .collect();
        let mut by_single: Vec<usize> = (0..palette.len()).collect();
        by_single.sort_by(|&a, &b| singles[a].total_cmp(&singles[b]).then(a.cmp(&b)));
        let mut menu_singles: Vec<LookOption> = by_single
            .iter()
            .take(keep.max(4))
            .map(|&i| LookOption {
                background: i,
                foreground: None,
                error: self.fine.single_error(&palette.lab[i]),
            })
            .collect();
        sort_options(&mut menu_singles);
        menu_singles.truncate(keep);
        (by_single, menu_singles)
    }

    /// Every pair of the [shortlist](Self::shortlist) with its error on the search samples,
    /// as `(error, i, j)` with `i < j`, best first, without repeats.
    fn scored_shortlist(
        &self,
        palette: &PreparedPalette,
        by_single: &[usize],
    ) -> Vec<(f64, usize, usize)> {
        let short = self.shortlist(palette, by_single);
        let mut scored: Vec<(f64, usize, usize)> = Vec::new();
        for (a, &i) in short.iter().enumerate() {
            for &j in &short[a + 1..] {
                let e = self.search.pair_error(&palette.lin[i], &palette.lin[j]);
                scored.push((e, i.min(j), i.max(j)));
            }
        }
        scored.sort_by(|a, b| a.0.total_cmp(&b.0).then((a.1, a.2).cmp(&(b.1, b.2))));
        scored.dedup_by(|a, b| (a.1, a.2) == (b.1, b.2));
        scored
    }

    /// The pairs to score on the fine samples: the best 12 of `scored` and, by alternating
    /// refinement over the whole palette, the best partner of one thread, then of the
    /// other, from each of the best 3, until neither changes (4 rounds at most). Sorted,
    /// without repeats.
    fn finalists(
        &self,
        palette: &PreparedPalette,
        scored: &[(f64, usize, usize)],
    ) -> Vec<(usize, usize)> {
        let mut finalists: Vec<(usize, usize)> =
            scored.iter().take(12).map(|s| (s.1, s.2)).collect();
        for &(_, i0, j0) in scored.iter().take(3) {
            let (mut i, mut j) = (i0, j0);
            for _ in 0..4 {
                let j2 = self.best_partner(palette, i, j);
                let i2 = self.best_partner(palette, j2, i);
                if (i2, j2) == (i, j) {
                    break;
                }
                (i, j) = (i2, j2);
            }
            finalists.push((i.min(j), i.max(j)));
        }
        finalists.sort_unstable();
        finalists.dedup();
        finalists
    }

    /// The thread of `palette` (other than `fixed`) that pairs best with `fixed` on the
    /// refinement samples; `current` wins ties.
    fn best_partner(&self, palette: &PreparedPalette, fixed: usize, current: usize) -> usize {
        let f = &palette.lin[fixed];
        let mut best = (self.refine.pair_error(f, &palette.lin[current]), current);
        for (k, c) in palette.lin.iter().enumerate() {
            if k == fixed || k == current {
                continue;
            }
            let e = self.refine.pair_error(f, c);
            if e < best.0 {
                best = (e, k);
            }
        }
        best.1
    }

    /// The shortlist of [`RegionLook::menu`], sorted and without repeats.
    fn shortlist(&self, palette: &PreparedPalette, by_single: &[usize]) -> Vec<usize> {
        let budget = self.params.shortlist;
        let mut out: Vec<usize> = by_single.iter().take(budget / 4).copied().collect();
        let s = &self.search;
        // Anchor colours: samples at weighted quantiles along the axis.
        let (_, _, order) = s.axis_order();
        let anchors: Vec<usize> = [0.02, 0.15, 0.35, 0.5, 0.65, 0.85, 0.98]
            .iter()
            .filter_map(|&q| s.weighted_quantile(&order, q))
            .collect();
        let per_anchor = (budget / 4 / anchors.len()).max(2);
        for &k in &anchors {
            let mut near: Vec<(f64, usize)> = palette
                .lab
                .iter()
                .enumerate()
                .map(|(i, l)| (ciede2000(&s.lab[k], l), i))
                .collect();
            near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            out.extend(near.iter().take(per_anchor).map(|x| x.1));
        }
        // Beyond each end: threads seen from the opposite end in the axis' direction
        // (smallest angle), which mixed at partial cover reproduce the end's pixels.
        let lo = s.lin[anchors[0]];
        let hi = s.lin[anchors[anchors.len() - 1]];
        let per_end = (budget / 4).max(2);
        for (from, to) in [(lo, hi), (hi, lo)] {
            let dir = sub3(&to, &from);
            let dn = dot3(&dir, &dir).sqrt();
            if dn <= 1e-9 {
                continue;
            }
            let mut ranked: Vec<(f64, usize)> = palette
                .lin
                .iter()
                .enumerate()
                .filter_map(|(i, c)| {
                    let v = sub3(c, &from);
                    let along = dot3(&v, &dir) / dn;
                    if along < 0.5 * dn {
                        return None;
                    }
                    let vn = dot3(&v, &v).sqrt();
                    Some((1.0 - along / vn.max(1e-12), i))
                })
                .collect();
            ranked.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            out.extend(ranked.iter().take(per_end).map(|x| x.1));
        }
        // Fill up with the next best singles.
        out.sort_unstable();
        out.dedup();
        for &i in by_single {
            if out.len() >= budget {
                break;
            }
            if out.binary_search(&i).is_err() {
                let at = out.binary_search(&i).unwrap_or_else(|p| p);
                out.insert(at, i);
            }
        }
        out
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

    /// The share `t` of `fg` over `bg` at every pixel: the coverage that reproduces the
    /// pixel's (denoised, blurred) colour with the two threads mixed in linear light,
    /// clipped to `[0, 1]`. The grid has the layout of
    /// [`RegionTone::tone`](crate::RegionTone::tone) (pixel units, the region's box plus
    /// 2 nodes on every side, a ring of neighbour means, NaN beyond). The mean `t` is
    /// [`Prediction::foreground_share`].
    pub fn tone(&self, bg: Color, fg: Color) -> ScalarGrid {
        let b = bg.linear;
        let d = sub3(&fg.linear, &b);
        let dd = dot3(&d, &d);
        let tone_of = |c: &[f32; 3]| coverage(&c.map(f64::from), &b, &d, dd);
        let threads = par::threads_for(self.mask.width() as usize * self.mask.height() as usize);
        tone_grid(&self.mask, threads, |k| tone_of(&self.colors[k]))
    }
}

fn sort_options(v: &mut [LookOption]) {
    v.sort_by(|a, b| {
        a.error
            .total_cmp(&b.error)
            .then((a.background, a.foreground).cmp(&(b.background, b.foreground)))
    });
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

/// A Gaussian blur of `colors` (the mask's box) restricted to the mask: only mask pixels
/// enter the averages, and each is divided by the blurred mask weight, so colours never
/// leak across the outline. Three passes of a box filter in each direction (running sums,
/// linear time whatever the radius) approximate the Gaussian of standard deviation
/// `sigma`: for a box of width `2r + 1`, three passes have variance `((2r + 1)^2 - 1) / 4`.
fn masked_blur(colors: &[[f32; 3]], mask: &PixelMask, sigma: f64) -> Vec<[f32; 3]> {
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

/// CIE L\*a\*b\* (D65) of a linear-light sRGB colour, as `palette` computes it (the sRGB
/// primaries' matrix to XYZ, then the CIE 1976 formulas).
pub(crate) fn lab(c: [f64; 3]) -> [f64; 3] {
    let [r, g, b] = c;
    let x = 0.4124564 * r + 0.3575761 * g + 0.1804375 * b;
    let y = 0.2126729 * r + 0.7151522 * g + 0.0721750 * b;
    let z = 0.0193339 * r + 0.1191920 * g + 0.9503041 * b;
    let f = |t: f64| {
        const E: f64 = 216.0 / 24389.0;
        const K: f64 = 24389.0 / 27.0;
        if t > E {
            t.cbrt()
        } else {
            (K * t + 16.0) / 116.0
        }
    };
    let (fx, fy, fz) = (f(x / 0.95047), f(y), f(z / 1.08883));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

/// CIEDE2000 (Sharma, Wu and Dalal 2005) between two L\*a\*b\* colours, written out so the
/// search runs on precomputed Lab values (checked against `palette`'s in the tests).
pub(crate) fn ciede2000(p: &[f64; 3], q: &[f64; 3]) -> f64 {
    use std::f64::consts::PI;
    const P25_7: f64 = 6_103_515_625.0; // 25^7
    let (l1, a1, b1) = (p[0], p[1], p[2]);
    let (l2, a2, b2) = (q[0], q[1], q[2]);
    let c1 = a1.hypot(b1);
    let c2 = a2.hypot(b2);
    let cb = 0.5 * (c1 + c2);
    let cb7 = cb.powi(7);
    let g = 0.5 * (1.0 - (cb7 / (cb7 + P25_7)).sqrt());
    let a1p = (1.0 + g) * a1;
    let a2p = (1.0 + g) * a2;
    let c1p = a1p.hypot(b1);
    let c2p = a2p.hypot(b2);
    let hue = |b: f64, a: f64| {
        if a == 0.0 && b == 0.0 {
            0.0
        } else {
            let h = b.atan2(a);
            if h < 0.0 { h + 2.0 * PI } else { h }
        }
    };
    let h1p = hue(b1, a1p);
    let h2p = hue(b2, a2p);
    let dl = l2 - l1;
    let dc = c2p - c1p;
    let cc = c1p * c2p;
    let dh = if cc == 0.0 {
        0.0
    } else {
        let d = h2p - h1p;
        if d > PI {
            d - 2.0 * PI
        } else if d < -PI {
            d + 2.0 * PI
        } else {
            d
        }
    };
    let dhh = 2.0 * cc.sqrt() * (0.5 * dh).sin();
    let lbp = 0.5 * (l1 + l2);
    let cbp = 0.5 * (c1p + c2p);
    let hbp = if cc == 0.0 {
        h1p + h2p
    } else if (h1p - h2p).abs() <= PI {
        0.5 * (h1p + h2p)
    } else if h1p + h2p < 2.0 * PI {
        0.5 * (h1p + h2p + 2.0 * PI)
    } else {
        0.5 * (h1p + h2p - 2.0 * PI)
    };
    let deg = PI / 180.0;
    let t = 1.0 - 0.17 * (hbp - 30.0 * deg).cos()
        + 0.24 * (2.0 * hbp).cos()
        + 0.32 * (3.0 * hbp + 6.0 * deg).cos()
        - 0.20 * (4.0 * hbp - 63.0 * deg).cos();
    let x = (hbp / deg - 275.0) / 25.0;
    let dtheta = 30.0 * deg * (-x * x).exp();
    let cbp7 = cbp.powi(7);
    let rc = 2.0 * (cbp7 / (cbp7 + P25_7)).sqrt();
    let l50 = (lbp - 50.0) * (lbp - 50.0);
    let sl = 1.0 + 0.015 * l50 / (20.0 + l50).sqrt();
    let sc = 1.0 + 0.045 * cbp;
    let sh = 1.0 + 0.015 * cbp * t;
    let rt = -(2.0 * dtheta).sin() * rc;
    let (fl, fc, fh) = (dl / sl, dc / sc, dhh / sh);
    (fl * fl + fc * fc + fh * fh + rt * fc * fh).max(0.0).sqrt()
}

#[cfg(test)]
mod tests {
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
        assert!(
            (ciede2000(&[50.0, 2.6772, -79.7751], &[50.0, 0.0, -82.7485]) - 2.0425).abs() < 1e-4
        );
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
            let (img, _) = blend(c1, c2, 64, 24);
            let look = RegionLook::new(
                &img,
                &square(0.0, 0.0, 64.0, 24.0),
                &ToneParams::default(),
                &LookParams::default(),
            )
            .unwrap();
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
}
