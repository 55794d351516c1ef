//! The two inputs of the paper's engine (section 3): a direction field `v` and a density
//! field `alpha`, read through traits so the engine runs on closures and analytic fields as
//! well as on the concrete fields of `embroider-fields`.

use crate::geom::{Point, Vector};

/// A unit vector field `v : Omega -> S^1` (paper section 3).
///
/// Closures `Fn(Point) -> Option<Vector>` implement it. Engine functions take `&F` with
/// `F: DirectionField + ?Sized`, so `&dyn DirectionField` works too.
///
/// Implementations return a unit vector, or `None` where the direction is undefined (outside
/// the region, or where interpolated strokes cancel out). The engine stops a streamline where
/// the field is undefined.
pub trait DirectionField {
    /// The unit direction at `p` (design mm), or `None` where undefined.
    fn direction(&self, p: Point) -> Option<Vector>;
}

/// A density field `alpha : Omega -> R>0`, in lines per millimetre (paper section 3; section
/// 4.3 derives it from the tone as `alpha = t / b`).
pub trait DensityField {
    /// The density at `p` (design mm) in lines per mm, or `None` where undefined.
    fn density(&self, p: Point) -> Option<f64>;
}

impl<F> DirectionField for F
where
    F: Fn(Point) -> Option<Vector>,
{
    fn direction(&self, p: Point) -> Option<Vector> {
        self(p)
    }
}

impl<F> DensityField for F
where
    F: Fn(Point) -> Option<f64>,
{
    fn density(&self, p: Point) -> Option<f64> {
        self(p)
    }
}

/// A direction field turned by a fixed angle (radians, positive = counter-clockwise in x-right,
/// y-up terms). The background layer runs at 90 degrees to the foreground's field.
#[derive(Debug, Clone)]
pub struct Rotated<F> {
    /// The field to turn.
    pub field: F,
    cos: f64,
    sin: f64,
}

impl<F> Rotated<F> {
    /// `field` turned by `angle` radians.
    pub fn new(field: F, angle: f64) -> Rotated<F> {
        Rotated {
            field,
            cos: angle.cos(),
            sin: angle.sin(),
        }
    }
}

impl<F: DirectionField> DirectionField for Rotated<F> {
    fn direction(&self, p: Point) -> Option<Vector> {
        self.field.direction(p).map(|v| {
            Vector::new(
                self.cos * v.x - self.sin * v.y,
                self.sin * v.x + self.cos * v.y,
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::pt;

    #[test]
    fn closures_are_fields() {
        let v = |_: Point| Some(Vector::new(1.0, 0.0));
        let a = |p: Point| (p.x > 0.0).then_some(2.0);
        fn dir(f: &dyn DirectionField) -> Option<Vector> {
            f.direction(pt(1.0, 1.0))
        }
        fn den(f: impl DensityField) -> Option<f64> {
            f.density(pt(-1.0, 0.0))
        }
        assert_eq!(dir(&v), Some(Vector::new(1.0, 0.0)));
        assert_eq!(den(a), None);
        let r = Rotated::new(v, std::f64::consts::FRAC_PI_2);
        let d = r.direction(pt(0.0, 0.0)).unwrap();
        assert!((d - Vector::new(0.0, 1.0)).norm() < 1e-12);
    }
}
