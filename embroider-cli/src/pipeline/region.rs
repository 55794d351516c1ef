//! One region's work (paper section 4.3): its look, direction field and background layer
//! before threads are chosen, its foreground after; each layer through the engine, the
//! regulariser, joining and stitch planning.

use std::time::Instant;

use embroider_color::{Prediction, RegionLook, RgbImage, ThreadColor as _};
use embroider_core::{
    DensityField, DirectionField, EngineParams, Point, Region, RegularizeParams, Regularizer,
    Rotated, Weights, streamlines,
};
use embroider_fields::{DesignRegion, PixelTransform, RasterDensity, StrokeField};
use rayon::prelude::*;

use embroider_stitch::{JoinEdgeKind, JoinParams, JoinedPath, join_lines, plan_stitches};

use crate::metrics::{
    LayerReport, LayerTimings, StitchHistogram, density_error, direction_error_runs,
};
use crate::{Error, RegionError};

use super::{PipelineParams, Progress, ms};

/// One layer of one region, before threads are chosen.
pub(super) struct LayerWork {
    /// The needle points of each continuous run, in sewing order.
    pub(super) needles: Vec<Vec<Point>>,
    /// The connectors of the joined path, as segments.
    pub(super) connectors: Vec<[Point; 2]>,
    pub(super) report: LayerReport,
}

/// One region before threads are chosen: its colours, field and background layer (the
/// background's lines do not depend on the threads).
pub(super) struct RegionPrep {
    pub(super) look: RegionLook,
    pub(super) field: StrokeField,
    pub(super) background: LayerWork,
    pub(super) look_ms: f64,
    pub(super) field_ms: f64,
}

/// One region's layers and predicted look.
pub(super) struct RegionWork {
    pub(super) prediction: Prediction,
    pub(super) background: LayerWork,
    pub(super) foreground: Option<LayerWork>,
    pub(super) look_ms: f64,
    pub(super) field_ms: f64,
}

/// `f` on every region and its prepared work, in parallel, collected in region order.
/// Progress goes through a channel to the calling thread, which owns the (not
/// thread-safe) callback.
pub(super) fn run_regions<F>(
    regions: &[DesignRegion],
    prep: Vec<RegionPrep>,
    src: &str,
    progress: &mut dyn FnMut(Progress),
    f: F,
) -> Result<Vec<RegionWork>, Error>
where
    F: Fn(&DesignRegion, RegionPrep, usize) -> Result<RegionWork, RegionError> + Sync + Send,
{
    let total = regions.len();
    let (tx, rx) = std::sync::mpsc::channel::<u32>();
    std::thread::scope(|s| {
        let worker = s.spawn(move || {
            prep.into_par_iter()
                .enumerate()
                .map(|(k, p)| {
                    let r = &regions[k];
                    let out = f(r, p, k).map_err(|source| Error::Region {
                        source_name: src.to_owned(),
                        label: r.label.clone(),
                        source: Box::new(source),
                    });
                    // The receiver only goes away once every region is done.
                    let _ = tx.send(r.number);
                    out
                })
                // Every region runs to the end, so the error reported is the first in
                // region order whatever the scheduling.
                .collect::<Vec<Result<RegionWork, Error>>>()
                .into_iter()
                .collect::<Result<Vec<_>, Error>>()
        });
        for (done, number) in rx.iter().enumerate() {
            progress(Progress::RegionDone {
                number,
                done: done + 1,
                total,
            });
        }
        worker.join().unwrap_or_else(|_| {
            Err(Error::Panicked {
                source_name: src.to_owned(),
            })
        })
    })
}

/// Colours, field and background layer of one region; errors are prefixed with the
/// stage.
pub(super) fn prepare_region(
    r: &DesignRegion,
    image: &RgbImage,
    transform: &PixelTransform,
    params: &PipelineParams,
) -> Result<RegionPrep, RegionError> {
    let b = params.thread_mm;
    let t = Instant::now();
    let px: Vec<Point> = r
        .region
        .vertices()
        .iter()
        .map(|&p| transform.to_px(p))
        .collect();
    let px_region = Region::new(px).map_err(RegionError::Outline)?;
    let look_params = params
        .look
        .with_blur_px(params.look_mm / transform.mm_per_px);
    let look = RegionLook::new(image, &px_region, &params.tone, &look_params)
        .map_err(RegionError::Colors)?;
    let look_ms = ms(t);

    let t = Instant::now();
    let field =
        StrokeField::build(&r.region, &r.strokes, &params.field).map_err(RegionError::Field)?;
    let field_ms = ms(t);

    let angle = params.background_angle_deg.to_radians();
    let bg_dir = Rotated::new(|p: Point| field.direction(p), angle);
    let bg_den = |_: Point| Some(1.0 / b);
    let background =
        layer(&r.region, &bg_dir, &bg_den, None, params, "background").map_err(|e| {
            RegionError::Layer {
                layer: "background",
                source: Box::new(e),
            }
        })?;
    Ok(RegionPrep {
        look,
        field,
        background,
        look_ms,
        field_ms,
    })
}

/// The foreground layer of region `k` with its chosen threads: the tone `t` is the
/// coverage that reproduces each pixel with the two threads, and `alpha = t / b`.
pub(super) fn foreground_work(
    r: &DesignRegion,
    p: RegionPrep,
    assignment: &embroider_color::ThreadAssignment,
    k: usize,
    transform: &PixelTransform,
    params: &PipelineParams,
) -> Result<RegionWork, RegionError> {
    let b = params.thread_mm;
    let a = &assignment.regions[k];
    let color = |i: usize| assignment.catalogue.threads[i].color();
    let bg = color(a.background);
    let fg = a.foreground.map(color);
    let prediction = p.look.predict(bg, fg);
    let foreground = match fg {
        None => None,
        Some(fg) => {
            let mut grid = p.look.tone(bg, fg);
            grid.spec.origin = transform.to_mm(grid.spec.origin);
            grid.spec.spacing *= transform.mm_per_px;
            let density = RasterDensity::from_tone(grid, b).map_err(RegionError::Density)?;
            // The foreground follows a colour change, so its start is free: no entry, the
            // walk starts at one end of its longest route, sewn once (feather region-2
            // `sdir_off` 4.4 % -> 3.6 % against starting at the background's end,
            // docs/stitching.md).
            let fg =
                layer(&r.region, &p.field, &density, None, params, "foreground").map_err(|e| {
                    RegionError::Layer {
                        layer: "foreground",
                        source: Box::new(e),
                    }
                })?;
            Some(fg)
        }
    };
    Ok(RegionWork {
        prediction,
        background: p.background,
        foreground,
        look_ms: p.look_ms,
        field_ms: p.field_ms,
    })
}

/// Each run of the joined path planned on its own, with its own locks (the assembly trims
/// between runs farther apart than the trim threshold); runs that plan to nothing (too
/// short for one stitch of `min_corner_stitch_mm`, see `plan_stitches`) left out.
pub(super) fn plan_runs(
    joined: &embroider_stitch::JoinedPath,
    params: &PipelineParams,
) -> Result<Vec<Vec<Point>>, Error> {
    let mut runs = Vec::with_capacity(joined.jumps + 1);
    for run in joined.runs() {
        let needles = plan_stitches(run, &params.plan)?;
        if !needles.is_empty() {
            runs.push(needles);
        }
    }
    Ok(runs)
}

/// The layer report's stitch figures: trims, stitches, lengths, thread, direction error.
pub(super) fn stitch_report<V: DirectionField + ?Sized>(
    report: &mut LayerReport,
    runs: &[Vec<Point>],
    dir: &V,
    params: &PipelineParams,
) {
    report.trims = runs
        .windows(2)
        .filter(|w| match (w[0].last(), w[1].first()) {
            (Some(&a), Some(&b)) => (b - a).norm() > params.layer.trim_threshold_mm,
            _ => false,
        })
        .count();
    report.stitches = runs.iter().map(Vec::len).sum();
    report.stitch_lengths = StitchHistogram::from_runs(runs);
    report.thread_length_mm = runs
        .iter()
        .flat_map(|r| r.windows(2))
        .map(|w| (w[1] - w[0]).norm())
        .sum();
    report.direction_error_deg = direction_error_runs(runs, dir);
}

/// Engine -> regulariser -> join -> plan for one layer.
pub(super) fn layer<V, A>(
    region: &Region,
    dir: &V,
    den: &A,
    entry: Option<Point>,
    params: &PipelineParams,
    name: &'static str,
) -> Result<LayerWork, Error>
where
    V: DirectionField + ?Sized,
    A: DensityField + ?Sized,
{
    let b = params.thread_mm;
    let mut timings = LayerTimings::default();
    let t = Instant::now();
    let engine = EngineParams::DEFAULT.with_thread_width_mm(b);
    let s = streamlines(region, dir, den, &engine)?;
    timings.engine_ms = ms(t);
    let lines: Vec<Vec<Point>> = s
        .lines
        .iter()
        .filter(|l| l.points.len() >= 2)
        .map(|l| l.points.clone())
        .collect();
    let mut report = LayerReport::traced(name, &s.stats, lines.len(), timings);
    if lines.is_empty() {
        return Ok(LayerWork {
            needles: Vec::new(),
            connectors: Vec::new(),
            report,
        });
    }

    let t = Instant::now();
    let reg_params = RegularizeParams::DEFAULT
        .with_thread_width_mm(b)
        .with_weights(Weights::from_trade_off(params.trade_off));
    let regularizer = Regularizer::new(region, &lines, dir, den, &reg_params)?;
    let solved = regularizer.solve();
    report.density_error = density_error(&solved.lines, regularizer.density_edges());
    drop(regularizer);
    report.timings.regularize_ms = ms(t);

    let t = Instant::now();
    let joined = join_layer(region, &solved.lines, den, entry, params, name)?;
    report.timings.join_ms = ms(t);
    report.record_join(&joined);

    let t = Instant::now();
    let runs = plan_runs(&joined, params)?;
    report.timings.plan_ms = ms(t);
    stitch_report(&mut report, &runs, dir, params);
    let flat: Vec<Point> = solved.lines.iter().flatten().copied().collect();
    let connectors = joined
        .tree
        .iter()
        .filter(|e| e.kind != JoinEdgeKind::Line)
        .map(|e| [flat[e.a as usize], flat[e.b as usize]])
        .collect();
    Ok(LayerWork {
        needles: runs,
        connectors,
        report,
    })
}

/// Joins a layer's regularised lines into one path (paper section 4.1).
pub(super) fn join_layer<A: DensityField + ?Sized>(
    region: &Region,
    lines: &[Vec<Point>],
    den: &A,
    entry: Option<Point>,
    params: &PipelineParams,
    name: &'static str,
) -> Result<JoinedPath, Error> {
    let join = JoinParams::DEFAULT
        .with_entry(entry)
        // The background is sewn out and back everywhere: sewn once along the route its
        // lines leave the cover thinner (feather region-3 dE00_lin 3.03 -> 3.27,
        // docs/stitching.md).
        .with_single_route(name == "foreground")
        .with_max_connector_mm(params.max_connector_mm);
    Ok(join_lines(region, lines, den, &join)?)
}
