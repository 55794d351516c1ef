//! The error type of the whole-design pipeline.

/// What can go wrong while converting a design: the Labelme document, the parameters, the
/// image, the thread budget, the memory budget, one region's stages.
///
/// Messages are lowercase, have no final period and name the document and, where one region
/// is at fault, its label.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A geometry or parameter check of `embroider-core` failed.
    #[error(transparent)]
    Core(#[from] embroider_core::Error),
    /// Joining, planning or building the design failed (`embroider-stitch`).
    #[error(transparent)]
    Stitch(#[from] embroider_stitch::Error),
    /// Encoding the demo's image failed.
    #[error("png encoding failed: {0}")]
    Png(#[source] image::ImageError),
    /// A Labelme document could not be read or turned into a design (the message names the
    /// file and the shape).
    #[error(transparent)]
    Fields(#[from] embroider_fields::Error),
    /// The parameters are invalid ([`crate::PipelineParams::validate`]'s error, with the
    /// document it was given for).
    #[error("{source_name}: {source}")]
    Params {
        /// The document.
        source_name: String,
        /// What is wrong.
        source: Box<Error>,
    },
    /// A built-in palette name that does not exist.
    #[error("{name}: unknown palette (built in: {})", embroider_color::BUILTIN_CATALOGUES.join(", "))]
    UnknownPalette {
        /// The name given.
        name: String,
    },
    /// The design's image could not be decoded.
    #[error("{source_name}: {source}")]
    Image {
        /// The document.
        source_name: String,
        /// The decoder's error (it names the image).
        source: Box<embroider_color::Error>,
    },
    /// The threads could not be chosen (a budget that cannot hold the regions, say).
    #[error("{source_name}: threads: {source}")]
    Threads {
        /// The document.
        source_name: String,
        /// Why.
        source: Box<embroider_color::Error>,
    },
    /// The design would need more memory than the budget
    /// ([`crate::PipelineParams::memory_budget_bytes`]); refused before any work.
    #[error(
        "{source_name}: the design would need about {} ({}), above the budget of {}; lower --size-mm or raise --thread-mm",
        gib(*bytes), stitch_count(*stitches), gib(*budget_bytes as f64)
    )]
    TooMuchWork {
        /// The document.
        source_name: String,
        /// Estimated peak memory, bytes ([`crate::WorkEstimate::bytes`]).
        bytes: f64,
        /// Estimated stitches ([`crate::WorkEstimate::stitches`]).
        stitches: f64,
        /// The budget, bytes.
        budget_bytes: u64,
    },
    /// One region could not be converted.
    #[error("{source_name}: {label}: {source}")]
    Region {
        /// The document.
        source_name: String,
        /// The region's label (`region-N`).
        label: String,
        /// The stage that failed and its error (boxed: it keeps [`Error`] small).
        source: Box<RegionError>,
    },
    /// A file could not be read, written or renamed (`embroider serve`'s save).
    #[error("{}: cannot {action}: {source}", .path.display())]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// What was being done: `write`, `rename`, `back up`, ...
        action: &'static str,
        /// The system's error.
        source: std::io::Error,
    },
    /// The server could not listen on its address (`embroider serve`).
    #[error("cannot listen on {addr}: {source}")]
    Listen {
        /// The address, `127.0.0.1:PORT`.
        addr: String,
        /// The system's error.
        source: std::io::Error,
    },
    /// A bug: a region worker panicked.
    #[error("{source_name}: internal error: a region worker panicked")]
    Panicked {
        /// The document.
        source_name: String,
    },
}

/// The stage of one region's conversion that failed, with the failing crate's error, so a
/// caller can match it (`RegionError::Colors(embroider_color::Error::EmptyMask { .. })`).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RegionError {
    /// The outline, converted to image pixels, is not a valid region.
    #[error("outline in pixels: {0}")]
    Outline(#[source] embroider_core::Error),
    /// Colour extraction (`embroider-color`).
    #[error("colours: {0}")]
    Colors(#[source] embroider_color::Error),
    /// The direction field from the strokes (`embroider-fields`).
    #[error("direction field: {0}")]
    Field(#[source] embroider_fields::Error),
    /// The search for the direction field's singular points (`embroider-core`).
    #[error("singular points: {0}")]
    Singular(#[source] embroider_core::Error),
    /// The foreground's density from the tone (`embroider-fields`).
    #[error("density: {0}")]
    Density(#[source] embroider_fields::Error),
    /// A layer's engine, regulariser, joining or planning.
    #[error("{layer} layer: {source}")]
    Layer {
        /// "background" or "foreground".
        layer: &'static str,
        /// What failed.
        source: Box<Error>,
    },
}

/// `1.5 GiB`, `300 MiB`.
fn gib(bytes: f64) -> String {
    let g = bytes / f64::from(1u32 << 30);
    if g >= 1.0 {
        format!("{g:.1} GiB")
    } else {
        format!("{:.0} MiB", bytes / f64::from(1u32 << 20))
    }
}

/// `about 3.1 M stitches`, `about 73000 stitches`.
fn stitch_count(n: f64) -> String {
    if n >= 1e6 {
        format!("about {:.1} M stitches", n / 1e6)
    } else {
        format!("about {} stitches", (n / 1000.0).round() as u64 * 1000)
    }
}

/// The error and its causes on one line, each cause once: many library errors already quote
/// their source in their own message, so a cause whose text is already there is skipped.
/// What the `embroider` binary prints after `embroider: ` and what `embroider serve`'s page
/// shows for a refused edit.
pub fn one_line(e: &(dyn std::error::Error + 'static)) -> String {
    let mut line = String::new();
    let mut cause = Some(e);
    while let Some(c) = cause {
        let text = c.to_string();
        if !line.contains(&text) {
            if !line.is_empty() {
                line.push_str(": ");
            }
            line.push_str(&text);
        }
        cause = c.source();
    }
    let line = line.replace(['\n', '\r'], " ");
    // A last guard: the messages quote user values already shortened, but never print an
    // unbounded line.
    embroider_fields::internals::shorten_to(&line, 2000).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_cause_is_printed_once() {
        // A library error that quotes its source and also returns it from `source()`.
        let io = std::io::Error::from(std::io::ErrorKind::IsADirectory);
        let e = embroider_color::Error::PaletteIo {
            file: "p.csv".into(),
            source: io,
        };
        let line = one_line(&e);
        assert_eq!(line.matches("directory").count(), 1, "{line}");
        assert!(line.starts_with("cannot read palette p.csv: "), "{line}");
    }

    #[test]
    fn causes_not_yet_quoted_are_kept() {
        let e = Error::Io {
            path: "out.json".into(),
            action: "write",
            source: std::io::Error::other("disk on fire"),
        };
        assert_eq!(one_line(&e), "out.json: cannot write: disk on fire");
    }
}
