//! Tajima DST: a 512-byte text header, then 3-byte records.
//!
//! Each record stores a displacement of -121..=121 units per axis in balanced ternary (one
//! bit pair per power of three: 1, 3, 9, 27, 81, spread over the three bytes) and flags in
//! the third byte: `0x03` always, `0x80` jump, `0xC3` colour change, `0xF3` end. DST's y
//! axis points up; ours points down, so y is negated on the way in and out. DST has no trim
//! command: a trim is written as three jumps `(+2, +2)`, `(-4, -4)`, `(+2, +2)` (0.1 mm, y
//! down), which returns to the same point and is the convention machines cut on (three or
//! more jumps) and pyembroidery writes; the reader turns exactly that sequence back into a
//! `Trim`.

use std::io::{Read, Write};

use embroider_core::Thread;

use super::{Builder, CHUNK, Op, Spec, flush_full, label, machine, read_all};
use crate::Error;
use crate::design::{Command, Design};

/// DST limits: +-121 units per record; +-99999 units absolute, the width of the header's
/// extent and position fields.
pub(crate) const SPEC: Spec = Spec {
    name: "DST",
    max_step: 121,
    max_abs: 99_999,
};

const HEADER_LEN: usize = 512;

/// The three jumps that encode a trim, in 0.1 mm, y down.
const TRIM_JUMPS: [(i32, i32); 3] = [(2, 2), (-4, -4), (2, 2)];

/// Where each balanced-ternary digit (weights 1, 3, 9, 27, 81) of x lives: (byte, bit for
/// +1, bit for -1).
const X_PLACES: [(usize, u8, u8); 5] = [
    (0, 0x01, 0x02),
    (1, 0x01, 0x02),
    (0, 0x04, 0x08),
    (1, 0x04, 0x08),
    (2, 0x04, 0x08),
];

/// The same for y (DST y up).
const Y_PLACES: [(usize, u8, u8); 5] = [
    (0, 0x80, 0x40),
    (1, 0x80, 0x40),
    (0, 0x20, 0x10),
    (1, 0x20, 0x10),
    (2, 0x20, 0x10),
];

/// Balanced-ternary digits of `v` (|v| <= 121), least significant first.
const fn ternary(mut v: i32) -> [i32; 5] {
    let mut d = [0; 5];
    let mut k = 0;
    while k < 5 {
        match v.rem_euclid(3) {
            1 => {
                d[k] = 1;
                v = (v - 1) / 3;
            }
            2 => {
                d[k] = -1;
                v = (v + 1) / 3;
            }
            _ => v /= 3,
        }
        k += 1;
    }
    d
}

/// Record bits of every displacement -121..=121 (index `v + 121`) for one axis.
const fn encode_table(places: [(usize, u8, u8); 5]) -> [[u8; 3]; 243] {
    let mut t = [[0u8; 3]; 243];
    let mut i = 0;
    while i < 243 {
        let d = ternary(i as i32 - 121);
        let mut k = 0;
        while k < 5 {
            let (byte, plus, minus) = places[k];
            if d[k] == 1 {
                t[i][byte] |= plus;
            } else if d[k] == -1 {
                t[i][byte] |= minus;
            }
            k += 1;
        }
        i += 1;
    }
    t
}

/// What each value of each record byte adds to one axis.
const fn decode_table(places: [(usize, u8, u8); 5]) -> [[i8; 256]; 3] {
    let mut t = [[0i8; 256]; 3];
    let weights = [1i8, 3, 9, 27, 81];
    let mut byte = 0;
    while byte < 3 {
        let mut v = 0;
        while v < 256 {
            let mut sum = 0i8;
            let mut k = 0;
            while k < 5 {
                let (b, plus, minus) = places[k];
                if b == byte {
                    if v as u8 & plus != 0 {
                        sum += weights[k];
                    }
                    if v as u8 & minus != 0 {
                        sum -= weights[k];
                    }
                }
                k += 1;
            }
            t[byte][v] = sum;
            v += 1;
        }
        byte += 1;
    }
    t
}

static X_ENCODE: [[u8; 3]; 243] = encode_table(X_PLACES);
static Y_ENCODE: [[u8; 3]; 243] = encode_table(Y_PLACES);
static X_DECODE: [[i8; 256]; 3] = decode_table(X_PLACES);
static Y_DECODE: [[i8; 256]; 3] = decode_table(Y_PLACES);

/// One record moving by `(dx, dy)` (y down, |d| <= 121) with the third byte's `flags`.
fn encode(dx: i32, dy: i32, flags: u8) -> [u8; 3] {
    let x = X_ENCODE[(dx + 121) as usize];
    let y = Y_ENCODE[(121 - dy) as usize];
    [x[0] | y[0], x[1] | y[1], x[2] | y[2] | flags]
}

/// The displacement of a record, y down.
fn decode(b: [u8; 3]) -> (i64, i64) {
    let dx = X_DECODE[0][b[0] as usize] + X_DECODE[1][b[1] as usize] + X_DECODE[2][b[2] as usize];
    let dy = Y_DECODE[0][b[0] as usize] + Y_DECODE[1][b[1] as usize] + Y_DECODE[2][b[2] as usize];
    (i64::from(dx), -i64::from(dy))
}

/// Writes `design` as Tajima DST (see the module docs; header fields in `docs/formats.md`).
pub fn write_dst(design: &Design, mut w: impl Write) -> Result<(), Error> {
    let m = machine(design, &SPEC)?;
    let count = (m.stitch_records + m.jump_records + 3 * m.trims + m.color_changes + 1) as u64;
    if count > 9_999_999 {
        return Err(SPEC.too_large("records", count, 9_999_999));
    }
    let color_changes = m.color_changes as u64;
    if color_changes > 999 {
        return Err(SPEC.too_large("colour changes", color_changes, 999));
    }
    // Extents are distances from the start point (the origin) to the design's edges, in DST's
    // y-up frame: +Y is how far the design reaches up, that is -min(y down).
    let (min_x, min_y, max_x, max_y) = m.bounds;
    let (end_x, end_y) = m.end;
    let signed = |v: i32| format!("{}{:>5}", if v < 0 { '-' } else { '+' }, v.unsigned_abs());
    let text = format!(
        "LA:{:<16}\rST:{:>7}\rCO:{:>3}\r+X:{:>5}\r-X:{:>5}\r+Y:{:>5}\r-Y:{:>5}\rAX:{}\rAY:{}\rMX:+    0\rMY:+    0\rPD:******\r\x1a",
        label(&design.name, 16),
        count,
        color_changes,
        max_x.max(0),
        (-min_x).max(0),
        (-min_y).max(0),
        max_y.max(0),
        signed(end_x),
        signed(-end_y),
    );
    let mut buf = text.into_bytes();
    buf.resize(HEADER_LEN, b' ');
    buf.reserve(CHUNK + 16);
    for r in m.records() {
        match r.op {
            Op::Stitch => buf.extend_from_slice(&encode(r.dx, r.dy, 0x03)),
            Op::Jump => buf.extend_from_slice(&encode(r.dx, r.dy, 0x83)),
            Op::Trim => {
                for (dx, dy) in TRIM_JUMPS {
                    buf.extend_from_slice(&encode(dx, dy, 0x83));
                }
            }
            Op::ColorChange => buf.extend_from_slice(&[0x00, 0x00, 0xC3]),
        }
        flush_full(&mut buf, &mut w)?;
    }
    buf.extend_from_slice(&[0x00, 0x00, 0xF3]);
    w.write_all(&buf)?;
    Ok(())
}

/// Reads Tajima DST. Takes the name from `LA:` and thread colours from extended-header `TC:`
/// lines when present (placeholder threads otherwise). Tolerates a missing end record and a
/// trailing partial record; sequin records are read as jumps.
pub fn read_dst(r: impl Read) -> Result<Design, Error> {
    let bytes = read_all(r, SPEC.name)?;
    if bytes.len() < HEADER_LEN {
        return Err(Error::Truncated {
            format: SPEC.name,
            what: "header",
            needed: HEADER_LEN as u64,
            len: bytes.len() as u64,
        });
    }
    let (name, palette) = parse_header(&bytes[..HEADER_LEN]);
    let body = &bytes[HEADER_LEN..];
    let mut b = Builder::new(SPEC.name, body.len() / 3 + 1);
    let mut i = 0;
    while i + 3 <= body.len() {
        let rec = [body[i], body[i + 1], body[i + 2]];
        let (dx, dy) = decode(rec);
        let flags = rec[2];
        i += 3;
        if flags & 0xF3 == 0xF3 {
            break;
        } else if flags & 0xC3 == 0xC3 {
            b.push(Command::ColorChange, 0, 0)?;
            if dx != 0 || dy != 0 {
                b.push(Command::Jump, dx, dy)?;
            }
        } else if flags & 0xC3 == 0x43 {
            // Sequin mode toggle: we stitch no sequins; keep the move.
            if dx != 0 || dy != 0 {
                b.push(Command::Jump, dx, dy)?;
            }
        } else if flags & 0x83 == 0x83 {
            if (dx, dy) == (2, 2) && is_trim(&body[i - 3..]) {
                b.push(Command::Trim, 0, 0)?;
                i += 6;
            } else {
                b.push(Command::Jump, dx, dy)?;
            }
        } else {
            b.push(Command::Stitch, dx, dy)?;
        }
    }
    b.finish(name, palette)
}

/// Whether `records` starts with the three jumps that encode a trim.
fn is_trim(records: &[u8]) -> bool {
    records.len() >= 9
        && TRIM_JUMPS.iter().enumerate().all(|(k, &(tx, ty))| {
            let rec = [records[3 * k], records[3 * k + 1], records[3 * k + 2]];
            let (dx, dy) = decode(rec);
            rec[2] & 0xF3 == 0x83 && (dx, dy) == (i64::from(tx), i64::from(ty))
        })
}

/// The label and the `TC:` threads of a header (lines end with CR or LF; 0x1A ends it).
fn parse_header(header: &[u8]) -> (String, Vec<Thread>) {
    let end = header
        .iter()
        .position(|&c| c == 0x1A)
        .unwrap_or(header.len());
    let mut name = String::new();
    let mut threads = Vec::new();
    for line in header[..end].split(|&c| c == b'\r' || c == b'\n') {
        let Ok(line) = std::str::from_utf8(line) else {
            continue;
        };
        if let Some(v) = line.strip_prefix("LA:") {
            name = v.trim().to_string();
        } else if let Some(v) = line.strip_prefix("TC:") {
            let f: Vec<&str> = v.split(',').map(str::trim).collect();
            let hex = f[0].trim_start_matches('#');
            if let (6, Ok(c)) = (hex.len(), u32::from_str_radix(hex, 16)) {
                threads.push(Thread {
                    brand: "custom".to_string(),
                    code: f.get(2).unwrap_or(&"").to_string(),
                    name: f.get(1).unwrap_or(&"").to_string(),
                    rgb: [(c >> 16) as u8, (c >> 8) as u8, c as u8],
                });
            }
        }
    }
    (name, threads)
}

#[cfg(test)]
mod tests {
    use super::*;
    use embroider_core::pt;

    #[test]
    fn ternary_tables_round_trip_every_displacement() {
        for dx in -121..=121 {
            for dy in [-121, -40, -1, 0, 1, 13, 14, 121] {
                let rec = encode(dx, dy, 0x03);
                assert_eq!(decode(rec), (i64::from(dx), i64::from(dy)), "{dx} {dy}");
                assert_eq!(rec[2] & 0x03, 0x03);
                assert_eq!(rec[2] & 0xC0, 0);
            }
        }
        // Hand-worked: x = 10 = 9 + 1; y = 20 down = -20 up = -27 + 9 - 3 + 1.
        assert_eq!(encode(10, 20, 0x03), [0xA5, 0x50, 0x03]);
    }

    #[test]
    fn header_fields_and_y_axis() {
        let mut d = Design::new("tiny", Vec::new());
        d.stitch_to(pt(1.0, 2.0));
        d.stitch_to(pt(-0.5, -3.0));
        d.color_change();
        d.stitch_to(pt(0.0, -3.0));
        let mut out = Vec::new();
        write_dst(&d, &mut out).unwrap();
        assert_eq!(out.len(), 512 + 3 * 5);
        let h = String::from_utf8_lossy(&out[..125]).to_string();
        let lines: Vec<&str> = h.split('\r').collect();
        assert_eq!(lines[0], "LA:tiny            ");
        assert_eq!(lines[1], "ST:      5");
        assert_eq!(lines[2], "CO:  1");
        assert_eq!(lines[3], "+X:   10");
        assert_eq!(lines[4], "-X:    5");
        // y down -3 mm is 30 units up; +2 mm down is 20 units below the start.
        assert_eq!(lines[5], "+Y:   30");
        assert_eq!(lines[6], "-Y:   20");
        assert_eq!(lines[7], "AX:+    0");
        assert_eq!(lines[8], "AY:+   30");
        assert_eq!(&lines[9..12], ["MX:+    0", "MY:+    0", "PD:******"]);
        assert_eq!(out[124], 0x1A);
        assert!(out[125..512].iter().all(|&c| c == b' '));
        assert_eq!(&out[512..515], &[0xA5, 0x50, 0x03]);
        assert_eq!(&out[518..521], &[0x00, 0x00, 0xC3]);
        assert_eq!(&out[524..527], &[0x00, 0x00, 0xF3]);
        let r = read_dst(&out[..]).unwrap();
        assert_eq!(r.name, "tiny");
        assert_eq!(r.stitches[1].pos(), pt(-0.5, -3.0));
        assert_eq!(r.threads.len(), 2);
    }

    #[test]
    fn trims_are_three_jumps_and_read_back() {
        let mut d = Design::default();
        d.stitch_to(pt(1.0, 1.0));
        d.trim();
        d.jump_to(pt(30.0, 1.0));
        d.stitch_to(pt(31.0, 1.0));
        let mut out = Vec::new();
        write_dst(&d, &mut out).unwrap();
        // stitch, 3 trim jumps, 3 jumps for 29 mm, stitch, end
        assert_eq!(out.len(), 512 + 3 * 9);
        let r = read_dst(&out[..]).unwrap();
        let c = r.counts();
        assert_eq!((c.stitches, c.jumps, c.trims), (2, 3, 1));
        assert_eq!(r.stitches[1].command, Command::Trim);
    }

    #[test]
    fn reader_tolerates_and_reports() {
        let e = read_dst(&[0u8; 100][..]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "DST: file ends at byte 100 but header needs 512 bytes"
        );
        let mut f = b"LA:x\rTC:#ff0000,Red,1\r\x1a".to_vec();
        f.resize(512, b' ');
        f.extend_from_slice(&encode(5, 5, 0x03));
        f.extend_from_slice(&[0x00]);
        let r = read_dst(&f[..]).unwrap();
        assert_eq!(r.counts().stitches, 1);
        assert_eq!(r.threads[0].rgb, [255, 0, 0]);
        assert_eq!(r.threads[0].name, "Red");
        assert_eq!(r.stitches.last().unwrap().command, Command::End);
    }
}
