//! Concrete fields for embroider: the direction field interpolated from strokes, raster
//! densities, analytic fields, and the Labelme reader.
#![deny(clippy::print_stdout, clippy::print_stderr)]

mod strokes;

pub use strokes::Stroke;
