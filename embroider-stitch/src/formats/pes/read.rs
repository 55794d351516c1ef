//! Reading a PES file: its version 6 header and thread list when present, then the PEC block.

use std::io::Read;

use embroider_core::{Catalogue, Thread};

use super::pec::{PEC_HEADER_LEN, STITCH_HEADER_LEN, decode_pec_stitches};
use super::{MAX_COLOR_CHANGES, chart_thread, get_u32, read_all};
use super::{MIN_THREAD_LEN, SPEC};
use crate::Error;
use crate::design::Design;

/// Where the version 5 to 10 headers keep their strings: bytes skipped after the five
/// metadata strings, then, from version 9, a hoop name and the bytes after it, and the bytes
/// skipped after the image file name (the offsets of pyembroidery's reader).
pub(super) struct HeaderLayout {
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
pub(super) struct PesHeader {
    name: String,
    threads: Vec<Thread>,
}

/// Reads the PES section, which ends where the PEC block starts.
pub(super) struct HeaderReader<'a> {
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
pub(super) fn read_header(bytes: &[u8], pec: usize) -> Result<Option<PesHeader>, Error> {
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
pub(super) fn block_threads(list: Vec<Thread>, indices: &[u8], chart: &Catalogue) -> Vec<Thread> {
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
