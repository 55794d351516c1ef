//! Closed-form fields for tests and benches, with the exact divergence of `Z = alpha v`, the
//! quantity whose sign places sources and sinks (paper section 3.1).
//!
//! Angles are in radians, measured from +x towards +y. With y pointing down (design
//! coordinates) a positive angle turns clockwise on screen.

use embroider_core::{DensityField, DirectionField, Point, Vector, perp};

/// The floor of [`AnalyticDensity::ramp`], in lines per mm: low enough not to matter, high
/// enough to keep the density positive as the paper's `alpha : Omega -> R>0` requires.
pub const RAMP_MIN_DENSITY: f64 = 1e-3;

/// A unit direction field given by a formula.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum AnalyticDirection {
    /// The same direction everywhere: `v = (cos angle, sin angle)`. Divergence 0.
    Constant {
        /// The direction's angle.
        angle: f64,
    },
    /// Pointing away from `center`: `v = (p - c) / |p - c|`, undefined at the centre.
    /// Divergence `1 / |p - c|`.
    Radial {
        /// The centre.
        center: Point,
    },
    /// Turning around `center`: the radial direction turned by +90 degrees,
    /// `v = perp((p - c) / |p - c|)` (clockwise on screen, y down), undefined at the centre.
    /// Divergence 0.
    Circular {
        /// The centre.
        center: Point,
    },
    /// A wave: `v = (cos phi, sin phi)` with `phi = base_angle + amplitude * sin(k . p)`.
    Wave {
        /// The mean angle.
        base_angle: f64,
        /// The swing of the angle either side of `base_angle`.
        amplitude: f64,
        /// The wave vector `k` (radians per mm; wavelength `2 pi / |k|`).
        wavevector: Vector,
    },
}

impl AnalyticDirection {
    /// [`AnalyticDirection::Constant`].
    pub fn constant(angle: f64) -> AnalyticDirection {
        AnalyticDirection::Constant { angle }
    }

    /// [`AnalyticDirection::Radial`].
    pub fn radial(center: Point) -> AnalyticDirection {
        AnalyticDirection::Radial { center }
    }

    /// [`AnalyticDirection::Circular`].
    pub fn circular(center: Point) -> AnalyticDirection {
        AnalyticDirection::Circular { center }
    }

    /// [`AnalyticDirection::Wave`] around angle 0: `phi = amplitude * sin(k . p)`.
    pub fn wave(amplitude: f64, wavevector: Vector) -> AnalyticDirection {
        AnalyticDirection::Wave {
            base_angle: 0.0,
            amplitude,
            wavevector,
        }
    }

    /// The exact divergence of `v` at `p`, `None` where `v` is undefined.
    pub fn divergence(&self, p: Point) -> Option<f64> {
        let div = match *self {
            AnalyticDirection::Constant { .. } => 0.0,
            AnalyticDirection::Radial { center } => {
                let r = (p - center).norm();
                if r == 0.0 {
                    return None;
                }
                1.0 / r
            }
            AnalyticDirection::Circular { center } => {
                if p == center {
                    return None;
                }
                0.0
            }
            AnalyticDirection::Wave {
                base_angle,
                amplitude,
                wavevector: k,
            } => {
                let phase = k.dot(&p.coords);
                let phi = base_angle + amplitude * phase.sin();
                // grad phi = A cos(k . p) k; div (cos phi, sin phi) = grad phi . (-sin, cos).
                amplitude * phase.cos() * (-phi.sin() * k.x + phi.cos() * k.y)
            }
        };
        div.is_finite().then_some(div)
    }
}

impl DirectionField for AnalyticDirection {
    fn direction(&self, p: Point) -> Option<Vector> {
        let v = match *self {
            AnalyticDirection::Constant { angle } => Vector::new(angle.cos(), angle.sin()),
            AnalyticDirection::Radial { center } => unit(p - center)?,
            AnalyticDirection::Circular { center } => perp(unit(p - center)?),
            AnalyticDirection::Wave {
                base_angle,
                amplitude,
                wavevector,
            } => {
                let phi = base_angle + amplitude * wavevector.dot(&p.coords).sin();
                Vector::new(phi.cos(), phi.sin())
            }
        };
        (v.x.is_finite() && v.y.is_finite()).then_some(v)
    }
}

fn unit(d: Vector) -> Option<Vector> {
    let n = d.norm();
    (n > 0.0 && n.is_finite()).then(|| d / n)
}

/// A density field (lines per mm) given by a formula.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum AnalyticDensity {
    /// `alpha = value` everywhere.
    Constant {
        /// The density, in lines per mm.
        value: f64,
    },
    /// A linear ramp along an arbitrary axis, clamped below:
    /// `alpha = max(value + gradient . (p - origin), min)`.
    Ramp {
        /// The density at `origin`, in lines per mm.
        value: f64,
        /// Where the density is `value`.
        origin: Point,
        /// The change in lines per mm per mm.
        gradient: Vector,
        /// The floor, in lines per mm (where the ramp would fall below it, the density is
        /// `min` and its gradient 0).
        min: f64,
    },
}

impl AnalyticDensity {
    /// [`AnalyticDensity::Constant`].
    pub fn constant(value: f64) -> AnalyticDensity {
        AnalyticDensity::Constant { value }
    }

    /// [`AnalyticDensity::Ramp`] with the floor [`RAMP_MIN_DENSITY`].
    pub fn ramp(value: f64, origin: Point, gradient: Vector) -> AnalyticDensity {
        AnalyticDensity::Ramp {
            value,
            origin,
            gradient,
            min: RAMP_MIN_DENSITY,
        }
    }

    /// The exact gradient of the density at `p`. On the clamp's kink (where the ramp equals
    /// `min`) it is the ramp's gradient.
    pub fn gradient(&self, p: Point) -> Option<Vector> {
        let g = match *self {
            AnalyticDensity::Constant { .. } => Vector::zeros(),
            AnalyticDensity::Ramp {
                value,
                origin,
                gradient,
                min,
            } => {
                if value + gradient.dot(&(p - origin)) >= min {
                    gradient
                } else {
                    Vector::zeros()
                }
            }
        };
        (g.x.is_finite() && g.y.is_finite()).then_some(g)
    }
}

impl DensityField for AnalyticDensity {
    fn density(&self, p: Point) -> Option<f64> {
        let a = match *self {
            AnalyticDensity::Constant { value } => value,
            AnalyticDensity::Ramp {
                value,
                origin,
                gradient,
                min,
            } => (value + gradient.dot(&(p - origin))).max(min),
        };
        a.is_finite().then_some(a)
    }
}

/// A direction and a density together: the flow `Z = alpha v` of the paper (section 3.1),
/// with its exact divergence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnalyticFlow {
    /// The direction field `v`.
    pub direction: AnalyticDirection,
    /// The density field `alpha`.
    pub density: AnalyticDensity,
}

impl AnalyticFlow {
    /// The flow of `direction` and `density`.
    pub fn new(direction: AnalyticDirection, density: AnalyticDensity) -> AnalyticFlow {
        AnalyticFlow { direction, density }
    }

    /// `Z = alpha v` at `p`, `None` where either is undefined.
    pub fn z(&self, p: Point) -> Option<Vector> {
        Some(self.direction.direction(p)? * self.density.density(p)?)
    }

    /// The exact divergence of `Z = alpha v`: `grad alpha . v + alpha div v`; positive where
    /// streamlines start (sources), negative where they end (sinks). `None` where a field is
    /// undefined.
    pub fn div_z(&self, p: Point) -> Option<f64> {
        let v = self.direction.direction(p)?;
        let alpha = self.density.density(p)?;
        let d = self.density.gradient(p)?.dot(&v) + alpha * self.direction.divergence(p)?;
        d.is_finite().then_some(d)
    }
}

impl DirectionField for AnalyticFlow {
    fn direction(&self, p: Point) -> Option<Vector> {
        self.direction.direction(p)
    }
}

impl DensityField for AnalyticFlow {
    fn density(&self, p: Point) -> Option<f64> {
        self.density.density(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use embroider_core::pt;

    /// The divergence of `alpha v` by central differences.
    fn fd_div(flow: &AnalyticFlow, p: Point) -> f64 {
        let h = 1e-5;
        let zx = |q: Point| flow.z(q).unwrap().x;
        let zy = |q: Point| flow.z(q).unwrap().y;
        (zx(pt(p.x + h, p.y)) - zx(pt(p.x - h, p.y))) / (2.0 * h)
            + (zy(pt(p.x, p.y + h)) - zy(pt(p.x, p.y - h))) / (2.0 * h)
    }

    fn flows() -> Vec<AnalyticFlow> {
        let c = pt(5.0, 5.0);
        let directions = [
            AnalyticDirection::constant(0.7),
            AnalyticDirection::radial(c),
            AnalyticDirection::circular(c),
            AnalyticDirection::wave(0.6, Vector::new(0.5, -0.3)),
            AnalyticDirection::Wave {
                base_angle: 1.0,
                amplitude: 1.3,
                wavevector: Vector::new(-0.2, 0.9),
            },
        ];
        let densities = [
            AnalyticDensity::constant(2.5),
            AnalyticDensity::ramp(1.0, pt(0.0, 0.0), Vector::new(0.1, 0.25)),
            AnalyticDensity::ramp(3.0, pt(2.0, 1.0), Vector::new(-0.05, 0.02)),
        ];
        let mut out = Vec::new();
        for d in directions {
            for a in densities {
                out.push(AnalyticFlow::new(d, a));
            }
        }
        out
    }

    #[test]
    fn divergence_matches_finite_differences() {
        let mut checked = 0;
        for flow in flows() {
            for j in 0..7 {
                for i in 0..7 {
                    let p = pt(0.37 + 1.53 * i as f64, 0.81 + 1.47 * j as f64);
                    let exact = flow.div_z(p).unwrap();
                    let fd = fd_div(&flow, p);
                    assert!(
                        (exact - fd).abs() < 1e-5 * (1.0 + exact.abs()),
                        "{flow:?} at {p}: exact {exact}, fd {fd}"
                    );
                    checked += 1;
                }
            }
        }
        assert_eq!(checked, 15 * 49);
    }

    #[test]
    fn known_values() {
        let c = pt(1.0, 1.0);
        let radial =
            AnalyticFlow::new(AnalyticDirection::radial(c), AnalyticDensity::constant(2.0));
        assert!((radial.div_z(pt(3.0, 1.0)).unwrap() - 1.0).abs() < 1e-15);
        assert!(radial.div_z(c).is_none());
        assert!(radial.direction(c).is_none());
        let circ = AnalyticDirection::circular(c);
        // perp((1, 0)) = (0, 1): clockwise on screen with y down.
        assert_eq!(circ.direction(pt(2.0, 1.0)), Some(Vector::new(0.0, 1.0)));
        assert!(circ.direction(c).is_none());
        let k = AnalyticDirection::constant(std::f64::consts::FRAC_PI_2);
        let v = k.direction(pt(0.0, 0.0)).unwrap();
        assert!((v - Vector::new(0.0, 1.0)).norm() < 1e-15);
        // A ramp along x under a constant direction along x: div Z = gradient.x.
        let ramp = AnalyticFlow::new(
            AnalyticDirection::constant(0.0),
            AnalyticDensity::ramp(1.0, pt(0.0, 0.0), Vector::new(0.2, 0.0)),
        );
        assert!((ramp.div_z(pt(3.0, 4.0)).unwrap() - 0.2).abs() < 1e-15);
        // Below the floor the density is clamped and its gradient vanishes.
        assert_eq!(ramp.density(pt(-10.0, 0.0)), Some(RAMP_MIN_DENSITY));
        assert_eq!(ramp.div_z(pt(-10.0, 0.0)), Some(0.0));
        assert!(
            AnalyticDensity::constant(f64::NAN)
                .density(pt(0.0, 0.0))
                .is_none()
        );
    }

    #[test]
    fn directions_are_unit() {
        for flow in flows() {
            for &(x, y) in &[(0.0, 0.0), (1.0, 7.0), (-3.0, 2.5), (9.0, 9.0)] {
                let v = flow.direction(pt(x, y)).unwrap();
                assert!((v.norm() - 1.0).abs() < 1e-12, "{flow:?}");
            }
        }
    }
}
