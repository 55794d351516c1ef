//! Colour for embroider (paper section 4.3, "Colors and Density" and "Thread Colors").
//!
//! * Tone extraction ([`extract_tone`]): the pixels of a region, optional bilateral
//!   denoising, PCA in CMY, robust end colours `s1` (background) and `s2` (foreground), and
//!   the share `t` of `s2` at every pixel as a [`ScalarGrid`](embroider_core::ScalarGrid) in
//!   pixel units, from which the density `alpha = t / b` follows.
//! * Threads: built-in machine charts ([`Catalogue::builtin`]), user palettes in GIMP `.gpl`
//!   or CSV form ([`read_gpl`], [`read_csv`]).
//! * Matching ([`Matcher`]): the paper's loss
//!   `E(t1, t2) = dE00(s1, t1) + dE00(s2, t2) + w max(C(s1, s2) - C(t1, t2), 0)`, minimised
//!   exactly over ordered pairs of distinct threads; and a design-level thread budget
//!   ([`assign_threads`]) that keeps the whole design within `max_threads` threads.
//!
//! ```
//! use embroider_color::{Catalogue, Color, MatchParams, Matcher};
//!
//! let brother = Catalogue::brother_pec();
//! let matcher = Matcher::new(&brother)?;
//! let pink = Color::from_srgb8([240, 150, 170]);
//! let white = Color::from_srgb8([250, 250, 250]);
//! let best = matcher.best_pair(pink, white, &MatchParams::default())?;
//! assert_ne!(best.background, best.foreground);
//! assert!(best.energy < 15.0);
//! # Ok::<(), embroider_color::Error>(())
//! ```
#![deny(clippy::print_stdout, clippy::print_stderr)]

mod bilateral;
mod budget;
mod color;
mod error;
mod imageio;
mod look;
mod mask;
mod matching;
mod palettes;
mod par;
mod pca;
mod threads;

pub use bilateral::BilateralParams;
pub use budget::{
    BudgetParams, RegionColors, RegionThreads, ThreadAssignment, ThreadSource, assign_threads,
    choose_threads,
};
pub use color::{Color, contrast_from_luminance, contrast_ratio, delta_e2000};
/// The layer below (regions, grids, threads), re-exported so callers name the same version.
pub use embroider_core;
pub use error::Error;
/// The image crate of [`RgbImage`], re-exported so callers use the same version.
pub use image;
pub use image::RgbImage;
pub use imageio::{decode_image, decode_image_named, read_image};
pub use look::{LookOption, LookParams, Menu, Prediction, PreparedPalette, RegionLook};
pub use mask::PixelMask;
pub use matching::{MatchParams, Matcher, PairMatch, SingleMatch};
pub use palettes::{read_csv, read_csv_path, read_gpl, read_gpl_path, read_palette_path};
pub use pca::{RegionTone, ToneParams, ToneSpace, ToneStats, extract_tone, extract_tone_masked};
pub use threads::{BUILTIN_CATALOGUES, Catalogue, Thread, ThreadColor};
