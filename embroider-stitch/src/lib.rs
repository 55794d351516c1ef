//! From streamlines to machine files (paper section 3.5 and after).
//!
//! Planned content: joining streamlines into one path per layer, stitch planning, the
//! `Design` model, DST/EXP/PES/JEF writers and readers, previews, quality metrics, and the
//! whole-design pipeline. Nothing is public yet.
#![deny(clippy::print_stdout, clippy::print_stderr)]
