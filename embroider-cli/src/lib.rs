//! The whole-design pipeline of embroider, and the library half of the `embroider` command
//! line.
//!
//! [`convert`] composes the other crates (paper sections 3 and 4.3): a Labelme document and
//! its image (`embroider-fields`) in; per region the tone and colours (`embroider-color`), the
//! direction and density fields, the streamline engine and the regulariser
//! (`embroider-core`), joining and stitch planning (`embroider-stitch`); the threads chosen
//! for the whole design; a [`Design`](embroider_stitch::Design) and its quality [`Report`]
//! out. [`demo_document`] is the built-in demo design.
//!
//! The `cli` feature (on by default) builds the `embroider` binary and pulls its
//! command-line dependencies (clap, indicatif, anyhow); depend on this crate with
//! `default-features = false` for the pipeline alone.
//!
//! ```
//! use embroider_cli::{PipelineParams, convert, demo_document};
//! use embroider_stitch::Format;
//!
//! let doc = demo_document()?;
//! let params = PipelineParams::default().with_size_mm(20.0);
//! let out = convert(&doc, &params, &mut |_| {})?;
//! assert_eq!(out.report.regions.len(), 2);
//! let mut dst = Vec::new();
//! Format::Dst.write(&out.design, &mut dst)?;
//! # Ok::<(), embroider_cli::Error>(())
//! ```
//!
//! [`paths`] holds the checks the binary runs before any work (no output may be an input or
//! another output), kept as plain functions so tests can call them; it is internal to the
//! command line and outside semver:
//!
//! ```
//! use embroider_cli::paths::{Role, find_conflict};
//! use std::path::Path;
//!
//! let inputs = [Role::new("the input design", Path::new("design.json"))];
//! let outputs = [Role::new("--report", Path::new("./design.json"))];
//! let conflict = find_conflict(&inputs, &outputs).expect("the same file");
//! assert_eq!(conflict.to_string(), "--report ./design.json is the input design (design.json)");
//! ```
#![deny(clippy::print_stdout, clippy::print_stderr)]

mod demo;
mod error;
mod live;
mod metrics;
pub mod paths;
mod pipeline;
#[cfg(feature = "serve")]
pub mod serve;

pub use demo::{
    DiscFlow, RingMiddle, demo_document, flow_disc_document, ring_document, ring_document_with,
};
pub use error::{Error, RegionError, one_line};
pub use live::{LiveDesign, Rerun};
pub use metrics::{
    CountsReport, HISTOGRAM_BIN_MM, HISTOGRAM_BINS, LONG_STITCH_MM, LayerReport, LayerTimings,
    RegionReport, Report, SHORT_STITCH_MM, SingularPointReport, Stats, StitchHistogram,
    ThreadReport, Timings,
};
pub use pipeline::{
    BYTES_PER_AREA_CELL, BYTES_PER_GRID_CELL, DEFAULT_PALETTE, DEFAULT_TRADE_OFF, MAX_CONNECTOR_MM,
    MEMORY_BUDGET_BYTES, Palette, PipelineOutput, PipelineParams, Progress, SewingOrder,
    WorkEstimate, convert, estimate_work,
};
/// The crates the pipeline composes, re-exported so callers name the same versions.
pub use {embroider_color, embroider_core, embroider_fields, embroider_stitch};

/// The report's error measures, shared with the binary's tests and the benchmarks. Public
/// only for them, with no stability promise.
#[doc(hidden)]
pub mod internals {
    pub use crate::metrics::{density_error, direction_error};
}
