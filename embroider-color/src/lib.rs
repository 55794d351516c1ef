//! Colour for embroider (paper section 4.3, "Colors and Density" and "Thread Colors"):
//! thread catalogues, and (to come) tone extraction by PCA in CMY space and CIEDE2000 plus
//! WCAG-contrast thread matching.
#![deny(clippy::print_stdout, clippy::print_stderr)]

mod threads;

pub use threads::{Catalogue, Thread};
