//! The quality report of a converted design: per region and layer, what the engine placed
//! (sources, sinks, lines), what the machine sews (stitches, thread, stitch lengths), and how
//! well it follows the inputs: the angle between stitches and the direction field (paper
//! section 3, the field `v`), the spacing of neighbouring lines against `1 / alpha` (the
//! density term of Eq. (2)), and the thread spent on connectors (section 3.5).
//!
//! Everything here is plain data that serialises to JSON with serde; the CLI writes it with
//! `--report` and `--json`. Timings are the only values that change from run to run.

use embroider_core::{
    DensityEdge, DirectionField, EngineStats, Point, SingularKind, SingularPoint,
};
use serde::Serialize;

use embroider_stitch::{Command, Design, JoinedPath};

/// Stitches shorter than this, in mm, break the thread and nest (see `docs/stitching.md`).
pub const SHORT_STITCH_MM: f64 = 0.3;
/// Stitches longer than this, in mm, snag (see `docs/stitching.md`).
pub const LONG_STITCH_MM: f64 = 7.0;
/// Width of a bin of [`StitchHistogram`], in mm.
pub const HISTOGRAM_BIN_MM: f64 = 0.5;
/// Number of bins of [`StitchHistogram`]: `[0, 0.5)`, ..., `[7.5, 8)` and `8 mm or more`.
pub const HISTOGRAM_BINS: usize = 17;

/// Summary statistics of a non-negative quantity, weighted or not.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Stats {
    /// Number of samples.
    pub count: usize,
    /// Mean (length-weighted where the quantity says so).
    pub mean: f64,
    /// 90th percentile (weighted likewise).
    pub p90: f64,
    /// Largest sample.
    pub max: f64,
}

impl Stats {
    /// Statistics of `(value, weight)` samples; samples with a non-positive or non-finite
    /// weight or a non-finite value are skipped. All zero without samples.
    pub fn weighted(mut samples: Vec<(f64, f64)>) -> Stats {
        samples.retain(|&(v, w)| v.is_finite() && w.is_finite() && w > 0.0);
        if samples.is_empty() {
            return Stats::default();
        }
        samples.sort_by(|a, b| a.0.total_cmp(&b.0));
        let total: f64 = samples.iter().map(|s| s.1).sum();
        let mean = samples.iter().map(|s| s.0 * s.1).sum::<f64>() / total;
        let mut acc = 0.0;
        let mut p90 = samples[samples.len() - 1].0;
        for &(v, w) in &samples {
            acc += w;
            if acc >= 0.9 * total {
                p90 = v;
                break;
            }
        }
        Stats {
            count: samples.len(),
            mean,
            p90,
            max: samples[samples.len() - 1].0,
        }
    }
}

/// Counts of stitch lengths in bins of [`HISTOGRAM_BIN_MM`], plus the counts outside the
/// safe range.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StitchHistogram {
    /// Width of a bin, in mm.
    pub bin_mm: f64,
    /// `counts[k]`: stitches with a length in `[k * bin_mm, (k + 1) * bin_mm)`; the last bin
    /// holds everything longer.
    pub counts: Vec<usize>,
    /// Stitches shorter than [`SHORT_STITCH_MM`].
    pub below_0_3_mm: usize,
    /// Stitches longer than [`LONG_STITCH_MM`].
    pub above_7_mm: usize,
    /// Shortest stitch, in mm (0 without stitches).
    pub min_mm: f64,
    /// Longest stitch, in mm.
    pub max_mm: f64,
}

impl Default for StitchHistogram {
    fn default() -> StitchHistogram {
        StitchHistogram {
            bin_mm: HISTOGRAM_BIN_MM,
            counts: vec![0; HISTOGRAM_BINS],
            below_0_3_mm: 0,
            above_7_mm: 0,
            min_mm: 0.0,
            max_mm: 0.0,
        }
    }
}

impl StitchHistogram {
    /// Adds one stitch length.
    pub fn add(&mut self, length: f64) {
        let k = ((length / self.bin_mm) as usize).min(self.counts.len() - 1);
        let first = self.counts.iter().all(|&c| c == 0);
        self.counts[k] += 1;
        self.below_0_3_mm += usize::from(length < SHORT_STITCH_MM);
        self.above_7_mm += usize::from(length > LONG_STITCH_MM);
        self.min_mm = if first {
            length
        } else {
            self.min_mm.min(length)
        };
        self.max_mm = self.max_mm.max(length);
    }

    /// The lengths between consecutive needle points of one layer.
    pub fn from_points(points: &[Point]) -> StitchHistogram {
        let mut h = StitchHistogram::default();
        for w in points.windows(2) {
            h.add((w[1] - w[0]).norm());
        }
        h
    }

    /// The lengths between consecutive points of each run (no length between runs).
    pub fn from_runs(runs: &[Vec<Point>]) -> StitchHistogram {
        let mut h = StitchHistogram::default();
        for w in runs.iter().flat_map(|r| r.windows(2)) {
            h.add((w[1] - w[0]).norm());
        }
        h
    }

    /// The lengths between consecutive `Stitch` records of a design (what the machine sews;
    /// the first stitch after a jump is a penetration, not a length).
    pub fn from_design(design: &Design) -> StitchHistogram {
        let mut h = StitchHistogram::default();
        for w in design.stitches.windows(2) {
            if w[0].command == Command::Stitch && w[1].command == Command::Stitch {
                h.add((w[1].pos() - w[0].pos()).norm());
            }
        }
        h
    }

    /// Number of stitches counted.
    pub fn total(&self) -> usize {
        self.counts.iter().sum()
    }
}

/// The angle between the stitches of a layer and the field they should follow, in degrees
/// (0 to 90: a stitch has no orientation), weighted by stitch length and read at the
/// stitch's midpoint. Stitches where the field is undefined are skipped.
pub fn direction_error<V: DirectionField + ?Sized>(points: &[Point], field: &V) -> Stats {
    direction_error_runs(std::slice::from_ref(&points.to_vec()), field)
}

/// [`direction_error`] over the stitches of several runs (none between runs).
pub(crate) fn direction_error_runs<V: DirectionField + ?Sized>(
    runs: &[Vec<Point>],
    field: &V,
) -> Stats {
    let samples = runs
        .iter()
        .flat_map(|r| r.windows(2))
        .filter_map(|w| {
            let e = w[1] - w[0];
            let len = e.norm();
            if !(len > 0.0) {
                return None;
            }
            let mid = Point::from((w[0].coords + w[1].coords) * 0.5);
            let v = field.direction(mid)?;
            let c = (e.dot(&v).abs() / (len * v.norm())).min(1.0);
            Some((c.acos().to_degrees(), len))
        })
        .collect();
    Stats::weighted(samples)
}

/// The density error of regularised lines: for each density edge of the regulariser (a pair
/// of vertices on neighbouring lines, Eq. (2)'s set `D`), the spacing across the flow
/// `|(p_b - p_a) . vperp|` against the target `1 / alpha`, as the relative error
/// `|alpha * spacing - 1|`. `lines` are the regulariser's output, whose vertices are
/// numbered as the edges' (line by line).
pub fn density_error(lines: &[Vec<Point>], edges: &[DensityEdge]) -> Stats {
    let flat: Vec<Point> = lines.iter().flatten().copied().collect();
    let samples = edges
        .iter()
        .filter_map(|e| {
            let (a, b) = (flat.get(e.a as usize)?, flat.get(e.b as usize)?);
            let spacing = (b - a).dot(&e.vperp).abs();
            Some(((e.alpha * spacing - 1.0).abs(), 1.0))
        })
        .collect();
    Stats::weighted(samples)
}

/// Wall time of the stages of one layer, in milliseconds.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct LayerTimings {
    /// The streamline engine (paper sections 3.1 to 3.3).
    pub engine_ms: f64,
    /// The regulariser (section 3.4).
    pub regularize_ms: f64,
    /// Joining (section 3.5).
    pub join_ms: f64,
    /// Stitch planning.
    pub plan_ms: f64,
}

/// The report of one layer (a region's background or foreground).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LayerReport {
    /// `background` or `foreground`.
    pub layer: &'static str,
    /// Interior plus boundary sources placed by the engine.
    pub sources: usize,
    /// Interior sinks placed.
    pub sinks: usize,
    /// Streamlines after trimming.
    pub lines: usize,
    /// Of them, the closed laps seeded for flow circling a hole or a singular point's disc
    /// (issue 16).
    pub lap_lines: usize,
    /// Dots over singular points' discs, joined with the lines (issue 16).
    pub dots: usize,
    /// Needle points, locks included.
    pub stitches: usize,
    /// Thread laid on top, in mm (the sum of stitch lengths).
    pub thread_length_mm: f64,
    /// Angle between stitches and the layer's field, in degrees, length-weighted.
    pub direction_error_deg: Stats,
    /// Relative spacing error of neighbouring lines against `1 / alpha` after the
    /// regulariser.
    pub density_error: Stats,
    /// Thread along connectors and bridges, in mm (each walked twice, out and back, except
    /// those on the foreground's single route, walked once).
    pub connector_length_mm: f64,
    /// Connectors and bridges joining the layer's lines.
    pub connectors: usize,
    /// The longest connector, in mm (0 without any).
    pub longest_connector_mm: f64,
    /// `connector_length_mm` over the thread of the path before stitch planning (connectors
    /// plus lines), 0 for an empty layer.
    pub connector_share: f64,
    /// Turns at the outline taken (`--turn-reach-mm`): each joins two lines' ends so both
    /// are sewn once; 0 for a background or when sewing out and back cost less.
    pub turns: usize,
    /// Trims inside the layer: where `--max-connector-mm` cut the path or a part of the
    /// region no connector reaches began.
    pub trims: usize,
    /// Jumps inside the layer's path (0 for a connected layer).
    pub jumps: usize,
    /// Stitch lengths.
    pub stitch_lengths: StitchHistogram,
    /// Per-stage wall time.
    pub timings: LayerTimings,
}

impl LayerReport {
    /// The report of a layer just traced, before any regularisation, joining or stitches.
    pub(crate) fn traced(
        layer: &'static str,
        stats: &EngineStats,
        lines: usize,
        timings: LayerTimings,
    ) -> LayerReport {
        LayerReport {
            layer,
            sources: stats.interior_sources + stats.boundary_sources,
            sinks: stats.sinks,
            lines,
            lap_lines: stats.lap_lines,
            dots: 0,
            stitches: 0,
            thread_length_mm: 0.0,
            direction_error_deg: Default::default(),
            density_error: Default::default(),
            connector_length_mm: 0.0,
            connectors: 0,
            longest_connector_mm: 0.0,
            connector_share: 0.0,
            turns: 0,
            trims: 0,
            jumps: 0,
            stitch_lengths: StitchHistogram::default(),
            timings,
        }
    }

    /// Records the connectors of the joined path (paper section 4.1).
    pub(crate) fn record_join(&mut self, joined: &JoinedPath) {
        self.connector_length_mm = joined.connector_length_mm;
        self.connectors = joined.connectors;
        self.longest_connector_mm = joined.longest_connector_mm;
        let path_mm = joined.connector_length_mm + joined.line_length_mm;
        if path_mm > 0.0 {
            self.connector_share = joined.connector_length_mm / path_mm;
        }
        self.jumps = joined.jumps;
        self.turns = joined.turns;
    }
}

/// One thread of the design.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ThreadReport {
    /// Brand (`Brother`, `Janome`, a palette's name, or `exact`).
    pub brand: String,
    /// Catalogue code.
    pub code: String,
    /// Name.
    pub name: String,
    /// Colour as `#RRGGBB`.
    pub hex: String,
}

impl ThreadReport {
    /// The report of thread `t`.
    pub(crate) fn of(t: &embroider_core::Thread) -> ThreadReport {
        ThreadReport {
            brand: t.brand.clone(),
            code: t.code.clone(),
            name: t.name.clone(),
            hex: t.hex(),
        }
    }
}

/// The report of one region.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RegionReport {
    /// The `N` of `region-N`.
    pub number: u32,
    /// The label.
    pub label: String,
    /// Area, in mm^2 (holes left out).
    pub area_mm2: f64,
    /// Number of holes (`hole-N` polygons) cut in it.
    pub holes: usize,
    /// Whether the region is sewn with one thread (background layer only).
    pub flat: bool,
    /// Index into [`Report::threads`] of the background thread.
    pub background_thread: usize,
    /// Index into [`Report::threads`] of the foreground thread.
    pub foreground_thread: Option<usize>,
    /// Predicted colour error: mean CIEDE2000 between the image (denoised, blurred at
    /// the look scale) and the two threads mixed in linear light at the coverage that is
    /// sewn, over the region's pixels.
    pub predicted_delta_e: f64,
    /// 90th percentile of the same over the region's pixels.
    pub predicted_delta_e_p90: f64,
    /// Mean share of foreground `t` over the region (0 with one thread).
    pub foreground_share: f64,
    /// The layers, background first.
    pub layers: Vec<LayerReport>,
    /// Reading the region's colours and choosing its threads' candidates, wall time in ms.
    pub look_ms: f64,
    /// Direction field interpolation wall time, in ms.
    pub field_ms: f64,
    /// The direction field's singular points (issue 16), found on a grid at the thread
    /// width; none in a field without whirls, radial centres or saddles.
    pub singular_points: Vec<SingularPointReport>,
    /// The singular-point search's wall time, in ms.
    pub singular_ms: f64,
}

/// A singular point of a region's direction field.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SingularPointReport {
    /// Where it is, in design mm (`[x, y]`, y down).
    pub position_mm: [f64; 2],
    /// Its Poincare index: +1 for a source, sink or vortex, -1 for a saddle.
    pub index: i32,
    /// `source`, `sink`, `vortex`, `saddle` or `other`.
    pub kind: &'static str,
}

impl From<&SingularPoint> for SingularPointReport {
    fn from(s: &SingularPoint) -> SingularPointReport {
        SingularPointReport {
            position_mm: [s.position.x, s.position.y],
            index: s.index,
            kind: match s.kind {
                SingularKind::Source => "source",
                SingularKind::Sink => "sink",
                SingularKind::Vortex => "vortex",
                SingularKind::Saddle => "saddle",
                _ => "other",
            },
        }
    }
}

/// Record counts of the design as written.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct CountsReport {
    /// `Stitch` records.
    pub stitches: usize,
    /// `Jump` records (before a format splits long ones).
    pub jumps: usize,
    /// Trims.
    pub trims: usize,
    /// Colour changes.
    pub color_changes: usize,
}

/// Wall time of the whole conversion, in milliseconds.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Timings {
    /// Validating the document and decoding the image.
    pub read_ms: f64,
    /// All regions (in parallel).
    pub regions_ms: f64,
    /// Choosing threads under the budget.
    pub threads_ms: f64,
    /// Assembling the design.
    pub assemble_ms: f64,
    /// Everything.
    pub total_ms: f64,
}

/// The quality report of a converted design.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// The document the design came from.
    pub source: String,
    /// Width and height of the stitches' bounding box, in mm.
    pub size_mm: [f64; 2],
    /// Thread width `b`, in mm.
    pub thread_mm: f64,
    /// Sewing order chosen (`per-region` or `backgrounds-first`).
    pub order: &'static str,
    /// The regions, in region-number order.
    pub regions: Vec<RegionReport>,
    /// The distinct threads, in the order they are sewn first.
    pub threads: Vec<ThreadReport>,
    /// Thread catalogue used (`brother`, `janome`, `exact`, or a palette's name).
    pub catalogue: String,
    /// What the thread budget cost: the increase of the matching loss over every region's
    /// own best pair (0 when the budget did not bind).
    pub budget_loss: f64,
    /// Record counts.
    pub counts: CountsReport,
    /// Stitch lengths over the whole design.
    pub stitch_lengths: StitchHistogram,
    /// Total thread on top, in mm.
    pub thread_length_mm: f64,
    /// Wall time.
    pub timings: Timings,
    /// What was accepted but looks wrong, one line each, in this order: `imageWidth` /
    /// `imageHeight` differing from the decoded image (whose size is used), pairs of
    /// regions that overlap (sewn twice), regions partly outside the image.
    pub warnings: Vec<String>,
}

impl CountsReport {
    /// The counts of `design`.
    pub fn of(design: &Design) -> CountsReport {
        let c = design.counts();
        CountsReport {
            stitches: c.stitches,
            jumps: c.jumps,
            trims: c.trims,
            color_changes: c.color_changes,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use embroider_core::{Vector, pt};

    #[test]
    fn weighted_stats() {
        let s = Stats::weighted(vec![(1.0, 1.0), (3.0, 3.0), (f64::NAN, 1.0), (5.0, 0.0)]);
        assert_eq!(s.count, 2);
        assert!((s.mean - 2.5).abs() < 1e-12);
        assert_eq!(s.p90, 3.0);
        assert_eq!(s.max, 3.0);
        assert_eq!(Stats::weighted(Vec::new()), Stats::default());
    }

    #[test]
    fn histogram_counts_extremes() {
        let h = StitchHistogram::from_points(&[
            pt(0.0, 0.0),
            pt(0.2, 0.0),
            pt(2.4, 0.0),
            pt(10.4, 0.0),
        ]);
        assert_eq!(h.total(), 3);
        assert_eq!((h.below_0_3_mm, h.above_7_mm), (1, 1));
        assert_eq!(h.counts[0], 1);
        assert_eq!(h.counts[4], 1);
        assert_eq!(h.counts[HISTOGRAM_BINS - 1], 1);
        assert!((h.min_mm - 0.2).abs() < 1e-12 && (h.max_mm - 8.0).abs() < 1e-12);
    }

    #[test]
    fn direction_error_is_unsigned_and_weighted() {
        let along_x = |_: Point| Some(Vector::new(1.0, 0.0));
        // Backwards along the field: no error. A 1 mm stitch at 90 degrees, 3 mm along.
        let s = direction_error(&[pt(3.0, 0.0), pt(0.0, 0.0), pt(0.0, 1.0)], &along_x);
        assert_eq!(s.count, 2);
        assert!((s.mean - 22.5).abs() < 1e-9, "{s:?}");
        assert!((s.max - 90.0).abs() < 1e-9);
    }

    #[test]
    fn density_error_measures_spacing_across_the_flow() {
        let lines = vec![vec![pt(0.0, 0.0)], vec![pt(0.3, 0.5)]];
        let edge = DensityEdge {
            a: 0,
            b: 1,
            alpha: 2.5,
            vperp: Vector::new(0.0, 1.0),
        };
        let s = density_error(&lines, &[edge]);
        assert_eq!(s.count, 1);
        assert!((s.mean - 0.25).abs() < 1e-12);
    }
}
