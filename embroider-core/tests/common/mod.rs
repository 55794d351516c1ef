//! Shared generators for the engine's property tests: smooth random flows on random
//! star-shaped regions.
#![allow(dead_code)]

use embroider_core::{DensityField, DirectionField, Point, Region, Vector, pt};
use proptest::prelude::*;
use std::f64::consts::TAU;

/// A random smooth flow: direction angle `theta0 + k . p` (a gentle wave or a constant) and
/// density `a0 + g . p` clamped positive.
#[derive(Debug, Clone, Copy)]
pub struct Flow {
    pub theta0: f64,
    pub k: Vector,
    pub a0: f64,
    pub g: Vector,
}

impl DirectionField for Flow {
    fn direction(&self, p: Point) -> Option<Vector> {
        let t = self.theta0 + self.k.dot(&p.coords);
        Some(Vector::new(t.cos(), t.sin()))
    }
}

impl DensityField for Flow {
    fn density(&self, p: Point) -> Option<f64> {
        Some((self.a0 + self.g.dot(&p.coords)).max(0.05))
    }
}

pub fn star(n: usize, r: f64, seed: u64) -> Region {
    let mut s = seed | 1;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let pts: Vec<Point> = (0..n)
        .map(|i| {
            let a = (i as f64 + 0.8 * next()) / n as f64 * TAU;
            let rr = r * (0.55 + 0.45 * next());
            pt(r + rr * a.cos(), r + rr * a.sin())
        })
        .collect();
    Region::new(pts).unwrap()
}

pub fn case() -> impl Strategy<Value = (Region, Flow)> {
    (
        5usize..24,
        8.0f64..25.0,
        any::<u64>(),
        0.0f64..TAU,
        -0.04f64..0.04,
        -0.04f64..0.04,
        0.3f64..1.5,
        -0.06f64..0.06,
        -0.06f64..0.06,
    )
        .prop_map(|(n, r, seed, theta0, kx, ky, a0, gx, gy)| {
            (
                star(n, r, seed),
                Flow {
                    theta0,
                    k: Vector::new(kx, ky),
                    a0,
                    g: Vector::new(gx, gy),
                },
            )
        })
}

/// The angle between two vectors, degrees.
pub fn angle_deg(a: Vector, b: Vector) -> f64 {
    a.normalize()
        .dot(&b.normalize())
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}
