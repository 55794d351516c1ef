//! Machine embroidery formats: Tajima DST, Melco EXP, Brother PES (with its PEC block) and
//! Janome JEF.
//!
//! Machine units (0.1 mm, integers) appear only in this module. A writer first checks the
//! design with [`machine`] (validation and the format's range, in one pass) and then turns it
//! into machine records with [`Machine::records`]: every absolute position is rounded to the
//! 0.1 mm grid and only then are differences taken, so rounding never accumulates; a move
//! longer than the format's per-record limit is split into several records of the same kind
//! on the straight line (a long stitch into shorter stitches, a long jump into jumps), never
//! wrapped. Facts and conventions are collected in `docs/formats.md`.
//!
//! The readers bound what a file can cost: at most [`MAX_FILE_BYTES`] of input,
//! [`MAX_RECORDS`] records and [`MAX_COLOR_CHANGES`] colour changes, far beyond any real
//! design (the "Limits" section of `docs/formats.md`).

use std::io::{Read, Write};
use std::path::Path;

use crate::Error;
use crate::design::Design;

mod builder;
mod bytes;
mod machine;

pub(crate) mod dst;
pub(crate) mod exp;
pub(crate) mod jef;
pub(crate) mod pes;

pub(crate) use builder::Builder;
pub(crate) use bytes::{
    CHUNK, chart_thread, flush_full, get_u32, label, palette_indices, put_f32, put_i16, put_i32,
    put_u16, put_u32, read_all,
};
pub use dst::{read_dst, write_dst};
pub use exp::{read_exp, write_exp};
pub use jef::{read_jef, write_jef};
pub(crate) use machine::{Machine, Op, machine};
pub use pes::{read_pes, write_pes};

/// A machine embroidery file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Format {
    /// Tajima DST: 512-byte text header, 3-byte balanced-ternary records, +-12.1 mm per record.
    Dst,
    /// Melco EXP (read by Bernina): headerless 2-byte records, +-12.7 mm per record.
    Exp,
    /// Brother PES version 6 with its PEC block: the threads' RGB, code, name and brand in the
    /// PES header, Brother palette indices and 7- or 12-bit deltas (+-204.7 mm per record) in
    /// the PEC block.
    Pes,
    /// Janome JEF: binary header with Janome palette indices, 2-byte records, +-12.7 mm.
    Jef,
}

/// Per-format limits in machine units (0.1 mm).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Spec {
    /// Format name for messages.
    pub name: &'static str,
    /// Largest displacement per axis in one record.
    pub max_step: i32,
    /// Largest absolute coordinate per axis.
    pub max_abs: i32,
}

impl Spec {
    /// A count or size beyond what this format's header can store.
    pub(crate) fn too_large(&self, what: &'static str, value: u64, max: u64) -> Error {
        Error::TooLarge {
            format: self.name,
            what,
            value,
            max,
        }
    }

    /// A file of `len` bytes that ends before `what`, which needs `needed` bytes.
    pub(crate) fn truncated(&self, what: &'static str, needed: usize, len: usize) -> Error {
        Error::Truncated {
            format: self.name,
            what,
            needed: needed as u64,
            len: len as u64,
        }
    }
}

impl Format {
    /// All formats, in the order DST, EXP, PES, JEF.
    pub const ALL: [Format; 4] = [Format::Dst, Format::Exp, Format::Pes, Format::Jef];

    /// The format for a file extension (`"dst"`, `".PES"`, ...; case-insensitive).
    pub fn from_extension(ext: &str) -> Option<Format> {
        let e = ext.trim_start_matches('.').to_ascii_lowercase();
        match e.as_str() {
            "dst" => Some(Format::Dst),
            "exp" => Some(Format::Exp),
            "pes" => Some(Format::Pes),
            "jef" => Some(Format::Jef),
            _ => None,
        }
    }

    /// The format for a path's extension.
    pub fn from_path(path: impl AsRef<Path>) -> Option<Format> {
        path.as_ref()
            .extension()
            .and_then(|e| e.to_str())
            .and_then(Format::from_extension)
    }

    /// The usual file extension, lowercase without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Dst => "dst",
            Format::Exp => "exp",
            Format::Pes => "pes",
            Format::Jef => "jef",
        }
    }

    /// The format's name, uppercase ("DST").
    pub fn name(self) -> &'static str {
        self.spec().name
    }

    pub(crate) fn spec(self) -> Spec {
        match self {
            Format::Dst => dst::SPEC,
            Format::Exp => exp::SPEC,
            Format::Pes => pes::SPEC,
            Format::Jef => jef::SPEC,
        }
    }

    /// Largest displacement per axis that one record stores, in mm (DST 12.1, EXP and JEF
    /// 12.7, PES 204.7). Longer moves are split into several records.
    pub fn max_step_mm(self) -> f64 {
        f64::from(self.spec().max_step) / 10.0
    }

    /// Largest absolute coordinate per axis the writer accepts, in mm.
    pub fn max_coordinate_mm(self) -> f64 {
        f64::from(self.spec().max_abs) / 10.0
    }

    /// Writes `design` in this format. The design is validated first.
    pub fn write(self, design: &Design, w: impl Write) -> Result<(), Error> {
        match self {
            Format::Dst => write_dst(design, w),
            Format::Exp => write_exp(design, w),
            Format::Pes => write_pes(design, w),
            Format::Jef => write_jef(design, w),
        }
    }

    /// Reads a design in this format. Input beyond [`MAX_FILE_BYTES`], [`MAX_RECORDS`] or
    /// [`MAX_COLOR_CHANGES`] is refused with [`Error::ReaderLimit`] (at most
    /// `MAX_FILE_BYTES + 1` bytes are taken from `r`).
    pub fn read(self, r: impl Read) -> Result<Design, Error> {
        match self {
            Format::Dst => read_dst(r),
            Format::Exp => read_exp(r),
            Format::Pes => read_pes(r),
            Format::Jef => read_jef(r),
        }
    }

    /// The design as this format stores it and as [`Format::read`] returns its records:
    /// every position rounded to 0.1 mm, moves longer than [`Format::max_step_mm`] split into
    /// several records, jumps that do not move dropped, `Trim`/`ColorChange` at the current
    /// position, and one `End` last. Name and threads are kept as given (readers return what
    /// the file can store of them).
    pub fn quantize(self, design: &Design) -> Result<Design, Error> {
        let m = machine(design, &self.spec())?;
        let mut b = Builder::unlimited(design.stitches.len() + 1);
        for r in m.records() {
            b.push(r.op.command(), i64::from(r.dx), i64::from(r.dy))?;
        }
        let mut d = b.finish(String::new(), Vec::new())?;
        d.name = design.name.clone();
        d.threads = design.threads.clone();
        Ok(d)
    }
}

impl std::fmt::Display for Format {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Largest machine file the readers accept, in bytes (64 MiB).
///
/// [`MAX_RECORDS`] records take at most 40 MB in any of the formats (DST 3 bytes a record,
/// EXP, JEF and PES 2 to 4), so no design the readers accept needs a larger file; a real
/// design of a few hundred thousand stitches is about 1 MB. The readers read at most this
/// many bytes plus one, so an endless stream ends with [`Error::ReaderLimit`].
pub const MAX_FILE_BYTES: u64 = 64 << 20;

/// Most stitch records (of any command) the readers return: 10 million.
///
/// A large design has a few hundred thousand stitches, and a 10 million stitch design takes
/// days to sew; the cap bounds a read design at 240 MB (24 bytes a record).
pub const MAX_RECORDS: usize = 10_000_000;

/// Most colour changes the readers accept in one file: 10,000.
///
/// A real design has at most a few hundred (a machine has 1 to 15 needles, and the headers
/// count them in 3 decimal digits for DST and one byte for PEC). Each colour block gets a
/// thread with three strings (about 200 bytes), so the cap keeps the threads of a read design
/// under 2 MB however the file is made; a file declaring more threads than this has only its
/// first `MAX_COLOR_CHANGES + 1` read.
pub const MAX_COLOR_CHANGES: usize = 10_000;

#[cfg(test)]
mod tests {
    use super::machine::{Record, to_units};
    use super::*;
    use embroider_core::pt;

    const SPEC: Spec = Spec {
        name: "TEST",
        max_step: 121,
        max_abs: 1000,
    };

    fn machine_records(d: &Design, spec: &Spec) -> Result<Vec<Record>, Error> {
        Ok(machine(d, spec)?.records().collect())
    }

    /// The records of one move by `(dx, dy)` from `(x, y)`, in units.
    fn split(x: i32, y: i32, dx: i32, dy: i32) -> Vec<Record> {
        let mut d = Design::default();
        let mm = |u: i32| f64::from(u) / 10.0;
        d.jump_to(pt(mm(x), mm(y)));
        d.stitch_to(pt(mm(x + dx), mm(y + dy)));
        let spec = Spec {
            max_abs: 30_000,
            ..SPEC
        };
        let r = machine_records(&d, &spec).unwrap();
        r.into_iter().filter(|r| r.op == Op::Stitch).collect()
    }

    #[test]
    fn rounding_is_on_absolute_positions() {
        // 0.04 mm steps round to 0 one by one but the absolute position still arrives.
        let mut d = Design::default();
        for k in 1..=100 {
            d.stitch_to(pt(0.04 * f64::from(k), 0.0));
        }
        let r = machine_records(&d, &SPEC).unwrap();
        assert_eq!(r.last().unwrap().x, 40);
        assert_eq!(r.iter().map(|r| r.dx).sum::<i32>(), 40);
    }

    #[test]
    fn long_moves_split_into_fewest_records_within_the_limit() {
        let out = split(5, -3, 500, -121);
        assert_eq!(out.len(), 5);
        assert!(out.iter().all(|r| r.dx.abs() <= 121 && r.dy.abs() <= 121));
        assert_eq!((out[4].x, out[4].y), (505, -124));
        assert_eq!(out.iter().map(|r| r.dx).sum::<i32>(), 500);
        let out = split(0, 0, 242, 0);
        assert_eq!(out.len(), 2);
        assert_eq!((out[0].dx, out[1].dx), (121, 121));
        for (dx, dy) in [(-1000, 7), (243, -243), (1, 0), (0, 0), (-122, 122)] {
            let out = split(0, 0, dx, dy);
            let n = (dx.abs().max(dy.abs()) + 120) / 121;
            assert_eq!(out.len() as i32, n.max(1));
            assert!(out.iter().all(|r| r.dx.abs() <= 121 && r.dy.abs() <= 121));
            assert_eq!((out.last().unwrap().x, out.last().unwrap().y), (dx, dy));
        }
    }

    #[test]
    fn conversion_is_checked() {
        assert_eq!(to_units(1.25, 1000), Some(13));
        assert_eq!(to_units(-1.25, 1000), Some(-13));
        assert_eq!(to_units(100.0, 1000), Some(1000));
        assert_eq!(to_units(100.06, 1000), None);
        assert_eq!(to_units(f64::NAN, 1000), None);
        assert_eq!(to_units(f64::INFINITY, 1000), None);
        let mut d = Design::default();
        d.stitch_to(pt(1.0, 0.0));
        d.stitch_to(pt(1.0, -150.0));
        let e = machine_records(&d, &SPEC).unwrap_err();
        assert_eq!(
            e.to_string(),
            "stitch record 1 at (1.0, -150.0) mm is outside the TEST range of +-100 mm"
        );
    }

    #[test]
    fn zero_jumps_are_dropped_and_non_moves_sit_at_the_position() {
        let mut d = Design::default();
        d.jump_to(pt(1.0, 1.0));
        d.jump_to(pt(1.01, 1.0));
        d.trim();
        d.stitch_to(pt(1.0, 1.0));
        d.end();
        let r = machine_records(&d, &SPEC).unwrap();
        assert_eq!(r.len(), 3);
        assert_eq!(r[1].op, Op::Trim);
        assert_eq!((r[1].x, r[1].y), (10, 10));
        assert_eq!((r[2].dx, r[2].dy), (0, 0));
    }

    #[test]
    fn extensions_and_labels() {
        assert_eq!(Format::from_extension(".PES"), Some(Format::Pes));
        assert_eq!(Format::from_extension("vp3"), None);
        assert_eq!(Format::from_path("a/b.Jef"), Some(Format::Jef));
        assert_eq!(Format::from_path("noext"), None);
        for f in Format::ALL {
            assert_eq!(Format::from_extension(f.extension()), Some(f));
        }
        assert_eq!(label("feather\u{e9} design", 9), "feather_");
        assert_eq!(label(&label("feather\u{e9} design", 9), 9), "feather_");
        assert_eq!(label("  padded  ", 16), "padded");
        assert_eq!(label("", 8), "Untitled");
        assert_eq!(Format::Dst.max_step_mm(), 12.1);
        assert_eq!(Format::Pes.max_step_mm(), 204.7);
    }
}
