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

use crate::color::{Color, contrast_from_luminance};
use crate::error::Error;
use crate::look::{Menu, PreparedPalette, RegionLook};
use crate::matching::{MatchParams, Matcher, best_pair_in};
use crate::pca::RegionTone;
use crate::threads::ThreadColor;
use crate::threads::{Catalogue, Thread};
use embroider_core::internals::{require_positive, require_range};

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

/// A region's CIEDE2000 from `s1`, and from `s2` for a two-colour region, to every thread
/// (catalogue indices) or, in [`Problem`], to every pool position.
type DeltaTable = (Vec<f64>, Option<Vec<f64>>);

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

/// Every region's [`DeltaTable`] over the whole catalogue.
fn delta_e_tables(regions: &[RegionColors], matcher: &Matcher) -> Vec<DeltaTable> {
    regions
        .iter()
        .map(|g| {
            (
                matcher.delta_e_to(g.s1),
                g.s2.map(|c| matcher.delta_e_to(c)),
            )
        })
        .collect()
}

/// Step 2's pool, sorted: the threads `used` by the regions' own optima and, per region
/// colour, the `candidates` threads nearest to it (ties: the smaller index).
fn candidate_pool(used: &[usize], full: &[DeltaTable], candidates: usize) -> Vec<usize> {
    let mut pool: Vec<usize> = used.to_vec();
    for (a, b) in full {
        for d in std::iter::once(a).chain(b.as_ref()) {
            let mut order: Vec<usize> = (0..d.len()).collect();
            order.sort_by(|&x, &y| d[x].total_cmp(&d[y]).then(x.cmp(&y)));
            pool.extend(order.into_iter().take(candidates));
        }
    }
    pool.sort_unstable();
    pool.dedup();
    pool
}

/// Steps 3 and 4 on `pool` (sorted catalogue indices), from the threads `used` by the
/// regions' own optima: every region's pick as catalogue indices, and the weighted total.
fn search_pool(
    problem: &impl Costs,
    used: &[usize],
    pool: &[usize],
    params: &BudgetParams,
) -> (Vec<Pick>, f64) {
    let set: Vec<usize> = used
        .iter()
        .map(|t| pool.binary_search(t).unwrap_or(0))
        .collect();
    let (costs, current) = local_search(problem, set, pool.len(), params);
    let chosen = costs
        .iter()
        .map(|c| (pool[c.bg], c.fg.map(|f| pool[f]), c.energy))
        .collect();
    (chosen, current)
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

/// What the budget search needs of a cost model: per region, the best choice within a set
/// of pool positions, and the best after adding one position to a set.
trait Costs {
    fn weight(&self, r: usize) -> f64;
    fn regions(&self) -> usize;
    /// The best choice for region `r` using only the pool positions in `set` (sorted).
    fn best(&self, r: usize, set: &[usize]) -> Choice;
    /// Region `r`'s choice after adding `inn` to a set `rest` whose best is `cur`
    /// (`cur` uses no thread outside `rest`).
    fn improve_with(&self, r: usize, cur: Choice, inn: usize, rest: &[usize]) -> Choice;
}

/// Steps 3 and 4 of the module docs on pool positions: greedy drop from `set` down to
/// `params.max_threads`, then the best improving swap with a pool position, repeated.
/// Returns every region's choice and the weighted total.
fn local_search(
    problem: &impl Costs,
    mut set: Vec<usize>,
    pool_len: usize,
    params: &BudgetParams,
) -> (Vec<Choice>, f64) {
    set.sort_unstable();
    set.dedup();
    let costs = greedy_drop(problem, &mut set, params.max_threads);
    swap_search(problem, &mut set, costs, pool_len, params.max_rounds)
}

/// Step 3, greedy drop: removes from `set` the position whose removal raises the total
/// least (ties: the first), until at most `max_threads` remain. Returns every region's
/// best choice within the final set.
fn greedy_drop(problem: &impl Costs, set: &mut Vec<usize>, max_threads: usize) -> Vec<Choice> {
    let regions = problem.regions();
    let mut costs: Vec<Choice> = (0..regions).map(|r| problem.best(r, set)).collect();
    while set.len() > max_threads {
        let mut best: Option<(f64, usize, Vec<Choice>)> = None;
        for (k, &drop) in set.iter().enumerate() {
            let rest: Vec<usize> = set.iter().copied().filter(|&s| s != drop).collect();
            let mut new = costs.clone();
            let mut total = 0.0;
            for (r, c) in new.iter_mut().enumerate() {
                if c.uses(drop) {
                    *c = problem.best(r, &rest);
                }
                total += problem.weight(r) * c.energy;
            }
            if best.as_ref().is_none_or(|b| total < b.0) {
                best = Some((total, k, new));
            }
        }
        let Some((_, k, new)) = best else { break };
        set.remove(k);
        costs = new;
    }
    costs
}

/// Step 4, swap local search: applies the best swap of a position of `set` with a pool
/// position outside it while one improves the total (by more than a relative 1e-12),
/// for at most `max_rounds` rounds. Returns every region's choice and the total.
fn swap_search(
    problem: &impl Costs,
    set: &mut Vec<usize>,
    mut costs: Vec<Choice>,
    pool_len: usize,
    max_rounds: usize,
) -> (Vec<Choice>, f64) {
    let mut current = total_cost(problem, &costs);
    for _ in 0..max_rounds {
        let mut best: Option<(f64, usize, usize, Vec<Choice>)> = None;
        for k in 0..set.len() {
            let out = set[k];
            let rest: Vec<usize> = set.iter().copied().filter(|&s| s != out).collect();
            for inn in 0..pool_len {
                if set.binary_search(&inn).is_ok() {
                    continue;
                }
                let mut trial = rest.clone();
                insert_sorted(&mut trial, inn);
                let mut new = costs.clone();
                for (r, c) in new.iter_mut().enumerate() {
                    *c = if c.uses(out) {
                        problem.best(r, &trial)
                    } else {
                        problem.improve_with(r, *c, inn, &rest)
                    };
                }
                let t = total_cost(problem, &new);
                if t < current - 1e-12 * (1.0 + current.abs())
                    && best.as_ref().is_none_or(|b| t < b.0)
                {
                    best = Some((t, k, inn, new));
                }
            }
        }
        let Some((t, k, inn, new)) = best else { break };
        set.remove(k);
        insert_sorted(set, inn);
        costs = new;
        current = t;
    }
    (costs, current)
}

/// The weighted total of every region's choice, in region order.
fn total_cost(problem: &impl Costs, costs: &[Choice]) -> f64 {
    costs
        .iter()
        .enumerate()
        .map(|(r, c)| problem.weight(r) * c.energy)
        .sum::<f64>()
}

/// Inserts `x` into the sorted `v`, keeping it sorted.
fn insert_sorted(v: &mut Vec<usize>, x: usize) {
    let pos = v.binary_search(&x).unwrap_or_else(|p| p);
    v.insert(pos, x);
}

/// One region's choice within a set, as pool positions.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Choice {
    bg: usize,
    fg: Option<usize>,
    energy: f64,
}

impl Choice {
    fn uses(&self, t: usize) -> bool {
        self.bg == t || self.fg == Some(t)
    }
}

/// The pair costs of [`assign_threads`] on pool positions: the regions' [`DeltaTable`]s
/// over the pool, the pool threads' luminances, the regions' own contrasts `C(s1, s2)`
/// (1 for a flat region), their weights and the contrast weight `w`.
struct Problem {
    tables: Vec<DeltaTable>,
    lum: Vec<f64>,
    cs: Vec<f64>,
    weights: Vec<f64>,
    w: f64,
}

impl Costs for Problem {
    fn weight(&self, r: usize) -> f64 {
        self.weights[r]
    }

    fn regions(&self) -> usize {
        self.tables.len()
    }

    fn best(&self, r: usize, set: &[usize]) -> Choice {
        Problem::best(self, r, set)
    }

    fn improve_with(&self, r: usize, cur: Choice, inn: usize, rest: &[usize]) -> Choice {
        Problem::improve_with(self, r, cur, inn, rest)
    }
}

impl Problem {
    /// Step 2's cost tables of `regions` over `pool`, from their tables `full` over the
    /// whole catalogue.
    fn new(
        regions: &[RegionColors],
        matcher: &Matcher,
        full: &[DeltaTable],
        pool: &[usize],
        w: f64,
    ) -> Problem {
        let tables = full
            .iter()
            .map(|(a, b)| {
                (
                    pool.iter().map(|&t| a[t]).collect(),
                    b.as_ref().map(|b| pool.iter().map(|&t| b[t]).collect()),
                )
            })
            .collect();
        let lum = pool.iter().map(|&t| matcher.luminance()[t]).collect();
        let cs = regions
            .iter()
            .map(|g| {
                g.s2.map_or(1.0, |s2| {
                    contrast_from_luminance(g.s1.luminance(), s2.luminance())
                })
            })
            .collect();
        Problem {
            tables,
            lum,
            cs,
            weights: regions.iter().map(|g| g.weight).collect(),
            w,
        }
    }

    fn pair(&self, r: usize, i: usize, j: usize) -> f64 {
        let (a, b) = &self.tables[r];
        let b = b.as_ref().map_or(0.0, |b| b[j]);
        a[i] + b
            + self.w * (self.cs[r] - contrast_from_luminance(self.lum[i], self.lum[j])).max(0.0)
    }

    /// The best choice for region `r` using only the pool positions in `set` (sorted).
    fn best(&self, r: usize, set: &[usize]) -> Choice {
        let (a, b) = &self.tables[r];
        match b {
            None => {
                let mut best = Choice {
                    bg: set[0],
                    fg: None,
                    energy: f64::INFINITY,
                };
                for &i in set {
                    if a[i] < best.energy {
                        best = Choice {
                            bg: i,
                            fg: None,
                            energy: a[i],
                        };
                    }
                }
                best
            }
            Some(b) => {
                let sa: Vec<f64> = set.iter().map(|&i| a[i]).collect();
                let sb: Vec<f64> = set.iter().map(|&i| b[i]).collect();
                let sl: Vec<f64> = set.iter().map(|&i| self.lum[i]).collect();
                let (i, j, e) = best_pair_in(&sa, &sb, &sl, self.cs[r], self.w);
                Choice {
                    bg: set[i],
                    fg: Some(set[j]),
                    energy: e,
                }
            }
        }
    }

    /// Region `r`'s choice after adding `inn` to a set `rest` whose best is `cur`
    /// (`cur` uses no thread outside `rest`).
    fn improve_with(&self, r: usize, cur: Choice, inn: usize, rest: &[usize]) -> Choice {
        let mut best = cur;
        let mut consider = |c: Choice| {
            let key = |c: &Choice| (c.bg, c.fg);
            if c.energy < best.energy || (c.energy == best.energy && key(&c) < key(&best)) {
                best = c;
            }
        };
        if self.tables[r].1.is_none() {
            consider(Choice {
                bg: inn,
                fg: None,
                energy: self.tables[r].0[inn],
            });
        } else {
            for &x in rest {
                consider(Choice {
                    bg: inn,
                    fg: Some(x),
                    energy: self.pair(r, inn, x),
                });
                consider(Choice {
                    bg: x,
                    fg: Some(inn),
                    energy: self.pair(r, x, inn),
                });
            }
        }
        best
    }
}

/// Chooses threads for all regions jointly by their predicted look (see [`RegionLook`]):
/// each region's cost is its mean predicted CIEDE2000 with one thread, or with two plus
/// [`LookParams::two_thread_margin`](crate::LookParams::two_thread_margin) (a second
/// thread must earn its layer), weighted by the region's pixels; the design uses at most
/// `params.max_threads` distinct threads (the same greedy drop and swap search as
/// [`assign_threads`], on this cost).
///
/// Each region's own optimum comes from [`RegionLook::menu`] (the regions' menus are
/// computed in parallel); under a binding budget the pool holds the threads of every
/// region's `params.candidates` best pairs and singles. With [`ThreadSource::Exact`], the
/// palette is each region's [`RegionLook::exact_pair`] and mean colour. A pair is sewn
/// with the thread that covers more as the background (foreground share <= 0.5, paper
/// section 4.3: "the one with a larger density as the background").
/// [`RegionThreads::energy`] is the region's cost, margin included.
pub fn choose_threads(
    looks: &[RegionLook],
    source: ThreadSource<'_>,
    params: &BudgetParams,
) -> Result<ThreadAssignment, Error> {
    params.validate()?;
    let catalogue = match source {
        ThreadSource::Catalogue(c) => c.clone(),
        ThreadSource::Exact => exact_look_catalogue(looks),
    };
    if catalogue.is_empty() {
        return Err(Error::EmptyCatalogue {
            name: catalogue.name.clone(),
        });
    }
    if looks.is_empty() {
        return Ok(empty_assignment(catalogue));
    }
    let palette = PreparedPalette::new(&catalogue);
    let keep = params.candidates.max(1);
    let menus = region_menus(looks, &palette, keep);
    let weights: Vec<f64> = looks.iter().map(|l| l.pixels() as f64).collect();

    // 1. Each region's own optimum.
    let own: Vec<Pick> = menus
        .iter()
        .zip(looks)
        .map(|(m, l)| menu_optimum(m, l.params().two_thread_margin))
        .collect();
    let unconstrained = weighted_total(&own, weights.iter().copied());
    let used = distinct_threads(&own);
    let chosen = if used.len() <= params.max_threads {
        own.clone()
    } else {
        // 2. The pool: U and the threads of every region's best options.
        let pool = menu_pool(&used, &menus, keep);
        let problem = LookCosts::new(looks, &palette, &pool, &weights);
        search_pool(&problem, &used, &pool, params).0
    };
    let chosen = orient(chosen, looks, &catalogue);
    let energy = weighted_total(&chosen, weights.iter().copied());
    Ok(finish(catalogue, &chosen, &own, energy, unconstrained))
}

/// The palette of [`choose_threads`] with [`ThreadSource::Exact`]: each region's
/// [`RegionLook::exact_pair`] and mean colour.
fn exact_look_catalogue(looks: &[RegionLook]) -> Catalogue {
    let mut colors: Vec<RegionColors> = Vec::with_capacity(2 * looks.len());
    for l in looks {
        let (b, f) = l.exact_pair();
        colors.push(RegionColors {
            s1: b,
            s2: Some(f),
            weight: 1.0,
        });
        colors.push(RegionColors {
            s1: l.mean_color(),
            s2: None,
            weight: 1.0,
        });
    }
    exact_catalogue(&colors)
}

/// Every region's [`RegionLook::menu`] of its `keep` best pairs and singles, the regions
/// in parallel.
fn region_menus(looks: &[RegionLook], palette: &PreparedPalette, keep: usize) -> Vec<Menu> {
    let threads = rayon::current_num_threads();
    crate::par::map_blocks(looks.len(), 1, threads.min(looks.len()), |r| {
        looks[r.start].menu(palette, keep)
    })
}

/// Step 1 on a region's menu: its best single or, when cheaper with the two-thread
/// `margin` added, its best pair.
fn menu_optimum(m: &Menu, margin: f64) -> Pick {
    let single = m.singles.first().map(|o| (o.background, None, o.error));
    let pair = m
        .pairs
        .first()
        .map(|o| (o.background, o.foreground, o.error + margin));
    match (single, pair) {
        (Some(s), Some(p)) if p.2 < s.2 => p,
        (Some(s), _) => s,
        (None, Some(p)) => p,
        (None, None) => (0, None, f64::INFINITY),
    }
}

/// Step 2's pool for [`choose_threads`], sorted: the threads `used` by the regions' own
/// optima and those of every region's `2 keep` best options, pairs first.
fn menu_pool(used: &[usize], menus: &[Menu], keep: usize) -> Vec<usize> {
    let mut pool = used.to_vec();
    for m in menus {
        for o in m.pairs.iter().chain(&m.singles).take(2 * keep) {
            pool.push(o.background);
            pool.extend(o.foreground);
        }
    }
    pool.sort_unstable();
    pool.dedup();
    pool
}

/// Orientation: of a pair, the thread that covers more is the background (foreground
/// share <= 0.5, paper section 4.3).
fn orient(chosen: Vec<Pick>, looks: &[RegionLook], catalogue: &Catalogue) -> Vec<Pick> {
    chosen
        .into_iter()
        .zip(looks)
        .map(|((b, f, e), look)| match f {
            Some(f) => {
                let p = look.predict(
                    catalogue.threads[b].color(),
                    Some(catalogue.threads[f].color()),
                );
                if p.foreground_share > 0.5 {
                    (f, Some(b), e)
                } else {
                    (b, Some(f), e)
                }
            }
            None => (b, None, e),
        })
        .collect()
}

/// The look-based costs of [`choose_threads`] on pool positions, evaluated on demand and
/// remembered (the search asks for the same pairs many times).
struct LookCosts<'a> {
    looks: &'a [RegionLook],
    palette: &'a PreparedPalette,
    pool: &'a [usize],
    weights: &'a [f64],
    memo: Vec<std::cell::RefCell<std::collections::HashMap<(usize, usize), f64>>>,
}

impl<'a> LookCosts<'a> {
    /// The costs of `looks` over `pool` (catalogue indices into `palette`), nothing
    /// evaluated yet.
    fn new(
        looks: &'a [RegionLook],
        palette: &'a PreparedPalette,
        pool: &'a [usize],
        weights: &'a [f64],
    ) -> LookCosts<'a> {
        LookCosts {
            looks,
            palette,
            pool,
            weights,
            memo: (0..looks.len()).map(|_| Default::default()).collect(),
        }
    }

    /// Cost of pool positions `i` and `j` (`j == i` for one thread) for region `r`.
    fn cost(&self, r: usize, i: usize, j: usize) -> f64 {
        let key = (i.min(j), i.max(j));
        if let Some(&c) = self.memo[r].borrow().get(&key) {
            return c;
        }
        let look = &self.looks[r];
        let a = self.palette.linear(self.pool[key.0]);
        let c = if i == j {
            look.quick_error(a, None)
        } else {
            let b = self.palette.linear(self.pool[key.1]);
            look.quick_error(a, Some(b)) + look.params().two_thread_margin
        };
        self.memo[r].borrow_mut().insert(key, c);
        c
    }

    fn choice(&self, r: usize, i: usize, j: usize) -> Choice {
        Choice {
            bg: i.min(j),
            fg: (i != j).then_some(i.max(j)),
            energy: self.cost(r, i, j),
        }
    }
}

impl Costs for LookCosts<'_> {
    fn weight(&self, r: usize) -> f64 {
        self.weights[r]
    }

    fn regions(&self) -> usize {
        self.looks.len()
    }

    fn best(&self, r: usize, set: &[usize]) -> Choice {
        let mut best: Option<Choice> = None;
        for (a, &i) in set.iter().enumerate() {
            for &j in &set[a..] {
                let c = self.choice(r, i, j);
                if best.is_none_or(|b| c.energy < b.energy) {
                    best = Some(c);
                }
            }
        }
        best.unwrap_or(Choice {
            bg: 0,
            fg: None,
            energy: f64::INFINITY,
        })
    }

    fn improve_with(&self, r: usize, cur: Choice, inn: usize, rest: &[usize]) -> Choice {
        let mut best = cur;
        let key = |c: &Choice| (c.bg, c.fg);
        for c in std::iter::once(inn)
            .chain(rest.iter().copied())
            .map(|x| self.choice(r, inn, x))
        {
            if c.energy < best.energy || (c.energy == best.energy && key(&c) < key(&best)) {
                best = c;
            }
        }
        best
    }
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
