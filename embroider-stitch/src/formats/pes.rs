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

use std::io::{Read, Write};

use embroider_core::{Catalogue, Thread};

use super::{
    Builder, MAX_COLOR_CHANGES, Machine, Op, Spec, chart_thread, get_u32, label, machine,
    palette_indices, put_f32, put_i16, put_u16, put_u32, read_all,
};
use crate::Error;
use crate::design::{Command, Design};

/// PES limits: +-2047 units per record (12 bits); +-16383 absolute, so that positions
/// relative to the design's corner fit the PES section's signed 16-bit coordinates.
pub(crate) const SPEC: Spec = Spec {
    name: "PES",
    max_step: 2047,
    max_abs: 16_383,
};

const PEC_HEADER_LEN: usize = 512;
/// Stitch-block header: 2 unknown bytes, 24-bit length, `31 FF F0`, width, height, 2 words.
const STITCH_HEADER_LEN: usize = 16;
const ICON_W: usize = 48;
const ICON_H: usize = 38;
const ICON_STRIDE: usize = ICON_W / 8;
const ICON_LEN: usize = ICON_STRIDE * ICON_H;
const JUMP_FLAG: u8 = 0x10;
const TRIM_FLAG: u8 = 0x20;
const LONG_FLAG: u8 = 0x80;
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

/// The PEC block: header (with `label`), stitch block, thumbnails.
fn write_pec(out: &mut Vec<u8>, label: &str, m: &Machine<'_>, palette: &[u8]) -> Result<(), Error> {
    let start = out.len();
    out.extend_from_slice(format!("LA:{label:<16}\r").as_bytes());
    out.extend_from_slice(&[b' '; 12]);
    out.extend_from_slice(&[0xFF, 0x00, ICON_STRIDE as u8, ICON_H as u8]);
    out.extend_from_slice(&[b' '; 12]);
    out.push((palette.len() - 1) as u8);
    out.extend_from_slice(palette);
    out.resize(start + PEC_HEADER_LEN, b' ');

    let (min_x, min_y, max_x, max_y) = m.bounds;
    let block = out.len();
    out.extend_from_slice(&[0x00, 0x00, 0, 0, 0, 0x31, 0xFF, 0xF0]);
    put_u16(out, (max_x - min_x) as u16);
    put_u16(out, (max_y - min_y) as u16);
    put_u16(out, 0x1E0);
    put_u16(out, 0x1B0);
    let mut thumbs = Thumbnails::new(m.bounds, palette.len());
    encode_stitches(out, m, &mut thumbs);
    let len = out.len() - block;
    if len > 0xFF_FFFF {
        return Err(SPEC.too_large("stitch block bytes", len as u64, 0xFF_FFFF));
    }
    out[block + 2..block + 5].copy_from_slice(&(len as u32).to_le_bytes()[..3]);

    for icon in &thumbs.icons {
        out.extend_from_slice(icon);
    }
    Ok(())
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

/// Appends one value: short (7 bits) for a stitch in -63..=62, else long (12 bits) with flags.
fn put_value(out: &mut Vec<u8>, v: i32, flags: Option<u8>) {
    match flags {
        None if (-63..=62).contains(&v) => out.push((v & 0x7F) as u8),
        _ => {
            let v = (v & 0x0FFF) as u16;
            out.push(LONG_FLAG | flags.unwrap_or(0) | (v >> 8) as u8);
            out.push(v as u8);
        }
    }
}

/// Encodes the stitch records and draws the thumbnails in the same pass.
fn encode_stitches(out: &mut Vec<u8>, m: &Machine<'_>, thumbs: &mut Thumbnails) {
    let mut trim_pending = false;
    let mut color_byte = 2u8;
    for r in m.records() {
        if trim_pending && r.op != Op::Jump {
            put_value(out, 0, Some(TRIM_FLAG));
            put_value(out, 0, Some(TRIM_FLAG));
            trim_pending = false;
        }
        match r.op {
            Op::Stitch => {
                put_value(out, r.dx, None);
                put_value(out, r.dy, None);
                thumbs.stitch(r.x, r.y);
            }
            Op::Jump => {
                let flag = if trim_pending { TRIM_FLAG } else { JUMP_FLAG };
                trim_pending = false;
                put_value(out, r.dx, Some(flag));
                put_value(out, r.dy, Some(flag));
                thumbs.lift();
            }
            Op::Trim => {
                trim_pending = true;
                thumbs.lift();
            }
            Op::ColorChange => {
                out.extend_from_slice(&[0xFE, 0xB0, color_byte]);
                color_byte = 3 - color_byte;
                thumbs.next_block();
            }
        }
    }
    if trim_pending {
        put_value(out, 0, Some(TRIM_FLAG));
        put_value(out, 0, Some(TRIM_FLAG));
    }
    out.push(0xFF);
}

/// An empty thumbnail: the rounded frame PEC thumbnails are drawn in.
fn frame() -> [u8; ICON_LEN] {
    let mut icon = [0u8; ICON_LEN];
    for x in 4..=43 {
        set(&mut icon, x, 1);
        set(&mut icon, x, 36);
    }
    for (y, x) in [(2, 3), (3, 2), (34, 2), (35, 3)] {
        set(&mut icon, x, y);
        set(&mut icon, ICON_W - 1 - x, y);
    }
    for y in 4..=33 {
        set(&mut icon, 1, y);
        set(&mut icon, 46, y);
    }
    icon
}

/// Sets pixel `(x, y)`; bits run least significant first within each byte.
fn set(icon: &mut [u8; ICON_LEN], x: usize, y: usize) {
    icon[y * ICON_STRIDE + x / 8] |= 1 << (x % 8);
}

/// The design thumbnail and one per colour block: stitch lines drawn into the frame's
/// interior (x 4..=43, y 4..=33), all with the same scale so blocks keep their place.
struct Thumbnails {
    /// `icons[0]` is the whole design, `icons[1 + i]` colour block `i`.
    icons: Vec<[u8; ICON_LEN]>,
    block: usize,
    prev: Option<(i32, i32)>,
    min: (i32, i32),
    /// Scale and offsets in 16.16 fixed point (integer arithmetic keeps this pass cheap).
    scale: i64,
    offset: (i64, i64),
}

/// The interior's first pixel and its extent minus one.
const THUMB_X0: i32 = 4;
const THUMB_Y0: i32 = 4;
const THUMB_W: i32 = 39;
const THUMB_H: i32 = 29;

impl Thumbnails {
    fn new((min_x, min_y, max_x, max_y): (i32, i32, i32, i32), blocks: usize) -> Thumbnails {
        let (w, h) = (
            f64::from((max_x - min_x).max(1)),
            f64::from((max_y - min_y).max(1)),
        );
        let scale = (f64::from(THUMB_W) / w).min(f64::from(THUMB_H) / h);
        // Centre the drawing; `+ 0.5` makes the final truncation a rounding.
        let ox = f64::from(THUMB_X0) + (f64::from(THUMB_W) - w * scale) / 2.0 + 0.5;
        let oy = f64::from(THUMB_Y0) + (f64::from(THUMB_H) - h * scale) / 2.0 + 0.5;
        let fixed = |v: f64| (v * 65536.0) as i64;
        Thumbnails {
            icons: vec![frame(); blocks + 1],
            block: 0,
            prev: None,
            min: (min_x, min_y),
            scale: fixed(scale),
            offset: (fixed(ox), fixed(oy)),
        }
    }

    fn pixel(&self, x: i32, y: i32) -> (i32, i32) {
        let px = (i64::from(x - self.min.0) * self.scale + self.offset.0) >> 16;
        let py = (i64::from(y - self.min.1) * self.scale + self.offset.1) >> 16;
        (
            (px as i32).clamp(THUMB_X0, THUMB_X0 + THUMB_W),
            (py as i32).clamp(THUMB_Y0, THUMB_Y0 + THUMB_H),
        )
    }

    /// A needle penetration at `(x, y)`, joined to the previous one of the same run.
    fn stitch(&mut self, x: i32, y: i32) {
        let p = self.pixel(x, y);
        let a = self.prev.unwrap_or(p);
        let (main, rest) = self.icons.split_at_mut(1);
        let block = self.block.min(rest.len() - 1);
        line(&mut main[0], &mut rest[block], a, p);
        self.prev = Some(p);
    }

    /// A jump or trim: the next stitch starts a new line.
    fn lift(&mut self) {
        self.prev = None;
    }

    fn next_block(&mut self) {
        self.block += 1;
        self.prev = None;
    }
}

/// Draws the line from `a` to `b` into two thumbnails (Bresenham).
fn line(main: &mut [u8; ICON_LEN], block: &mut [u8; ICON_LEN], a: (i32, i32), b: (i32, i32)) {
    if a == b {
        set(main, a.0 as usize, a.1 as usize);
        set(block, a.0 as usize, a.1 as usize);
        return;
    }
    let (mut x, mut y) = a;
    let (dx, dy) = ((b.0 - x).abs(), -(b.1 - y).abs());
    let (sx, sy) = (if x < b.0 { 1 } else { -1 }, if y < b.1 { 1 } else { -1 });
    let mut err = dx + dy;
    loop {
        set(main, x as usize, y as usize);
        set(block, x as usize, y as usize);
        if (x, y) == b {
            break;
        }
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x += sx;
        }
        if e2 <= dx {
            err += dx;
            y += sy;
        }
    }
}

/// Where the version 5 to 10 headers keep their strings: bytes skipped after the five
/// metadata strings, then, from version 9, a hoop name and the bytes after it, and the bytes
/// skipped after the image file name (the offsets of pyembroidery's reader).
struct HeaderLayout {
    after_metadata: usize,
    hoop_name_then: Option<usize>,
    after_image: usize,
}

impl HeaderLayout {
    /// The layout of a `#PESxxxx` version with a thread list, or `None` for the others.
    fn of(version: &[u8]) -> Option<HeaderLayout> {
        let (after_metadata, hoop_name_then, after_image) = match version {
            b"0050" | b"0055" | b"0056" => (24, None, 24),
            b"0060" | b"0070" => (36, None, 24),
            b"0080" => (38, None, 26),
            b"0090" => (14, Some(30), 34),
            b"0100" => (14, Some(38), 34),
            _ => return None,
        };
        Some(HeaderLayout {
            after_metadata,
            hoop_name_then,
            after_image,
        })
    }
}

/// What the PES section of a version 5+ file says: the design's name and its threads
/// (empty when the header holds objects whose size is unknown before the list).
struct PesHeader {
    name: String,
    threads: Vec<Thread>,
}

/// Reads the PES section, which ends where the PEC block starts.
struct HeaderReader<'a> {
    bytes: &'a [u8],
    /// Offset of the PEC block.
    pec: usize,
    /// End of the section: the PEC block or the end of the file.
    end: usize,
    at: usize,
}

impl<'a> HeaderReader<'a> {
    fn take(&mut self, n: usize, what: &'static str) -> Result<&'a [u8], Error> {
        match self.at.checked_add(n).filter(|&stop| stop <= self.end) {
            Some(stop) => {
                let s = &self.bytes[self.at..stop];
                self.at = stop;
                Ok(s)
            }
            None => Err(self.overrun(n, what)),
        }
    }

    /// `what` needs `n` more bytes than the section has.
    fn overrun(&self, n: usize, what: &'static str) -> Error {
        if self.end == self.bytes.len() {
            SPEC.truncated(what, self.at.saturating_add(n), self.bytes.len())
        } else {
            Error::BadHeader {
                format: SPEC.name,
                reason: format!(
                    "{what} at byte {} runs past the PEC block at byte {}",
                    self.at, self.pec
                ),
            }
        }
    }

    fn u16(&mut self, what: &'static str) -> Result<u16, Error> {
        let b = self.take(2, what)?;
        Ok(u16::from_le_bytes([b[0], b[1]]))
    }

    /// A byte count and that many bytes (at most 255), as text.
    fn string(&mut self, what: &'static str) -> Result<String, Error> {
        let n = usize::from(self.take(1, what)?[0]);
        Ok(String::from_utf8_lossy(self.take(n, what)?).into_owned())
    }

    fn skip(&mut self, n: usize, what: &'static str) -> Result<(), Error> {
        self.take(n, what).map(|_| ())
    }
}

/// The name and thread list of a version 5 to 10 header, `None` for other versions.
fn read_header(bytes: &[u8], pec: usize) -> Result<Option<PesHeader>, Error> {
    let Some(layout) = bytes.get(4..8).and_then(HeaderLayout::of) else {
        return Ok(None);
    };
    const DESIGN: &str = "PES design header";
    const THREADS: &str = "PES thread list";
    let mut r = HeaderReader {
        bytes,
        pec,
        end: pec.min(bytes.len()),
        at: 12,
    };
    r.skip(4, DESIGN)?; // hoop, two digits
    let name = r.string(DESIGN)?;
    for _ in 0..4 {
        r.string(DESIGN)?; // category, author, keywords, comments
    }
    r.skip(layout.after_metadata, DESIGN)?;
    if let Some(n) = layout.hoop_name_then {
        r.string(DESIGN)?;
        r.skip(n, DESIGN)?;
    }
    r.string(DESIGN)?; // image file name
    r.skip(layout.after_image, DESIGN)?;
    let (fills, motifs, feathers) = (r.u16(DESIGN)?, r.u16(DESIGN)?, r.u16(DESIGN)?);
    if (fills, motifs, feathers) != (0, 0, 0) {
        // Their records come before the thread list and their size is not known: the PEC
        // palette is all there is to go on.
        return Ok(Some(PesHeader {
            name,
            threads: Vec::new(),
        }));
    }
    let count = usize::from(r.u16(THREADS)?);
    // Checked against the bytes left before anything is allocated.
    let needed = count * MIN_THREAD_LEN;
    if r.end - r.at < needed {
        return Err(r.overrun(needed, THREADS));
    }
    // A design has at most `MAX_COLOR_CHANGES + 1` blocks: the threads after them are
    // never used, and nothing after the list is read.
    let count = count.min(MAX_COLOR_CHANGES + 1);
    let mut threads = Vec::with_capacity(count);
    for _ in 0..count {
        let code = r.string(THREADS)?;
        let c = r.take(3, THREADS)?;
        let rgb = [c[0], c[1], c[2]];
        r.skip(5, THREADS)?; // unknown byte, thread type
        let name = r.string(THREADS)?;
        let brand = r.string(THREADS)?;
        r.string(THREADS)?; // chart
        threads.push(Thread {
            brand,
            code,
            name,
            rgb,
        });
    }
    Ok(Some(PesHeader { name, threads }))
}

/// The thread of each block from the PES thread list and the PEC palette indices, the way
/// pyembroidery reads them: no list, the palette's threads; at least one thread per block,
/// the list in block order; a shorter list, one thread per distinct palette index in order of
/// first use, then the palette's threads when the list runs out.
fn block_threads(list: Vec<Thread>, indices: &[u8], chart: &Catalogue) -> Vec<Thread> {
    if !list.is_empty() && list.len() >= indices.len() {
        return list;
    }
    let mut list = list.into_iter();
    let mut table: Vec<(u8, Thread)> = Vec::new();
    indices
        .iter()
        .enumerate()
        .map(|(k, &idx)| {
            if let Some((_, t)) = table.iter().find(|(i, _)| *i == idx) {
                return t.clone();
            }
            let t = list.next().unwrap_or_else(|| chart_thread(chart, idx, k));
            table.push((idx, t.clone()));
            t
        })
        .collect()
}

/// Reads PES or a bare PEC file (`#PEC0001`). The stitches come from the PEC block the
/// header points to, in any version. Threads: those of the PES thread list (versions 5 to
/// 10), else the Brother chart's threads for the PEC palette indices (placeholders for
/// unknown indices and for blocks beyond the palette); a list with fewer threads than blocks
/// gives its threads to the distinct palette indices in order of first use, as pyembroidery
/// reads it. The name is the PES header's, else the PEC label. A trim-flagged record is a
/// `Trim`, followed by a `Jump` when it moves.
pub fn read_pes(r: impl Read) -> Result<Design, Error> {
    let bytes = read_all(r, SPEC.name)?;
    let truncated = |what, needed: usize| SPEC.truncated(what, needed, bytes.len());
    if bytes.len() < 8 {
        return Err(truncated("signature", 8));
    }
    let (pec, header) = if bytes.starts_with(b"#PEC0001") {
        (8, None)
    } else if bytes.starts_with(b"#PES") {
        let pec = get_u32(&bytes, 8).ok_or_else(|| truncated("PEC offset", 12))? as usize;
        (pec, read_header(&bytes, pec)?)
    } else {
        return Err(Error::BadHeader {
            format: SPEC.name,
            reason: format!(
                "signature {:?} is neither #PES nor #PEC",
                String::from_utf8_lossy(&bytes[..8])
            ),
        });
    };
    let stitches_at = pec.saturating_add(PEC_HEADER_LEN + STITCH_HEADER_LEN);
    if bytes.len() < stitches_at {
        return Err(truncated("PEC header", stitches_at));
    }
    if &bytes[pec..pec + 3] != b"LA:" {
        return Err(Error::BadHeader {
            format: SPEC.name,
            reason: format!("PEC block at byte {pec} does not start with LA:"),
        });
    }
    let count = match bytes[pec + 48] {
        0xFF => 0,
        n => usize::from(n) + 1,
    };
    let indices = &bytes[pec + 49..pec + 49 + count];
    let chart = Catalogue::brother_pec();
    let (name, list) = match header {
        Some(h) if !h.name.is_empty() => (h.name, h.threads),
        other => (
            String::from_utf8_lossy(&bytes[pec + 3..pec + 19])
                .trim()
                .to_string(),
            other.map_or_else(Vec::new, |h| h.threads),
        ),
    };
    let palette = block_threads(list, indices, &chart);
    let block = pec + PEC_HEADER_LEN;
    let len =
        u32::from_le_bytes([bytes[block + 2], bytes[block + 3], bytes[block + 4], 0]) as usize;
    let end = (block + len).clamp(stitches_at, bytes.len());
    let data = &bytes[stitches_at..end];

    decode_pec_stitches(data)?.finish(name, palette)
}

/// One PEC coordinate: (value, jump and trim flags, bytes it took): seven bits signed, or
/// with the long flag twelve bits signed over two bytes carrying the flags.
fn pec_value(data: &[u8], i: usize) -> Option<(i64, u8, usize)> {
    let v1 = *data.get(i)?;
    if v1 & LONG_FLAG == 0 {
        let v = i64::from(v1);
        return Some((if v > 63 { v - 128 } else { v }, 0, 1));
    }
    let v2 = *data.get(i + 1)?;
    let v = (i64::from(v1 & 0x0F) << 8) | i64::from(v2);
    Some((
        if v > 0x7FF { v - 0x1000 } else { v },
        v1 & (JUMP_FLAG | TRIM_FLAG),
        2,
    ))
}

/// The PEC stitch block's records up to its end mark (or a record cut short), as commands.
fn decode_pec_stitches(data: &[u8]) -> Result<Builder, Error> {
    let mut b = Builder::new(SPEC.name, data.len() / 2 + 1);
    let mut i = 0;
    while let Some(&v1) = data.get(i) {
        if v1 == 0xFF {
            break;
        }
        if v1 == 0xFE && data.get(i + 1) == Some(&0xB0) {
            b.push(Command::ColorChange, 0, 0)?;
            i += 3;
            continue;
        }
        let Some((dx, fx, nx)) = pec_value(data, i) else {
            break;
        };
        let Some((dy, fy, ny)) = pec_value(data, i + nx) else {
            break;
        };
        i += nx + ny;
        let flags = fx | fy;
        if flags & TRIM_FLAG != 0 {
            b.push(Command::Trim, 0, 0)?;
            if dx != 0 || dy != 0 {
                b.push(Command::Jump, dx, dy)?;
            }
        } else if flags & JUMP_FLAG != 0 {
            b.push(Command::Jump, dx, dy)?;
        } else {
            b.push(Command::Stitch, dx, dy)?;
        }
    }
    Ok(b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Format;
    use embroider_core::pt;

    fn thread(rgb: [u8; 3]) -> Thread {
        Thread {
            brand: "custom".into(),
            code: String::new(),
            name: String::new(),
            rgb,
        }
    }

    #[test]
    fn values_short_and_long() {
        let mut out = Vec::new();
        put_value(&mut out, 62, None);
        put_value(&mut out, -63, None);
        put_value(&mut out, 63, None);
        put_value(&mut out, -2047, None);
        put_value(&mut out, 5, Some(JUMP_FLAG));
        put_value(&mut out, -1, Some(TRIM_FLAG));
        assert_eq!(
            out,
            [0x3E, 0x41, 0x80, 0x3F, 0x88, 0x01, 0x90, 0x05, 0xAF, 0xFF]
        );
    }

    #[test]
    fn frame_matches_the_pec_template() {
        let f = frame();
        // Rows 1 and 36 are the straight edges, rows 4..=33 the sides.
        assert_eq!(&f[6..12], &[0xF0, 0xFF, 0xFF, 0xFF, 0xFF, 0x0F]);
        assert_eq!(&f[12..18], &[0x08, 0, 0, 0, 0, 0x10]);
        assert_eq!(&f[18..24], &[0x04, 0, 0, 0, 0, 0x20]);
        assert_eq!(&f[24..30], &[0x02, 0, 0, 0, 0, 0x40]);
        assert_eq!(&f[33 * 6..34 * 6], &[0x02, 0, 0, 0, 0, 0x40]);
        assert_eq!(&f[36 * 6..37 * 6], &[0xF0, 0xFF, 0xFF, 0xFF, 0xFF, 0x0F]);
        assert!(f[..6].iter().chain(&f[37 * 6..]).all(|&b| b == 0));
    }

    #[test]
    fn layout_palette_and_trims() {
        let mut d = Design::new(
            "a long design name",
            vec![thread([0, 0, 0]), thread([250, 250, 0])],
        );
        d.jump_to(pt(-10.0, -10.0));
        d.stitch_to(pt(10.0, -10.0));
        d.stitch_to(pt(10.0, 10.0));
        d.trim();
        d.color_change();
        d.trim();
        d.jump_to(pt(-10.0, 10.0));
        d.stitch_to(pt(-10.0, 0.0));
        d.trim();
        let mut out = Vec::new();
        write_pes(&d, &mut out).unwrap();
        assert_eq!(&out[..8], b"#PES0060");
        let pec = get_u32(&out, 8).unwrap() as usize;
        assert_eq!(&out[pec..pec + 20], b"LA:a long d        \r");
        assert_eq!(out[pec + 48], 1);
        // Brother palette: black is index 20, yellow 13.
        assert_eq!(&out[pec + 49..pec + 52], &[20, 13, b' ']);
        let block = pec + 512;
        let len = get_u32(&out, block + 2).unwrap() as usize & 0xFF_FFFF;
        let addendum = block + len + 3 * ICON_LEN;
        assert_eq!(out.len(), addendum + 128 + 2 * (0x90 + 3) + 2);
        let s = &out[block + 16..block + len];
        let expected: &[u8] = &[
            0x9F, 0x9C, 0x9F, 0x9C, // jump (-100, -100)
            0x80, 0xC8, 0x00, // stitch (200, 0): x long, y short
            0x00, 0x80, 0xC8, // stitch (0, 200)
            0xA0, 0x00, 0xA0, 0x00, // trim before the colour change: zero-length record
            0xFE, 0xB0, 0x02, // colour change
            0xAF, 0x38, 0xA0, 0x00, // trim merged into the jump (-200, 0)
            0x00, 0x8F, 0x9C, // stitch (0, -100)
            0xA0, 0x00, 0xA0, 0x00, // final trim
            0xFF,
        ];
        assert_eq!(s, expected);
        // The addendum: the PEC colour bytes padded to 128, zeros, then blue, green, red.
        assert_eq!(&out[addendum..addendum + 4], &[1, 20, 13, b' ']);
        assert!(
            out[addendum + 128..addendum + 128 + 2 * 0x90]
                .iter()
                .all(|&b| b == 0)
        );
        assert_eq!(
            &out[out.len() - 8..],
            &[0, 0, 0, 0, 250, 250, 0, 0],
            "black, yellow as b g r, then u16 0"
        );
        let r = read_pes(&out[..]).unwrap();
        assert_eq!(r.name, "a long design name");
        assert_eq!(r.threads, d.threads);
        assert_eq!(r.stitches, Format::Pes.quantize(&d).unwrap().stitches);
    }

    /// Offsets counted the way libpes' decoder counts them (its `init_version6`), not with
    /// our reader: 12 + 4, the name, 8, the hoop, 59, the thread list, 6, then `CEmbOne`.
    #[test]
    fn header_fields_sit_where_other_readers_look() {
        let custom = Thread {
            brand: "Madeira Polyneon".into(),
            code: "1681".into(),
            name: "Crème".into(),
            rgb: [12, 200, 177],
        };
        let mut d = Design::new("tiny", vec![custom.clone(), thread([1, 2, 3])]);
        d.stitch_to(pt(1.0, 1.0));
        d.color_change();
        d.stitch_to(pt(2.0, 1.0));
        let mut out = Vec::new();
        write_pes(&d, &mut out).unwrap();
        let mut at = 12 + 4;
        assert_eq!(&out[at..at + 5], b"\x04tiny");
        at += 5 + 8;
        assert_eq!(
            &out[at..at + 4],
            &[130, 0, 180, 0],
            "hoop width, height in mm"
        );
        at += 4 + 59;
        assert_eq!(&out[at..at + 2], &[2, 0], "two threads");
        at += 2;
        let mut first = vec![4];
        first.extend_from_slice(b"1681");
        first.extend_from_slice(&[12, 200, 177, 0, 0x0A, 0, 0, 0, 6]);
        first.extend_from_slice("Crème".as_bytes());
        first.push(16);
        first.extend_from_slice(b"Madeira Polyneon");
        first.push(0);
        assert_eq!(&out[at..at + first.len()], &first[..]);
        at += first.len();
        let mut second = vec![0, 1, 2, 3, 0, 0x0A, 0, 0, 0, 0, 6];
        second.extend_from_slice(b"custom");
        second.push(0);
        assert_eq!(&out[at..at + second.len()], &second[..]);
        at += second.len();
        assert_eq!(&out[at..at + 6], &[1, 0, 0xFF, 0xFF, 0, 0]);
        at += 6;
        assert_eq!(&out[at..at + 9], b"\x07\x00CEmbOne");
        // CSewSeg 73 bytes on: its segments name threads 0 and 1 of the list, and so does
        // its colour log, followed by the version 6 object order.
        at += 73;
        assert_eq!(&out[at..at + 9], b"\x07\x00CSewSeg");
        at += 9;
        assert_eq!(&out[at..at + 10], &[0, 0, 0, 0, 1, 0, 0, 0, 0, 0]);
        at += 10;
        assert_eq!(&out[at..at + 2], &[0x03, 0x80]);
        at += 2;
        assert_eq!(&out[at..at + 6], &[0, 0, 1, 0, 1, 0]);
        at += 6 + 4;
        let rest: &[u8] = &[
            2, 0, 0, 0, 0, 0, 1, 0, 1, 0, // colour log: (segment 0, thread 0), (1, 1)
            0, 0, 0, 0, // end of the object
            0, 0, 0, 0, 0, 0, 0, 0, // object order
            0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0,
        ];
        assert_eq!(&out[at..at + rest.len()], rest);
        assert_eq!(get_u32(&out, 8).unwrap() as usize, at + rest.len());
        let r = read_pes(&out[..]).unwrap();
        assert_eq!(r.threads, d.threads);
    }

    /// A version 6 file whose list has `list` threads (and no objects) for the PEC block of
    /// `d`.
    fn with_thread_list(d: &Design, list: &[Thread]) -> Vec<u8> {
        let m = machine(d, &SPEC).unwrap();
        let chart = Catalogue::brother_pec();
        let palette = palette_indices(d, &chart, m.color_changes + 1);
        let mut out = b"#PES0060".to_vec();
        put_u32(&mut out, 0);
        write_design_header(&mut out, "listed", list);
        out.extend_from_slice(&[0; 6]);
        let pec = out.len() as u32;
        out[8..12].copy_from_slice(&pec.to_le_bytes());
        write_pec(&mut out, "listed", &m, &palette).unwrap();
        out
    }

    #[test]
    fn short_thread_lists_go_to_distinct_palette_indices() {
        // Four blocks: black, yellow, black, red; the list has two threads.
        let rgb = [[0, 0, 0], [250, 250, 0], [0, 0, 0], [237, 23, 31]];
        let mut d = Design::new("", rgb.iter().map(|&c| thread(c)).collect());
        for k in 0..4 {
            if k > 0 {
                d.color_change();
            }
            d.stitch_to(pt(f64::from(k), 0.0));
        }
        let a = Thread {
            name: "a".into(),
            ..thread([1, 1, 1])
        };
        let b = Thread {
            name: "b".into(),
            ..thread([2, 2, 2])
        };
        let r = read_pes(&with_thread_list(&d, &[a.clone(), b.clone()])[..]).unwrap();
        let red = chart_thread(&Catalogue::brother_pec(), 5, 3);
        assert_eq!(r.threads, [a.clone(), b.clone(), a.clone(), red]);
        assert_eq!(r.name, "listed");
        // A full list is taken in block order, extra threads dropped.
        let list = [b.clone(), a.clone(), b.clone(), a.clone(), b.clone()];
        let r = read_pes(&with_thread_list(&d, &list)[..]).unwrap();
        assert_eq!(r.threads, list[..4]);
        // No list: the palette's threads.
        let r = read_pes(&with_thread_list(&d, &[])[..]).unwrap();
        assert_eq!(r.threads[1].name, "Yellow");
    }

    /// `v6` rewritten as another version: the 36 bytes after the metadata strings become
    /// `before` zero bytes and the 24 after the image name `after` (a hoop name in versions
    /// 9 and 10 is an empty string, a zero byte).
    fn as_version(v6: &[u8], signature: &[u8; 8], before: usize, after: usize) -> Vec<u8> {
        let pec = get_u32(v6, 8).unwrap() as usize;
        let mut at = 16;
        for _ in 0..5 {
            at += 1 + usize::from(v6[at]);
        }
        let mut out = signature.to_vec();
        out.extend_from_slice(&[0; 4]);
        out.extend_from_slice(&v6[12..at]);
        out.resize(out.len() + before, 0);
        out.push(0); // image name
        out.resize(out.len() + after, 0);
        out.extend_from_slice(&v6[at + 36 + 1 + 24..]);
        let moved = pec + out.len() - v6.len();
        out[8..12].copy_from_slice(&(moved as u32).to_le_bytes());
        out
    }

    #[test]
    fn versions_5_to_10_read_their_thread_lists() {
        let mut d = Design::new(
            "versions",
            vec![
                thread([10, 20, 30]),
                Thread {
                    code: "7".into(),
                    ..thread([40, 50, 60])
                },
            ],
        );
        d.stitch_to(pt(3.0, 4.0));
        d.color_change();
        d.stitch_to(pt(5.0, 4.0));
        let mut v6 = Vec::new();
        write_pes(&d, &mut v6).unwrap();
        assert_eq!(as_version(&v6, b"#PES0060", 36, 24).len(), v6.len());
        for (sig, before, after) in [
            (b"#PES0060", 36, 24),
            (b"#PES0050", 24, 24),
            (b"#PES0055", 24, 24),
            (b"#PES0056", 24, 24),
            (b"#PES0070", 36, 24),
            (b"#PES0080", 38, 26),
            (b"#PES0090", 45, 34),
            (b"#PES0100", 53, 34),
        ] {
            let f = as_version(&v6, sig, before, after);
            let r = read_pes(&f[..]).unwrap();
            assert_eq!(r.threads, d.threads, "{}", String::from_utf8_lossy(sig));
            assert_eq!(r.name, "versions");
        }
        // Version 4 has no thread list: the palette's threads.
        let mut v4 = v6.clone();
        v4[..8].copy_from_slice(b"#PES0040");
        let r = read_pes(&v4[..]).unwrap();
        assert_eq!(r.threads[0].brand, "Brother");
        assert_eq!(r.stitches, Format::Pes.quantize(&d).unwrap().stitches);
    }

    #[test]
    fn thumbnails_show_the_stitches() {
        let mut d = Design::new("", vec![thread([0, 0, 0]), thread([255, 0, 0])]);
        d.jump_to(pt(0.0, 0.0));
        d.stitch_to(pt(0.0, 0.0));
        d.stitch_to(pt(40.0, 0.0));
        d.color_change();
        d.jump_to(pt(40.0, 30.0));
        d.stitch_to(pt(40.0, 30.0));
        d.stitch_to(pt(0.0, 30.0));
        let m = machine(&d, &SPEC).unwrap();
        let mut thumbs = Thumbnails::new(m.bounds, 2);
        encode_stitches(&mut Vec::new(), &m, &mut thumbs);
        let icons = thumbs.icons;
        let lit = |icon: &[u8; ICON_LEN], x: usize, y: usize| icon[y * 6 + x / 8] >> (x % 8) & 1;
        // The first block is the top edge, the second the bottom edge; the jump between
        // them is not drawn.
        for (x, y) in [(4, 4), (20, 4), (43, 4), (43, 33), (20, 33), (4, 33)] {
            assert_eq!(lit(&icons[0], x, y), 1, "{x} {y}");
        }
        assert_eq!((lit(&icons[1], 20, 4), lit(&icons[1], 20, 33)), (1, 0));
        assert_eq!((lit(&icons[2], 20, 4), lit(&icons[2], 20, 33)), (0, 1));
        assert_eq!(lit(&icons[0], 43, 20), 0);
        assert_eq!(lit(&icons[0], 20, 20), 0);
    }

    #[test]
    fn reader_rejects_what_it_cannot_read() {
        assert!(matches!(
            read_pes(&b"#PES"[..]),
            Err(Error::Truncated { .. })
        ));
        let e = read_pes(&b"#XYZ0001abcd"[..]).unwrap_err();
        assert!(e.to_string().contains("neither #PES nor #PEC"), "{e}");
        let mut f = b"#PES0001".to_vec();
        f.extend_from_slice(&12u32.to_le_bytes());
        assert!(matches!(read_pes(&f[..]), Err(Error::Truncated { .. })));
        f.resize(12 + 600, 0);
        assert!(matches!(read_pes(&f[..]), Err(Error::BadHeader { .. })));
    }

    #[test]
    fn hostile_thread_lists_are_errors() {
        let mut d = Design::new("h", vec![thread([1, 2, 3])]);
        d.stitch_to(pt(1.0, 1.0));
        let mut good = Vec::new();
        write_pes(&d, &mut good).unwrap();
        let count_at = 12 + 4 + 2 + 8 + 4 + 59;
        assert_eq!(&good[count_at..count_at + 2], &[1, 0]);
        // A count far beyond the bytes before the PEC block: rejected before allocating.
        let mut f = good.clone();
        f[count_at..count_at + 2].copy_from_slice(&u16::MAX.to_le_bytes());
        let e = read_pes(&f[..]).unwrap_err();
        assert!(matches!(e, Error::BadHeader { .. }), "{e}");
        assert_eq!(
            e.to_string(),
            format!(
                "PES: PES thread list at byte {} runs past the PEC block at byte {}",
                count_at + 2,
                get_u32(&f, 8).unwrap()
            )
        );
        // The same count in a file cut inside the list: truncated.
        let e = read_pes(&f[..count_at + 20]).unwrap_err();
        let want = (count_at + 2 + MIN_THREAD_LEN * 65535) as u64;
        assert!(
            matches!(e, Error::Truncated { needed, .. } if needed == want),
            "{e}"
        );
        // A string longer than what is left of the section.
        let mut f = good.clone();
        f[count_at + 2] = 255;
        assert!(matches!(read_pes(&f[..]), Err(Error::BadHeader { .. })));
        // A PEC offset inside the header.
        let mut f = good.clone();
        f[8..12].copy_from_slice(&40u32.to_le_bytes());
        let e = read_pes(&f[..]).unwrap_err();
        assert!(
            e.to_string().contains("runs past the PEC block at byte 40"),
            "{e}"
        );
        // Programmable fills before the list: the PEC palette's threads.
        let mut f = good.clone();
        f[count_at - 6] = 1;
        let r = read_pes(&f[..]).unwrap();
        assert_eq!(r.threads[0].brand, "Brother");
        assert_eq!(r.name, "h");
    }
}
