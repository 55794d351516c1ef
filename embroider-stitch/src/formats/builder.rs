//! From machine records back to a design while reading, within the readers' limits.

use embroider_core::Thread;

use super::{MAX_COLOR_CHANGES, MAX_RECORDS};
use crate::Error;
use crate::design::{Command, Design, MAX_COORDINATE_MM, Stitch, placeholder_thread};

/// Most records a reader reserves up front from the file's length (2^20, 24 MiB: a real
/// design of up to a million records is read without growing the list); beyond that the
/// list grows as records come, so memory follows the records actually read.
const INITIAL_RECORDS: usize = 1 << 20;

/// Builds a design from machine records while reading, in 0.1 mm units, y down.
pub(crate) struct Builder {
    stitches: Vec<Stitch>,
    x: i64,
    y: i64,
    max_abs: i64,
    color_changes: usize,
    /// Format name for the limit errors.
    format: &'static str,
    max_records: usize,
    max_color_changes: usize,
}

impl Builder {
    /// A builder for a reader of `format` that expects about `estimate` records: reserves
    /// at most [`INITIAL_RECORDS`] of them and refuses more than [`MAX_RECORDS`] records or
    /// [`MAX_COLOR_CHANGES`] colour changes.
    pub(crate) fn new(format: &'static str, estimate: usize) -> Builder {
        Builder {
            stitches: Vec::with_capacity(estimate.min(INITIAL_RECORDS)),
            x: 0,
            y: 0,
            max_abs: 0,
            color_changes: 0,
            format,
            max_records: MAX_RECORDS,
            max_color_changes: MAX_COLOR_CHANGES,
        }
    }

    /// A builder without limits for `n` records, for a design already in memory.
    pub(crate) fn unlimited(n: usize) -> Builder {
        Builder {
            stitches: Vec::with_capacity(n),
            max_records: usize::MAX,
            max_color_changes: usize::MAX,
            ..Builder::new("design", 0)
        }
    }

    /// Appends a record; `Stitch` and `Jump` move by `(dx, dy)`, the others ignore it.
    /// Fails beyond the builder's record and colour change limits.
    #[inline]
    pub(crate) fn push(&mut self, command: Command, dx: i64, dy: i64) -> Result<(), Error> {
        if self.stitches.len() >= self.max_records {
            return Err(Error::ReaderLimit {
                format: self.format,
                what: "stitch records",
                limit: self.max_records as u64,
            });
        }
        if command == Command::ColorChange {
            if self.color_changes >= self.max_color_changes {
                return Err(Error::ReaderLimit {
                    format: self.format,
                    what: "colour changes",
                    limit: self.max_color_changes as u64,
                });
            }
            self.color_changes += 1;
        }
        self.record(command, dx, dy);
        Ok(())
    }

    #[inline]
    fn record(&mut self, command: Command, dx: i64, dy: i64) {
        if command.moves() {
            self.x += dx;
            self.y += dy;
            self.max_abs = self.max_abs.max(self.x.abs()).max(self.y.abs());
        }
        self.stitches.push(Stitch {
            x: self.x as f64 / 10.0,
            y: self.y as f64 / 10.0,
            command,
        });
    }

    /// Number of colour blocks so far.
    pub(crate) fn color_blocks(&self) -> usize {
        self.color_changes + 1
    }

    /// Appends `End` and wraps up; `palette` holds the threads the file names, in block
    /// order: missing ones are replaced by placeholders, extra ones dropped.
    pub(crate) fn finish(
        mut self,
        name: String,
        mut palette: Vec<Thread>,
    ) -> Result<Design, Error> {
        let limit = (MAX_COORDINATE_MM * 10.0) as i64;
        if self.max_abs > limit {
            let s = self
                .stitches
                .iter()
                .position(|s| s.x.abs() > MAX_COORDINATE_MM || s.y.abs() > MAX_COORDINATE_MM)
                .unwrap_or(0);
            return Err(Error::OutOfRange {
                index: s,
                x: self.stitches[s].x,
                y: self.stitches[s].y,
                scope: "design",
                limit_mm: MAX_COORDINATE_MM,
            });
        }
        self.record(Command::End, 0, 0);
        let blocks = self.color_blocks();
        palette.truncate(blocks);
        while palette.len() < blocks {
            palette.push(placeholder_thread(palette.len()));
        }
        Ok(Design {
            name,
            threads: palette,
            stitches: self.stitches,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::Command;

    #[test]
    fn builder_refuses_records_beyond_its_limits() {
        let mut b = Builder {
            max_records: 3,
            max_color_changes: 1,
            ..Builder::new("TEST", usize::MAX)
        };
        assert!(b.stitches.capacity() <= INITIAL_RECORDS);
        b.push(Command::Stitch, 1, 0).unwrap();
        b.push(Command::ColorChange, 0, 0).unwrap();
        let e = b.push(Command::ColorChange, 0, 0).unwrap_err();
        assert_eq!(
            e.to_string(),
            "TEST: more than 1 colour changes (the readers' limit for machine files)"
        );
        b.push(Command::Stitch, 1, 0).unwrap();
        let e = b.push(Command::Stitch, 1, 0).unwrap_err();
        assert!(matches!(
            e,
            Error::ReaderLimit {
                what: "stitch records",
                limit: 3,
                ..
            }
        ));
        // `End` comes on top of the limit.
        let d = b.finish(String::new(), Vec::new()).unwrap();
        assert_eq!(d.stitches.len(), 4);
        assert_eq!(d.threads.len(), 2);
        assert_eq!(MAX_RECORDS, 10_000_000);
    }
}
