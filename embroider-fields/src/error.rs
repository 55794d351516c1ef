//! The error type of `embroider-fields`.

use std::borrow::Cow;
use std::path::PathBuf;

/// What can go wrong while reading a Labelme file, building a design from it, or building a
/// raster field.
///
/// Messages are lowercase, have no final period and name the file (`source_name`: the path,
/// or `<input>` for text without one), the shape (its index in `shapes` and its label) and
/// the problem, e.g. `feather.json: shape 4 (region-2): outline crosses itself at (12.500,
/// 40.100) mm (edges 3 and 7)`. Coordinates are design millimetres unless the message says
/// `px`. Wrapped errors are part of the message, not a [`std::error::Error::source`], so a
/// chain printer does not repeat them.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The file could not be read.
    #[error("{source_name}: cannot read: {source}")]
    Io {
        /// The file.
        source_name: String,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// The text is not JSON, or stops early.
    #[error(
        "{source_name}: {} at line {line}, column {column}: {reason}",
        json_kind(.truncated)
    )]
    Json {
        /// The file.
        source_name: String,
        /// Whether the text ends before the JSON does.
        truncated: bool,
        /// Line of the problem (1-based).
        line: usize,
        /// Column of the problem (1-based).
        column: usize,
        /// What serde_json reported.
        reason: String,
    },
    /// The JSON is valid but is not shaped like a Labelme document (a missing `shapes`, a
    /// string where a number belongs, ...), outside any one shape.
    #[error("{source_name}: not a labelme document: {}{}", shorten_to(.reason, 300), at(.position))]
    Format {
        /// The file.
        source_name: String,
        /// What serde reported.
        reason: String,
        /// Line and column (1-based) of the problem, when known.
        position: Option<(usize, usize)>,
    },
    /// A shape has the wrong JSON types (points that are not pairs of numbers, ...).
    #[error("{source_name}: shape {index} ({}): {}{}", shorten(.label), shorten_to(.reason, 300), at(.position))]
    ShapeFormat {
        /// The file.
        source_name: String,
        /// Index of the shape in `shapes`.
        index: usize,
        /// Its label, or `no label` when it has none.
        label: String,
        /// What serde reported.
        reason: String,
        /// Line and column (1-based) of the problem, when known.
        position: Option<(usize, usize)>,
    },
    /// A label looks like `region-<N>` or `direction-<N>` but its number is malformed
    /// (a leading zero, or too large).
    #[error("{source_name}: shape {index} ({}): {reason}", shorten(.label))]
    MalformedLabel {
        /// The file.
        source_name: String,
        /// Index of the shape in `shapes`.
        index: usize,
        /// Its label.
        label: String,
        /// What is wrong with the number.
        reason: String,
    },
    /// A region drawn as something other than a polygon, or a stroke drawn as something
    /// other than a line or line strip.
    #[error(
        "{source_name}: shape {index} ({}): a {role} must be drawn as {expected}, not as shape_type {}",
        shorten(.label),
        quoted(.shape_type)
    )]
    WrongShapeType {
        /// The file.
        source_name: String,
        /// Index of the shape in `shapes`.
        index: usize,
        /// Its label.
        label: String,
        /// `region outline`, `hole outline` or `direction stroke`.
        role: &'static str,
        /// The shape type found.
        shape_type: String,
        /// The shape types allowed.
        expected: &'static str,
    },
    /// A polygon with fewer than 3 points, a line without exactly 2 or a line strip with
    /// fewer than 2.
    #[error(
        "{source_name}: shape {index} ({}): {} has {count} {}; {expected}",
        shorten(.label),
        shorten(.shape_type),
        points_word(.count)
    )]
    PointCount {
        /// The file.
        source_name: String,
        /// Index of the shape in `shapes`.
        index: usize,
        /// Its label.
        label: String,
        /// The shape type.
        shape_type: String,
        /// Number of points found.
        count: usize,
        /// What the shape type needs.
        expected: &'static str,
    },
    /// A coordinate is not finite or lies more than [`crate::MAX_COORDINATE_PX`] from 0.
    #[error(
        "{source_name}: shape {index} ({}): point {point} ({}, {}) px is not a finite coordinate within 1e6 px",
        shorten(.label),
        coord(.x),
        coord(.y)
    )]
    BadCoordinate {
        /// The file.
        source_name: String,
        /// Index of the shape in `shapes`.
        index: usize,
        /// Its label.
        label: String,
        /// Index of the point in the shape.
        point: usize,
        /// Its x coordinate, in pixels.
        x: f64,
        /// Its y coordinate, in pixels.
        y: f64,
    },
    /// No polygon is labelled `region-<N>`.
    #[error(
        "{source_name}: no regions: no polygon is labelled region-<N> ({ignored} other shapes ignored)"
    )]
    NoRegions {
        /// The file.
        source_name: String,
        /// Number of shapes with other labels.
        ignored: usize,
    },
    /// Two polygons carry the same `region-<N>` label.
    #[error(
        "{source_name}: shape {index} ({}): duplicate region label, shape {first} has it too",
        shorten(.label)
    )]
    DuplicateRegion {
        /// The file.
        source_name: String,
        /// Index of the second shape with the label.
        index: usize,
        /// The label.
        label: String,
        /// Index of the first shape with the label.
        first: usize,
    },
    /// A `direction-<N>` stroke or a `hole-<N>` polygon whose region `N` does not exist.
    #[error(
        "{source_name}: shape {index} ({}): {what} for region {region}, but no polygon is labelled region-{region}",
        shorten(.label)
    )]
    MissingRegion {
        /// The file.
        source_name: String,
        /// `stroke` or `hole`.
        what: &'static str,
        /// Index of the stroke's or hole's shape.
        index: usize,
        /// Its label.
        label: String,
        /// The region number it names.
        region: u32,
    },
    /// A region with no stroke of non-zero length that reaches into it.
    #[error(
        "{source_name}: shape {index} ({}): region has no usable direction stroke ({zero_length} of zero length, {outside} outside the region); draw a line labelled direction-{region} inside it",
        shorten(.label)
    )]
    NoUsableStrokes {
        /// The file.
        source_name: String,
        /// Index of the region's shape.
        index: usize,
        /// Its label.
        label: String,
        /// The region number.
        region: u32,
        /// Stroke segments dropped for zero length.
        zero_length: usize,
        /// Stroke segments dropped for lying entirely outside the region.
        outside: usize,
    },
    /// The regions together span no extent to scale to the design size.
    #[error("{source_name}: the regions span {extent_px} px; nothing to scale to the design size")]
    Degenerate {
        /// The file.
        source_name: String,
        /// The longest side of the bounding box of all regions, in pixels.
        extent_px: f64,
    },
    /// A region outline is invalid once in millimetres (vertex indices count the vertices
    /// left after dropping repeated points).
    #[error("{source_name}: shape {index} ({}): {outline}", shorten(.label))]
    Outline {
        /// The file.
        source_name: String,
        /// Index of the region's shape.
        index: usize,
        /// Its label.
        label: String,
        /// What the core found wrong with the outline.
        outline: embroider_core::Error,
    },
    /// A `hole-<N>` polygon that is a simple polygon on its own (else [`Error::Outline`]
    /// names it) but does not fit its region.
    #[error("{source_name}: shape {index} ({}): {}", shorten(.label), .problem.describe(.label, *.region))]
    HoleFit {
        /// The file.
        source_name: String,
        /// Index of the hole's shape.
        index: usize,
        /// Its label (`hole-N`).
        label: String,
        /// Its region's number `N`.
        region: u32,
        /// What is wrong.
        problem: HoleProblem,
    },
    /// `imageData` is not valid base64.
    #[error("{source_name}: imageData is not valid base64: {source}")]
    ImageData {
        /// The file.
        source_name: String,
        /// What the decoder reported.
        source: base64::DecodeError,
    },
    /// The image was asked for but neither the file nor embedded data is available.
    #[error("{source_name}: {}", missing_image(.image_path, .looked_at))]
    ImageMissing {
        /// The file.
        source_name: String,
        /// `imagePath` as written in the document.
        image_path: String,
        /// Where the image file was looked for, when a path could be resolved.
        looked_at: Option<PathBuf>,
    },
    /// The image file exists but could not be read.
    #[error("{source_name}: cannot read image {}: {source}", .path.display())]
    ImageRead {
        /// The file.
        source_name: String,
        /// The image file.
        path: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// The document cannot be written as JSON: a coordinate is not finite (JSON has no
    /// NaN, and serde_json's `null` would not read back).
    #[error("{source_name}: cannot write JSON: {reason}")]
    Write {
        /// The document's source name.
        source_name: String,
        /// Which shape and point.
        reason: String,
    },
    /// Writing the JSON text failed (the writer's error, or serde_json's).
    #[error("{source_name}: cannot write JSON: {source}")]
    WriteFailed {
        /// The document's source name.
        source_name: String,
        /// The cause.
        source: Box<dyn std::error::Error + Send + Sync + 'static>,
    },
    /// A grid whose geometry does not fit its values (raster fields).
    #[error("{what} grid: {reason}")]
    Grid {
        /// `tone` or `density`.
        what: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A grid node holding a value outside the allowed range (raster fields).
    #[error("{what} grid node ({i}, {j}) holds {value}; expected {expected} or NaN")]
    GridValue {
        /// `tone` or `density`.
        what: &'static str,
        /// Column of the node.
        i: usize,
        /// Row of the node.
        j: usize,
        /// The value found.
        value: f64,
        /// The allowed values.
        expected: &'static str,
    },
    /// The stroke field got no stroke with a non-zero length and a part inside the region.
    #[error("no usable direction stroke: every stroke has zero length or lies outside the region")]
    NoStrokesInRegion,
    /// The stroke interpolation's linear solve failed (should not happen for valid input).
    #[error("direction field interpolation failed: {0}")]
    Interpolation(embroider_core::Error),
    /// An invalid parameter ([`crate::DesignOptions`], a thread width, a clamp, ...).
    #[error("{0}")]
    Parameter(#[from] embroider_core::Error),
}

/// How a hole does not fit its region ([`Error::HoleFit`]); points in design mm, other
/// holes by their shape index (they carry the same label).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum HoleProblem {
    /// The hole crosses or touches the region's outline at `(x, y)`.
    CrossesOutline {
        /// x of a point they share.
        x: f64,
        /// y of a point they share.
        y: f64,
    },
    /// The hole crosses or touches the hole of shape `other` at `(x, y)`.
    CrossesHole {
        /// The other hole's shape index.
        other: usize,
        /// x of a point they share.
        x: f64,
        /// y of a point they share.
        y: f64,
    },
    /// The hole lies outside the region's outline.
    Outside,
    /// The hole lies inside the hole of shape `other`.
    InsideHole {
        /// The other hole's shape index.
        other: usize,
    },
}

impl HoleProblem {
    /// The problem in words, for a hole labelled `label` of region `region`.
    fn describe(&self, label: &str, region: u32) -> String {
        let label = shorten(label);
        match *self {
            HoleProblem::CrossesOutline { x, y } => {
                format!("hole crosses the outline of region-{region} at ({x:.3}, {y:.3}) mm")
            }
            HoleProblem::CrossesHole { other, x, y } => {
                format!("hole crosses shape {other} ({label}) at ({x:.3}, {y:.3}) mm")
            }
            HoleProblem::Outside => format!("hole lies outside region-{region}"),
            HoleProblem::InsideHole { other } => {
                format!("hole lies inside shape {other} ({label})")
            }
        }
    }
}

fn at(position: &Option<(usize, usize)>) -> String {
    match position {
        Some((line, column)) => format!(" at line {line}, column {column}"),
        None => String::new(),
    }
}

/// A value from the file, quoted and cut to 40 characters, for a message.
fn quoted(s: &str) -> String {
    const MAX: usize = 40;
    if s.chars().nth(MAX).is_some() {
        let head: String = s.chars().take(MAX).collect();
        format!("{head:?}...")
    } else {
        format!("{s:?}")
    }
}

/// A pixel coordinate for a message: as written when moderate, in exponent notation when
/// huge (`1e300` would otherwise print as 301 digits).
fn coord(x: &f64) -> String {
    if x.abs() >= 1e9 {
        format!("{x:e}")
    } else {
        x.to_string()
    }
}

fn points_word(count: &usize) -> &'static str {
    if *count == 1 { "point" } else { "points" }
}

fn json_kind(truncated: &bool) -> &'static str {
    if *truncated {
        "truncated JSON"
    } else {
        "not valid JSON"
    }
}

fn missing_image(image_path: &str, looked_at: &Option<PathBuf>) -> String {
    let quoted = shorten(image_path);
    match (image_path.is_empty(), looked_at) {
        (true, _) => "no image: imagePath is empty and no imageData is embedded".to_owned(),
        // Resolving looks for a regular file, so a folder (`"."`, say) is "missing" too:
        // say what it is rather than "not found".
        (false, Some(p)) if p.is_dir() => format!(
            "no image: imagePath '{quoted}' is a directory ({}) and no imageData is embedded",
            p.display()
        ),
        (false, Some(p)) if p.exists() => format!(
            "no image: imagePath '{quoted}' is not a regular file ({}) and no imageData is embedded",
            p.display()
        ),
        (false, Some(p)) => format!(
            "no image: {quoted} not found at {} and no imageData is embedded",
            p.display()
        ),
        (false, None) => format!(
            "no image: {quoted} cannot be resolved (no folder known for the document) and no imageData is embedded"
        ),
    }
}

/// How many characters of a user's value (a label, a path written in the document) a
/// message quotes before cutting it.
pub const MESSAGE_VALUE_CHARS: usize = 60;

/// A user's value as quoted in a message: cut to [`MESSAGE_VALUE_CHARS`] characters with an
/// ellipsis and the full length, so a 100,000-character label does not make a 200 KB line.
pub fn shorten(value: &str) -> Cow<'_, str> {
    shorten_to(value, MESSAGE_VALUE_CHARS)
}

/// [`shorten`] with another limit, in characters.
pub fn shorten_to(value: &str, max_chars: usize) -> Cow<'_, str> {
    match value.char_indices().nth(max_chars) {
        None => Cow::Borrowed(value),
        Some((cut, _)) => Cow::Owned(format!(
            "{}... ({} characters)",
            &value[..cut],
            value.chars().count()
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::{shorten, shorten_to};

    #[test]
    fn long_values_are_cut_with_their_length() {
        assert_eq!(shorten("region-1"), "region-1");
        let long = "é".repeat(100_000);
        let cut = shorten(&long);
        assert!(cut.starts_with(&"é".repeat(60)), "{cut}");
        assert!(cut.ends_with("... (100000 characters)"), "{cut}");
        assert_eq!(shorten_to("abcdef", 3), "abc... (6 characters)");
        assert_eq!(shorten_to("abc", 3), "abc");
    }
}
