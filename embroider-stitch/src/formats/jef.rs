//! Janome JEF: a binary header with Janome palette indices, then 2-byte records.
//!
//! Header (little-endian): stitch offset, flags `0x14`, a 14-digit date, colour count, point
//! count (2-byte units in the body), hoop code, the extents as distances from the origin
//! (left, top, right, bottom), the distances to the edges of four reference hoops, then per
//! colour block its palette index and the thread type `0x0D`. Records: `dx, dy` signed bytes
//! (-127..=127, y up), escapes `80 01 00 00` colour change, `80 02 dx dy` jump, `80 10` end.
//!
//! JEF has no trim command. Janome machines cut before long jumps on their own, and readers
//! such as pyembroidery infer a trim from a jump over 3 mm; we write each `Trim` explicitly
//! as three zero-length jumps (`80 02 00 00` three times, the encoding pyembroidery's
//! `trims` option uses): a no-op move for a machine, and exactly what our reader turns back
//! into a `Trim`.

use std::io::{Read, Write};

use embroider_core::Catalogue;

use super::{
    Builder, CHUNK, MAX_COLOR_CHANGES, Op, Spec, chart_thread, flush_full, get_u32, machine,
    palette_indices, put_i32, put_u32, read_all,
};
use crate::Error;
use crate::design::{Command, Design};

/// JEF limits: +-127 units per record; +-32767 absolute.
pub(crate) const SPEC: Spec = Spec {
    name: "JEF",
    max_step: 127,
    max_abs: 32_767,
};

const HEADER_LEN: usize = 116;

/// The date written into every header: a fixed one, so that output is deterministic.
const DATE: &[u8; 14] = b"20000101000000";

/// A trim: three zero-length jumps.
const TRIM_JUMPS: [u8; 12] = [0x80, 0x02, 0, 0, 0x80, 0x02, 0, 0, 0x80, 0x02, 0, 0];

/// Janome hoop codes with their sewing fields in 0.1 mm, smallest first.
const HOOPS: [(u32, i32, i32); 5] = [
    (1, 500, 500),   // 50 x 50 mm
    (0, 1100, 1100), // 110 x 110 mm
    (3, 1260, 1100), // 126 x 110 mm
    (2, 1400, 2000), // 140 x 200 mm
    (4, 2000, 2000), // 200 x 200 mm
];

/// Half sizes of the reference hoops whose edge distances the header lists: 110 x 110,
/// 50 x 50, 140 x 200, and 140 x 200 again in the "custom" slot.
const EDGE_HOOPS: [(i32, i32); 4] = [(550, 550), (250, 250), (700, 1000), (700, 1000)];

/// The smallest hoop whose field holds the design centred on the origin (machines start at
/// the hoop centre), or the largest (200 x 200 mm) when none does.
fn hoop_code(left: i32, top: i32, right: i32, bottom: i32) -> u32 {
    let (w, h) = (2 * left.max(right), 2 * top.max(bottom));
    HOOPS
        .iter()
        .find(|&&(_, hw, hh)| w < hw && h < hh)
        .map_or(4, |&(code, _, _)| code)
}

/// Writes `design` as Janome JEF (see the module docs).
pub fn write_jef(design: &Design, mut w: impl Write) -> Result<(), Error> {
    let m = machine(design, &SPEC)?;
    let blocks = m.color_changes + 1;
    // 2-byte units: one per stitch and for the end, two per jump and colour change, six per
    // trim (three zero jumps).
    let points =
        (m.stitch_records + 2 * (m.jump_records + m.color_changes) + 6 * m.trims + 1) as u64;
    if points > u64::from(u32::MAX) {
        return Err(Error::TooLarge {
            format: SPEC.name,
            what: "points",
            value: points,
            max: u64::from(u32::MAX),
        });
    }
    let palette = palette_indices(design, &Catalogue::janome_jef(), blocks);
    let (min_x, min_y, max_x, max_y) = m.bounds;
    let (left, top, right, bottom) = ((-min_x).max(0), (-min_y).max(0), max_x.max(0), max_y.max(0));

    let mut h = Vec::with_capacity(HEADER_LEN + 8 * blocks + CHUNK + 16);
    put_u32(&mut h, (HEADER_LEN + 8 * blocks) as u32);
    put_u32(&mut h, 0x14);
    h.extend_from_slice(DATE);
    h.extend_from_slice(&[0, 0]);
    put_u32(&mut h, blocks as u32);
    put_u32(&mut h, points as u32);
    put_u32(&mut h, hoop_code(left, top, right, bottom));
    for v in [left, top, right, bottom] {
        put_i32(&mut h, v);
    }
    for (hw, hh) in EDGE_HOOPS {
        let edges = [hw - left, hh - top, hw - right, hh - bottom];
        let fits = edges.iter().all(|&e| e >= 0);
        for e in edges {
            put_i32(&mut h, if fits { e } else { -1 });
        }
    }
    debug_assert_eq!(h.len(), HEADER_LEN);
    for p in &palette {
        put_i32(&mut h, i32::from(*p));
    }
    for _ in 0..blocks {
        put_u32(&mut h, 0x0D);
    }
    let mut buf = h;
    for r in m.records() {
        let (x, y) = (r.dx as i8 as u8, (-r.dy) as i8 as u8);
        match r.op {
            Op::Stitch => buf.extend_from_slice(&[x, y]),
            Op::Jump => buf.extend_from_slice(&[0x80, 0x02, x, y]),
            Op::Trim => buf.extend_from_slice(&TRIM_JUMPS),
            Op::ColorChange => buf.extend_from_slice(&[0x80, 0x01, 0x00, 0x00]),
        }
        flush_full(&mut buf, &mut w)?;
    }
    buf.extend_from_slice(&[0x80, 0x10]);
    w.write_all(&buf)?;
    Ok(())
}

/// Reads Janome JEF. Palette indices map to the Janome chart's threads (placeholders for
/// indices outside the chart, and for blocks beyond the palette). Three consecutive
/// zero-length jumps are a `Trim`; other jumps are kept as they are (no trims are inferred
/// from long jumps: use [`Design::with_implied_trims`] for that). A colour change that
/// carries a move becomes `ColorChange` then `Jump`. A missing end record and a trailing
/// partial record are tolerated.
pub fn read_jef(r: impl Read) -> Result<Design, Error> {
    let bytes = read_all(r, SPEC.name)?;
    let truncated = |what, needed: usize| SPEC.truncated(what, needed, bytes.len());
    let (Some(offset), Some(colors)) = (get_u32(&bytes, 0), get_u32(&bytes, 24)) else {
        return Err(truncated("header", HEADER_LEN));
    };
    let (offset, colors) = (offset as usize, colors as usize);
    if bytes.len() < HEADER_LEN {
        return Err(truncated("header", HEADER_LEN));
    }
    let palette_end = colors
        .checked_mul(4)
        .and_then(|n| n.checked_add(HEADER_LEN))
        .filter(|&n| n <= bytes.len())
        .ok_or_else(|| {
            truncated(
                "colour table",
                HEADER_LEN.saturating_add(colors.saturating_mul(4)),
            )
        })?;
    if offset > bytes.len() {
        return Err(truncated("stitch offset", offset));
    }
    if offset < palette_end {
        return Err(Error::BadHeader {
            format: SPEC.name,
            reason: format!(
                "stitch offset {offset} lies inside the colour table ending at {palette_end}"
            ),
        });
    }
    let chart = Catalogue::janome_jef();
    // A design has at most `MAX_COLOR_CHANGES + 1` blocks: threads beyond are never used.
    let palette: Vec<_> = (0..colors.min(MAX_COLOR_CHANGES + 1))
        .map(|k| {
            let v = get_u32(&bytes, HEADER_LEN + 4 * k).unwrap_or(0) as i32;
            let idx = u8::try_from(v).unwrap_or(0);
            chart_thread(&chart, idx, k)
        })
        .collect();

    let body = &bytes[offset..];
    let mut b = Builder::new(SPEC.name, body.len() / 2 + 1);
    let mut i = 0;
    while i + 2 <= body.len() {
        let (b0, b1) = (body[i], body[i + 1]);
        if b0 != 0x80 {
            b.push(Command::Stitch, i64::from(b0 as i8), -i64::from(b1 as i8))?;
            i += 2;
            continue;
        }
        if b1 == 0x10 {
            break;
        }
        if i + 4 > body.len() {
            break;
        }
        let (dx, dy) = (i64::from(body[i + 2] as i8), -i64::from(body[i + 3] as i8));
        match b1 {
            0x02 if body[i..].starts_with(&TRIM_JUMPS) => {
                b.push(Command::Trim, 0, 0)?;
                i += 8;
            }
            0x02 => b.push(Command::Jump, dx, dy)?,
            0x01 => {
                b.push(Command::ColorChange, 0, 0)?;
                if dx != 0 || dy != 0 {
                    b.push(Command::Jump, dx, dy)?;
                }
            }
            _ if i + 4 == body.len() => break,
            _ => {
                return Err(Error::UnknownRecord {
                    format: SPEC.name,
                    offset: (offset + i) as u64,
                    bytes: body[i..i + 4].to_vec(),
                });
            }
        }
        i += 4;
    }
    b.finish(String::new(), palette)
}

#[cfg(test)]
mod tests {
    use super::*;
    use embroider_core::Thread;
    use embroider_core::pt;

    #[test]
    fn hoops_are_chosen_from_extents_around_the_origin() {
        assert_eq!(hoop_code(200, 200, 200, 200), 1);
        assert_eq!(hoop_code(0, 0, 300, 10), 0);
        assert_eq!(hoop_code(600, 500, 600, 500), 3);
        assert_eq!(hoop_code(600, 900, 600, 900), 2);
        assert_eq!(hoop_code(900, 900, 900, 900), 4);
        assert_eq!(hoop_code(1500, 10, 10, 10), 4);
    }

    #[test]
    fn header_layout() {
        let red = Thread {
            brand: "custom".into(),
            code: String::new(),
            name: "red".into(),
            rgb: [250, 0, 0],
        };
        let white = Thread {
            rgb: [255, 255, 255],
            ..red.clone()
        };
        let mut d = Design::new("", vec![red, white]);
        d.jump_to(pt(-3.0, -2.0));
        d.stitch_to(pt(4.0, 2.0));
        d.trim();
        d.color_change();
        d.stitch_to(pt(4.0, 3.0));
        let mut out = Vec::new();
        write_jef(&d, &mut out).unwrap();
        let u = |at| get_u32(&out, at).unwrap();
        assert_eq!(u(0), 116 + 16);
        assert_eq!(u(4), 0x14);
        assert_eq!(&out[8..22], b"20000101000000");
        assert_eq!(u(24), 2);
        // jump 2 + stitch 1 + trim 6 + colour change 2 + stitch 1 + end 1
        assert_eq!(u(28), 13);
        assert_eq!(out.len(), 132 + 2 * 13);
        assert_eq!(u(32), 1);
        assert_eq!([u(36), u(40), u(44), u(48)], [30, 20, 40, 30]);
        assert_eq!([u(52), u(56), u(60), u(64)], [520, 530, 510, 520]);
        // Janome palette: red is index 10, white index 2.
        assert_eq!([u(116), u(120)], [10, 2]);
        assert_eq!([u(124), u(128)], [0x0D, 0x0D]);
        assert_eq!(&out[132..136], &[0x80, 0x02, 0xE2, 0x14]);
        let r = read_jef(&out[..]).unwrap();
        assert_eq!(r.counts().trims, 1);
        assert_eq!(r.threads[0].name, "Red");
        assert_eq!(r.threads[1].name, "White");
    }

    #[test]
    fn reader_checks_the_header() {
        assert!(matches!(
            read_jef(&[0u8; 40][..]),
            Err(Error::Truncated { .. })
        ));
        let mut f = vec![0u8; 116];
        f[0] = 200;
        assert!(matches!(read_jef(&f[..]), Err(Error::Truncated { .. })));
        f[0] = 4;
        let e = read_jef(&f[..]).unwrap_err();
        assert!(e.to_string().contains("inside the colour table"), "{e}");
        f[0] = 116;
        f[24] = 0xFF;
        f[27] = 0x7F;
        assert!(matches!(read_jef(&f[..]), Err(Error::Truncated { .. })));
        f[24] = 0;
        f[27] = 0;
        f.extend_from_slice(&[1, 1, 0x80, 0x10, 9, 9]);
        let r = read_jef(&f[..]).unwrap();
        assert_eq!(r.counts().stitches, 1);
        assert_eq!(r.threads.len(), 1);
    }
}
