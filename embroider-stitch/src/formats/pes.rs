//! Brother PES version 1 and its PEC block.
//!
//! A PES file is a PES section (signature `#PES0001`, the offset of the PEC block, and a
//! `CEmbOne`/`CSewSeg` description of the design for Brother's PC software) followed by the
//! PEC block, which is what the machines sew:
//!
//! - a 512-byte PEC header: `LA:` label (8 characters shown, padded to 16), thumbnail size
//!   (6 bytes x 38 rows), the number of colour blocks minus one and each block's Brother
//!   palette index (1..=64, the chart thread nearest to the block's thread);
//! - the stitch block: length, size, then records of two values (x, then y; y down). A value
//!   in -63..=62 is one byte (7 bits); otherwise two bytes `0x80 | flags | high nibble, low
//!   byte` hold 12 bits (-2047..=2047) with flags `0x10` jump and `0x20` trim. A colour change
//!   is `FE B0` and a byte alternating 2, 1; the end is `FF`;
//! - the thumbnails: 48 x 38 pixels at 1 bit each, one for the whole design and one per
//!   colour block, rendered from the stitches inside a rounded frame.
//!
//! A `Trim` sets the trim flag on the jump that follows it (machines cut, then move); a trim
//! with no jump after it is a zero-length record with the trim flag.

use std::io::{Read, Write};

use embroider_color::Catalogue;

use super::{
    Builder, Machine, Op, Spec, chart_thread, get_u32, label, machine, palette_indices, put_f32,
    put_i16, put_u16, put_u32, read_all,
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

/// Writes `design` as PES version 1 with its PEC block (see the module docs).
pub fn write_pes(design: &Design, mut w: impl Write) -> Result<(), Error> {
    let m = machine(design, &SPEC)?;
    let blocks = m.color_changes + 1;
    if blocks > 255 {
        return Err(SPEC.too_large("colour blocks", blocks as u64, 255));
    }
    let palette = palette_indices(design, &Catalogue::brother_pec(), blocks);
    let mut out = Vec::with_capacity(8 * design.stitches.len() + 4096);
    out.extend_from_slice(b"#PES0001");
    put_u32(&mut out, 0); // PEC offset, patched below
    put_u16(&mut out, 1); // scale to fit
    put_u16(&mut out, 1); // hoop: 130 x 180 mm
    if m.has_moves {
        put_u16(&mut out, 1); // one distinct block object
        put_u16(&mut out, 0xFFFF);
        put_u16(&mut out, 0);
        write_sew_segments(&mut out, &m, &palette)?;
    } else {
        put_u16(&mut out, 0);
        put_u16(&mut out, 0);
        put_u16(&mut out, 0);
    }
    let pec = out.len() as u32;
    out[8..12].copy_from_slice(&pec.to_le_bytes());
    write_pec(&mut out, design, &m, &palette)?;
    w.write_all(&out)?;
    Ok(())
}

fn put_string16(out: &mut Vec<u8>, s: &str) {
    put_u16(out, s.len() as u16);
    out.extend_from_slice(s.as_bytes());
}

/// The `CEmbOne` object and its `CSewSeg` segments: runs of stitches (flag 0) and jumps
/// (flag 1, from the last stitch to the jump's end) with their palette index, positions
/// relative to the design's lower-left corner, then the list of colour switches.
fn write_sew_segments(out: &mut Vec<u8>, m: &Machine<'_>, palette: &[u8]) -> Result<(), Error> {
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
        let code = u16::from(palette[block]);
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
    let code = u16::from(palette[block]);
    match run {
        Some(Op::Stitch) => seg.put(out, 0, code, &points),
        Some(Op::Jump) => seg.put(out, 1, code, &[seg.rel(jump_from), seg.rel(jump_to)]),
        _ => {}
    }
    if seg.sections > usize::from(u16::MAX) {
        return Err(SPEC.too_large("segments", seg.sections as u64, u64::from(u16::MAX)));
    }
    put_u16(out, seg.color_log.len() as u16);
    for (section, code) in seg.color_log {
        put_u16(out, section as u16);
        put_u16(out, code);
    }
    put_u16(out, 0);
    put_u16(out, 0);
    out[sections_at..sections_at + 2].copy_from_slice(&(seg.sections as u16).to_le_bytes());
    Ok(())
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

/// The PEC block: header, stitch block, thumbnails.
fn write_pec(
    out: &mut Vec<u8>,
    design: &Design,
    m: &Machine<'_>,
    palette: &[u8],
) -> Result<(), Error> {
    let start = out.len();
    out.extend_from_slice(format!("LA:{:<16}\r", label(&design.name, 8)).as_bytes());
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

/// Reads PES (any version: the stitches come from the PEC block its header points to) or a
/// bare PEC file (`#PEC0001`). Palette indices map to the Brother chart's threads
/// (placeholders for unknown indices and for blocks beyond the palette); the name is the PEC
/// label. A trim-flagged record is a `Trim`, followed by a `Jump` when it moves. The PES
/// section itself (and a version 5+ thread list) is not read.
pub fn read_pes(r: impl Read) -> Result<Design, Error> {
    let bytes = read_all(r)?;
    let truncated = |what, needed: usize| SPEC.truncated(what, needed, bytes.len());
    if bytes.len() < 8 {
        return Err(truncated("signature", 8));
    }
    let pec = if bytes.starts_with(b"#PEC0001") {
        8
    } else if bytes.starts_with(b"#PES") {
        get_u32(&bytes, 8).ok_or_else(|| truncated("PEC offset", 12))? as usize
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
    let name = String::from_utf8_lossy(&bytes[pec + 3..pec + 19])
        .trim()
        .to_string();
    let count = match bytes[pec + 48] {
        0xFF => 0,
        n => usize::from(n) + 1,
    };
    let chart = Catalogue::brother_pec();
    let palette = bytes[pec + 49..pec + 49 + count]
        .iter()
        .enumerate()
        .map(|(k, &idx)| chart_thread(&chart, idx, k))
        .collect();
    let block = pec + PEC_HEADER_LEN;
    let len =
        u32::from_le_bytes([bytes[block + 2], bytes[block + 3], bytes[block + 4], 0]) as usize;
    let end = (block + len).clamp(stitches_at, bytes.len());
    let data = &bytes[stitches_at..end];

    let mut b = Builder::with_capacity(data.len() / 2 + 1);
    let mut i = 0;
    // One value: (value, flags), and how many bytes it took.
    let value = |i: usize| -> Option<(i64, u8, usize)> {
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
    };
    while let Some(&v1) = data.get(i) {
        if v1 == 0xFF {
            break;
        }
        if v1 == 0xFE && data.get(i + 1) == Some(&0xB0) {
            b.push(Command::ColorChange, 0, 0);
            i += 3;
            continue;
        }
        let Some((dx, fx, nx)) = value(i) else { break };
        let Some((dy, fy, ny)) = value(i + nx) else {
            break;
        };
        i += nx + ny;
        let flags = fx | fy;
        if flags & TRIM_FLAG != 0 {
            b.push(Command::Trim, 0, 0);
            if dx != 0 || dy != 0 {
                b.push(Command::Jump, dx, dy);
            }
        } else if flags & JUMP_FLAG != 0 {
            b.push(Command::Jump, dx, dy);
        } else {
            b.push(Command::Stitch, dx, dy);
        }
    }
    b.finish(name, palette)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Format;
    use embroider_color::Thread;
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
        assert_eq!(&out[..8], b"#PES0001");
        let pec = get_u32(&out, 8).unwrap() as usize;
        assert_eq!(&out[pec..pec + 20], b"LA:a long d        \r");
        assert_eq!(out[pec + 48], 1);
        // Brother palette: black is index 20, yellow 13.
        assert_eq!(&out[pec + 49..pec + 52], &[20, 13, b' ']);
        let block = pec + 512;
        let len = get_u32(&out, block + 2).unwrap() as usize & 0xFF_FFFF;
        assert_eq!(out.len(), block + len + 3 * ICON_LEN);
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
        let r = read_pes(&out[..]).unwrap();
        assert_eq!(r.name, "a long d");
        assert_eq!(r.threads[0].name, "Black");
        assert_eq!(r.threads[1].name, "Yellow");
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
}
