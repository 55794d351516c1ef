//! The cost model of [`assign_threads`](super::assign_threads): the regions' CIEDE2000
//! tables over the catalogue and the candidate pool (step 2), and the pair costs on pool
//! positions.

use super::RegionColors;
use super::search::{Choice, Costs};
use crate::color::contrast_from_luminance;
use crate::matching::{Matcher, best_pair_in};

/// A region's CIEDE2000 from `s1`, and from `s2` for a two-colour region, to every thread
/// (catalogue indices) or, in [`Problem`], to every pool position.
pub(super) type DeltaTable = (Vec<f64>, Option<Vec<f64>>);

/// Every region's [`DeltaTable`] over the whole catalogue.
pub(super) fn delta_e_tables(regions: &[RegionColors], matcher: &Matcher) -> Vec<DeltaTable> {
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
pub(super) fn candidate_pool(used: &[usize], full: &[DeltaTable], candidates: usize) -> Vec<usize> {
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

/// The pair costs of [`assign_threads`](super::assign_threads) on pool positions: the
/// regions' [`DeltaTable`]s over the pool, the pool threads' luminances, the regions' own
/// contrasts `C(s1, s2)` (1 for a flat region), their weights and the contrast weight `w`.
pub(super) struct Problem {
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
    pub(super) fn new(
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
