//! The geometry vocabulary and the streamline engine of embroider.
//!
//! This crate implements the core of Liu et al., "Directionality-Aware Design of Embroidery
//! Patterns" (Eurographics 2023): given a region `Omega`, a unit direction field `v` and a
//! density `alpha` (lines per mm), it places sources and sinks from the divergence of
//! `alpha v`, traces and trims streamlines, and regularises them. It depends on no other
//! embroider crate; fields are read through the [`DirectionField`] and [`DensityField`]
//! traits, which closures implement.
//!
//! Coordinates are design millimetres with y pointing down, as in the input image.
//!
//! ```
//! use embroider_core::{Region, pt};
//!
//! let square = Region::new(vec![pt(0.0, 0.0), pt(20.0, 0.0), pt(20.0, 10.0), pt(0.0, 10.0)])?;
//! assert!(square.contains(pt(5.0, 5.0)));
//! assert_eq!(square.area(), 200.0);
//! assert!((square.signed_distance(pt(5.0, 2.0)) + 2.0).abs() < 1e-12);
//! # Ok::<(), embroider_core::Error>(())
//! ```
#![deny(clippy::print_stdout, clippy::print_stderr)]

mod assign;
mod cholesky;
mod divergence;
mod error;
mod field;
mod geom;
mod grid;
mod region;
mod regularize;
mod sampling;
mod sparse;
mod streamlines;
mod trace;
mod triangulate;

pub use assign::{
    AssignParams, Assignment, SparseAssignment, assign_sinks, solve_sparse_assignment, trim,
};
pub use divergence::Divergence;
pub use error::{Error, require_positive, require_range};
pub use field::{DensityField, DirectionField, Rotated};
pub use geom::{
    BBox, Point, Polyline, PolylineProjection, Vector, closest_on_segment, cross, orient, perp, pt,
    segment_intersection,
};
pub use grid::{GridSpec, ScalarGrid, Stencil};
pub use region::{OutlineHit, OutlinePoint, Region};
pub use regularize::{
    DensityEdge, Energy, RegularizeParams, Regularized, Regularizer, TRADE_OFF_DECADES, Weights,
    regularize,
};
pub use sampling::{BoundarySamples, InteriorSamples, Leaf, sample_boundary, sample_interior};
pub use sparse::{SpdSolver, SymmetricBuilder, adjacency, nested_dissection};
pub use streamlines::{EngineParams, EngineStats, Streamline, Streamlines, streamlines};
pub use trace::{EndReason, SourceKind, TraceParams, trace};
pub use triangulate::{LineTriangulation, VertexRef, triangulate_lines};
