//! The design-level thread budget: a machine holds about 10 threads (paper section 3, "can
//! typically load only up to 10 colors"), so the regions' threads are chosen jointly so the
//! whole design uses at most `max_threads` distinct threads.
//!
//! Problem: choose a set `S` of at most `K` threads minimising
//! `F(S) = sum_r w_r min E_r(t1, t2)` over ordered distinct pairs in `S` (two-colour regions)
//! or `min dE00(s, t)` over `S` (flat regions). With flat regions only this is the k-median
//! problem, which is NP-hard, so the search is a deterministic heuristic:
//!
//! 1. every region's unconstrained optimum (the exact pair search of [`Matcher`]); if the
//!    union `U` of their threads fits the budget, that is the answer (loss 0);
//! 2. a candidate pool: `U` plus, per region, the `candidates` threads nearest to each of its
//!    colours;
//! 3. greedy drop: starting from `S = U`, remove the thread whose removal raises `F` least,
//!    until `|S| = K` (ties: the smallest thread index);
//! 4. swap local search: try replacing each thread of `S` by each pool thread outside it,
//!    apply the best improving swap, repeat until none improves or `max_rounds` is reached.
//!
//! The result reports `F` with the budget and the unconstrained total, their difference
//! being the loss the budget costs.

use crate::color::Color;
use crate::error::Error;
use crate::matching::{MatchParams, Matcher};
use crate::pca::RegionTone;
use crate::threads::{Catalogue, Thread};
use embroider_core::internals::{require_positive, require_range};

mod choose;
mod problem;
mod search;

pub use choose::choose_threads;
use problem::{Problem, candidate_pool, delta_e_tables};
use search::search_pool;

/// The colours of one region, as the budget sees them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RegionColors {
    /// Background colour `s1`.
    pub s1: Color,
    /// Foreground colour `s2`; `None` for a flat region (one thread).
    pub s2: Option<Color>,
    /// Weight of the region's loss in the design total (1, or the region's area to favour
    /// large regions). Must be positive.
    pub weight: f64,
}

impl From<&RegionTone> for RegionColors {
    fn from(t: &RegionTone) -> Self {
        RegionColors {
            s1: t.s1,
            s2: t.s2,
            weight: 1.0,
        }
    }
}

/// Where threads come from.
#[derive(Debug, Clone, Copy)]
pub enum ThreadSource<'a> {
    /// A thread catalogue (a machine chart or a user palette).
    Catalogue(&'a Catalogue),
    /// No catalogue: the extracted colours themselves, for formats that store RGB. The
    /// budget still applies, merging similar colours when the design has too many.
    Exact,
}

/// Parameters of the design-level assignment.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct BudgetParams {
    /// The pair loss. Default: [`MatchParams::default`] (w = 10, paper section 4.3).
    pub matching: MatchParams,
    /// Most distinct threads in the design. Default: 10 (paper section 3). At least 1, and
    /// at least 2 when a region has two colours.
    pub max_threads: usize,
    /// Pool threads per region colour for the local search. Default: 8.
    pub candidates: usize,
    /// Most rounds of swap search. Default: 100.
    pub max_rounds: usize,
}

impl Default for BudgetParams {
    fn default() -> BudgetParams {
        BudgetParams::DEFAULT
    }
}

embroider_core::setters!(BudgetParams {
    with_matching => matching: MatchParams,
    with_max_threads => max_threads: usize,
    with_candidates => candidates: usize,
    with_max_rounds => max_rounds: usize,
});

impl BudgetParams {
    /// The defaults written on each field.
    pub const DEFAULT: BudgetParams = BudgetParams {
        matching: MatchParams::DEFAULT,
        max_threads: 10,
        candidates: 8,
        max_rounds: 100,
    };

    /// Rejects a zero budget or pool and invalid matching weights.
    pub fn validate(&self) -> Result<(), Error> {
        self.matching.validate()?;
        require_range("max_threads", self.max_threads as f64, 1.0, 65535.0)?;
        require_range("candidates", self.candidates as f64, 1.0, 65535.0)?;
        Ok(())
    }
}

/// The threads of one region.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RegionThreads {
    /// Index of the background thread in [`ThreadAssignment::catalogue`].
    pub background: usize,
    /// Index of the foreground thread, `None` for a flat region.
    pub foreground: Option<usize>,
    /// The region's loss `E` with these threads (unweighted).
    pub energy: f64,
    /// The region's loss with its unconstrained optimum (unweighted).
    pub unconstrained_energy: f64,
}

/// Threads for a whole design.
#[derive(Debug, Clone, PartialEq)]
pub struct ThreadAssignment {
    /// The catalogue the indices refer to: the source catalogue, or for
    /// [`ThreadSource::Exact`] one made of the extracted colours.
    pub catalogue: Catalogue,
    /// One entry per input region, in order.
    pub regions: Vec<RegionThreads>,
    /// The distinct threads used, in order of first use (region order, background first).
    pub threads: Vec<usize>,
    /// Weighted total loss with the budget.
    pub energy: f64,
    /// Weighted total loss of every region's own optimum (no budget).
    pub unconstrained_energy: f64,
}

impl ThreadAssignment {
    /// What the budget costs: `energy - unconstrained_energy` (0 when it did not bind).
    pub fn loss(&self) -> f64 {
        (self.energy - self.unconstrained_energy).max(0.0)
    }
}

/// Chooses threads for all regions jointly within `params.max_threads` distinct threads.
///
/// ```
/// use embroider_color::{BudgetParams, Catalogue, Color, RegionColors, ThreadSource, assign_threads};
///
/// let regions: Vec<RegionColors> = (0..8u8)
///     .map(|k| RegionColors {
///         s1: Color::from_srgb8([30 * k, 100, 200 - 20 * k]),
///         s2: Some(Color::from_srgb8([250, 250, 240])),
///         weight: 1.0,
///     })
///     .collect();
/// let brother = Catalogue::brother_pec();
/// let params = BudgetParams::DEFAULT.with_max_threads(4);
/// let a = assign_threads(&regions, ThreadSource::Catalogue(&brother), &params)?;
/// assert!(a.threads.len() <= 4);
/// assert!(a.energy >= a.unconstrained_energy);
/// # Ok::<(), embroider_color::Error>(())
/// ```
pub fn assign_threads(
    regions: &[RegionColors],
    source: ThreadSource<'_>,
    params: &BudgetParams,
) -> Result<ThreadAssignment, Error> {
    params.validate()?;
    validate_regions(regions, params.max_threads)?;
    let catalogue = match source {
        ThreadSource::Catalogue(c) => c.clone(),
        ThreadSource::Exact => exact_catalogue(regions),
    };
    if regions.is_empty() {
        return Ok(empty_assignment(catalogue));
    }
    let matcher = Matcher::new(&catalogue)?;
    let weights = || regions.iter().map(|g| g.weight);

    // 1. Unconstrained optimum per region.
    let own = own_optima(regions, &matcher, &params.matching)?;
    let unconstrained = weighted_total(&own, weights());
    let used = distinct_threads(&own);
    if used.len() <= params.max_threads {
        return Ok(finish(catalogue, &own, &own, unconstrained, unconstrained));
    }

    // 2. Candidate pool and per-region cost tables over it.
    let full = delta_e_tables(regions, &matcher);
    let pool = candidate_pool(&used, &full, params.candidates);
    let problem = Problem::new(
        regions,
        &matcher,
        &full,
        &pool,
        params.matching.contrast_weight,
    );

    // 3 and 4. Greedy drop from U (as pool positions), then swaps.
    let (chosen, current) = search_pool(&problem, &used, &pool, params);
    Ok(finish(catalogue, &chosen, &own, current, unconstrained))
}

/// One region's threads as catalogue indices, background then foreground (`None` for one
/// thread), and its unweighted loss.
type Pick = (usize, Option<usize>, f64);

/// Rejects non-finite colours and non-positive weights (in region order), then a budget
/// of fewer than 2 threads when a region has two colours.
fn validate_regions(regions: &[RegionColors], max_threads: usize) -> Result<(), Error> {
    for (r, reg) in regions.iter().enumerate() {
        if !reg.s1.is_finite() {
            return Err(Error::NonFiniteColor {
                region: r,
                which: "s1",
            });
        }
        if reg.s2.is_some_and(|c| !c.is_finite()) {
            return Err(Error::NonFiniteColor {
                region: r,
                which: "s2",
            });
        }
        require_positive("weight", reg.weight)?;
    }
    if let Some(r) = regions.iter().position(|g| g.s2.is_some())
        && max_threads < 2
    {
        return Err(Error::BudgetTooSmall {
            max_threads,
            region: r,
        });
    }
    Ok(())
}

/// The assignment of a design without regions.
fn empty_assignment(catalogue: Catalogue) -> ThreadAssignment {
    ThreadAssignment {
        catalogue,
        regions: Vec::new(),
        threads: Vec::new(),
        energy: 0.0,
        unconstrained_energy: 0.0,
    }
}

/// Step 1: every region's unconstrained optimum, the exact search of [`Matcher`]; errors
/// name the region.
fn own_optima(
    regions: &[RegionColors],
    matcher: &Matcher,
    matching: &MatchParams,
) -> Result<Vec<Pick>, Error> {
    let mut own: Vec<Pick> = Vec::with_capacity(regions.len());
    for (r, reg) in regions.iter().enumerate() {
        own.push(match reg.s2 {
            None => {
                let m = matcher.best_single(reg.s1);
                (m.thread, None, m.delta_e)
            }
            Some(s2) => {
                let m = matcher
                    .best_pair(reg.s1, s2, matching)
                    .map_err(|e| match e {
                        Error::NonFiniteColor { which, .. } => {
                            Error::NonFiniteColor { region: r, which }
                        }
                        e => e,
                    })?;
                (m.background, Some(m.foreground), m.energy)
            }
        });
    }
    Ok(own)
}

/// The sum of the picks' losses, each times its region's weight, in region order.
fn weighted_total(picks: &[Pick], weights: impl IntoIterator<Item = f64>) -> f64 {
    picks.iter().zip(weights).map(|(o, w)| w * o.2).sum()
}

/// The distinct threads of `picks`, in order of first use (region order, background
/// first).
fn distinct_threads(picks: &[Pick]) -> Vec<usize> {
    let mut used: Vec<usize> = Vec::new();
    for o in picks {
        for t in std::iter::once(o.0).chain(o.1) {
            if !used.contains(&t) {
                used.push(t);
            }
        }
    }
    used
}

/// The assignment of the `chosen` picks (weighted total `energy`), next to the regions'
/// `own` optima (weighted total `unconstrained`).
fn finish(
    catalogue: Catalogue,
    chosen: &[Pick],
    own: &[Pick],
    energy: f64,
    unconstrained: f64,
) -> ThreadAssignment {
    let regions = chosen
        .iter()
        .zip(own)
        .map(|(c, o)| RegionThreads {
            background: c.0,
            foreground: c.1,
            energy: c.2,
            unconstrained_energy: o.2,
        })
        .collect();
    ThreadAssignment {
        catalogue,
        regions,
        threads: distinct_threads(chosen),
        energy,
        unconstrained_energy: unconstrained,
    }
}

/// A catalogue of the distinct extracted colours (8-bit sRGB), in region order.
fn exact_catalogue(regions: &[RegionColors]) -> Catalogue {
    let mut threads: Vec<Thread> = Vec::new();
    for g in regions {
        for c in std::iter::once(g.s1).chain(g.s2) {
            let rgb = c.srgb8();
            if threads.iter().all(|t| t.rgb != rgb) {
                let code = (threads.len() + 1).to_string();
                threads.push(Thread {
                    brand: "custom".to_string(),
                    code,
                    name: c.hex(),
                    rgb,
                });
            }
        }
    }
    Catalogue::new("exact", threads)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn region(s1: [u8; 3], s2: Option<[u8; 3]>) -> RegionColors {
        RegionColors {
            s1: Color::from_srgb8(s1),
            s2: s2.map(Color::from_srgb8),
            weight: 1.0,
        }
    }

    #[test]
    fn loose_budget_gives_each_region_its_optimum() {
        let cat = Catalogue::brother_pec();
        let regs = vec![
            region([200, 20, 30], Some([250, 250, 250])),
            region([0, 0, 0], None),
        ];
        let a = assign_threads(
            &regs,
            ThreadSource::Catalogue(&cat),
            &BudgetParams::default(),
        )
        .unwrap();
        assert_eq!(a.loss(), 0.0);
        assert!(a.regions[1].foreground.is_none());
        assert_eq!(cat.threads[a.regions[1].background].name, "Black");
        assert_eq!(a.threads.len(), 3);
    }

    #[test]
    fn exact_mode_reuses_the_colours() {
        let regs = vec![
            region([200, 20, 30], Some([250, 250, 250])),
            region([10, 100, 10], Some([250, 250, 250])),
            region([10, 100, 10], None),
        ];
        let a = assign_threads(&regs, ThreadSource::Exact, &BudgetParams::default()).unwrap();
        assert_eq!(a.catalogue.len(), 3);
        assert!(a.energy.abs() < 1e-9);
        assert_eq!(
            a.catalogue.threads[a.regions[0].background].rgb,
            [200, 20, 30]
        );
        let tight = BudgetParams {
            max_threads: 2,
            ..Default::default()
        };
        let b = assign_threads(&regs, ThreadSource::Exact, &tight).unwrap();
        assert!(b.threads.len() <= 2);
        assert!(b.loss() > 0.0);
    }

    #[test]
    fn budget_too_small_for_two_colours() {
        let regs = vec![
            region([0, 0, 0], None),
            region([200, 20, 30], Some([250, 250, 250])),
        ];
        let one = BudgetParams {
            max_threads: 1,
            ..Default::default()
        };
        let e = assign_threads(&regs, ThreadSource::Exact, &one).unwrap_err();
        assert!(matches!(e, Error::BudgetTooSmall { region: 1, .. }), "{e}");
        let flat = vec![region([0, 0, 0], None), region([255, 255, 255], None)];
        let a = assign_threads(&flat, ThreadSource::Exact, &one).unwrap();
        assert_eq!(a.threads.len(), 1);
        assert_eq!(a.regions[0].background, a.regions[1].background);
    }
}
