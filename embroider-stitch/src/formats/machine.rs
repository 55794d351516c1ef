//! From a design to machine records: commands, 0.1 mm units, long moves split into the
//! format's largest step.

use super::Spec;
use crate::Error;
use crate::design::{Command, Design, Stitch};

/// A machine-level command: the design's commands without `End` (writers add their own end
/// marker).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Op {
    Stitch,
    Jump,
    Trim,
    ColorChange,
}

impl Op {
    pub(crate) fn command(self) -> Command {
        match self {
            Op::Stitch => Command::Stitch,
            Op::Jump => Command::Jump,
            Op::Trim => Command::Trim,
            Op::ColorChange => Command::ColorChange,
        }
    }
}

/// One machine record in 0.1 mm units, y down: the displacement it stores (within the
/// format's `max_step`; zero for `Trim` and `ColorChange`) and the absolute position after it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Record {
    pub op: Op,
    pub dx: i32,
    pub dy: i32,
    pub x: i32,
    pub y: i32,
}

/// Rounds a coordinate in mm to machine units (half away from zero), or `None` when it is
/// not finite or beyond `max_abs` units.
#[inline]
pub(crate) fn to_units(mm: f64, max_abs: i32) -> Option<i32> {
    let u = mm * 10.0;
    // The comparison is false for NaN, so NaN is rejected too. Within the range the integer
    // part and the fraction `u - t` are exact, which makes this `u.round()` without libm.
    if !(u.abs() < f64::from(max_abs) + 0.5) {
        return None;
    }
    let t = u as i32;
    let f = u - f64::from(t);
    // Branch-free: the fraction of real coordinates is random, so branches mispredict.
    Some(t + i32::from(f >= 0.5) - i32::from(f <= -0.5))
}

/// `a / n` rounded half away from zero, for `n > 0`.
fn round_div(a: i64, n: i64) -> i64 {
    if a >= 0 {
        (2 * a + n) / (2 * n)
    } else {
        -((-2 * a + n) / (2 * n))
    }
}

/// The fewest records of at most `max_step` units per axis for a move by `(dx, dy)`.
fn steps(dx: i32, dy: i32, max_step: i32) -> u32 {
    let m = max_step as u32;
    dx.unsigned_abs()
        .div_ceil(m)
        .max(dy.unsigned_abs().div_ceil(m))
        .max(1)
}

/// A design checked against a format's range, with what headers need to know up front.
/// [`Machine::records`] turns it into machine records, as often as a writer needs.
pub(crate) struct Machine<'a> {
    stitches: &'a [Stitch],
    max_step: i32,
    /// Bounds `(min_x, min_y, max_x, max_y)` of the positions of the `Stitch` and `Jump`
    /// records (split records lie on segments between them), or zeros without moves.
    pub bounds: (i32, i32, i32, i32),
    /// Whether there is at least one `Stitch` or `Jump` record.
    pub has_moves: bool,
    /// Number of colour changes.
    pub color_changes: usize,
    /// Number of trims.
    pub trims: usize,
    /// Number of `Stitch` records after splitting.
    pub stitch_records: usize,
    /// Number of `Jump` records after splitting (zero-length jumps dropped).
    pub jump_records: usize,
    /// The last position.
    pub end: (i32, i32),
}

/// Validates the design and checks every position against `spec`'s range (see the module
/// docs for the rounding).
pub(crate) fn machine<'a>(design: &'a Design, spec: &Spec) -> Result<Machine<'a>, Error> {
    let mut m = Machine {
        stitches: &design.stitches,
        max_step: spec.max_step,
        bounds: (0, 0, 0, 0),
        has_moves: false,
        color_changes: 0,
        trims: 0,
        stitch_records: 0,
        jump_records: 0,
        end: (0, 0),
    };
    let (mut x, mut y) = (0, 0);
    let (mut lo_x, mut lo_y, mut hi_x, mut hi_y) = (i32::MAX, i32::MAX, i32::MIN, i32::MIN);
    // One pass: `Design::validate` and the format's range (a second pass over a large design
    // costs as much as the conversion itself).
    for (index, s) in design.stitches.iter().enumerate() {
        design.check_record(index, s)?;
        match s.command {
            Command::ColorChange => m.color_changes += 1,
            Command::Trim => m.trims += 1,
            Command::Stitch | Command::Jump => {
                let (Some(nx), Some(ny)) =
                    (to_units(s.x, spec.max_abs), to_units(s.y, spec.max_abs))
                else {
                    return Err(Error::OutOfRange {
                        index,
                        x: s.x,
                        y: s.y,
                        scope: spec.name,
                        limit_mm: f64::from(spec.max_abs) / 10.0,
                    });
                };
                if s.command == Command::Jump && (nx, ny) == (x, y) {
                    continue;
                }
                let (dx, dy) = (nx - x, ny - y);
                let n = if dx.abs() <= spec.max_step && dy.abs() <= spec.max_step {
                    1
                } else {
                    steps(dx, dy, spec.max_step) as usize
                };
                if s.command == Command::Stitch {
                    m.stitch_records += n;
                } else {
                    m.jump_records += n;
                }
                (x, y) = (nx, ny);
                m.has_moves = true;
                (lo_x, lo_y, hi_x, hi_y) = (lo_x.min(x), lo_y.min(y), hi_x.max(x), hi_y.max(y));
            }
            Command::End => {}
        }
    }
    design.check_threads(m.color_changes)?;
    m.end = (x, y);
    if m.has_moves {
        m.bounds = (lo_x, lo_y, hi_x, hi_y);
    }
    Ok(m)
}

impl Machine<'_> {
    /// The machine records: every absolute position rounded to the grid, then differences;
    /// a move beyond `max_step` split into the fewest records on the straight line, each
    /// ending on a rounded point of the segment; jumps that do not move dropped; `End`
    /// gives no record.
    #[inline]
    pub(crate) fn records(&self) -> Records<'_> {
        Records {
            stitches: self.stitches.iter(),
            max_step: self.max_step,
            x: 0,
            y: 0,
            split: None,
        }
    }
}

/// Iterator over the records of a [`Machine`].
pub(crate) struct Records<'a> {
    stitches: std::slice::Iter<'a, Stitch>,
    max_step: i32,
    x: i32,
    y: i32,
    split: Option<Split>,
}

/// A long move being split: record `k` of `n` from `(x0, y0)` by `(dx, dy)`.
struct Split {
    op: Op,
    x0: i32,
    y0: i32,
    dx: i64,
    dy: i64,
    k: i64,
    n: i64,
    px: i32,
    py: i32,
}

impl Iterator for Records<'_> {
    type Item = Record;

    // Always inlined: writers loop over records several times and a call per record costs
    // as much as the conversion.
    #[inline(always)]
    fn next(&mut self) -> Option<Record> {
        loop {
            if let Some(s) = &mut self.split {
                s.k += 1;
                // Absolute targets on the segment, rounded; differences of rounded targets
                // stay within `max_step` because each exact step is at most `max_step`.
                let qx = s.x0 + round_div(s.k * s.dx, s.n) as i32;
                let qy = s.y0 + round_div(s.k * s.dy, s.n) as i32;
                let r = Record {
                    op: s.op,
                    dx: qx - s.px,
                    dy: qy - s.py,
                    x: qx,
                    y: qy,
                };
                (s.px, s.py) = (qx, qy);
                if s.k == s.n {
                    self.split = None;
                }
                return Some(r);
            }
            let s = self.stitches.next()?;
            let op = match s.command {
                Command::Stitch => Op::Stitch,
                Command::Jump => Op::Jump,
                Command::Trim => Op::Trim,
                Command::ColorChange => Op::ColorChange,
                Command::End => continue,
            };
            if op == Op::Trim || op == Op::ColorChange {
                return Some(Record {
                    op,
                    dx: 0,
                    dy: 0,
                    x: self.x,
                    y: self.y,
                });
            }
            // `machine` checked the range, so the fallback never applies.
            let nx = to_units(s.x, i32::MAX / 2).unwrap_or(self.x);
            let ny = to_units(s.y, i32::MAX / 2).unwrap_or(self.y);
            let (x0, y0) = (self.x, self.y);
            let (dx, dy) = (nx - x0, ny - y0);
            if op == Op::Jump && dx == 0 && dy == 0 {
                continue;
            }
            (self.x, self.y) = (nx, ny);
            if dx.abs() <= self.max_step && dy.abs() <= self.max_step {
                return Some(Record {
                    op,
                    dx,
                    dy,
                    x: nx,
                    y: ny,
                });
            }
            // Emitted piece by piece by the branch above.
            self.split = Some(Split {
                op,
                x0,
                y0,
                dx: i64::from(dx),
                dy: i64::from(dy),
                k: 0,
                n: i64::from(steps(dx, dy, self.max_step)),
                px: x0,
                py: y0,
            });
        }
    }
}
