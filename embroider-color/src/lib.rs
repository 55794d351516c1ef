//! Colour for embroider (paper section 4.3, "Colors and Density" and "Thread Colors").
//!
//! Planned content: tone extraction by PCA in CMY space, thread catalogues, and CIEDE2000 plus
//! WCAG-contrast thread matching. Nothing is public yet.
#![deny(clippy::print_stdout, clippy::print_stderr)]
