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

use embroider_core::{Catalogue, Thread};

use crate::Error;
use crate::design::{Command, Design, MAX_COORDINATE_MM, Stitch, placeholder_thread};

pub(crate) mod dst;
pub(crate) mod exp;
pub(crate) mod jef;
pub(crate) mod pes;

pub use dst::{read_dst, write_dst};
pub use exp::{read_exp, write_exp};
pub use jef::{read_jef, write_jef};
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

/// A machine-level command: the design's commands without `End` (writers add their own end
/// marker).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Op {
    Stitch,
    Jump,
    Trim,
    ColorChange,
}

impl Op {
    pub(crate) fn command(self) -> Command {
        match self {
            Op::Stitch => Command::Stitch,
            Op::Jump => Command::Jump,
            Op::Trim => Command::Trim,
            Op::ColorChange => Command::ColorChange,
        }
    }
}

/// One machine record in 0.1 mm units, y down: the displacement it stores (within the
/// format's `max_step`; zero for `Trim` and `ColorChange`) and the absolute position after it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Record {
    pub op: Op,
    pub dx: i32,
    pub dy: i32,
    pub x: i32,
    pub y: i32,
}

/// Rounds a coordinate in mm to machine units (half away from zero), or `None` when it is
/// not finite or beyond `max_abs` units.
#[inline]
pub(crate) fn to_units(mm: f64, max_abs: i32) -> Option<i32> {
    let u = mm * 10.0;
    // The comparison is false for NaN, so NaN is rejected too. Within the range the integer
    // part and the fraction `u - t` are exact, which makes this `u.round()` without libm.
    if !(u.abs() < f64::from(max_abs) + 0.5) {
        return None;
    }
    let t = u as i32;
    let f = u - f64::from(t);
    // Branch-free: the fraction of real coordinates is random, so branches mispredict.
    Some(t + i32::from(f >= 0.5) - i32::from(f <= -0.5))
}

/// `a / n` rounded half away from zero, for `n > 0`.
fn round_div(a: i64, n: i64) -> i64 {
    if a >= 0 {
        (2 * a + n) / (2 * n)
    } else {
        -((-2 * a + n) / (2 * n))
    }
}

/// The fewest records of at most `max_step` units per axis for a move by `(dx, dy)`.
fn steps(dx: i32, dy: i32, max_step: i32) -> u32 {
    let m = max_step as u32;
    dx.unsigned_abs()
        .div_ceil(m)
        .max(dy.unsigned_abs().div_ceil(m))
        .max(1)
}

/// A design checked against a format's range, with what headers need to know up front.
/// [`Machine::records`] turns it into machine records, as often as a writer needs.
pub(crate) struct Machine<'a> {
    stitches: &'a [Stitch],
    max_step: i32,
    /// Bounds `(min_x, min_y, max_x, max_y)` of the positions of the `Stitch` and `Jump`
    /// records (split records lie on segments between them), or zeros without moves.
    pub bounds: (i32, i32, i32, i32),
    /// Whether there is at least one `Stitch` or `Jump` record.
    pub has_moves: bool,
    /// Number of colour changes.
    pub color_changes: usize,
    /// Number of trims.
    pub trims: usize,
    /// Number of `Stitch` records after splitting.
    pub stitch_records: usize,
    /// Number of `Jump` records after splitting (zero-length jumps dropped).
    pub jump_records: usize,
    /// The last position.
    pub end: (i32, i32),
}

/// Validates the design and checks every position against `spec`'s range (see the module
/// docs for the rounding).
pub(crate) fn machine<'a>(design: &'a Design, spec: &Spec) -> Result<Machine<'a>, Error> {
    let mut m = Machine {
        stitches: &design.stitches,
        max_step: spec.max_step,
        bounds: (0, 0, 0, 0),
        has_moves: false,
        color_changes: 0,
        trims: 0,
        stitch_records: 0,
        jump_records: 0,
        end: (0, 0),
    };
    let (mut x, mut y) = (0, 0);
    let (mut lo_x, mut lo_y, mut hi_x, mut hi_y) = (i32::MAX, i32::MAX, i32::MIN, i32::MIN);
    // One pass: `Design::validate` and the format's range (a second pass over a large design
    // costs as much as the conversion itself).
    for (index, s) in design.stitches.iter().enumerate() {
        design.check_record(index, s)?;
        match s.command {
            Command::ColorChange => m.color_changes += 1,
            Command::Trim => m.trims += 1,
            Command::Stitch | Command::Jump => {
                let (Some(nx), Some(ny)) =
                    (to_units(s.x, spec.max_abs), to_units(s.y, spec.max_abs))
                else {
                    return Err(Error::OutOfRange {
                        index,
                        x: s.x,
                        y: s.y,
                        scope: spec.name,
                        limit_mm: f64::from(spec.max_abs) / 10.0,
                    });
                };
                if s.command == Command::Jump && (nx, ny) == (x, y) {
                    continue;
                }
                let (dx, dy) = (nx - x, ny - y);
                let n = if dx.abs() <= spec.max_step && dy.abs() <= spec.max_step {
                    1
                } else {
                    steps(dx, dy, spec.max_step) as usize
                };
                if s.command == Command::Stitch {
                    m.stitch_records += n;
                } else {
                    m.jump_records += n;
                }
                (x, y) = (nx, ny);
                m.has_moves = true;
                (lo_x, lo_y, hi_x, hi_y) = (lo_x.min(x), lo_y.min(y), hi_x.max(x), hi_y.max(y));
            }
            Command::End => {}
        }
    }
    design.check_threads(m.color_changes)?;
    m.end = (x, y);
    if m.has_moves {
        m.bounds = (lo_x, lo_y, hi_x, hi_y);
    }
    Ok(m)
}

impl Machine<'_> {
    /// The machine records: every absolute position rounded to the grid, then differences;
    /// a move beyond `max_step` split into the fewest records on the straight line, each
    /// ending on a rounded point of the segment; jumps that do not move dropped; `End`
    /// gives no record.
    #[inline]
    pub(crate) fn records(&self) -> Records<'_> {
        Records {
            stitches: self.stitches.iter(),
            max_step: self.max_step,
            x: 0,
            y: 0,
            split: None,
        }
    }
}

/// Iterator over the records of a [`Machine`].
pub(crate) struct Records<'a> {
    stitches: std::slice::Iter<'a, Stitch>,
    max_step: i32,
    x: i32,
    y: i32,
    split: Option<Split>,
}

/// A long move being split: record `k` of `n` from `(x0, y0)` by `(dx, dy)`.
struct Split {
    op: Op,
    x0: i32,
    y0: i32,
    dx: i64,
    dy: i64,
    k: i64,
    n: i64,
    px: i32,
    py: i32,
}

impl Iterator for Records<'_> {
    type Item = Record;

    // Always inlined: writers loop over records several times and a call per record costs
    // as much as the conversion.
    #[inline(always)]
    fn next(&mut self) -> Option<Record> {
        loop {
            if let Some(s) = &mut self.split {
                s.k += 1;
                // Absolute targets on the segment, rounded; differences of rounded targets
                // stay within `max_step` because each exact step is at most `max_step`.
                let qx = s.x0 + round_div(s.k * s.dx, s.n) as i32;
                let qy = s.y0 + round_div(s.k * s.dy, s.n) as i32;
                let r = Record {
                    op: s.op,
                    dx: qx - s.px,
                    dy: qy - s.py,
                    x: qx,
                    y: qy,
                };
                (s.px, s.py) = (qx, qy);
                if s.k == s.n {
                    self.split = None;
                }
                return Some(r);
            }
            let s = self.stitches.next()?;
            let op = match s.command {
                Command::Stitch => Op::Stitch,
                Command::Jump => Op::Jump,
                Command::Trim => Op::Trim,
                Command::ColorChange => Op::ColorChange,
                Command::End => continue,
            };
            if op == Op::Trim || op == Op::ColorChange {
                return Some(Record {
                    op,
                    dx: 0,
                    dy: 0,
                    x: self.x,
                    y: self.y,
                });
            }
            // `machine` checked the range, so the fallback never applies.
            let nx = to_units(s.x, i32::MAX / 2).unwrap_or(self.x);
            let ny = to_units(s.y, i32::MAX / 2).unwrap_or(self.y);
            let (x0, y0) = (self.x, self.y);
            let (dx, dy) = (nx - x0, ny - y0);
            if op == Op::Jump && dx == 0 && dy == 0 {
                continue;
            }
            (self.x, self.y) = (nx, ny);
            if dx.abs() <= self.max_step && dy.abs() <= self.max_step {
                return Some(Record {
                    op,
                    dx,
                    dy,
                    x: nx,
                    y: ny,
                });
            }
            // Emitted piece by piece by the branch above.
            self.split = Some(Split {
                op,
                x0,
                y0,
                dx: i64::from(dx),
                dy: i64::from(dy),
                k: 0,
                n: i64::from(steps(dx, dy, self.max_step)),
                px: x0,
                py: y0,
            });
        }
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

/// Most records a reader reserves up front from the file's length (2^20, 24 MiB: a real
/// design of up to a million records is read without growing the list); beyond that the
/// list grows as records come, so memory follows the records actually read.
const INITIAL_RECORDS: usize = 1 << 20;

/// Builds a design from machine records while reading, in 0.1 mm units, y down.
pub(crate) struct Builder {
    stitches: Vec<Stitch>,
    x: i64,
    y: i64,
    max_abs: i64,
    color_changes: usize,
    /// Format name for the limit errors.
    format: &'static str,
    max_records: usize,
    max_color_changes: usize,
}

impl Builder {
    /// A builder for a reader of `format` that expects about `estimate` records: reserves
    /// at most [`INITIAL_RECORDS`] of them and refuses more than [`MAX_RECORDS`] records or
    /// [`MAX_COLOR_CHANGES`] colour changes.
    pub(crate) fn new(format: &'static str, estimate: usize) -> Builder {
        Builder {
            stitches: Vec::with_capacity(estimate.min(INITIAL_RECORDS)),
            x: 0,
            y: 0,
            max_abs: 0,
            color_changes: 0,
            format,
            max_records: MAX_RECORDS,
            max_color_changes: MAX_COLOR_CHANGES,
        }
    }

    /// A builder without limits for `n` records, for a design already in memory.
    pub(crate) fn unlimited(n: usize) -> Builder {
        Builder {
            stitches: Vec::with_capacity(n),
            max_records: usize::MAX,
            max_color_changes: usize::MAX,
            ..Builder::new("design", 0)
        }
    }

    /// Appends a record; `Stitch` and `Jump` move by `(dx, dy)`, the others ignore it.
    /// Fails beyond the builder's record and colour change limits.
    #[inline]
    pub(crate) fn push(&mut self, command: Command, dx: i64, dy: i64) -> Result<(), Error> {
        if self.stitches.len() >= self.max_records {
            return Err(Error::ReaderLimit {
                format: self.format,
                what: "stitch records",
                limit: self.max_records as u64,
            });
        }
        if command == Command::ColorChange {
            if self.color_changes >= self.max_color_changes {
                return Err(Error::ReaderLimit {
                    format: self.format,
                    what: "colour changes",
                    limit: self.max_color_changes as u64,
                });
            }
            self.color_changes += 1;
        }
        self.record(command, dx, dy);
        Ok(())
    }

    #[inline]
    fn record(&mut self, command: Command, dx: i64, dy: i64) {
        if command.moves() {
            self.x += dx;
            self.y += dy;
            self.max_abs = self.max_abs.max(self.x.abs()).max(self.y.abs());
        }
        self.stitches.push(Stitch {
            x: self.x as f64 / 10.0,
            y: self.y as f64 / 10.0,
            command,
        });
    }

    /// Number of colour blocks so far.
    pub(crate) fn color_blocks(&self) -> usize {
        self.color_changes + 1
    }

    /// Appends `End` and wraps up; `palette` holds the threads the file names, in block
    /// order: missing ones are replaced by placeholders, extra ones dropped.
    pub(crate) fn finish(
        mut self,
        name: String,
        mut palette: Vec<Thread>,
    ) -> Result<Design, Error> {
        let limit = (MAX_COORDINATE_MM * 10.0) as i64;
        if self.max_abs > limit {
            let s = self
                .stitches
                .iter()
                .position(|s| s.x.abs() > MAX_COORDINATE_MM || s.y.abs() > MAX_COORDINATE_MM)
                .unwrap_or(0);
            return Err(Error::OutOfRange {
                index: s,
                x: self.stitches[s].x,
                y: self.stitches[s].y,
                scope: "design",
                limit_mm: MAX_COORDINATE_MM,
            });
        }
        self.record(Command::End, 0, 0);
        let blocks = self.color_blocks();
        palette.truncate(blocks);
        while palette.len() < blocks {
            palette.push(placeholder_thread(palette.len()));
        }
        Ok(Design {
            name,
            threads: palette,
            stitches: self.stitches,
        })
    }
}

/// The label a format stores: printable ASCII only (others become `_`), at most `max`
/// characters, surrounding spaces removed, `"Untitled"` when empty. Idempotent, so a file
/// read and written again keeps its label.
pub(crate) fn label(name: &str, max: usize) -> String {
    let s: String = name
        .chars()
        .map(|c| if (' '..='~').contains(&c) { c } else { '_' })
        .take(max)
        .collect();
    let s = s.trim();
    if s.is_empty() {
        "Untitled".to_string()
    } else {
        s.to_string()
    }
}

/// Machine palette index of the chart thread nearest to each colour block's thread
/// ([`Catalogue::nearest_rgb`]); blocks without a thread use black.
pub(crate) fn palette_indices(design: &Design, chart: &Catalogue, blocks: usize) -> Vec<u8> {
    (0..blocks)
        .map(|i| {
            let rgb = design.threads.get(i).map_or([0, 0, 0], |t| t.rgb);
            chart
                .nearest_rgb(rgb)
                .and_then(|k| chart.indices[k])
                .unwrap_or(1)
        })
        .collect()
}

/// The chart's thread for a stored palette index, or a placeholder for block `block`.
pub(crate) fn chart_thread(chart: &Catalogue, index: u8, block: usize) -> Thread {
    chart
        .indices
        .iter()
        .position(|&i| i == Some(index))
        .map_or_else(|| placeholder_thread(block), |k| chart.threads[k].clone())
}

/// Reads the whole input, at most [`MAX_FILE_BYTES`] (a million stitches is a few MB):
/// reads one byte more to tell, so an endless stream stops there.
pub(crate) fn read_all(r: impl Read, format: &'static str) -> Result<Vec<u8>, Error> {
    let mut buf = Vec::new();
    r.take(MAX_FILE_BYTES + 1).read_to_end(&mut buf)?;
    if buf.len() as u64 > MAX_FILE_BYTES {
        return Err(Error::ReaderLimit {
            format,
            what: "bytes of input",
            limit: MAX_FILE_BYTES,
        });
    }
    Ok(buf)
}

/// Buffer size of the writers that stream their records.
pub(crate) const CHUNK: usize = 1 << 16;

/// Writes `buf` out once it holds at least [`CHUNK`] bytes (streaming writers call this
/// after each record, so memory stays small and output goes straight to `w`).
#[inline]
pub(crate) fn flush_full(buf: &mut Vec<u8>, w: &mut impl Write) -> Result<(), Error> {
    if buf.len() >= CHUNK {
        w.write_all(buf)?;
        buf.clear();
    }
    Ok(())
}

/// Little-endian helpers for the binary formats.
pub(crate) fn put_u16(buf: &mut Vec<u8>, v: u16) {
    buf.extend_from_slice(&v.to_le_bytes());
}

pub(crate) fn put_i16(buf: &mut Vec<u8>, v: i16) {
    buf.extend_from_slice(&v.to_le_bytes());
}

pub(crate) fn put_u32(buf: &mut Vec<u8>, v: u32) {
    buf.extend_from_slice(&v.to_le_bytes());
}

pub(crate) fn put_i32(buf: &mut Vec<u8>, v: i32) {
    buf.extend_from_slice(&v.to_le_bytes());
}

pub(crate) fn put_f32(buf: &mut Vec<u8>, v: f32) {
    buf.extend_from_slice(&v.to_le_bytes());
}

/// `bytes[at..at + 4]` as a little-endian u32, or `None` past the end.
pub(crate) fn get_u32(bytes: &[u8], at: usize) -> Option<u32> {
    let b = bytes.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

#[cfg(test)]
mod tests {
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
    fn builder_refuses_records_beyond_its_limits() {
        let mut b = Builder {
            max_records: 3,
            max_color_changes: 1,
            ..Builder::new("TEST", usize::MAX)
        };
        assert!(b.stitches.capacity() <= INITIAL_RECORDS);
        b.push(Command::Stitch, 1, 0).unwrap();
        b.push(Command::ColorChange, 0, 0).unwrap();
        let e = b.push(Command::ColorChange, 0, 0).unwrap_err();
        assert_eq!(
            e.to_string(),
            "TEST: more than 1 colour changes (the readers' limit for machine files)"
        );
        b.push(Command::Stitch, 1, 0).unwrap();
        let e = b.push(Command::Stitch, 1, 0).unwrap_err();
        assert!(matches!(
            e,
            Error::ReaderLimit {
                what: "stitch records",
                limit: 3,
                ..
            }
        ));
        // `End` comes on top of the limit.
        let d = b.finish(String::new(), Vec::new()).unwrap();
        assert_eq!(d.stitches.len(), 4);
        assert_eq!(d.threads.len(), 2);
        assert_eq!(MAX_RECORDS, 10_000_000);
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
