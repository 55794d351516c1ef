//! The PEC block the machines sew: its header, the stitch records and the thumbnails.

use super::SPEC;
use super::{Builder, Machine, Op, put_u16};
use crate::Error;
use crate::design::Command;

pub(super) const PEC_HEADER_LEN: usize = 512;
/// Stitch-block header: 2 unknown bytes, 24-bit length, `31 FF F0`, width, height, 2 words.
pub(super) const STITCH_HEADER_LEN: usize = 16;
pub(super) const ICON_W: usize = 48;
pub(super) const ICON_H: usize = 38;
pub(super) const ICON_STRIDE: usize = ICON_W / 8;
pub(super) const ICON_LEN: usize = ICON_STRIDE * ICON_H;
pub(super) const JUMP_FLAG: u8 = 0x10;
pub(super) const TRIM_FLAG: u8 = 0x20;
pub(super) const LONG_FLAG: u8 = 0x80;

/// The PEC block: header (with `label`), stitch block, thumbnails.
pub(super) fn write_pec(
    out: &mut Vec<u8>,
    label: &str,
    m: &Machine<'_>,
    palette: &[u8],
) -> Result<(), Error> {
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

/// Appends one value: short (7 bits) for a stitch in -63..=62, else long (12 bits) with flags.
pub(super) fn put_value(out: &mut Vec<u8>, v: i32, flags: Option<u8>) {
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
pub(super) fn encode_stitches(out: &mut Vec<u8>, m: &Machine<'_>, thumbs: &mut Thumbnails) {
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
pub(super) fn frame() -> [u8; ICON_LEN] {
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
pub(super) fn set(icon: &mut [u8; ICON_LEN], x: usize, y: usize) {
    icon[y * ICON_STRIDE + x / 8] |= 1 << (x % 8);
}

/// The design thumbnail and one per colour block: stitch lines drawn into the frame's
/// interior (x 4..=43, y 4..=33), all with the same scale so blocks keep their place.
pub(super) struct Thumbnails {
    /// `icons[0]` is the whole design, `icons[1 + i]` colour block `i`.
    pub(super) icons: Vec<[u8; ICON_LEN]>,
    block: usize,
    prev: Option<(i32, i32)>,
    min: (i32, i32),
    /// Scale and offsets in 16.16 fixed point (integer arithmetic keeps this pass cheap).
    scale: i64,
    offset: (i64, i64),
}

/// The interior's first pixel and its extent minus one.
pub(super) const THUMB_X0: i32 = 4;
pub(super) const THUMB_Y0: i32 = 4;
pub(super) const THUMB_W: i32 = 39;
pub(super) const THUMB_H: i32 = 29;

impl Thumbnails {
    pub(super) fn new(
        (min_x, min_y, max_x, max_y): (i32, i32, i32, i32),
        blocks: usize,
    ) -> Thumbnails {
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
pub(super) fn line(
    main: &mut [u8; ICON_LEN],
    block: &mut [u8; ICON_LEN],
    a: (i32, i32),
    b: (i32, i32),
) {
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

/// One PEC coordinate: (value, jump and trim flags, bytes it took): seven bits signed, or
/// with the long flag twelve bits signed over two bytes carrying the flags.
pub(super) fn pec_value(data: &[u8], i: usize) -> Option<(i64, u8, usize)> {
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
pub(super) fn decode_pec_stitches(data: &[u8]) -> Result<Builder, Error> {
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
