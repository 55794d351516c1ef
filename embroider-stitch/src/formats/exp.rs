//! Melco EXP (the format Bernina machines read): no header, 2-byte records.
//!
//! A stitch is `dx, dy` as signed bytes (-127..=127; y up, so y is negated). `0x80` in the
//! first byte escapes a 4-byte command: `80 04 dx dy` jump, `80 01 00 00` colour change,
//! `80 80 07 00` trim (the bytes real Melco files and pyembroidery use; the reader ignores the
//! two bytes after `80 80`). There is no end marker: the file simply ends.

use std::io::{Read, Write};

use super::{Builder, CHUNK, Op, Spec, flush_full, machine, read_all};
use crate::Error;
use crate::design::{Command, Design};

/// EXP limits: +-127 units per record (0x80 = -128 is the escape byte); +-32767 absolute.
pub(crate) const SPEC: Spec = Spec {
    name: "EXP",
    max_step: 127,
    max_abs: 32_767,
};

/// Writes `design` as Melco EXP (see the module docs).
pub fn write_exp(design: &Design, mut w: impl Write) -> Result<(), Error> {
    let m = machine(design, &SPEC)?;
    let mut body = Vec::with_capacity(CHUNK + 8);
    for r in m.records() {
        // |dx|, |dy| <= 127, so the casts keep the value and never produce the 0x80 escape.
        let (x, y) = (r.dx as i8 as u8, (-r.dy) as i8 as u8);
        match r.op {
            Op::Stitch => body.extend_from_slice(&[x, y]),
            Op::Jump => body.extend_from_slice(&[0x80, 0x04, x, y]),
            Op::Trim => body.extend_from_slice(&[0x80, 0x80, 0x07, 0x00]),
            Op::ColorChange => body.extend_from_slice(&[0x80, 0x01, 0x00, 0x00]),
        }
        flush_full(&mut body, &mut w)?;
    }
    w.write_all(&body)?;
    Ok(())
}

/// Reads Melco EXP. Colours are not stored: threads are placeholders. A colour change that
/// carries a move becomes `ColorChange` then `Jump`; `80 02 dx dy` is read as a stitch. An
/// unknown escape or a partial record at the very end is ignored (some writers end files with
/// one); an unknown escape with records after it is an error.
pub fn read_exp(r: impl Read) -> Result<Design, Error> {
    let bytes = read_all(r, SPEC.name)?;
    let mut b = Builder::new(SPEC.name, bytes.len() / 2 + 1);
    let mut i = 0;
    while i + 2 <= bytes.len() {
        let (b0, b1) = (bytes[i], bytes[i + 1]);
        if b0 != 0x80 {
            b.push(Command::Stitch, i64::from(b0 as i8), -i64::from(b1 as i8))?;
            i += 2;
            continue;
        }
        if i + 4 > bytes.len() {
            break;
        }
        let (dx, dy) = (
            i64::from(bytes[i + 2] as i8),
            -i64::from(bytes[i + 3] as i8),
        );
        match b1 {
            0x80 => b.push(Command::Trim, 0, 0)?,
            0x04 => b.push(Command::Jump, dx, dy)?,
            0x02 => b.push(Command::Stitch, dx, dy)?,
            0x01 => {
                b.push(Command::ColorChange, 0, 0)?;
                if dx != 0 || dy != 0 {
                    b.push(Command::Jump, dx, dy)?;
                }
            }
            _ if i + 4 == bytes.len() => break,
            _ => {
                return Err(Error::UnknownRecord {
                    format: SPEC.name,
                    offset: i as u64,
                    bytes: bytes[i..i + 4].to_vec(),
                });
            }
        }
        i += 4;
    }
    b.finish(String::new(), Vec::new())
}

#[cfg(test)]
mod tests {
    use super::*;
    use embroider_core::pt;

    #[test]
    fn records_and_escapes() {
        let mut d = Design::default();
        d.stitch_to(pt(1.0, 2.0));
        d.trim();
        d.jump_to(pt(-11.7, 2.0));
        d.color_change();
        d.stitch_to(pt(-11.7, -10.7));
        let mut out = Vec::new();
        write_exp(&d, &mut out).unwrap();
        assert_eq!(
            out,
            [
                10, 0xEC, 0x80, 0x80, 0x07, 0x00, 0x80, 0x04, 0x81, 0x00, 0x80, 0x01, 0x00, 0x00,
                0x00, 0x7F
            ]
        );
        let r = read_exp(&out[..]).unwrap();
        assert_eq!(r.stitches.len(), 6);
        assert_eq!(r.stitches[4].pos(), pt(-11.7, -10.7));
        assert_eq!(r.threads.len(), 2);
    }

    #[test]
    fn unknown_escapes() {
        // A trailing unknown escape (as in real Melco files) ends the design ...
        let r = read_exp(&[5u8, 5, 0x80, 0x81][..]).unwrap();
        assert_eq!(r.counts().stitches, 1);
        let r = read_exp(&[5u8, 5, 0x80, 0x33, 0, 0][..]).unwrap();
        assert_eq!(r.counts().stitches, 1);
        // ... one in the middle is reported.
        let e = read_exp(&[5u8, 5, 0x80, 0x33, 0, 0, 1, 1][..]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "EXP: unknown record [80, 33, 00, 00] at byte 2"
        );
        // A colour change with a move.
        let r = read_exp(&[0x80u8, 0x01, 3, 0xFD][..]).unwrap();
        assert_eq!(r.stitches[1].command, Command::Jump);
        assert_eq!(r.stitches[1].pos(), pt(0.3, 0.3));
    }
}
