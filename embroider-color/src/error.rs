//! The error type of `embroider-color`.

use std::path::PathBuf;

/// What can go wrong in colour processing: unreadable images and palette files, regions
/// that cover no pixel, invalid parameters, and thread budgets that cannot be met.
///
/// Messages are lowercase and have no final period, so a caller can prefix them
/// ("region-3: ...").
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// An image file could not be opened or read.
    #[error("cannot read image {path}: {source}")]
    ImageIo {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// Image bytes are not a PNG or JPEG we can decode: an unknown signature, another
    /// format, or a file cut short.
    #[error("cannot decode image {what}: {reason}")]
    ImageDecode {
        /// The file name, or "from memory".
        what: String,
        /// What is wrong with the bytes.
        reason: String,
    },
    /// The PNG or JPEG decoder failed.
    #[error("cannot decode image {what}: {source}")]
    ImageDecoder {
        /// The file name, or "from memory".
        what: String,
        /// The decoder's error.
        source: image::ImageError,
    },
    /// The image has no pixel.
    #[error("image is empty ({width} x {height} pixels)")]
    EmptyImage {
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
    },
    /// The region's outline holds no pixel centre of the image.
    #[error(
        "region covers no pixel centre of the {width} x {height} image \
         (outline bbox ({x0:.1}, {y0:.1}) to ({x1:.1}, {y1:.1}) px)"
    )]
    EmptyMask {
        /// Image width in pixels.
        width: u32,
        /// Image height in pixels.
        height: u32,
        /// Smallest x of the outline, in pixels.
        x0: f64,
        /// Smallest y of the outline, in pixels.
        y0: f64,
        /// Largest x of the outline, in pixels.
        x1: f64,
        /// Largest y of the outline, in pixels.
        y1: f64,
    },
    /// A pixel mask was built for an image of another size.
    #[error("pixel mask was built for a {}x{} image, not {}x{}", mask.0, mask.1, image.0, image.1)]
    MaskMismatch {
        /// The mask's image size.
        mask: (u32, u32),
        /// The image's size.
        image: (u32, u32),
    },
    /// A palette file could not be read.
    #[error("cannot read palette {file}: {source}")]
    PaletteIo {
        /// The file name as given.
        file: String,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// A palette file has a malformed line.
    #[error("{file}:{line}: {reason}")]
    PaletteSyntax {
        /// The file name as given.
        file: String,
        /// The 1-based line number.
        line: usize,
        /// What is wrong with the line.
        reason: String,
    },
    /// A palette or catalogue holds no thread.
    #[error("thread catalogue {name} holds no thread")]
    EmptyCatalogue {
        /// The catalogue's name.
        name: String,
    },
    /// A two-colour region needs two distinct threads but the catalogue has fewer.
    #[error("thread catalogue {name} has {count} thread(s); a two-colour region needs 2")]
    TooFewThreads {
        /// The catalogue's name.
        name: String,
        /// Number of threads in it.
        count: usize,
    },
    /// The design-level budget cannot hold a two-colour region.
    #[error("max_threads = {max_threads} cannot hold region {region}, which needs 2 threads")]
    BudgetTooSmall {
        /// The budget given.
        max_threads: usize,
        /// Index of the first two-colour region.
        region: usize,
    },
    /// A colour given to the matcher is not finite.
    #[error("region {region}: colour {which} is not finite")]
    NonFiniteColor {
        /// Index of the region.
        region: usize,
        /// "s1" or "s2".
        which: &'static str,
    },
    /// A parameter is NaN, infinite, zero, negative or out of range.
    #[error(transparent)]
    Parameter(#[from] embroider_core::Error),
}
