//! The search over a palette ([`RegionLook::menu`]): the best singles, the shortlist of
//! pair candidates, the all-pairs search over it and the alternating refinement.

use super::cielab::ciede2000;
use super::samples::{dot3, sub3};
use super::{LookOption, Menu, PreparedPalette, RegionLook};

/// The best pairs of the shortlist that go on to the fine samples.
const SHORTLIST_FINALISTS: usize = 12;

impl RegionLook {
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

    /// The best [`SHORTLIST_FINALISTS`] pairs of the [shortlist](Self::shortlist) with their
    /// error on the search samples, as `(error, i, j)` with `i < j`, best first (ties: the
    /// smaller pair). Only these are used, so a pair is dropped as soon as its partial error
    /// passes the last of them (exact, see [`super::samples::Samples::pair_error_within`]).
    pub(super) fn scored_shortlist(
        &self,
        palette: &PreparedPalette,
        by_single: &[usize],
    ) -> Vec<(f64, usize, usize)> {
        let short = self.shortlist(palette, by_single);
        let order = |a: &(f64, usize, usize), b: &(f64, usize, usize)| {
            a.0.total_cmp(&b.0).then((a.1, a.2).cmp(&(b.1, b.2)))
        };
        let mut best: Vec<(f64, usize, usize)> = Vec::with_capacity(SHORTLIST_FINALISTS + 1);
        for (a, &i) in short.iter().enumerate() {
            for &j in &short[a + 1..] {
                let bound = match best.get(SHORTLIST_FINALISTS - 1) {
                    Some(last) => last.0,
                    None => f64::INFINITY,
                };
                let Some(e) =
                    self.search
                        .pair_error_within(&palette.lin[i], &palette.lin[j], bound)
                else {
                    continue;
                };
                let entry = (e, i.min(j), i.max(j));
                let at = best.partition_point(|x| order(x, &entry).is_lt());
                best.insert(at, entry);
                best.truncate(SHORTLIST_FINALISTS);
            }
        }
        best
    }

    /// The pairs to score on the fine samples: the best of `scored` and, by alternating
    /// refinement over the whole palette, the best partner of one thread, then of the
    /// other, from each of the best 3, until neither changes (4 rounds at most). Sorted,
    /// without repeats.
    fn finalists(
        &self,
        palette: &PreparedPalette,
        scored: &[(f64, usize, usize)],
    ) -> Vec<(usize, usize)> {
        let mut finalists: Vec<(usize, usize)> = scored
            .iter()
            .take(SHORTLIST_FINALISTS)
            .map(|s| (s.1, s.2))
            .collect();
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
            // Exact pruning: a candidate whose partial error passes the best cannot win.
            if let Some(e) = self.refine.pair_error_within(f, c, best.0)
                && e < best.0
            {
                best = (e, k);
            }
        }
        best.1
    }

    /// The shortlist of [`RegionLook::menu`], sorted and without repeats.
    pub(super) fn shortlist(&self, palette: &PreparedPalette, by_single: &[usize]) -> Vec<usize> {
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
}

fn sort_options(v: &mut [LookOption]) {
    v.sort_by(|a, b| {
        a.error
            .total_cmp(&b.error)
            .then((a.background, a.foreground).cmp(&(b.background, b.foreground)))
    });
}
