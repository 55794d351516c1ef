//! Slider moves timed one by one, for comparisons on a shared machine, where criterion's
//! means follow the other jobs' load: run two builds in turn several times and compare the
//! medians and low percentiles of all their moves (docs/benchmarks.md, "Sparse solvers").
//!
//! `cargo run --release -p embroider-benches --example slider_probe -- 60` prints one line
//! per move, `CASE move|refactor MS`: 60 moves (`Regularizer::set_weights` then `solve`,
//! two trade-offs in turn) on the feather's largest layer at 99 mm and on the generated
//! 20k system, 15 on the 80k one. Build it a second time with
//! `--features embroider-core/faer-numeric` for faer's numeric phase; `RAYON_NUM_THREADS=1`
//! runs ours on one thread.

use embroider_benches::{feather_largest_layer, regularizer_instance};
use embroider_core::{Point, RegularizeParams, Regularizer, Vector, Weights};
use std::time::Instant;

/// `iters` moves: the times of the whole moves and of their refactorisations, ms.
fn time(reg: &mut Regularizer, trade_offs: [f64; 2], iters: usize) -> (Vec<f64>, Vec<f64>) {
    let w = trade_offs.map(Weights::from_trade_off);
    let (mut moves, mut refactors) = (Vec::new(), Vec::new());
    for k in 0..iters {
        let start = Instant::now();
        reg.set_weights(&w[k % 2]).expect("the weights are valid");
        let refactor = start.elapsed().as_secs_f64() * 1e3;
        std::hint::black_box(reg.solve());
        moves.push(start.elapsed().as_secs_f64() * 1e3);
        refactors.push(refactor);
    }
    (moves, refactors)
}

fn main() {
    let iters: usize = std::env::args()
        .nth(1)
        .map(|a| a.parse().expect("a number of moves"))
        .unwrap_or(60);
    let v = |_: Point| Some(Vector::new(1.0, 0.0));
    let a = |_: Point| Some(2.0);
    let params = RegularizeParams::default();
    let mut cases: Vec<(&str, Regularizer, [f64; 2], usize)> = Vec::new();
    if let Some((_, reg)) = feather_largest_layer(99.0) {
        cases.push(("feather", reg, [0.4, 0.6], iters));
    }
    for (name, vertices, n) in [("20k", 20_000, iters), ("80k", 80_000, iters.div_ceil(4))] {
        let (region, lines) = regularizer_instance(vertices, 3);
        let reg = Regularizer::new(&region, &lines, &v, &a, &params).expect("the instance solves");
        cases.push((name, reg, [0.3, 0.7], n));
    }
    for (name, reg, trade_offs, n) in &mut cases {
        time(reg, *trade_offs, 2);
        let (moves, refactors) = time(reg, *trade_offs, *n);
        for (what, times) in [("move", moves), ("refactor", refactors)] {
            for t in times {
                println!("{name} {what} {t:.4}");
            }
        }
    }
}
