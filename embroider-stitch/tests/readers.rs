//! The machine-file readers on hostile input: the limits (`MAX_FILE_BYTES`,
//! `MAX_COLOR_CHANGES`; `MAX_RECORDS` is checked by a unit test of the builder, since a file
//! at the limit reads into 240 MB) and a seeded mutation fuzz loop over the fixture files.
//!
//! `formats.rs` has property tests that damage files written from random designs (byte edits
//! and cuts); the loop here starts from the committed fixtures, including files written by
//! other software, and also inserts, deletes, duplicates and overwrites header fields with
//! large counts, with a time bound on every case.

use std::io::Read;
use std::path::Path;
use std::time::{Duration, Instant};

use embroider_core::pt;
use embroider_stitch::{Command, Design, Error, Format, MAX_COLOR_CHANGES, MAX_FILE_BYTES};

/// Counts the bytes read through it.
struct Counting<R> {
    inner: R,
    read: u64,
}

impl<R: Read> Read for Counting<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.read += n as u64;
        Ok(n)
    }
}

#[test]
fn endless_input_is_refused_after_the_size_limit() {
    for f in Format::ALL {
        let mut r = Counting {
            inner: std::io::repeat(0x80),
            read: 0,
        };
        let e = f.read(&mut r).unwrap_err();
        assert!(
            matches!(e, Error::ReaderLimit { limit, .. } if limit == MAX_FILE_BYTES),
            "{f}: {e}"
        );
        assert_eq!(
            e.to_string(),
            format!(
                "{f}: more than 67108864 bytes of input (the readers' limit for machine files)"
            )
        );
        assert_eq!(r.read, MAX_FILE_BYTES + 1, "{f} read past the limit");
    }
}

/// A design of `n` colour changes with one stitch before each.
fn color_changes(n: usize) -> Design {
    let mut d = Design::default();
    for k in 0..n {
        d.stitch_to(pt((k % 2) as f64, 0.0));
        d.color_change();
    }
    d.end();
    d
}

/// `file` with the records of its PEC block replaced by `body` (which ends with `FF`).
fn pec_with_body(file: &[u8], body: &[u8]) -> Vec<u8> {
    let pec = u32::from_le_bytes([file[8], file[9], file[10], file[11]]) as usize;
    let block = pec + 512;
    let mut out = file[..block + 16].to_vec();
    let len = (16 + body.len()) as u32;
    out[block + 2..block + 5].copy_from_slice(&len.to_le_bytes()[..3]);
    out.extend_from_slice(body);
    out
}

/// Each format's file with `n` colour changes, one stitch before each (the DST, JEF and PES
/// headers hold fewer, so those records are written by hand).
fn file_with_color_changes(f: Format, n: usize) -> Vec<u8> {
    match f {
        Format::Exp => {
            let mut out = Vec::new();
            f.write(&color_changes(n), &mut out).unwrap();
            out
        }
        Format::Dst => {
            // The writer refuses more than the header's 999: a header, then the records.
            let mut out = Vec::new();
            f.write(&color_changes(0), &mut out).unwrap();
            out.truncate(512);
            for k in 0..n {
                out.extend_from_slice(&[if k % 2 == 0 { 0x01 } else { 0x02 }, 0, 0x03]);
                out.extend_from_slice(&[0, 0, 0xC3]);
            }
            out.extend_from_slice(&[0, 0, 0xF3]);
            out
        }
        Format::Jef => {
            // The header of a one-block file, the body of `n` colour changes.
            let mut out = Vec::new();
            f.write(&color_changes(0), &mut out).unwrap();
            let offset = u32::from_le_bytes([out[0], out[1], out[2], out[3]]) as usize;
            out.truncate(offset);
            for k in 0..n {
                out.extend_from_slice(&[if k % 2 == 0 { 1 } else { 0xFF }, 0]);
                out.extend_from_slice(&[0x80, 0x01, 0, 0]);
            }
            out.extend_from_slice(&[0x80, 0x10]);
            out
        }
        Format::Pes => {
            let mut one = Vec::new();
            f.write(&color_changes(0), &mut one).unwrap();
            let mut body = Vec::new();
            for k in 0..n {
                body.extend_from_slice(&[if k % 2 == 0 { 1 } else { 0x7F }, 0]);
                body.extend_from_slice(&[0xFE, 0xB0, if k % 2 == 0 { 2 } else { 1 }]);
            }
            body.push(0xFF);
            pec_with_body(&one, &body)
        }
    }
}

#[test]
fn colour_changes_read_into_small_storage_up_to_the_limit() {
    for f in Format::ALL {
        let n = MAX_COLOR_CHANGES;
        let d = f.read(&file_with_color_changes(f, n)[..]).unwrap();
        assert!(d.validate().is_ok(), "{f}");
        let c = d.counts();
        assert_eq!((c.color_changes, c.stitches), (n, n), "{f}");
        // One thread per block, each small: storage proportional to the colour changes
        // with a small constant, not a block structure per change.
        assert_eq!(d.threads.len(), n + 1, "{f}");
        let strings: usize = d
            .threads
            .iter()
            .map(|t| t.brand.capacity() + t.code.capacity() + t.name.capacity())
            .sum();
        assert!(
            strings <= 48 * (n + 1),
            "{f}: {strings} bytes of thread names"
        );
        assert!(d.threads.capacity() <= 2 * (n + 1), "{f}");
        // Records reserved: what was read (with the list's doubling), not the file length.
        assert!(
            d.stitches.capacity() <= (2 * d.stitches.len()).max(1 << 16),
            "{f}: {} records reserved for {}",
            d.stitches.capacity(),
            d.stitches.len()
        );
    }
}

#[test]
fn colour_changes_beyond_the_limit_are_refused() {
    for f in Format::ALL {
        let e = f
            .read(&file_with_color_changes(f, MAX_COLOR_CHANGES + 1)[..])
            .unwrap_err();
        assert!(
            matches!(e, Error::ReaderLimit { limit, .. } if limit == MAX_COLOR_CHANGES as u64),
            "{f}: {e}"
        );
        assert_eq!(
            e.to_string(),
            format!("{f}: more than 10000 colour changes (the readers' limit for machine files)")
        );
    }
    // 100,000 colour changes (the 300 KB DST of the fuzz report) are refused as quickly.
    let dst = file_with_color_changes(Format::Dst, 100_000);
    assert!(matches!(
        Format::Dst.read(&dst[..]),
        Err(Error::ReaderLimit { .. })
    ));
}

#[test]
fn huge_declared_thread_counts_read_only_what_blocks_use() {
    // A JEF header declaring 2^20 colours, with the table present: only the blocks' threads
    // are kept.
    let mut f = Vec::new();
    Format::Jef.write(&color_changes(1), &mut f).unwrap();
    let offset = u32::from_le_bytes([f[0], f[1], f[2], f[3]]) as usize;
    let body = f[offset..].to_vec();
    let colors = 1usize << 20;
    let mut big = f[..116].to_vec();
    big[24..28].copy_from_slice(&(colors as u32).to_le_bytes());
    big.resize(116 + 4 * colors, 0);
    let offset = big.len() as u32;
    big[..4].copy_from_slice(&offset.to_le_bytes());
    big.extend_from_slice(&body);
    let d = Format::Jef.read(&big[..]).unwrap();
    assert_eq!(d.threads.len(), 2);
    assert!(d.threads.capacity() <= MAX_COLOR_CHANGES + 1);
}

// ---- seeded mutation fuzz ------------------------------------------------------------

/// xorshift64*: small, seeded, the same on every platform.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Uniform in `0..n` (n > 0; the bias is irrelevant here).
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }

    fn byte(&mut self) -> u8 {
        // Bytes the readers treat specially come up often.
        const SPECIAL: [u8; 10] = [0x00, 0x01, 0x02, 0x10, 0x80, 0xB0, 0xC3, 0xF3, 0xFE, 0xFF];
        if self.below(3) == 0 {
            SPECIAL[self.below(SPECIAL.len())]
        } else {
            self.next() as u8
        }
    }
}

/// One to four random edits: overwrite, insert, delete, duplicate a range, write a large
/// little-endian count, or truncate.
fn mutate(rng: &mut Rng, input: &[u8]) -> Vec<u8> {
    let mut b = input.to_vec();
    for _ in 0..1 + rng.below(4) {
        let len = b.len();
        let at = rng.below(len + 1);
        match rng.below(6) {
            0 if at < len => b[at] = rng.byte(),
            1 => {
                let n = 1 + rng.below(8);
                let bytes: Vec<u8> = (0..n).map(|_| rng.byte()).collect();
                b.splice(at..at, bytes);
            }
            2 if at < len => {
                let n = (1 + rng.below(16)).min(len - at);
                b.drain(at..at + n);
            }
            3 if at < len => {
                let n = (1 + rng.below(64)).min(len - at);
                let copy = b[at..at + n].to_vec();
                let to = rng.below(b.len() + 1);
                b.splice(to..to, copy);
            }
            4 if at + 4 <= len => {
                let v: u32 = [0xFFFF_FFFF, 0x7FFF_FFFF, 0x0001_0000, 0xFFFF, 10_001][rng.below(5)];
                b[at..at + 4].copy_from_slice(&v.to_le_bytes());
            }
            _ => b.truncate(at),
        }
    }
    b
}

/// What an accepted file must give: a valid design (finite coordinates within range, one
/// `End` last, one thread per block).
fn check_design(f: Format, d: &Design, case: usize) {
    assert!(d.validate().is_ok(), "{f} case {case}: {:?}", d.validate());
    assert_eq!(
        d.stitches.last().map(|s| s.command),
        Some(Command::End),
        "{f} case {case}"
    );
    assert_eq!(
        d.threads.len(),
        d.counts().color_blocks(),
        "{f} case {case}"
    );
    assert!(
        d.stitches
            .iter()
            .all(|s| s.x.is_finite() && s.y.is_finite()),
        "{f} case {case}"
    );
}

/// The fixtures of one format (golden, pyembroidery's, real files).
fn fixtures(f: Format) -> Vec<Vec<u8>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures");
    let mut out = Vec::new();
    for dir in ["golden", "pyembroidery", "real"] {
        let Ok(entries) = std::fs::read_dir(root.join(dir)) else {
            continue;
        };
        let mut paths: Vec<_> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
        paths.sort();
        for p in paths {
            if Format::from_path(&p) == Some(f) {
                out.push(std::fs::read(&p).unwrap());
            }
        }
    }
    assert!(!out.is_empty(), "no {f} fixtures");
    out
}

/// Cases per reader: 4 readers x 1000 cases, about 2 s in debug.
const CASES: usize = 1000;

/// Longest a single case may take, even on a slow CI machine in debug (a case reads at most
/// a few KB, so anything near this is a hang or a quadratic path).
const CASE_TIME: Duration = Duration::from_secs(2);

fn fuzz(f: Format, seed: u64) {
    let seeds = fixtures(f);
    let mut rng = Rng(seed);
    let (mut ok, mut err) = (0, 0);
    for case in 0..CASES {
        let input = mutate(&mut rng, &seeds[case % seeds.len()]);
        let start = Instant::now();
        match f.read(&input[..]) {
            Ok(d) => {
                check_design(f, &d, case);
                ok += 1;
            }
            Err(e) => {
                // A format error with a one-line message, never an i/o error.
                assert!(!matches!(e, Error::Io(_)), "{f} case {case}: {e}");
                assert!(!e.to_string().contains('\n'), "{f} case {case}: {e}");
                err += 1;
            }
        }
        let took = start.elapsed();
        assert!(took < CASE_TIME, "{f} case {case} took {took:?}");
    }
    // Both outcomes occur, so the mutations reach past the header checks.
    assert!(
        ok > 0 && (err > 0 || f == Format::Dst),
        "{f}: {ok} ok, {err} errors"
    );
}

#[test]
fn dst_reader_survives_mutated_fixtures() {
    fuzz(Format::Dst, 0xD57_0001);
}

#[test]
fn exp_reader_survives_mutated_fixtures() {
    fuzz(Format::Exp, 0xE49_0002);
}

#[test]
fn pes_reader_survives_mutated_fixtures() {
    fuzz(Format::Pes, 0x9E5_0003);
}

#[test]
fn jef_reader_survives_mutated_fixtures() {
    fuzz(Format::Jef, 0x3EF_0004);
}
