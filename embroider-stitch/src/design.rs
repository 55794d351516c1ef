//! The `Design` model: threads, colour blocks and stitch records in design millimetres.
//!
//! A design is the one thing the machine-format writers read and the readers return. It is a
//! flat list of records, as every machine format stores it; coordinates are absolute design
//! millimetres, y down, and the machine starts at the origin `(0, 0)` (the hoop centre on most
//! machines, see [`Design::centered`]).

use embroider_core::Thread;
use embroider_core::{BBox, Point, Vector, pt};

use crate::Error;

/// Largest absolute coordinate a design may use, in mm. Ten metres is far beyond any
/// embroidery frame; the bound only keeps later integer conversions safe. Each format has a
/// smaller range of its own (see `docs/formats.md`).
pub const MAX_COORDINATE_MM: f64 = 10_000.0;

/// What a stitch record tells the machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Command {
    /// Move to the record's position and put the needle through the fabric.
    Stitch,
    /// Move the frame to the record's position without a needle penetration.
    Jump,
    /// Cut the thread at the current position (the record's position is not a move).
    Trim,
    /// Stop and switch to the next thread: the `i`-th `ColorChange` (counting from 1) makes
    /// `threads[i]` active. Not a move.
    ColorChange,
    /// The end of the design; only allowed as the last record. Not a move.
    End,
}

impl Command {
    /// Whether the command moves the needle to the record's position (`Stitch` and `Jump`).
    pub fn moves(self) -> bool {
        matches!(self, Command::Stitch | Command::Jump)
    }
}

/// One record of a design: a command and the absolute position it happens at, in mm.
///
/// For `Trim`, `ColorChange` and `End` the position is, by convention, the current needle
/// position (the builders on [`Design`] and every reader set it so); writers ignore it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stitch {
    /// x in design millimetres (to the right).
    pub x: f64,
    /// y in design millimetres (down).
    pub y: f64,
    /// What happens at this record.
    pub command: Command,
}

impl Stitch {
    /// A record with `command` at `p`.
    pub fn new(command: Command, p: Point) -> Stitch {
        Stitch {
            x: p.x,
            y: p.y,
            command,
        }
    }

    /// The record's position.
    pub fn pos(&self) -> Point {
        pt(self.x, self.y)
    }
}

/// An embroidery design: a name, the threads of its colour blocks and its stitch records.
///
/// Thread `0` is active from the start; the `i`-th [`Command::ColorChange`] switches to
/// `threads[i]`, so a valid design has exactly one thread per colour block
/// (`colour changes + 1`), or no threads at all when the colours are unknown (writers then
/// use placeholder palette entries).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Design {
    /// Label shown by machines. DST keeps 16 printable ASCII characters, PEC 8; EXP and JEF
    /// store no name.
    pub name: String,
    /// One thread per colour block, in stitching order (or none).
    pub threads: Vec<Thread>,
    /// The records, in stitching order.
    pub stitches: Vec<Stitch>,
}

/// Number of records of each command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CommandCounts {
    /// `Stitch` records.
    pub stitches: usize,
    /// `Jump` records.
    pub jumps: usize,
    /// `Trim` records.
    pub trims: usize,
    /// `ColorChange` records.
    pub color_changes: usize,
    /// `End` records (0 or 1 in a valid design).
    pub ends: usize,
}

impl CommandCounts {
    /// Number of colour blocks: colour changes + 1.
    pub fn color_blocks(&self) -> usize {
        self.color_changes + 1
    }
}

/// One colour block: the records sewn with one thread.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColorBlock<'a> {
    /// Index of the block, which is also the index of its thread.
    pub index: usize,
    /// The block's thread, or `None` when the design has no threads.
    pub thread: Option<&'a Thread>,
    /// The block's records, without the `ColorChange` records that delimit it.
    pub stitches: &'a [Stitch],
}

/// Statistics of stitch lengths: the distance between consecutive needle penetrations within
/// a run of `Stitch` records (a jump, trim or colour change starts a new run).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StitchLengths {
    /// Number of lengths measured.
    pub count: usize,
    /// Shortest, in mm.
    pub min: f64,
    /// Longest, in mm.
    pub max: f64,
    /// Mean, in mm.
    pub mean: f64,
    /// Sum (thread length on the top side, roughly), in mm.
    pub total: f64,
}

impl Design {
    /// An empty design with a name and threads.
    pub fn new(name: impl Into<String>, threads: Vec<Thread>) -> Design {
        Design {
            name: name.into(),
            threads,
            stitches: Vec::new(),
        }
    }

    /// The needle position after the last record: the position of the last `Stitch` or
    /// `Jump`, or the origin.
    pub fn position(&self) -> Point {
        self.stitches
            .iter()
            .rev()
            .find(|s| s.command.moves())
            .map_or(pt(0.0, 0.0), Stitch::pos)
    }

    /// Appends a `Stitch` record at `p`.
    pub fn stitch_to(&mut self, p: Point) {
        self.stitches.push(Stitch::new(Command::Stitch, p));
    }

    /// Appends a `Jump` record to `p`.
    pub fn jump_to(&mut self, p: Point) {
        self.stitches.push(Stitch::new(Command::Jump, p));
    }

    /// Appends a `Trim` at the current position.
    pub fn trim(&mut self) {
        self.stitches
            .push(Stitch::new(Command::Trim, self.position()));
    }

    /// Appends a `ColorChange` at the current position (the caller adds the next thread).
    pub fn color_change(&mut self) {
        self.stitches
            .push(Stitch::new(Command::ColorChange, self.position()));
    }

    /// Appends an `End` at the current position.
    pub fn end(&mut self) {
        self.stitches
            .push(Stitch::new(Command::End, self.position()));
    }

    /// The box around every `Stitch` and `Jump` position, or `None` without moves. The
    /// origin is not included unless a record lies there.
    pub fn bounds(&self) -> Option<BBox> {
        let mut it = self.stitches.iter().filter(|s| s.command.moves());
        let first = it.next()?.pos();
        let mut b = BBox::new(first, first);
        for s in it {
            b.include(s.pos());
        }
        Some(b)
    }

    /// Number of records of each command.
    pub fn counts(&self) -> CommandCounts {
        let mut c = CommandCounts::default();
        for s in &self.stitches {
            match s.command {
                Command::Stitch => c.stitches += 1,
                Command::Jump => c.jumps += 1,
                Command::Trim => c.trims += 1,
                Command::ColorChange => c.color_changes += 1,
                Command::End => c.ends += 1,
            }
        }
        c
    }

    /// The colour blocks, in order: always `colour changes + 1` of them, some possibly empty.
    pub fn color_blocks(&self) -> impl Iterator<Item = ColorBlock<'_>> + '_ {
        self.stitches
            .split(|s| s.command == Command::ColorChange)
            .enumerate()
            .map(|(index, stitches)| ColorBlock {
                index,
                thread: self.threads.get(index),
                stitches,
            })
    }

    /// Stitch-length statistics, or `None` when no two `Stitch` records follow each other.
    pub fn stitch_lengths(&self) -> Option<StitchLengths> {
        let mut count = 0usize;
        let (mut min, mut max, mut total) = (f64::INFINITY, 0.0f64, 0.0f64);
        for w in self.stitches.windows(2) {
            if w[0].command == Command::Stitch && w[1].command == Command::Stitch {
                let l = (w[1].pos() - w[0].pos()).norm();
                count += 1;
                min = min.min(l);
                max = max.max(l);
                total += l;
            }
        }
        (count > 0).then(|| StitchLengths {
            count,
            min,
            max,
            mean: total / count as f64,
            total,
        })
    }

    /// Checks what every writer relies on: finite coordinates within
    /// [`MAX_COORDINATE_MM`], `End` only as the last record, and one thread per colour block
    /// (or no threads).
    pub fn validate(&self) -> Result<(), Error> {
        let mut color_changes = 0;
        for (index, s) in self.stitches.iter().enumerate() {
            self.check_record(index, s)?;
            color_changes += usize::from(s.command == Command::ColorChange);
        }
        self.check_threads(color_changes)
    }

    /// The per-record part of [`Design::validate`], for `self.stitches[index] == *s` (shared
    /// with the writers, which check while they convert, in one pass).
    #[inline]
    pub(crate) fn check_record(&self, index: usize, s: &Stitch) -> Result<(), Error> {
        if !(s.x.abs() <= MAX_COORDINATE_MM && s.y.abs() <= MAX_COORDINATE_MM) {
            return Err(if s.x.is_finite() && s.y.is_finite() {
                Error::OutOfRange {
                    index,
                    x: s.x,
                    y: s.y,
                    scope: "design",
                    limit_mm: MAX_COORDINATE_MM,
                }
            } else {
                Error::NonFinite {
                    index,
                    x: s.x,
                    y: s.y,
                }
            });
        }
        if s.command == Command::End && index + 1 != self.stitches.len() {
            return Err(Error::MisplacedEnd {
                index,
                after: self.stitches.len() - index - 1,
            });
        }
        Ok(())
    }

    /// The thread-count part of [`Design::validate`].
    pub(crate) fn check_threads(&self, color_changes: usize) -> Result<(), Error> {
        let blocks = color_changes + 1;
        if !self.threads.is_empty() && self.threads.len() != blocks {
            return Err(Error::ThreadCount {
                threads: self.threads.len(),
                blocks,
            });
        }
        Ok(())
    }

    /// Moves every record by `v`.
    pub fn translate(&mut self, v: Vector) {
        for s in &mut self.stitches {
            s.x += v.x;
            s.y += v.y;
        }
    }

    /// A copy moved so that the centre of [`Design::bounds`] is the origin, where machines
    /// start; a design without moves is returned unchanged. The shift is rounded to the
    /// 0.1 mm machine grid so that quantisation does not change the design's shape.
    pub fn centered(&self) -> Design {
        let mut d = self.clone();
        if let Some(b) = self.bounds() {
            let c = b.center();
            let v = Vector::new((c.x * 10.0).round() / 10.0, (c.y * 10.0).round() / 10.0);
            d.translate(-v);
        }
        d
    }

    /// A copy with a `Trim` inserted before every run of at least `min_run` consecutive
    /// `Jump` records that follows a stitch without a trim or colour change in between: what
    /// most machines do when they meet such a run (pyembroidery reads DST with
    /// `min_run = 3`). Useful for files from other software that encode trims as jumps.
    pub fn with_implied_trims(&self, min_run: usize) -> Design {
        let min_run = min_run.max(1);
        let mut out = Vec::with_capacity(self.stitches.len());
        let mut cut = true;
        let mut i = 0;
        while i < self.stitches.len() {
            let s = self.stitches[i];
            if s.command == Command::Jump {
                let run = self.stitches[i..]
                    .iter()
                    .take_while(|r| r.command == Command::Jump)
                    .count();
                if !cut && run >= min_run {
                    let p = out.last().map_or(pt(0.0, 0.0), |r: &Stitch| r.pos());
                    out.push(Stitch::new(Command::Trim, p));
                    cut = true;
                }
                out.extend_from_slice(&self.stitches[i..i + run]);
                i += run;
                continue;
            }
            match s.command {
                Command::Stitch => cut = false,
                Command::Trim | Command::ColorChange => cut = true,
                _ => {}
            }
            out.push(s);
            i += 1;
        }
        Design {
            name: self.name.clone(),
            threads: self.threads.clone(),
            stitches: out,
        }
    }
}

/// A stand-in thread for colour block `index` when a file stores no colour (DST, EXP) or an
/// index outside the chart: brand `"unknown"`, code `index + 1`, name `"colour <index + 1>"`,
/// and a colour from a fixed cycle of twelve distinct hues, so previews tell blocks apart.
pub fn placeholder_thread(index: usize) -> Thread {
    const CYCLE: [[u8; 3]; 12] = [
        [0, 0, 0],
        [230, 25, 75],
        [60, 180, 75],
        [0, 130, 200],
        [245, 130, 48],
        [145, 30, 180],
        [70, 240, 240],
        [240, 50, 230],
        [210, 245, 60],
        [128, 128, 128],
        [170, 110, 40],
        [0, 0, 128],
    ];
    Thread {
        brand: "unknown".to_string(),
        code: (index + 1).to_string(),
        name: format!("colour {}", index + 1),
        rgb: CYCLE[index % CYCLE.len()],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn thread(rgb: [u8; 3]) -> Thread {
        Thread {
            brand: "custom".into(),
            code: String::new(),
            name: "t".into(),
            rgb,
        }
    }

    fn sample() -> Design {
        let mut d = Design::new("s", vec![thread([255, 0, 0]), thread([0, 0, 255])]);
        d.jump_to(pt(1.0, 1.0));
        d.stitch_to(pt(4.0, 1.0));
        d.stitch_to(pt(4.0, 5.0));
        d.trim();
        d.color_change();
        d.jump_to(pt(-2.0, 0.0));
        d.stitch_to(pt(-2.0, 2.0));
        d.end();
        d
    }

    #[test]
    fn builders_put_non_moves_at_the_current_position() {
        let d = sample();
        assert_eq!(d.stitches[3].pos(), pt(4.0, 5.0));
        assert_eq!(d.stitches[3].command, Command::Trim);
        assert_eq!(d.stitches[7].pos(), pt(-2.0, 2.0));
        assert_eq!(Design::default().position(), pt(0.0, 0.0));
    }

    #[test]
    fn counts_bounds_and_blocks() {
        let d = sample();
        let c = d.counts();
        assert_eq!(
            c,
            CommandCounts {
                stitches: 3,
                jumps: 2,
                trims: 1,
                color_changes: 1,
                ends: 1
            }
        );
        assert_eq!(c.color_blocks(), 2);
        let b = d.bounds().unwrap();
        assert_eq!((b.min, b.max), (pt(-2.0, 0.0), pt(4.0, 5.0)));
        let blocks: Vec<_> = d.color_blocks().collect();
        assert_eq!(blocks.len(), 2);
        assert_eq!(blocks[0].stitches.len(), 4);
        assert_eq!(blocks[1].stitches.len(), 3);
        assert_eq!(blocks[1].thread.unwrap().rgb, [0, 0, 255]);
        assert!(Design::default().bounds().is_none());
        assert_eq!(Design::default().color_blocks().count(), 1);
    }

    #[test]
    fn stitch_lengths_only_within_runs() {
        // Only (4, 1) -> (4, 5): the stitches after the jumps have no penetration before them
        // in their run.
        let s = sample().stitch_lengths().unwrap();
        assert_eq!(s.count, 1);
        assert_eq!((s.min, s.max, s.mean, s.total), (4.0, 4.0, 4.0, 4.0));
        let mut d = sample();
        d.stitches.pop();
        d.stitch_to(pt(1.0, 2.0));
        let s = d.stitch_lengths().unwrap();
        assert_eq!((s.count, s.min, s.max, s.total), (2, 3.0, 4.0, 7.0));
        assert_eq!(s.mean, 3.5);
        assert!(Design::default().stitch_lengths().is_none());
    }

    #[test]
    fn validate_rejects_bad_designs() {
        assert!(sample().validate().is_ok());
        assert!(Design::default().validate().is_ok());
        let mut d = sample();
        d.stitches[2].y = f64::NAN;
        assert!(matches!(
            d.validate(),
            Err(Error::NonFinite { index: 2, .. })
        ));
        let mut d = sample();
        d.stitches[1].x = 2.0 * MAX_COORDINATE_MM;
        assert!(matches!(
            d.validate(),
            Err(Error::OutOfRange { index: 1, .. })
        ));
        let mut d = sample();
        d.stitches
            .insert(2, Stitch::new(Command::End, pt(4.0, 1.0)));
        let e = d.validate().unwrap_err();
        assert!(matches!(e, Error::MisplacedEnd { index: 2, after: 6 }));
        assert_eq!(
            e.to_string(),
            "stitch record 2 is an end command but 6 records follow it"
        );
        let mut d = sample();
        d.threads.pop();
        assert!(matches!(
            d.validate(),
            Err(Error::ThreadCount {
                threads: 1,
                blocks: 2
            })
        ));
        d.threads.clear();
        assert!(d.validate().is_ok());
    }

    #[test]
    fn centered_moves_the_box_centre_to_the_origin_on_the_grid() {
        let c = sample().centered();
        let b = c.bounds().unwrap();
        assert_eq!((b.min, b.max), (pt(-3.0, -2.5), pt(3.0, 2.5)));
        let mut d = Design::default();
        d.stitch_to(pt(0.0, 0.0));
        d.stitch_to(pt(1.03, 0.0));
        let b = d.centered().bounds().unwrap();
        // The centre 0.515 is rounded to 0.5, a whole number of machine units.
        assert!((b.min.x + 0.5).abs() < 1e-12 && (b.max.x - 0.53).abs() < 1e-12);
    }

    #[test]
    fn implied_trims_follow_machine_behaviour() {
        let mut d = Design::default();
        d.jump_to(pt(10.0, 0.0));
        d.jump_to(pt(20.0, 0.0));
        d.jump_to(pt(30.0, 0.0));
        d.stitch_to(pt(31.0, 0.0));
        d.jump_to(pt(40.0, 0.0));
        d.jump_to(pt(50.0, 0.0));
        d.stitch_to(pt(51.0, 0.0));
        for x in [60.0, 70.0, 80.0] {
            d.jump_to(pt(x, 0.0));
        }
        d.stitch_to(pt(81.0, 0.0));
        d.trim();
        for x in [90.0, 100.0, 110.0] {
            d.jump_to(pt(x, 0.0));
        }
        let t = d.with_implied_trims(3);
        // Not at the start (nothing to cut), not for a run of two, yes for the run of three
        // after a stitch, not again after an explicit trim.
        assert_eq!(t.counts().trims, 2);
        let i = t
            .stitches
            .iter()
            .position(|s| s.command == Command::Trim)
            .unwrap();
        assert_eq!(t.stitches[i].pos(), pt(51.0, 0.0));
        assert_eq!(t.stitches[i + 1].pos(), pt(60.0, 0.0));
    }

    #[test]
    fn placeholders_are_distinct_and_deterministic() {
        assert_ne!(placeholder_thread(0).rgb, placeholder_thread(1).rgb);
        assert_eq!(placeholder_thread(3), placeholder_thread(3));
        assert_eq!(placeholder_thread(13).rgb, placeholder_thread(1).rgb);
        assert_eq!(placeholder_thread(4).name, "colour 5");
    }
}
