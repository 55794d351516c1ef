//! Concrete fields for embroider: the direction field interpolated from strokes, raster
//! densities, analytic fields, and the Labelme reader.
//!
//! The engine of `embroider-core` reads a direction field `v` and a density `alpha` through
//! the [`embroider_core::DirectionField`] and [`embroider_core::DensityField`] traits (paper
//! section 3). This crate provides them:
//! - the Labelme reader ([`LabelmeDocument`], [`LabelmeDesign`]): region outlines and
//!   direction strokes drawn in Labelme (paper section 4.3), validated and scaled to
//!   millimetres;
//! - [`StrokeField`]: the direction field interpolated from the strokes ([`Stroke`]);
//! - [`RasterDensity`]: a density sampled on a grid, e.g. `alpha = t / b` from the tone;
//! - analytic fields with exact divergences for tests and benches ([`AnalyticFlow`]).
//!
//! All coordinates are design millimetres with y pointing down, as in the image.
//!
//! ```
//! use embroider_fields::{DesignOptions, LabelmeDocument};
//!
//! let json = r#"{
//!   "version": "5.4.1", "flags": {}, "imagePath": "", "imageData": null,
//!   "imageHeight": 100, "imageWidth": 200,
//!   "shapes": [
//!     {"label": "region-1", "points": [[0, 0], [200, 0], [200, 100], [0, 100]],
//!      "group_id": null, "shape_type": "polygon", "flags": {}},
//!     {"label": "direction-1", "points": [[20, 50], [180, 50]],
//!      "group_id": null, "shape_type": "line", "flags": {}}
//!   ]
//! }"#;
//! let doc = LabelmeDocument::from_json(json, "demo.json")?;
//! let design = doc.to_design(&DesignOptions::default())?;
//! // The longest side (200 px) becomes 100 mm.
//! assert_eq!(design.transform.mm_per_px, 0.5);
//! let region = &design.regions[0];
//! assert_eq!((region.number, region.region.area()), (1, 5000.0));
//! assert_eq!(region.strokes[0].length(), 80.0);
//! # Ok::<(), embroider_fields::Error>(())
//! ```
#![deny(clippy::print_stdout, clippy::print_stderr)]

mod analytic;
mod error;
mod labelme;
mod overlap;
mod raster;
mod strokes;

pub use analytic::{AnalyticDensity, AnalyticDirection, AnalyticFlow, RAMP_MIN_DENSITY};
/// The layer below: geometry, fields and the engine, re-exported so callers name the same
/// version.
pub use embroider_core;
pub use error::{Error, HoleProblem};
pub use labelme::{
    DesignOptions, DesignRegion, DocumentBuilder, DropReason, DroppedStroke, IgnoredShape,
    ImageSource, LABELME_VERSION, LabelmeDesign, LabelmeDocument, MAX_COORDINATE_PX,
    PixelTransform, Shape, ShapeRole, UNNAMED_SOURCE,
};
pub use overlap::{
    MAX_OVERLAP_ROWS, MIN_OUTSIDE_SHARE, MIN_OVERLAP_ROWS, MIN_OVERLAP_SHARE, OVERLAP_ROW_MM,
    OutsideImage, RegionOverlap,
};
pub use raster::RasterDensity;
/// The JSON crate of [`Shape::flags`] and [`LabelmeDocument::extra`], re-exported so
/// callers use the same version.
pub use serde_json;
pub use strokes::{Stroke, StrokeField, StrokeFieldParams, StrokeFieldReport};

/// Helpers the embroider crates share: how user values are shortened in messages. Public
/// only for the sibling crates, with no stability promise.
#[doc(hidden)]
pub mod internals {
    pub use crate::error::{MESSAGE_VALUE_CHARS, shorten, shorten_to};
}
