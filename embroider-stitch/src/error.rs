//! The error type of `embroider-stitch`.

/// What can go wrong while joining, planning, building, checking, writing, reading or
/// previewing a design. The whole-design pipeline's errors are `embroider_cli::Error`.
///
/// Messages are lowercase, have no final period and carry the context a user needs: the
/// index of the offending stitch record, coordinates in design millimetres, the format and the
/// byte offset in a file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Reading or writing the underlying stream failed.
    #[error("i/o error: {0}")]
    Io(#[from] std::io::Error),
    /// A geometry or parameter check of `embroider-core` failed.
    #[error(transparent)]
    Core(#[from] embroider_core::Error),
    /// A stitch record has a NaN or infinite coordinate.
    #[error("stitch record {index} is not a finite point ({x}, {y})")]
    NonFinite {
        /// Index of the record in `Design::stitches`.
        index: usize,
        /// Its x coordinate in mm.
        x: f64,
        /// Its y coordinate in mm.
        y: f64,
    },
    /// A stitch record lies farther from the origin than the design model or a format allows.
    #[error(
        "stitch record {index} at ({x:.1}, {y:.1}) mm is outside the {scope} range of +-{limit_mm} mm"
    )]
    OutOfRange {
        /// Index of the record in `Design::stitches`.
        index: usize,
        /// Its x coordinate in mm.
        x: f64,
        /// Its y coordinate in mm.
        y: f64,
        /// "design" or the format's name.
        scope: &'static str,
        /// The largest allowed absolute coordinate, in mm.
        limit_mm: f64,
    },
    /// An `End` record is followed by more records.
    #[error("stitch record {index} is an end command but {after} records follow it")]
    MisplacedEnd {
        /// Index of the `End` record.
        index: usize,
        /// Number of records after it.
        after: usize,
    },
    /// The thread list does not match the colour blocks (one thread per block, or none).
    #[error(
        "design has {threads} threads for {blocks} colour blocks (one per block, or none, is required)"
    )]
    ThreadCount {
        /// Number of threads in the design.
        threads: usize,
        /// Number of colour blocks (colour changes + 1).
        blocks: usize,
    },
    /// The design is too large for a field of the format.
    #[error("{format}: {what} is {value}, above the format's maximum of {max}")]
    TooLarge {
        /// Format name ("DST", ...).
        format: &'static str,
        /// What overflowed ("colour blocks", "stitch block bytes", ...).
        what: &'static str,
        /// The value needed.
        value: u64,
        /// The largest value the format can store.
        max: u64,
    },
    /// The file is shorter than its structure requires.
    #[error("{format}: file ends at byte {len} but {what} needs {needed} bytes")]
    Truncated {
        /// Format name.
        format: &'static str,
        /// What was being read ("header", "PEC block", ...).
        what: &'static str,
        /// Bytes the structure needs (counted from the start of the file).
        needed: u64,
        /// Actual file length.
        len: u64,
    },
    /// A file goes beyond one of the readers' limits: `MAX_FILE_BYTES`, `MAX_RECORDS` or
    /// `MAX_COLOR_CHANGES` (far beyond any real design; see `docs/formats.md`).
    #[error("{format}: more than {limit} {what} (the readers' limit for machine files)")]
    ReaderLimit {
        /// Format name.
        format: &'static str,
        /// What is counted ("bytes of input", "stitch records", "colour changes").
        what: &'static str,
        /// The limit.
        limit: u64,
    },
    /// The file does not have the format's signature or a header field is inconsistent.
    #[error("{format}: {reason}")]
    BadHeader {
        /// Format name.
        format: &'static str,
        /// What is wrong, with the offending value.
        reason: String,
    },
    /// A record the reader does not understand, with more data after it.
    #[error("{format}: unknown record {bytes:02x?} at byte {offset}")]
    UnknownRecord {
        /// Format name.
        format: &'static str,
        /// Byte offset of the record in the file.
        offset: u64,
        /// The record's bytes.
        bytes: Vec<u8>,
    },
    /// A triangulation handed to the joiner was computed on other lines.
    #[error("triangulation does not match the lines: {reason}")]
    TriangulationMismatch {
        /// What differs, with the counts.
        reason: String,
    },
    /// A preview image would be too large to allocate.
    #[error(
        "preview of {width} x {height} pixels is above the limit of {limit} pixels; lower px_per_mm"
    )]
    PreviewTooLarge {
        /// Width in pixels.
        width: u64,
        /// Height in pixels.
        height: u64,
        /// Largest pixel count allowed.
        limit: u64,
    },
    /// Encoding the preview image failed.
    #[error("png encoding failed: {0}")]
    Image(String),
    /// A line vertex handed to the joiner or the planner is NaN or infinite.
    #[error("line {line} vertex {index} is not a finite point ({x}, {y})")]
    NonFiniteVertex {
        /// Index of the line (0 for a single path).
        line: usize,
        /// Index of the vertex in the line.
        index: usize,
        /// Its x coordinate in mm.
        x: f64,
        /// Its y coordinate in mm.
        y: f64,
    },
}

/// `Err(NonFiniteVertex)` for the first vertex of `points` (line `line`) that is NaN or
/// infinite.
pub(crate) fn check_finite(line: usize, points: &[embroider_core::Point]) -> Result<(), Error> {
    match points
        .iter()
        .position(|p| !(p.x.is_finite() && p.y.is_finite()))
    {
        Some(index) => Err(Error::NonFiniteVertex {
            line,
            index,
            x: points[index].x,
            y: points[index].y,
        }),
        None => Ok(()),
    }
}
