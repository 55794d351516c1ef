//! Brother PES version 6 and its PEC block.
//!
//! A PES file is a PES section, which Brother's PC software (PE-Design) reads, followed by
//! the PEC block, which is what the machines sew. Version 6 (`#PES0060`) is written because
//! its thread list stores each colour block's own thread (RGB, code, name, brand); the PEC
//! block can only name one of Brother's 64 palette colours, and keeps, per block, the index of
//! the palette thread nearest to the block's thread for the machines that read nothing else.
//! The layout follows pyembroidery's PES v6 writer and reader (the reference reader, see
//! `docs/formats.md`) and libpes' description of the format; fields whose meaning is unknown
//! hold the values typical of PE-Design's files that both record.
//!
//! The sections, in order (little-endian):
//!
//! 1. Signature: `#PES0060`, u32 byte offset of the PEC block.
//! 2. Design: u16 1 (hoop 130 x 180 mm), `"02"`; the name (printable ASCII); empty category,
//!    author, keywords and comments; u16 0, 0 (optimise hoop change, custom page); u16 hoop
//!    width 130 and height 180 (mm); u16 0 (use existing design area); page and grid, u16
//!    200, 200, 100, 100, 100, 7, 19, 1, 1, 0, 100, 1, 0; an empty image file name; the image
//!    transform, 6 f32 (identity); u16 0, 0, 0 (programmable fills, motifs, feather patterns).
//! 3. Thread list: u16 number of threads, one per colour block; per thread its code, u8 red,
//!    green, blue, u8 0, u32 `0x0A` (a user-defined colour), its name, its brand, and an
//!    empty chart name.
//! 4. Objects: u16 1 (one object), `FFFF`, 0; `CEmbOne` and its `CSewSeg` segments (below);
//!    u32 0, 0 and, per colour switch, u32 index, 0 (version 6's object order). Without
//!    stitches: u16 0, 0, 0.
//! 5. PEC block: 512-byte header, stitch block, thumbnails (below).
//! 6. Addendum: the PEC colour bytes again (blocks minus one, palette indices) padded with
//!    spaces to 128 bytes; `0x90` zero bytes per thread; each thread's colour as blue, green,
//!    red; u16 0.
//!
//! Strings in the PES section are a u8 byte count and UTF-8 bytes, at most 255 (longer ones
//! are cut at a character boundary). The PES section's coordinates are signed 16-bit.
//!
//! - `CEmbOne`: bounds (zeros), an affine transform placing the design's centre at
//!   (1000, 1000) on PE-Design's page, the design's width and height. `CSewSeg`: runs of
//!   stitches (flag 0) and jumps (flag 1, from the last stitch to the jump's end) with the
//!   block's thread index, positions relative to the design's lower-left corner, then the
//!   list of colour switches (segment, thread index).
//! - PEC header: `LA:` label (8 characters shown, padded to 16), thumbnail size (6 bytes x 38
//!   rows), the number of colour blocks minus one and each block's Brother palette index
//!   (1..=64).
//! - PEC stitch block: length, size, then records of two values (x, then y; y down). A value
//!   in -63..=62 is one byte (7 bits); otherwise two bytes `0x80 | flags | high nibble, low
//!   byte` hold 12 bits (-2047..=2047) with flags `0x10` jump and `0x20` trim. A colour change
//!   is `FE B0` and a byte alternating 2, 1; the end is `FF`.
//! - PEC thumbnails: 48 x 38 pixels at 1 bit each, one for the whole design and one per
//!   colour block, rendered from the stitches inside a rounded frame.
//!
//! A `Trim` sets the trim flag on the jump that follows it (machines cut, then move); a trim
//! with no jump after it is a zero-length record with the trim flag.

use std::io::Write;

use embroider_core::{Catalogue, Thread};

use super::{
    Builder, MAX_COLOR_CHANGES, Machine, Op, Spec, chart_thread, get_u32, label, machine,
    palette_indices, put_f32, put_i16, put_u16, put_u32, read_all,
};
use crate::Error;
use crate::design::Design;

mod pec;
mod read;
#[cfg(test)]
mod tests;

use pec::write_pec;
pub use read::read_pes;

/// PES limits: +-2047 units per record (12 bits); +-16383 absolute, so that positions
/// relative to the design's corner fit the PES section's signed 16-bit coordinates.
pub(crate) const SPEC: Spec = Spec {
    name: "PES",
    max_step: 2047,
    max_abs: 16_383,
};

/// Most points one `CSewSeg` segment stores (a 16-bit count).
const MAX_SEGMENT_POINTS: usize = u16::MAX as usize;
/// Longest string of the PES section, in bytes (a one-byte count).
const MAX_STRING: usize = u8::MAX as usize;
/// The hoop written, in mm: 130 x 180, the hoop the `CEmbOne` transform centres the design in.
const HOOP_MM: (u16, u16) = (130, 180);
/// Design page and grid fields between the hoop and the image name: page 200 x 200, page
/// section 100 x 100, an unknown 100, background colour 7, foreground colour 19, grid shown,
/// axes shown, no snapping, grid interval 100, an unknown 1, entry/exit points not optimised
/// (the values PE-Design writes, as pyembroidery records them).
const PAGE_FIELDS: [u16; 13] = [200, 200, 100, 100, 100, 7, 19, 1, 1, 0, 100, 1, 0];
/// Thread type of a user-defined colour.
const CUSTOM_THREAD: u32 = 0x0A;
/// Fewest bytes one thread of the list takes: four empty strings, colour, 5 fixed bytes.
const MIN_THREAD_LEN: usize = 4 + 3 + 5;
/// The PEC colour bytes of the addendum are padded to this length.
const ADDENDUM_COLORS_LEN: usize = 128;
/// Zero bytes per thread in the addendum.
const ADDENDUM_THREAD_LEN: usize = 0x90;

/// Writes `design` as PES version 6 with its PEC block (see the module docs).
pub fn write_pes(design: &Design, mut w: impl Write) -> Result<(), Error> {
    let m = machine(design, &SPEC)?;
    let blocks = m.color_changes + 1;
    if blocks > 255 {
        return Err(SPEC.too_large("colour blocks", blocks as u64, 255));
    }
    let chart = Catalogue::brother_pec();
    let palette = palette_indices(design, &chart, blocks);
    // Blocks without a thread store the palette thread the PEC block names, so that both
    // sections agree.
    let threads: Vec<Thread> = (0..blocks)
        .map(|i| {
            design
                .threads
                .get(i)
                .cloned()
                .unwrap_or_else(|| chart_thread(&chart, palette[i], i))
        })
        .collect();
    let name = label(&design.name, MAX_STRING);
    let mut out = Vec::with_capacity(8 * design.stitches.len() + 4096);
    out.extend_from_slice(b"#PES0060");
    put_u32(&mut out, 0); // PEC offset, patched below
    write_design_header(&mut out, &name, &threads);
    if m.has_moves {
        put_u16(&mut out, 1); // one object
        put_u16(&mut out, 0xFFFF);
        put_u16(&mut out, 0);
        // Version 6 segments name the block's entry of the thread list.
        let codes: Vec<u16> = (0..blocks as u16).collect();
        let switches = write_sew_segments(&mut out, &m, &codes)?;
        put_u32(&mut out, 0);
        put_u32(&mut out, 0);
        for k in 0..switches as u32 {
            put_u32(&mut out, k);
            put_u32(&mut out, 0);
        }
    } else {
        put_u16(&mut out, 0);
        put_u16(&mut out, 0);
        put_u16(&mut out, 0);
    }
    let pec = out.len() as u32;
    out[8..12].copy_from_slice(&pec.to_le_bytes());
    // The label is cut from the stored name, so a file read and written again keeps both.
    write_pec(&mut out, &label(&name, 8), &m, &palette)?;
    write_addendum(&mut out, &palette, &threads);
    w.write_all(&out)?;
    Ok(())
}

/// `s` cut to at most `max` bytes at a character boundary.
fn truncate_utf8(s: &str, max: usize) -> &str {
    if s.len() <= max {
        return s;
    }
    let mut end = max;
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    &s[..end]
}

/// A string of the PES section: byte count, then UTF-8 (see the module docs).
fn put_string8(out: &mut Vec<u8>, s: &str) {
    let s = truncate_utf8(s, MAX_STRING);
    out.push(s.len() as u8);
    out.extend_from_slice(s.as_bytes());
}

fn put_string16(out: &mut Vec<u8>, s: &str) {
    put_u16(out, s.len() as u16);
    out.extend_from_slice(s.as_bytes());
}

/// The version 6 design header and thread list, up to the number of objects.
fn write_design_header(out: &mut Vec<u8>, name: &str, threads: &[Thread]) {
    put_u16(out, 1); // hoop 130 x 180 mm (0 is 100 x 100)
    out.extend_from_slice(b"02");
    put_string8(out, name);
    out.extend_from_slice(&[0; 4]); // category, author, keywords, comments
    put_u16(out, 0); // optimise hoop change: no
    put_u16(out, 0); // design page is custom: no
    put_u16(out, HOOP_MM.0);
    put_u16(out, HOOP_MM.1);
    put_u16(out, 0); // use existing design area: no
    for v in PAGE_FIELDS {
        put_u16(out, v);
    }
    out.push(0); // no image file
    for v in [1.0, 0.0, 0.0, 1.0, 0.0, 0.0] {
        put_f32(out, v); // image transform
    }
    for _ in 0..3 {
        put_u16(out, 0); // programmable fills, motifs, feather patterns
    }
    put_u16(out, threads.len() as u16);
    for t in threads {
        put_string8(out, &t.code);
        out.extend_from_slice(&t.rgb);
        out.push(0);
        put_u32(out, CUSTOM_THREAD);
        put_string8(out, &t.name);
        put_string8(out, &t.brand);
        out.push(0); // chart
    }
}

/// The `CEmbOne` object and its `CSewSeg` segments: runs of stitches (flag 0) and jumps
/// (flag 1, from the last stitch to the jump's end) with their block's colour code (`codes`,
/// one per block), positions relative to the design's lower-left corner, then the list of
/// colour switches. Returns the number of colour switches.
fn write_sew_segments(out: &mut Vec<u8>, m: &Machine<'_>, codes: &[u16]) -> Result<usize, Error> {
    let (min_x, min_y, max_x, max_y) = m.bounds;
    let (width, height) = (max_x - min_x, max_y - min_y);
    put_string16(out, "CEmbOne");
    out.extend_from_slice(&[0; 16]);
    // Affine transform placing the design's centre at (1000, 1000) on the page (hoop 130 x
    // 180 mm with the software's 350/100 margins, as Brother's software lays it out).
    for v in [1.0, 0.0, 0.0, 1.0] {
        put_f32(out, v);
    }
    put_f32(out, 1000.0 - width as f32 / 2.0);
    put_f32(out, 1000.0 + height as f32 / 2.0);
    put_u16(out, 1);
    put_u16(out, 0);
    put_u16(out, 0);
    put_u16(out, width as u16);
    put_u16(out, height as u16);
    out.extend_from_slice(&[0; 8]);
    let sections_at = out.len();
    put_u16(out, 0); // number of segments, patched below
    put_u16(out, 0xFFFF);
    put_u16(out, 0);
    put_string16(out, "CSewSeg");

    let mut seg = Segments {
        min_x,
        max_y,
        sections: 0,
        color_log: Vec::new(),
    };
    let mut block = 0usize;
    let mut run: Option<Op> = None;
    let mut points: Vec<(i16, i16)> = Vec::new();
    let (mut stitched, mut jump_from, mut jump_to) = ((0, 0), (0, 0), (0, 0));
    for r in m.records() {
        let code = codes[block];
        if run != Some(r.op) {
            match run {
                Some(Op::Stitch) => seg.put(out, 0, code, &points),
                Some(Op::Jump) => seg.put(out, 1, code, &[seg.rel(jump_from), seg.rel(jump_to)]),
                _ => {}
            }
            points.clear();
            run = Some(r.op);
            jump_from = stitched;
        }
        match r.op {
            Op::Stitch => {
                if points.len() == MAX_SEGMENT_POINTS {
                    // Continue in a new segment from the same point, so no stitch is lost.
                    let joint = points[points.len() - 1];
                    seg.put(out, 0, code, &points);
                    points.clear();
                    points.push(joint);
                }
                points.push(seg.rel((r.x, r.y)));
                stitched = (r.x, r.y);
            }
            Op::Jump => jump_to = (r.x, r.y),
            Op::ColorChange => block += 1,
            Op::Trim => {}
        }
    }
    let code = codes[block];
    match run {
        Some(Op::Stitch) => seg.put(out, 0, code, &points),
        Some(Op::Jump) => seg.put(out, 1, code, &[seg.rel(jump_from), seg.rel(jump_to)]),
        _ => {}
    }
    if seg.sections > usize::from(u16::MAX) {
        return Err(SPEC.too_large("segments", seg.sections as u64, u64::from(u16::MAX)));
    }
    let switches = seg.color_log.len();
    put_u16(out, switches as u16);
    for (section, code) in seg.color_log {
        put_u16(out, section as u16);
        put_u16(out, code);
    }
    put_u16(out, 0);
    put_u16(out, 0);
    out[sections_at..sections_at + 2].copy_from_slice(&(seg.sections as u16).to_le_bytes());
    Ok(switches)
}

/// Writes `CSewSeg` segments and remembers where the colour switches.
struct Segments {
    min_x: i32,
    max_y: i32,
    sections: usize,
    color_log: Vec<(usize, u16)>,
}

impl Segments {
    /// A position relative to the design's lower-left corner.
    fn rel(&self, (x, y): (i32, i32)) -> (i16, i16) {
        ((x - self.min_x) as i16, (y - self.max_y) as i16)
    }

    fn put(&mut self, out: &mut Vec<u8>, flag: u16, code: u16, points: &[(i16, i16)]) {
        if self.sections > 0 {
            put_u16(out, 0x8003);
        }
        if self.color_log.last().is_none_or(|&(_, c)| c != code) {
            self.color_log.push((self.sections, code));
        }
        put_u16(out, flag);
        put_u16(out, code);
        put_u16(out, points.len() as u16);
        for &(x, y) in points {
            put_i16(out, x);
            put_i16(out, y);
        }
        self.sections += 1;
    }
}

/// What follows the PEC block in version 6 (see the module docs; readers skip it). The
/// colour bytes are not cut when more than 127 blocks overflow their 128 bytes, as in
/// pyembroidery's writer.
fn write_addendum(out: &mut Vec<u8>, palette: &[u8], threads: &[Thread]) {
    let start = out.len();
    out.push((palette.len() - 1) as u8);
    out.extend_from_slice(palette);
    out.resize(out.len().max(start + ADDENDUM_COLORS_LEN), b' ');
    out.resize(out.len() + ADDENDUM_THREAD_LEN * threads.len(), 0);
    for t in threads {
        out.extend_from_slice(&[t.rgb[2], t.rgb[1], t.rgb[0]]);
    }
    put_u16(out, 0);
}
