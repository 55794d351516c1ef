//! Thread matching (paper section 4.3, "Thread Colors"):
//!
//! `E(t1, t2) = dE00(s1, t1) + dE00(s2, t2) + w max(C(s1, s2) - C(t1, t2), 0)`,
//!
//! minimised by exhaustive search over ordered pairs of distinct threads, `dE00` the
//! CIEDE2000 difference and `C` the WCAG 2 contrast ratio, `w = 10`.
//!
//! The search is exact but fast: `E` separates into a per-thread term for the background
//! (`a_i = dE00(s1, t_i)`), one for the foreground (`b_j = dE00(s2, t_j)`), computed once per
//! catalogue thread, and a non-negative contrast penalty that couples the pair. So
//! `a_i + b_j` is a lower bound of `E(i, j)`: visiting `i` by increasing `a_i` and `j` by
//! increasing `b_j`, a row or the whole search stops as soon as the bound exceeds the best
//! energy found. Pairs whose bound equals the best are still visited, so ties resolve as in
//! the plain double loop: the smallest `(background, foreground)` index pair wins.

use crate::color::{Color, contrast_from_luminance};
use crate::error::Error;
use crate::threads::Catalogue;
use crate::threads::ThreadColor;
use embroider_core::internals::require_range;
use palette::color_difference::Ciede2000;
use palette::{Lab, white_point::D65};

/// Parameters of the pair loss.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct MatchParams {
    /// The weight `w` of the contrast term. Default: 10 (paper section 4.3). Range
    /// `[0, 1000]`.
    pub contrast_weight: f64,
}

impl Default for MatchParams {
    fn default() -> MatchParams {
        MatchParams::DEFAULT
    }
}

embroider_core::setters!(MatchParams {
    with_contrast_weight => contrast_weight: f64,
});

impl MatchParams {
    /// The defaults written on each field.
    pub const DEFAULT: MatchParams = MatchParams {
        contrast_weight: 10.0,
    };

    /// Rejects NaN, negative and absurdly large weights.
    pub fn validate(&self) -> Result<(), Error> {
        require_range("contrast_weight", self.contrast_weight, 0.0, 1000.0)?;
        Ok(())
    }
}

/// The best pair of threads for a two-colour region.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairMatch {
    /// Index of the background thread `t1` (matched to `s1`) in the catalogue.
    pub background: usize,
    /// Index of the foreground thread `t2` (matched to `s2`).
    pub foreground: usize,
    /// The loss `E(t1, t2)`.
    pub energy: f64,
    /// `dE00(s1, t1)`.
    pub delta_e_background: f64,
    /// `dE00(s2, t2)`.
    pub delta_e_foreground: f64,
    /// `C(s1, s2)`, the contrast of the source colours.
    pub contrast_source: f64,
    /// `C(t1, t2)`, the contrast of the threads.
    pub contrast_threads: f64,
}

/// The best thread for a flat region: the nearest in CIEDE2000.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingleMatch {
    /// Index of the thread in the catalogue.
    pub thread: usize,
    /// `dE00(s, t)`, the region's whole loss.
    pub delta_e: f64,
}

/// A catalogue prepared for matching: CIE Lab and relative luminance of every thread,
/// computed once and reused for every region.
#[derive(Debug, Clone)]
pub struct Matcher {
    name: String,
    labs: Vec<Lab<D65, f64>>,
    luminance: Vec<f64>,
}

impl Matcher {
    /// Prepares `catalogue`; fails when it holds no thread.
    pub fn new(catalogue: &Catalogue) -> Result<Matcher, Error> {
        if catalogue.threads.is_empty() {
            return Err(Error::EmptyCatalogue {
                name: catalogue.name.clone(),
            });
        }
        let colors: Vec<Color> = catalogue.threads.iter().map(|t| t.color()).collect();
        Ok(Matcher {
            name: catalogue.name.clone(),
            labs: colors.iter().map(Color::lab).collect(),
            luminance: colors.iter().map(Color::luminance).collect(),
        })
    }

    /// Number of threads.
    pub fn len(&self) -> usize {
        self.labs.len()
    }

    /// Always false: a matcher holds at least one thread.
    pub fn is_empty(&self) -> bool {
        self.labs.is_empty()
    }

    /// The relative luminance of each thread.
    pub fn luminance(&self) -> &[f64] {
        &self.luminance
    }

    /// `dE00(c, t_i)` for every thread `i`.
    pub fn delta_e_to(&self, c: Color) -> Vec<f64> {
        let lab = c.lab();
        self.labs.iter().map(|&t| lab.difference(t)).collect()
    }

    /// The loss of one ordered pair (for reporting and checks).
    pub fn pair_energy(
        &self,
        s1: Color,
        s2: Color,
        background: usize,
        foreground: usize,
        params: &MatchParams,
    ) -> f64 {
        let cs = contrast_from_luminance(s1.luminance(), s2.luminance());
        let ct = contrast_from_luminance(self.luminance[background], self.luminance[foreground]);
        s1.lab().difference(self.labs[background])
            + s2.lab().difference(self.labs[foreground])
            + params.contrast_weight * (cs - ct).max(0.0)
    }

    /// The nearest thread to `s` in CIEDE2000 (ties: the smallest index).
    pub fn best_single(&self, s: Color) -> SingleMatch {
        let d = self.delta_e_to(s);
        let (thread, delta_e) =
            d.iter()
                .copied()
                .enumerate()
                .fold(
                    (0, f64::INFINITY),
                    |best, (i, v)| if v < best.1 { (i, v) } else { best },
                );
        SingleMatch { thread, delta_e }
    }

    /// The ordered pair of distinct threads minimising the paper's `E` for the background
    /// `s1` and foreground `s2`: the exact optimum of the exhaustive search.
    pub fn best_pair(
        &self,
        s1: Color,
        s2: Color,
        params: &MatchParams,
    ) -> Result<PairMatch, Error> {
        params.validate()?;
        if !s1.is_finite() || !s2.is_finite() {
            return Err(Error::NonFiniteColor {
                region: 0,
                which: if s1.is_finite() { "s2" } else { "s1" },
            });
        }
        if self.len() < 2 {
            return Err(Error::TooFewThreads {
                name: self.name.clone(),
                count: self.len(),
            });
        }
        let a = self.delta_e_to(s1);
        let b = self.delta_e_to(s2);
        let cs = contrast_from_luminance(s1.luminance(), s2.luminance());
        let (i, j, energy) = best_pair_in(&a, &b, &self.luminance, cs, params.contrast_weight);
        Ok(PairMatch {
            background: i,
            foreground: j,
            energy,
            delta_e_background: a[i],
            delta_e_foreground: b[j],
            contrast_source: cs,
            contrast_threads: contrast_from_luminance(self.luminance[i], self.luminance[j]),
        })
    }
}

/// The exact minimiser of `a[i] + b[j] + w max(cs - C(l[i], l[j]), 0)` over `i != j`
/// (at least two entries), ties to the smallest `(i, j)`.
pub(crate) fn best_pair_in(
    a: &[f64],
    b: &[f64],
    lum: &[f64],
    cs: f64,
    w: f64,
) -> (usize, usize, f64) {
    let n = a.len();
    let mut ia: Vec<usize> = (0..n).collect();
    ia.sort_by(|&x, &y| a[x].total_cmp(&a[y]).then(x.cmp(&y)));
    let mut jb: Vec<usize> = (0..n).collect();
    jb.sort_by(|&x, &y| b[x].total_cmp(&b[y]).then(x.cmp(&y)));
    let bs: Vec<f64> = jb.iter().map(|&j| b[j]).collect();
    let ls: Vec<f64> = jb.iter().map(|&j| lum[j]).collect();
    let (mut bi, mut bj, mut best) = (usize::MAX, usize::MAX, f64::INFINITY);
    for &i in &ia {
        let ai = a[i];
        if ai + bs[0] > best {
            break;
        }
        let li = lum[i];
        for (k, &j) in jb.iter().enumerate() {
            let bound = ai + bs[k];
            if bound > best {
                break;
            }
            if j == i {
                continue;
            }
            let e = bound + w * (cs - contrast_from_luminance(li, ls[k])).max(0.0);
            if e < best || (e == best && (i, j) < (bi, bj)) {
                (bi, bj, best) = (i, j, e);
            }
        }
    }
    (bi, bj, best)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::threads::Thread;

    fn cat(colors: &[[u8; 3]]) -> Catalogue {
        Catalogue::new(
            "t",
            colors
                .iter()
                .enumerate()
                .map(|(i, &rgb)| Thread {
                    brand: "x".into(),
                    code: i.to_string(),
                    name: i.to_string(),
                    rgb,
                })
                .collect(),
        )
    }

    #[test]
    fn exact_threads_are_found() {
        let c = cat(&[[255, 255, 255], [200, 30, 40], [0, 0, 0], [30, 200, 40]]);
        let m = Matcher::new(&c).unwrap();
        let r = m
            .best_pair(
                Color::from_srgb8([200, 30, 40]),
                Color::from_srgb8([255, 255, 255]),
                &MatchParams::default(),
            )
            .unwrap();
        assert_eq!((r.background, r.foreground), (1, 0));
        assert!(r.energy.abs() < 1e-9);
        assert_eq!(m.best_single(Color::from_srgb8([10, 10, 10])).thread, 2);
    }

    #[test]
    fn same_colours_still_get_two_threads() {
        let c = cat(&[[100, 100, 100], [101, 100, 100], [0, 0, 255]]);
        let m = Matcher::new(&c).unwrap();
        let g = Color::from_srgb8([100, 100, 100]);
        let r = m.best_pair(g, g, &MatchParams::default()).unwrap();
        assert_ne!(r.background, r.foreground);
        assert_eq!(r.background, 0);
    }

    #[test]
    fn contrast_term_can_beat_colour_distance() {
        // s1, s2 have strong contrast; the nearest threads to each are a low-contrast pair.
        let c = cat(&[
            [120, 120, 120],
            [135, 135, 135],
            [20, 20, 20],
            [250, 250, 250],
        ]);
        let m = Matcher::new(&c).unwrap();
        let (s1, s2) = (
            Color::from_srgb8([110, 110, 110]),
            Color::from_srgb8([145, 145, 145]),
        );
        let plain = m
            .best_pair(
                s1,
                s2,
                &MatchParams {
                    contrast_weight: 0.0,
                },
            )
            .unwrap();
        let paper = m.best_pair(s1, s2, &MatchParams::default()).unwrap();
        assert_eq!((plain.background, plain.foreground), (0, 1));
        assert!(paper.contrast_threads >= plain.contrast_threads);
        assert!(paper.energy <= m.pair_energy(s1, s2, 0, 1, &MatchParams::default()));
    }

    #[test]
    fn errors() {
        assert!(matches!(
            Matcher::new(&cat(&[])),
            Err(Error::EmptyCatalogue { .. })
        ));
        let m = Matcher::new(&cat(&[[1, 2, 3]])).unwrap();
        let c = Color::from_srgb8([1, 2, 3]);
        assert!(matches!(
            m.best_pair(c, c, &MatchParams::default()),
            Err(Error::TooFewThreads { .. })
        ));
        let bad = MatchParams {
            contrast_weight: f64::NAN,
        };
        assert!(matches!(m.best_pair(c, c, &bad), Err(Error::Parameter(_))));
        let nan = Color {
            linear: [f64::NAN, 0.0, 0.0],
        };
        let m2 = Matcher::new(&cat(&[[1, 2, 3], [4, 5, 6]])).unwrap();
        assert!(matches!(
            m2.best_pair(nan, c, &MatchParams::default()),
            Err(Error::NonFiniteColor { .. })
        ));
    }
}
