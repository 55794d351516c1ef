//! The error type of `embroider-core`.

/// What can go wrong in the core: invalid outlines and invalid parameters.
///
/// Messages are lowercase, carry coordinates in design millimetres and have no final period,
/// so a caller can prefix them ("region-3: outline crosses itself at ...").
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The outline has fewer than three distinct vertices.
    #[error("outline has {count} distinct vertices; a region needs at least 3")]
    TooFewVertices {
        /// Number of distinct vertices found.
        count: usize,
    },
    /// A vertex coordinate is NaN or infinite.
    #[error("outline vertex {index} is not a finite point ({x}, {y})")]
    NonFinite {
        /// Index of the vertex.
        index: usize,
        /// Its x coordinate.
        x: f64,
        /// Its y coordinate.
        y: f64,
    },
    /// A vertex of a line (a streamline, a path) is NaN or infinite.
    #[error("line {line} vertex {index} is not a finite point ({x}, {y})")]
    NonFiniteLineVertex {
        /// Index of the line.
        line: usize,
        /// Index of the vertex on its line.
        index: usize,
        /// Its x coordinate.
        x: f64,
        /// Its y coordinate.
        y: f64,
    },
    /// The Delaunay triangulation of the lines' vertices failed.
    #[error("triangulation failed: {reason}")]
    Triangulation {
        /// Why.
        reason: &'static str,
    },
    /// Two consecutive vertices coincide (the last and the first count as consecutive).
    #[error("outline vertex {index} repeats the previous vertex at ({x:.3}, {y:.3}) mm")]
    RepeatedVertex {
        /// Index of the repeated vertex.
        index: usize,
        /// Its x coordinate.
        x: f64,
        /// Its y coordinate.
        y: f64,
    },
    /// The outline encloses no area (all vertices on a line, or a sliver thinner than the
    /// numerical tolerance).
    #[error("outline encloses no area ({area:.3e} mm^2)")]
    ZeroArea {
        /// The signed shoelace area found.
        area: f64,
    },
    /// Two edges of the outline cross or touch.
    #[error("outline crosses itself at ({x:.3}, {y:.3}) mm (edges {first} and {second})")]
    SelfIntersection {
        /// Index of the first edge (from vertex `first` to `first + 1`).
        first: usize,
        /// Index of the second edge.
        second: usize,
        /// x of a point the two edges share.
        x: f64,
        /// y of a point the two edges share.
        y: f64,
    },
    /// A hole is not a simple polygon on its own (the message of the outline check, for the
    /// hole).
    #[error("hole {hole}: {source}")]
    Hole {
        /// The hole's position in the list given to [`crate::Region::with_holes`].
        hole: usize,
        /// What is wrong with it.
        source: Box<Error>,
    },
    /// A hole's outline crosses or touches the region's outline.
    #[error("hole {hole} crosses the outline at ({x:.3}, {y:.3}) mm")]
    HoleCrossesOutline {
        /// The hole's position in the list.
        hole: usize,
        /// x of a point they share.
        x: f64,
        /// y of a point they share.
        y: f64,
    },
    /// Two holes cross or touch.
    #[error("holes {first} and {second} cross at ({x:.3}, {y:.3}) mm")]
    HolesCross {
        /// The first hole's position in the list.
        first: usize,
        /// The second's.
        second: usize,
        /// x of a point they share.
        x: f64,
        /// y of a point they share.
        y: f64,
    },
    /// A hole lies outside the outline.
    #[error("hole {hole} lies outside the outline (its vertex 0 at ({x:.3}, {y:.3}) mm)")]
    HoleOutside {
        /// The hole's position in the list.
        hole: usize,
        /// x of its first vertex.
        x: f64,
        /// y of its first vertex.
        y: f64,
    },
    /// A hole lies inside another hole.
    #[error("hole {hole} lies inside hole {other}")]
    HoleInHole {
        /// The inner hole's position in the list.
        hole: usize,
        /// The hole around it.
        other: usize,
    },
    /// A parameter is NaN, infinite, zero or negative where it must be positive, or out of
    /// its range.
    #[error("parameter {name} = {value} is invalid: {reason}")]
    InvalidParameter {
        /// The parameter's field name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What the value must be.
        reason: &'static str,
    },
    /// A sparse linear solve failed.
    #[error("linear solve failed: {reason}")]
    Solver {
        /// Why.
        reason: &'static str,
    },
    /// A parameter lies outside its allowed range.
    #[error("parameter {name} = {value} is outside [{lo}, {hi}]")]
    OutOfRange {
        /// The parameter's field name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// Smallest allowed value.
        lo: f64,
        /// Largest allowed value.
        hi: f64,
    },
    /// A grid over the region would be too large to hold: the grid spacing (by default the
    /// thread width) is too fine for the region's size.
    #[error(
        "the {what} grid would have {nodes:.3e} nodes, above the limit of {max:.1e}: raise the thread width (or grid spacing) or shrink the region"
    )]
    GridTooLarge {
        /// Which grid.
        what: &'static str,
        /// Nodes asked for (a float: the count may not fit an integer).
        nodes: f64,
        /// The limit, [`crate::MAX_GRID_NODES`].
        max: f64,
    },
}

/// Checks that a parameter is finite and strictly positive.
pub fn require_positive(name: &'static str, value: f64) -> Result<(), Error> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidParameter {
            name,
            value,
            reason: "must be a finite number above zero",
        })
    }
}

/// Checks that a parameter is finite and within `[lo, hi]`.
pub fn require_range(name: &'static str, value: f64, lo: f64, hi: f64) -> Result<(), Error> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(Error::OutOfRange {
            name,
            value,
            lo,
            hi,
        })
    }
}
