//! From streamlines to machine files (paper section 3.5 and after).
//!
//! Joining a layer's streamlines into one continuous path (`join_lines`, paper
//! section 3.5), planning needle points along it ([`plan_stitches`], with lock stitches) and
//! appending layers to a design ([`add_layer`]); the [`Design`] model (threads, colour
//! blocks and stitch records in design millimetres, y down) and the machine formats that
//! read and write it: Tajima DST, Melco EXP, Brother PES (version 6 with its thread list,
//! and its PEC block) and Janome JEF; SVG and PNG previews (`render_svg`, `render_png`). The whole-design
//! pipeline that ties them to the other crates is `embroider_cli::convert`.
//!
//! ```
//! use embroider_stitch::{Design, Format, pt};
//!
//! let mut design = Design::default();
//! design.jump_to(pt(-5.0, 0.0));
//! design.stitch_to(pt(-5.0, 0.0));
//! design.stitch_to(pt(20.0, 0.0)); // longer than a DST record: split into 3 stitches
//! design.end();
//!
//! let mut bytes = Vec::new();
//! Format::Dst.write(&design, &mut bytes)?;
//! let read = Format::Dst.read(&bytes[..])?;
//! assert_eq!(read.counts().stitches, 4);
//! assert_eq!(read.stitches, Format::Dst.quantize(&design)?.stitches);
//! # Ok::<(), embroider_stitch::Error>(())
//! ```
//!
//! # Features
//!
//! A crate that only reads or writes machine files needs nothing else: [`Design`],
//! [`Thread`], [`Catalogue`] and [`pt`] are here, and with `default-features = false` the
//! build leaves out the joiner (feature `join`: the triangulation and the engine's solver
//! in `embroider-core`: `join_lines`, `JoinParams`) and the previews (feature `preview`:
//! tiny-skia and the `image` crate; `render_svg`, `render_png`). Both are on by default.
//! (Those items are named, not linked, here so the documentation builds without them.)
#![deny(clippy::print_stdout, clippy::print_stderr)]

mod design;
mod error;
mod formats;
#[cfg(feature = "join")]
mod join;
mod plan;
#[cfg(feature = "preview")]
mod preview;

pub use design::{
    ColorBlock, Command, CommandCounts, Design, MAX_COORDINATE_MM, Stitch, StitchLengths,
    placeholder_thread,
};
/// The layer below (points, threads, regions, the engine), re-exported so callers name the
/// same version.
pub use embroider_core;
pub use embroider_core::{Catalogue, Point, Thread, pt};
pub use error::Error;
pub use formats::{
    Format, MAX_COLOR_CHANGES, MAX_FILE_BYTES, MAX_RECORDS, read_dst, read_exp, read_jef, read_pes,
    write_dst, write_exp, write_jef, write_pes,
};
#[cfg(feature = "join")]
pub use join::{
    ACROSS_FACTOR, ACROSS_WEIGHT, JoinEdge, JoinEdgeKind, JoinParams, JoinedPath,
    TURN_ACROSS_WEIGHT, TURN_REACH_MM, join_lines, join_lines_with,
};
pub use plan::{LayerParams, PlanParams, add_layer, plan_stitches};
#[cfg(feature = "preview")]
pub use preview::{
    MAX_PREVIEW_PIXELS, PreviewParams, encode_png, render_compare, render_png, render_svg,
    render_svg_with_connectors, write_png,
};

/// Checks the tests and benchmarks share with the crate, public only for them and with no
/// stability promise.
#[doc(hidden)]
pub mod internals {
    #[cfg(feature = "join")]
    pub use crate::join::admissible;
}
