//! The direction field interpolated from the user's strokes (paper section 4.3, "Regions and
//! Direction Field").

use embroider_core::{Point, Vector};

/// A direction stroke: "the thread runs from `start` towards `end` here" (design mm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stroke {
    /// Where the stroke begins.
    pub start: Point,
    /// Where it ends; the direction is `end - start`.
    pub end: Point,
}

impl Stroke {
    /// A stroke from `start` to `end`.
    pub fn new(start: Point, end: Point) -> Stroke {
        Stroke { start, end }
    }

    /// Length in mm.
    pub fn length(&self) -> f64 {
        (self.end - self.start).norm()
    }

    /// The unit direction, or `None` for a zero-length stroke.
    pub fn direction(&self) -> Option<Vector> {
        let d = self.end - self.start;
        let n = d.norm();
        (n > 0.0 && n.is_finite()).then(|| d / n)
    }
}
