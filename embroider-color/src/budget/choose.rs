//! The look-based choice ([`choose_threads`]): the same budget search on the regions'
//! predicted looks ([`RegionLook`]) instead of their end colours.

use super::search::{Choice, Costs, search_pool};
use super::{
    BudgetParams, Pick, RegionColors, ThreadAssignment, ThreadSource, distinct_threads,
    empty_assignment, exact_catalogue, finish, weighted_total,
};
use crate::error::Error;
use crate::look::{Menu, PreparedPalette, RegionLook};
use crate::threads::Catalogue;
use crate::threads::ThreadColor;

/// Chooses threads for all regions jointly by their predicted look (see [`RegionLook`]):
/// each region's cost is its mean predicted CIEDE2000 with one thread, or with two plus
/// [`LookParams::two_thread_margin`](crate::LookParams::two_thread_margin) (a second
/// thread must earn its layer), weighted by the region's pixels; the design uses at most
/// `params.max_threads` distinct threads (the same greedy drop and swap search as
/// [`assign_threads`](crate::assign_threads), on this cost).
///
/// Each region's own optimum comes from [`RegionLook::menu`] (the regions' menus are
/// computed in parallel); under a binding budget the pool holds the threads of every
/// region's `params.candidates` best pairs and singles. With [`ThreadSource::Exact`], the
/// palette is each region's [`RegionLook::exact_pair`] and mean colour. A pair is sewn
/// with the thread that covers more as the background (foreground share <= 0.5, paper
/// section 4.3: "the one with a larger density as the background").
/// [`RegionThreads::energy`](crate::RegionThreads::energy) is the region's cost, margin included.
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
