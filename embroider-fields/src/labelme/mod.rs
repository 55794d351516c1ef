//! The Labelme reader: region outlines and direction strokes drawn in the image annotation
//! tool Labelme (paper section 4.3, "Regions and Direction Field": "we adopt the image
//! annotation tool Labelme [Wad21]").
//!
//! Two levels: [`LabelmeDocument`] is the file as written (pixel coordinates, every field
//! kept, unknown ones included, so it writes back unchanged), and [`LabelmeDesign`] is the
//! validated design model in millimetres that the pipeline consumes.
//!
//! # Labels
//! Matching is exact and case-sensitive, with no trimming:
//! - `region-<N>` on a `polygon` is the outline of region `N`;
//! - `hole-<N>` on a `polygon` cuts a hole in region `N` (any number per region, in file
//!   order): it must lie inside the outline without touching it, and holes of one region
//!   must not touch or nest (no island in a hole: draw it as a region of its own);
//! - `direction-<N>` on a `line` (2 points) or `linestrip` (2 or more points, read as
//!   consecutive segments) is a direction stroke of region `N`.
//!
//! `<N>` is a decimal number of ASCII digits without sign that fits in a `u32`. A leading
//! zero (`region-01`) is an error rather than an alias of `region-1`, so no two spellings
//! name one region. Anything else after the dash (`region-1x`, `region-`, `Region-1`,
//! `region-1 `) is not a region (hole, direction) label: such shapes are ignored and listed in
//! [`LabelmeDesign::ignored`], as are all shapes with other labels. So `direction-1` belongs
//! to region 1 only, never to region 10 (the authors' prototype matched by prefix).
//!
//! The module is split by concern: `document` is the file as written (serde model,
//! reading and writing, `imageData`), `labels` the label grammar above, `validate` the
//! shape checks and the pixel -> mm conversion, and `design` the builder of the
//! millimetre model ([`LabelmeDocument::to_design`]).

mod design;
mod document;
mod labels;
mod validate;

pub use design::{DesignRegion, DropReason, DroppedStroke, IgnoredShape, LabelmeDesign};
pub use document::{DocumentBuilder, ImageSource, LabelmeDocument, Shape};
pub use labels::ShapeRole;
pub use validate::{DesignOptions, PixelTransform};

/// The Labelme version written by [`DocumentBuilder`] (any 4.x or 5.x file is read).
pub const LABELME_VERSION: &str = "5.4.1";

/// Coordinates farther than this from 0, in pixels, are rejected as absurd: no photograph or
/// scan is a million pixels wide, and such values usually mean a corrupt file.
pub const MAX_COORDINATE_PX: f64 = 1e6;

/// The source name used for documents read from text or a reader without a name.
pub const UNNAMED_SOURCE: &str = "<input>";
