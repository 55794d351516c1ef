//! Byte-level helpers the formats share: labels, chart threads, bounded reads, chunked
//! writes, little-endian numbers.

use std::io::{Read, Write};

use embroider_core::{Catalogue, Thread};

use super::MAX_FILE_BYTES;
use crate::Error;
use crate::design::{Design, placeholder_thread};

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
