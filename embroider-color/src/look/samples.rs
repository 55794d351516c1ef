//! The region's colours as weighted bins ([`Samples`]) and the predicted error of a thread
//! or a pair on them (the coverage `t` by least squares in linear light, scored in
//! CIEDE2000).

use super::cielab::{ciede2000, lab};

/// Weighted colour samples of a region: bin means in linear light and CIE L\*a\*b\*.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Samples {
    pub(super) lin: Vec<[f64; 3]>,
    pub(super) lab: Vec<[f64; 3]>,
    /// Weights summing to 1.
    pub(super) w: Vec<f64>,
    /// [`LookParams::coverage_noise`](super::LookParams::coverage_noise).
    noise: f64,
}

/// Bins per channel of the fine samples (on the square root of linear light, which is
/// close to perceptually even: bins about 1 to 3 CIEDE2000 wide).
pub(super) const FINE_LEVELS: usize = 32;
/// Bins per channel of the search samples.
pub(super) const SEARCH_LEVELS: usize = 16;
/// Most search samples (the heaviest bins); the fine samples score the finalists.
pub(super) const MAX_SEARCH_SAMPLES: usize = 96;
/// Samples of the refinement passes over the whole palette.
pub(super) const MAX_REFINE_SAMPLES: usize = 32;

impl Samples {
    /// Bins `colors` (linear light; `None` for pixels not taken) at `levels` per channel.
    pub(super) fn binned<'a>(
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
    pub(super) fn heaviest(&self, n: usize) -> Samples {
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

    pub(super) fn len(&self) -> usize {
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
    pub(super) fn axis_order(&self) -> ([f64; 3], [f64; 3], Vec<usize>) {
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
    pub(super) fn weighted_quantile(&self, order: &[usize], q: f64) -> Option<usize> {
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
    pub(super) fn single_error(&self, c_lab: &[f64; 3]) -> f64 {
        self.lab
            .iter()
            .zip(&self.w)
            .map(|(l, w)| w * ciede2000(l, c_lab))
            .sum()
    }

    /// Per-sample predicted error of a pair and its coverage, through `f(k, t, error)`.
    pub(super) fn each_pair_error(
        &self,
        b: &[f64; 3],
        f: &[f64; 3],
        mut out: impl FnMut(usize, f64, f64),
    ) {
        let mix = Mix::new(b, f);
        for (k, c) in self.lin.iter().enumerate() {
            let (t, e) = self.sample_error(k, c, &mix);
            out(k, t, e);
        }
    }

    /// The coverage of sample `k` (linear light `c`) under `mix`, and its error.
    #[inline]
    fn sample_error(&self, k: usize, c: &[f64; 3], mix: &Mix) -> (f64, f64) {
        let t = coverage(c, &mix.b, &mix.d, mix.dd);
        let e = if self.noise > 0.0 && t > 0.0 && t < 1.0 {
            // The sewn coverage misses `t` by about `noise` (most where the lines are
            // half the cloth, none at 0 and 1): the mean error at `t -+ delta`.
            let delta = self.noise * 2.0 * (t * (1.0 - t)).sqrt();
            0.5 * (ciede2000(&self.lab[k], &mix.lab((t - delta).max(0.0)))
                + ciede2000(&self.lab[k], &mix.lab((t + delta).min(1.0))))
        } else {
            ciede2000(&self.lab[k], &mix.lab(t))
        };
        (t, e)
    }

    /// Mean predicted error of a pair (symmetric in `b` and `f`).
    pub(super) fn pair_error(&self, b: &[f64; 3], f: &[f64; 3]) -> f64 {
        self.pair_error_within(b, f, f64::INFINITY)
            .expect("no finite sum exceeds infinity")
    }

    /// [`Samples::pair_error`] when it is at most `bound`, else `None`, found as soon as
    /// the partial sum passes `bound`: its terms are not negative, so a partial sum never
    /// exceeds the whole (in floating point too), and the value returned is bit for bit
    /// the one `pair_error` gives. The search over the whole palette for a thread's best
    /// partner leaves most candidates after a few of its heaviest samples (issue 17).
    pub(super) fn pair_error_within(&self, b: &[f64; 3], f: &[f64; 3], bound: f64) -> Option<f64> {
        let mix = Mix::new(b, f);
        let mut e = 0.0;
        for (k, c) in self.lin.iter().enumerate() {
            e += self.w[k] * self.sample_error(k, c, &mix).1;
            if e > bound {
                return None;
            }
        }
        Some(e)
    }
}

/// The blend `b + t (f - b)` of two threads in linear light.
struct Mix {
    b: [f64; 3],
    d: [f64; 3],
    dd: f64,
}

impl Mix {
    fn new(b: &[f64; 3], f: &[f64; 3]) -> Mix {
        let d = sub3(f, b);
        Mix {
            b: *b,
            d,
            dd: dot3(&d, &d),
        }
    }

    /// CIE L\*a\*b\* of the blend at coverage `t`.
    #[inline]
    fn lab(&self, t: f64) -> [f64; 3] {
        let (b, d) = (&self.b, &self.d);
        lab([b[0] + t * d[0], b[1] + t * d[1], b[2] + t * d[2]])
    }
}

/// The blend of two threads tabulated in CIE L\*a\*b\* at [`BlendTable::STEPS`] + 1
/// coverages, to find the coverage whose colour is nearest a pixel's in CIEDE2000
/// ([`BlendTable::nearest`]).
pub(super) struct BlendTable {
    mix: Mix,
    lab: Vec<[f64; 3]>,
}

impl BlendTable {
    /// Table steps: 1/256 of coverage (then refined by a parabola), far below the sewn
    /// coverage's own error (`cov_mae_img` 0.01 to 0.07).
    pub(super) const STEPS: usize = 256;

    /// The blend of `b` and `f` (linear light).
    pub(super) fn new(b: &[f64; 3], f: &[f64; 3]) -> BlendTable {
        let mix = Mix::new(b, f);
        let lab = (0..=Self::STEPS)
            .map(|i| mix.lab(i as f64 / Self::STEPS as f64))
            .collect();
        BlendTable { mix, lab }
    }

    /// The coverage of `c` by least squares in linear light, not clipped.
    #[inline]
    pub(super) fn projection(&self, c: &[f64; 3]) -> f64 {
        let m = &self.mix;
        projection(c, &m.b, &m.d, m.dd)
    }

    /// The coverage `t` in `[0, 1]` whose blend is nearest colour `c` (linear light;
    /// `c_lab` its L\*a\*b\*) in CIEDE2000: the best of the least-squares coverage and
    /// every 16th entry of the table (CIEDE2000 along a blend can have more than one
    /// dip), a descent from there in halving steps, then the vertex of the parabola
    /// through the best entry and its two neighbours. The least-squares coverage weighs
    /// errors in linear light, where dark colours count for little; the eye (and
    /// `dE00_lin`) does not (docs/color.md, "Coverage by the eye").
    pub(super) fn nearest(&self, c: &[f64; 3], c_lab: &[f64; 3]) -> f64 {
        const COARSE: usize = 16;
        let n = Self::STEPS;
        let m = &self.mix;
        if m.dd <= 1e-12 {
            return 0.0;
        }
        let e = |i: usize| ciede2000(c_lab, &self.lab[i]);
        let mut i = (coverage(c, &m.b, &m.d, m.dd) * n as f64).round() as usize;
        let mut ei = e(i);
        for j in (0..=n).step_by(COARSE) {
            let ej = e(j);
            if ej < ei {
                (i, ei) = (j, ej);
            }
        }
        self.descend(c_lab, i, ei, COARSE / 2)
    }

    /// [`BlendTable::nearest`] from coverage `t`, a guess within a few table steps: a
    /// descent from there one entry at a time, then the parabola.
    pub(super) fn nearest_from(&self, c_lab: &[f64; 3], t: f64) -> f64 {
        if self.mix.dd <= 1e-12 {
            return 0.0;
        }
        let i = (t.clamp(0.0, 1.0) * Self::STEPS as f64).round() as usize;
        self.descend(c_lab, i, ciede2000(c_lab, &self.lab[i]), 1)
    }

    /// From table entry `i` (error `ei`), steps of `step` entries while the error falls,
    /// then of half as many, down to 1; then the vertex of the parabola through the best
    /// entry and its neighbours (whose errors the last steps found).
    fn descend(&self, c_lab: &[f64; 3], mut i: usize, mut ei: f64, mut step: usize) -> f64 {
        let n = Self::STEPS;
        let e = |i: usize| ciede2000(c_lab, &self.lab[i]);
        let (mut left, mut right) = (f64::NAN, f64::NAN);
        while step >= 1 {
            loop {
                if i >= step {
                    let ej = e(i - step);
                    left = ej;
                    if ej < ei {
                        (i, ei) = (i - step, ej);
                        continue;
                    }
                }
                if i + step <= n {
                    let ej = e(i + step);
                    right = ej;
                    if ej < ei {
                        (i, ei) = (i + step, ej);
                        continue;
                    }
                }
                break;
            }
            step /= 2;
        }
        let mut off = 0.0;
        if i > 0 && i < n {
            // At step 1 the loop ended having tried both neighbours of `i`.
            let den = left - 2.0 * ei + right;
            if den > 1e-12 {
                off = (0.5 * (left - right) / den).clamp(-0.5, 0.5);
            }
        }
        ((i as f64 + off) / n as f64).clamp(0.0, 1.0)
    }
}

/// The coverage `t` in `[0, 1]` of `b + t d` that comes closest to `c` in linear light.
#[inline]
pub(super) fn coverage(c: &[f64; 3], b: &[f64; 3], d: &[f64; 3], dd: f64) -> f64 {
    projection(c, b, d, dd).clamp(0.0, 1.0)
}

/// [`coverage`] before clipping to `[0, 1]` (0 when the two threads are one colour).
#[inline]
fn projection(c: &[f64; 3], b: &[f64; 3], d: &[f64; 3], dd: f64) -> f64 {
    if dd <= 1e-12 {
        return 0.0;
    }
    dot3(&sub3(c, b), d) / dd
}

/// `a - b`.
#[inline]
pub(super) fn sub3(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `a . b`, summed in component order.
#[inline]
pub(super) fn dot3(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
