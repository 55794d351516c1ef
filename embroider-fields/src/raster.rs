//! Densities sampled on a grid: the density `alpha = t / b` from the tone `t` of the image
//! (paper section 4.3, "Colors and Density"), or any raw density in lines per mm.

use embroider_core::{DensityField, Point, ScalarGrid};

use embroider_core::internals::require_positive;

use crate::error::Error;

/// A density field read bilinearly from a [`ScalarGrid`] in design mm, times a scale factor,
/// optionally clamped.
///
/// `density(p) = clamp(scale * g(p))`, where `g` is the bilinear interpolation of the grid.
/// Nodes holding NaN (outside the region) carry no value. When some of the four nodes of the
/// cell around `p` are NaN, `g(p)` is the average of the defined ones with their bilinear
/// weights renormalised to sum to 1, so points right on the region border, whose cells
/// straddle it, still get a value (a convex combination of defined nodes, so never outside
/// their range). `g(p)` is undefined outside the grid and where every node with a non-zero
/// weight is NaN (on a NaN node, or on a cell side between two).
///
/// With all four nodes defined this is plain bilinear interpolation, which reproduces affine
/// functions exactly.
#[derive(Debug, Clone, PartialEq)]
pub struct RasterDensity {
    grid: ScalarGrid,
    scale: f64,
    clamp: Option<(f64, f64)>,
}

impl RasterDensity {
    /// A raw density in lines per mm (scale 1, no clamp). Nodes must hold finite values
    /// `>= 0`, or NaN where undefined.
    pub fn new(grid: ScalarGrid) -> Result<RasterDensity, Error> {
        check_grid(
            &grid,
            "density",
            |v| v >= 0.0 && v.is_finite(),
            "a finite value >= 0",
        )?;
        Ok(RasterDensity {
            grid,
            scale: 1.0,
            clamp: None,
        })
    }

    /// The density from a tone grid: `alpha = t / b` lines per mm with `b` the thread width
    /// in mm (paper section 4.3: `s_2` lines `1 / alpha` apart with the thread `b` wide let
    /// `s_1` show through `1 / alpha - b`, so the blend is `t = b alpha`). Nodes must hold a
    /// tone in `[0, 1]`, or NaN where undefined; `t = 0` gives density 0 (no foreground), so
    /// the caller may want [`RasterDensity::with_clamp`].
    pub fn from_tone(tone: ScalarGrid, thread_width_mm: f64) -> Result<RasterDensity, Error> {
        require_positive("thread_width_mm", thread_width_mm)?;
        check_grid(
            &tone,
            "tone",
            |v| (0.0..=1.0).contains(&v),
            "a tone in [0, 1]",
        )?;
        Ok(RasterDensity {
            grid: tone,
            scale: 1.0 / thread_width_mm,
            clamp: None,
        })
    }

    /// The field with its grid values multiplied by `scale` (finite, `> 0`) instead.
    pub fn with_scale(mut self, scale: f64) -> Result<RasterDensity, Error> {
        require_positive("scale", scale)?;
        self.scale = scale;
        Ok(self)
    }

    /// The field with densities clamped to `[min, max]` lines per mm (finite,
    /// `0 <= min <= max`).
    pub fn with_clamp(mut self, min: f64, max: f64) -> Result<RasterDensity, Error> {
        embroider_core::internals::require_range("clamp_min", min, 0.0, f64::MAX)?;
        embroider_core::internals::require_range("clamp_max", max, min, f64::MAX)?;
        self.clamp = Some((min, max));
        Ok(self)
    }

    /// The grid of raw values (tone or density, before scaling).
    pub fn grid(&self) -> &ScalarGrid {
        &self.grid
    }

    /// The factor applied to the grid values (`1 / b` for [`RasterDensity::from_tone`]).
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// The clamp range, if any.
    pub fn clamp(&self) -> Option<(f64, f64)> {
        self.clamp
    }

    /// The grid value at `p` with NaN nodes left out and the weights renormalised (see the
    /// type's docs), before scaling and clamping.
    pub fn sample_raw(&self, p: Point) -> Option<f64> {
        let stencil = self.grid.spec.stencil(p)?;
        let (mut acc, mut weight, mut complete) = (0.0, 0.0, true);
        for (k, w) in stencil {
            let v = self.grid.values[k];
            if v.is_nan() {
                complete = false;
            } else if w > 0.0 {
                acc += w * v;
                weight += w;
            }
        }
        // A complete cell is plain bilinear interpolation (no division, so affine functions
        // come out exactly); otherwise renormalise over the defined nodes.
        if complete {
            Some(acc)
        } else {
            (weight > 0.0).then(|| acc / weight)
        }
    }
}

impl DensityField for RasterDensity {
    fn density(&self, p: Point) -> Option<f64> {
        let alpha = self.sample_raw(p)? * self.scale;
        Some(match self.clamp {
            Some((lo, hi)) => alpha.clamp(lo, hi),
            None => alpha,
        })
    }
}

/// Checks the grid geometry and that every value is NaN or passes `ok`.
fn check_grid(
    grid: &ScalarGrid,
    what: &'static str,
    ok: impl Fn(f64) -> bool,
    expected: &'static str,
) -> Result<(), Error> {
    let spec = &grid.spec;
    let bad = |reason: String| Err(Error::Grid { what, reason });
    if spec.nx < 2 || spec.ny < 2 {
        return bad(format!(
            "{} x {} nodes; at least 2 x 2 are needed",
            spec.nx, spec.ny
        ));
    }
    if !(spec.spacing.is_finite() && spec.spacing > 0.0) {
        return bad(format!(
            "spacing {} is not a finite length above zero",
            spec.spacing
        ));
    }
    if !(spec.origin.x.is_finite() && spec.origin.y.is_finite()) {
        return bad(format!(
            "origin ({}, {}) is not finite",
            spec.origin.x, spec.origin.y
        ));
    }
    if spec.nx.checked_mul(spec.ny) != Some(grid.values.len()) {
        return bad(format!(
            "{} values for {} x {} nodes",
            grid.values.len(),
            spec.nx,
            spec.ny
        ));
    }
    for (k, &value) in grid.values.iter().enumerate() {
        if !value.is_nan() && !ok(value) {
            return Err(Error::GridValue {
                what,
                i: k % spec.nx,
                j: k / spec.nx,
                value,
                expected,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use embroider_core::{BBox, GridSpec, pt};

    fn grid(f: impl Fn(Point) -> f64) -> ScalarGrid {
        let spec = GridSpec::covering(BBox::new(pt(0.0, 0.0), pt(4.0, 3.0)), 0.5, 1);
        let mut g = ScalarGrid::filled(spec, 0.0);
        for j in 0..spec.ny {
            for i in 0..spec.nx {
                g.values[spec.index(i, j)] = f(spec.node(i, j));
            }
        }
        g
    }

    #[test]
    fn reproduces_affine_functions() {
        let f = |p: Point| 2.0 + 0.3 * p.x - 0.2 * p.y;
        let d = RasterDensity::new(grid(f)).unwrap();
        for &(x, y) in &[
            (0.1, 0.2),
            (3.99, 2.5),
            (4.0, 3.0),
            (-0.5, -0.5),
            (1.23, 0.77),
        ] {
            let v = d.density(pt(x, y)).unwrap();
            assert!((v - f(pt(x, y))).abs() < 1e-12, "{x} {y}");
        }
        assert!(d.density(pt(-0.6, 0.0)).is_none());
        assert!(d.density(pt(0.0, f64::NAN)).is_none());
    }

    #[test]
    fn nan_nodes_are_left_out() {
        // Defined for x <= 1 only: the nodes at x = 1.5 and beyond are NaN.
        let d = RasterDensity::new(grid(|p| if p.x <= 1.0 { 3.0 } else { f64::NAN })).unwrap();
        // Inside a fully defined cell.
        assert_eq!(d.density(pt(0.7, 1.0)), Some(3.0));
        // A border cell between x = 1 (defined) and x = 1.5 (NaN): renormalised to 3.
        let v = d.density(pt(1.2, 1.1)).unwrap();
        assert!((v - 3.0).abs() < 1e-12);
        // On a NaN node or a side between two NaN nodes: undefined.
        assert!(d.density(pt(1.5, 1.0)).is_none());
        assert!(d.density(pt(2.0, 1.25)).is_none());
        assert!(d.density(pt(3.0, 2.0)).is_none());
    }

    #[test]
    fn renormalised_average_weighs_defined_nodes() {
        let spec = GridSpec {
            origin: pt(0.0, 0.0),
            spacing: 1.0,
            nx: 2,
            ny: 2,
        };
        let g = ScalarGrid {
            spec,
            values: vec![1.0, 2.0, 4.0, f64::NAN],
        };
        let d = RasterDensity::new(g).unwrap();
        // Weights at (0.5, 0.5): 0.25 each; the three defined ones renormalise to 1/3.
        let v = d.density(pt(0.5, 0.5)).unwrap();
        assert!((v - 7.0 / 3.0).abs() < 1e-12);
        // At (0.25, 0.25): 0.5625, 0.1875, 0.1875 -> (0.5625 + 0.375 + 0.75) / 0.9375.
        let v = d.density(pt(0.25, 0.25)).unwrap();
        assert!((v - 1.6875 / 0.9375).abs() < 1e-12);
    }

    #[test]
    fn tone_gives_t_over_b() {
        let tone = grid(|p| (p.x / 4.0).clamp(0.0, 1.0));
        let d = RasterDensity::from_tone(tone, 0.4).unwrap();
        assert_eq!(d.scale(), 2.5);
        let v = d.density(pt(2.0, 1.0)).unwrap();
        assert!((v - 0.5 / 0.4).abs() < 1e-12);
        let c = d.clone().with_clamp(0.1, 2.0).unwrap();
        assert_eq!(c.density(pt(0.0, 1.0)), Some(0.1));
        assert_eq!(c.density(pt(4.0, 1.0)), Some(2.0));
        let s = d.with_scale(1.0).unwrap();
        assert!((s.density(pt(2.0, 1.0)).unwrap() - 0.5).abs() < 1e-12);
    }

    #[test]
    fn rejects_bad_grids_and_parameters() {
        let e = RasterDensity::from_tone(grid(|p| p.x.max(0.0)), 0.4).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("tone grid node (4, 0) holds 1.5; expected a tone in [0, 1]"),
            "{e}"
        );
        let e = RasterDensity::from_tone(grid(|_| 0.5), 0.0).unwrap_err();
        assert!(e.to_string().contains("thread_width_mm"), "{e}");
        let e = RasterDensity::new(grid(|_| -1.0)).unwrap_err();
        assert!(
            e.to_string().contains("expected a finite value >= 0"),
            "{e}"
        );
        let mut g = grid(|_| 1.0);
        g.values.pop();
        let e = RasterDensity::new(g).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("density grid: 98 values for 11 x 9"),
            "{e}"
        );
        let mut g = grid(|_| 1.0);
        g.spec.nx = 1;
        g.values.truncate(g.spec.ny);
        assert!(RasterDensity::new(g).is_err());
        let d = RasterDensity::new(grid(|_| 1.0)).unwrap();
        assert!(d.clone().with_clamp(2.0, 1.0).is_err());
        assert!(d.clone().with_clamp(f64::NAN, 1.0).is_err());
        assert!(d.with_scale(-1.0).is_err());
    }
}
