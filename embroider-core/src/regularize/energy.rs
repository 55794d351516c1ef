//! Evaluating Eq. (2) (section 3.4): its unweighted terms at given vertex positions, the
//! weighted total, and the weighted sum of the per-term normal equations.

use super::model::Model;
use super::{Energy, Weights};
use crate::geom::{Point, perp};

impl Model {
    /// The terms of Eq. (2) for vertex positions `pos` (flat, same layout as the rest
    /// lines), unweighted (`total` left at 0).
    pub(super) fn terms(&self, pos: &[Point]) -> Energy {
        let b = self.params.thread_width_mm;
        let l = self.params.spacing();
        let theta0 = self.params.direction_unit_rad;
        let d = |v: usize| pos[v] - self.flat[v];
        let mut e = Energy::default();
        for de in &self.density_edges {
            let r = de.alpha * (pos[de.b as usize] - pos[de.a as usize]).dot(&de.vperp) - 1.0;
            e.den += r * r;
        }
        for (i, j, eb) in self.line_edges() {
            let nbar = perp(eb.normalize());
            let r = (pos[j] - pos[i]).dot(&nbar) / (theta0 * l);
            e.dir += r * r;
            let s = eb / (l * b);
            e.stretch += s.dot(&d(i)).powi(2) + s.dot(&d(j)).powi(2);
        }
        for v in 0..pos.len() {
            e.reg += d(v).norm_squared() / (b * b);
        }
        e
    }
}

/// `e` with its total for `weights`.
pub(super) fn weighed(weights: &Weights, mut e: Energy) -> Energy {
    let w = weights;
    e.total = w.den * e.den + w.dir * e.dir + w.stretch * e.stretch + w.reg * e.reg;
    e
}

/// The stored values of the weighted normal equations: `sum over terms of w_term * values`.
pub(super) fn weighted_sum(weights: &Weights, term_values: &[Vec<f64>; 4]) -> Vec<f64> {
    let ws = [weights.den, weights.dir, weights.stretch, weights.reg];
    let mut vals = vec![0.0; term_values[0].len()];
    for (w, tv) in ws.iter().zip(term_values) {
        for (v, t) in vals.iter_mut().zip(tv) {
            *v += w * t;
        }
    }
    vals
}
