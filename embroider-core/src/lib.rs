//! The geometry vocabulary and the streamline engine of embroider.
//!
//! This crate implements the core of Liu et al., "Directionality-Aware Design of Embroidery
//! Patterns" (Eurographics 2023): given a region `Omega`, a unit direction field `v` and a
//! density `alpha` (lines per mm), it places sources and sinks from the divergence of
//! `alpha v`, traces and trims streamlines, and regularises them. It depends on no other
//! embroider crate; fields are read through the [`DirectionField`] and [`DensityField`]
//! traits, which closures implement.
//!
//! It also holds the vocabulary the other crates share: [`Thread`] and the thread
//! [`Catalogue`]s with the built-in charts (the machine formats and the colour crate both
//! name them).
//!
//! The default feature `engine` builds the triangulation, the sparse solver and the
//! regulariser, with their dependencies (spade, faer, rayon, pulp). Without it the crate is
//! the geometry vocabulary, the field traits, grids, threads and the streamline engine on
//! nalgebra alone: what a reader or writer of machine files needs.
//!
//! Coordinates are design millimetres with y pointing down, as in the input image.
//!
//! # Options
//!
//! Every options struct of the workspace ([`EngineParams`], [`RegularizeParams`], the
//! stitch crate's `JoinParams`, the pipeline's `PipelineParams`, ...) is `#[non_exhaustive]`,
//! so a field added later breaks no caller. Each field's documentation gives its meaning,
//! unit and default; the defaults are a constant `DEFAULT` (or `Default` alone where a field
//! owns heap data). Outside the defining crate, start from the default and set what you
//! need with the `with_` methods (lyon's `FillOptions` pattern), or assign the public
//! fields of a binding:
//!
//! ```
//! use embroider_core::{AssignParams, EngineParams};
//!
//! let params = EngineParams::DEFAULT
//!     .with_thread_width_mm(0.3)
//!     .with_assign(AssignParams::DEFAULT.with_reach_mm(3.0));
//! assert_eq!(params.step(), 0.15);
//! let mut other = EngineParams::default();
//! other.step_mm = Some(0.1);
//! assert_eq!(other.step(), 0.1);
//! ```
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
#[cfg(feature = "engine")]
mod cholesky;
mod csr;
mod divergence;
mod error;
mod field;
mod geom;
mod grid;
mod laps;
mod options;
mod region;
#[cfg(feature = "engine")]
mod regularize;
mod sampling;
mod singular;
#[cfg(feature = "engine")]
mod sparse;
mod streamlines;
mod thread;
mod trace;
#[cfg(feature = "engine")]
mod triangulate;

pub use assign::{AssignParams, Assignment, assign_sinks, trim};
pub use divergence::{Divergence, MAX_GRID_NODES};
pub use error::Error;
pub use field::{DensityField, DirectionField, Rotated};
pub use geom::{
    BBox, DEFAULT_THREAD_WIDTH_MM, Point, Polyline, PolylineProjection, Vector, closest_on_segment,
    cross, orient, perp, pt, segment_intersection,
};
pub use grid::{GridSpec, ScalarGrid, Stencil};
/// The linear algebra crate of [`Point`] and [`Vector`], re-exported so callers use the
/// same version.
pub use nalgebra;
pub use region::{OutlineHit, OutlinePoint, Region};
#[cfg(feature = "engine")]
pub use regularize::{
    DensityEdge, Energy, RegularizeParams, Regularized, Regularizer, TRADE_OFF_DECADES, Weights,
    regularize,
};
pub use sampling::{BoundarySamples, InteriorSamples, Leaf, sample_boundary, sample_interior};
pub use singular::{SingularKind, SingularParams, SingularPoint, singular_points};
pub use streamlines::{EngineParams, EngineStats, Streamline, Streamlines, streamlines};
pub use thread::{BUILTIN_CATALOGUES, Catalogue, Thread};
pub use trace::{EndReason, SourceKind, TraceParams, trace};
#[cfg(feature = "engine")]
pub use triangulate::{LineTriangulation, VertexRef, triangulate_lines};

/// Building blocks the embroider crates share with each other and with their benchmarks:
/// the sparse Cholesky solver and its ordering, the sparse assignment solver, the
/// compressed-sparse-row lists, parameter checks. They are public only so the sibling crates can use them and carry no stability
/// promise (spade's `internals` module does the same): a release may change or remove any
/// of them.
#[doc(hidden)]
pub mod internals {
    pub use crate::assign::{SparseAssignment, solve_sparse_assignment};
    pub use crate::csr::{Csr, CsrCounter, CsrFiller, Offset};
    pub use crate::error::{require_positive, require_range};
    #[cfg(feature = "engine")]
    pub use crate::sparse::{SpdSolver, SymmetricBuilder, adjacency, nested_dissection};
}
