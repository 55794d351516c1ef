//! The budget's local search (steps 3 and 4 of the `budget` module docs): greedy drop,
//! then swaps, over any cost model ([`Costs`]) on pool positions.

use super::{BudgetParams, Pick};

/// Steps 3 and 4 on `pool` (sorted catalogue indices), from the threads `used` by the
/// regions' own optima: every region's pick as catalogue indices, and the weighted total.
pub(super) fn search_pool(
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

/// What the budget search needs of a cost model: per region, the best choice within a set
/// of pool positions, and the best after adding one position to a set.
pub(super) trait Costs {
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
pub(super) struct Choice {
    pub(super) bg: usize,
    pub(super) fg: Option<usize>,
    pub(super) energy: f64,
}

impl Choice {
    fn uses(&self, t: usize) -> bool {
        self.bg == t || self.fg == Some(t)
    }
}
