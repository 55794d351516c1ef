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
    Image(String),
    /// A Labelme document could not be read or turned into a design (the message names the
    /// file and the shape).
    #[error(transparent)]
    Fields(#[from] embroider_fields::Error),
    /// The design as a whole could not be converted: invalid parameters, an undecodable
    /// image, a thread budget that cannot be met.
    #[error("{source_name}: {reason}")]
    Input {
        /// The document.
        source_name: String,
        /// What is wrong.
        reason: String,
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
    #[error("{source_name}: {label}: {reason}")]
    Region {
        /// The document.
        source_name: String,
        /// The region's label (`region-N`).
        label: String,
        /// The stage and what went wrong in it.
        reason: String,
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
