//! One region's work (paper section 4.3): its look and direction field first, then its
//! background layer alongside the choice of threads, and its foreground once they are
//! chosen; each layer through the engine, the regulariser, joining and stitch planning.

use std::time::Instant;

use embroider_color::{
    Color, Prediction, RegionLook, RgbImage, ThreadAssignment, ThreadColor as _,
};
use embroider_core::{
    DensityField, DirectionField, EngineParams, LineTriangulation, Point, Region, RegularizeParams,
    Regularizer, Rotated, SingularParams, SingularPoint, Weights, singular_points, streamlines,
};
use embroider_fields::{DesignRegion, LabelmeDesign, PixelTransform, RasterDensity, StrokeField};
use rayon::prelude::*;

use embroider_stitch::{
    JoinEdgeKind, JoinParams, JoinedPath, join_lines, join_lines_with, plan_stitches,
};

use crate::metrics::{
    LayerReport, LayerTimings, StitchHistogram, density_error, direction_error_runs,
};
use crate::{Error, RegionError};

use super::singular::{SingularCut, dot_lines, singular_cut};
use super::{PipelineParams, Progress, ms};

/// One layer of one region, before threads are chosen.
pub(crate) struct LayerWork {
    /// The needle points of each continuous run, in sewing order.
    pub(crate) needles: Vec<Vec<Point>>,
    /// The connectors of the joined path, as segments.
    pub(crate) connectors: Vec<[Point; 2]>,
    pub(crate) report: LayerReport,
    /// For a live design ([`crate::LiveDesign`]): the factored regulariser, so that a new
    /// trade-off re-solves without tracing again. `None` in a one-shot conversion, which
    /// drops it before joining to keep the peak memory down.
    pub(crate) kept: Option<KeptLayer>,
}

/// What re-solving a layer for new weights needs (see [`LayerWork::kept`]).
pub(crate) struct KeptLayer {
    regularizer: Regularizer,
    /// Lines joined with the regularised ones but not regularised: the dots over the
    /// singular points' discs.
    dots: Vec<Vec<Point>>,
    /// The report as traced, before the regulariser's and later figures.
    traced: LayerReport,
}

impl KeptLayer {
    /// The regulariser's triangulation, for the join of its lines; none with dots, which it
    /// never saw (the join triangulates afresh).
    fn join_triangulation(&self) -> Option<&LineTriangulation> {
        self.dots
            .is_empty()
            .then(|| self.regularizer.triangulation())
    }
}

/// A region's background colour and foreground colour (none when it is flat).
pub(crate) type Colors = (Color, Option<Color>);

/// The colours region `k`'s threads have in `assignment`.
pub(crate) fn region_colors(assignment: &embroider_color::ThreadAssignment, k: usize) -> Colors {
    let a = &assignment.regions[k];
    let color = |i: usize| assignment.catalogue.threads[i].color();
    (color(a.background), a.foreground.map(color))
}

/// What the pipeline learnt about a region's direction field, for the report; it moves
/// with the field (a live design keeps both until the strokes change).
#[derive(Debug, Clone)]
pub(crate) struct FieldInfo {
    /// Interpolation wall time, in ms.
    pub(crate) ms: f64,
    /// The field's singular points (issue 16), found at the thread width.
    pub(crate) singular_points: Vec<SingularPoint>,
    /// Their search's wall time, in ms.
    pub(crate) singular_ms: f64,
    /// The region with a disc cut round each singular point, for both layers, and the
    /// discs; `None` without any.
    pub(crate) singular_cut: Option<SingularCut>,
}

/// One region's colours and field: what both of its layers start from.
pub(crate) struct RegionFirst {
    pub(crate) look: RegionLook,
    pub(crate) look_ms: f64,
    pub(crate) field: StrokeField,
    pub(crate) field_info: FieldInfo,
}

/// One region's layers and predicted look.
pub(crate) struct RegionWork {
    pub(crate) prediction: Prediction,
    pub(crate) background: LayerWork,
    pub(crate) foreground: Option<LayerWork>,
    pub(crate) look_ms: f64,
    pub(crate) field_info: FieldInfo,
    /// For a live design: what a later change re-uses.
    pub(crate) kept: Option<KeptRegion>,
}

/// The parts of a region a live design re-uses: its look (the threads are chosen from
/// it), its field and the foreground's density (a re-solve joins along them again).
pub(crate) struct KeptRegion {
    pub(crate) look: RegionLook,
    pub(crate) field: StrokeField,
    pub(crate) density: Option<RasterDensity>,
    /// The (background, foreground) colours the foreground was made for.
    pub(crate) colors: Colors,
}

/// Every region's look and then its field, in parallel, in region order.
pub(crate) fn region_firsts(
    design: &LabelmeDesign,
    image: &RgbImage,
    params: &PipelineParams,
) -> Vec<Result<RegionFirst, RegionError>> {
    design
        .regions
        .par_iter()
        .map(|r| {
            let (look, look_ms) = region_look(r, image, &design.transform, params)?;
            let (field, field_info) = region_field(r, params)?;
            Ok(RegionFirst {
                look,
                look_ms,
                field,
                field_info,
            })
        })
        .collect()
}

/// Backgrounds of at least this many estimated regulariser vertices (`area / b^2`) go one
/// at a time: about 60 MB of factor and structures each at the 400 mm feather's 140,000.
/// The smaller ones run in parallel with everything else.
const LARGE_BACKGROUND_VERTICES: f64 = 50_000.0;

/// Whether region `r`'s background is large (see [`LARGE_BACKGROUND_VERTICES`]).
pub(crate) fn large_background(r: &DesignRegion, params: &PipelineParams) -> bool {
    r.region.area() / (params.thread_mm * params.thread_mm) >= LARGE_BACKGROUND_VERTICES
}

/// What [`run_lanes`] needs besides the regions: the source's name (for errors), the
/// parameters, whether to keep the regularisers (a live design), and which backgrounds
/// go one at a time.
pub(crate) struct Lanes<'a> {
    pub(crate) src: &'a str,
    pub(crate) params: &'a PipelineParams,
    pub(crate) keep: bool,
    pub(crate) large: &'a (dyn Fn(&DesignRegion) -> bool + Sync),
}

/// The threads chosen for a design and their time in ms.
pub(crate) type ChosenThreads = (ThreadAssignment, f64);

/// What the worker of [`run_lanes`] tells the calling thread.
enum Lane {
    Threads(usize),
    LayerDone(usize),
}

/// The layers of every region in lanes side by side: the large backgrounds one region after
/// another (each factorisation parallel inside), the others in parallel, and `threads` on
/// the regions' looks then every foreground in parallel. One large background at a time
/// keeps the largest factors from overlapping (issue 17); the rest, the foregrounds once
/// the threads are chosen, fills the other core.
///
/// Backgrounds run for every region whose look and field succeeded; the threads and the
/// foregrounds only when all did. The error is the first region's (in label order) look,
/// field or background, then the threads', then the first region's foreground. Progress
/// goes through a channel to the calling thread, which owns the (not thread-safe) callback.
pub(crate) fn run_lanes<F>(
    design: &LabelmeDesign,
    firsts: Vec<Result<RegionFirst, RegionError>>,
    progress: &mut dyn FnMut(Progress),
    lanes: &Lanes<'_>,
    threads: F,
) -> Result<(Vec<RegionWork>, ThreadAssignment, f64), Error>
where
    F: FnOnce(&[&RegionLook]) -> Result<ChosenThreads, Error> + Send,
{
    let &Lanes {
        src,
        params,
        keep,
        large,
    } = lanes;
    type Fronts = Vec<Result<Foreground, RegionError>>;
    type Foreground = (Prediction, Option<LayerWork>, Option<RasterDensity>);
    let regions = &design.regions;
    let total = regions.len();
    let (tx, rx) = std::sync::mpsc::channel::<Lane>();
    let joined = std::thread::scope(|s| {
        let firsts = &firsts;
        let worker = s.spawn(move || {
            let tx_bg = tx.clone();
            let background = |k: usize| {
                let f = firsts[k].as_ref().ok()?;
                let cut = f.field_info.singular_cut.as_ref();
                let out = background_layer(&regions[k], &f.field, cut, params, keep);
                // The receiver only goes away once every layer is done.
                let _ = tx_bg.send(Lane::LayerDone(k));
                Some(out)
            };
            let big = |k: usize| large(&regions[k]);
            let ((big_bgs, small_bgs), fronts) = rayon::join(
                || {
                    rayon::join(
                        || {
                            (0..total)
                                .filter(|&k| big(k))
                                .map(|k| (k, background(k)))
                                .collect::<Vec<_>>()
                        },
                        || {
                            (0..total)
                                .into_par_iter()
                                .filter(|&k| !big(k))
                                .map(|k| (k, background(k)))
                                .collect::<Vec<_>>()
                        },
                    )
                },
                move || -> Option<(Result<ChosenThreads, Error>, Fronts)> {
                    let looks: Vec<&RegionLook> = firsts
                        .iter()
                        .map(|f| f.as_ref().ok().map(|f| &f.look))
                        .collect::<Option<_>>()?;
                    let chosen = threads(&looks);
                    let Ok((assignment, _)) = &chosen else {
                        return Some((chosen, Vec::new()));
                    };
                    let _ = tx.send(Lane::Threads(assignment.threads.len()));
                    let fronts = firsts
                        .par_iter()
                        .enumerate()
                        .map(|(k, f)| {
                            let f = f.as_ref().expect("every look and field succeeded");
                            let colors = region_colors(assignment, k);
                            let out = foreground_layer(
                                &regions[k],
                                &f.look,
                                &f.field,
                                &f.field_info,
                                colors,
                                &design.transform,
                                params,
                                keep,
                            );
                            let _ = tx.send(Lane::LayerDone(k));
                            out
                        })
                        .collect();
                    Some((chosen, fronts))
                },
            );
            drop(tx_bg);
            let mut backgrounds: Vec<Option<Result<LayerWork, RegionError>>> =
                (0..total).map(|_| None).collect();
            for (k, bg) in big_bgs.into_iter().chain(small_bgs) {
                backgrounds[k] = bg;
            }
            (backgrounds, fronts)
        });
        let mut layers = vec![0u8; total];
        let mut done = 0;
        for m in rx.iter() {
            match m {
                Lane::Threads(threads) => progress(Progress::ThreadsChosen { threads }),
                Lane::LayerDone(k) => {
                    layers[k] += 1;
                    if layers[k] == 2 {
                        done += 1;
                        progress(Progress::RegionDone {
                            number: regions[k].number,
                            done,
                            total,
                        });
                    }
                }
            }
        }
        worker.join()
    });
    let Ok((backgrounds, fronts)) = joined else {
        return Err(Error::Panicked {
            source_name: src.to_owned(),
        });
    };
    let region_error = |k: usize, source: RegionError| Error::Region {
        source_name: src.to_owned(),
        label: regions[k].label.clone(),
        source: Box::new(source),
    };
    let mut parts = Vec::with_capacity(total);
    for (k, (first, background)) in firsts.into_iter().zip(backgrounds).enumerate() {
        let first = first.map_err(|e| region_error(k, e))?;
        let background = background
            .expect("a background for every region whose field succeeded")
            .map_err(|e| region_error(k, e))?;
        parts.push((first, background));
    }
    let (chosen, fronts) = fronts.expect("every look succeeded, so the threads were chosen");
    let (assignment, threads_ms) = chosen?;
    let mut work = Vec::with_capacity(total);
    for (k, ((first, background), front)) in parts.into_iter().zip(fronts).enumerate() {
        let (prediction, foreground, density) = front.map_err(|e| region_error(k, e))?;
        work.push(RegionWork {
            prediction,
            background,
            foreground,
            look_ms: first.look_ms,
            field_info: first.field_info,
            kept: keep.then(|| KeptRegion {
                look: first.look,
                field: first.field,
                density,
                colors: region_colors(&assignment, k),
            }),
        });
    }
    Ok((work, assignment, threads_ms))
}

/// The region's look (its pixels, blurred at the scale threads mix), and its time in ms.
pub(crate) fn region_look(
    r: &DesignRegion,
    image: &RgbImage,
    transform: &PixelTransform,
    params: &PipelineParams,
) -> Result<(RegionLook, f64), RegionError> {
    let t = Instant::now();
    let to_px =
        |ring: &[Point]| -> Vec<Point> { ring.iter().map(|&p| transform.to_px(p)).collect() };
    let px_region = Region::with_holes(
        to_px(r.region.vertices()),
        r.region.holes().map(to_px).collect(),
    )
    .map_err(RegionError::Outline)?;
    let look_params = params
        .look
        .with_blur_px(params.look_mm / transform.mm_per_px);
    let look = RegionLook::new(image, &px_region, &params.tone, &look_params)
        .map_err(RegionError::Colors)?;
    Ok((look, ms(t)))
}

/// The region's direction field, with its time and singular points.
pub(crate) fn region_field(
    r: &DesignRegion,
    params: &PipelineParams,
) -> Result<(StrokeField, FieldInfo), RegionError> {
    let t = Instant::now();
    let field =
        StrokeField::build(&r.region, &r.strokes, &params.field).map_err(RegionError::Field)?;
    let field_ms = ms(t);
    let t = Instant::now();
    let singular = SingularParams::DEFAULT.with_spacing_mm(params.thread_mm);
    let singular_points =
        singular_points(&field, &r.region, &singular).map_err(RegionError::Singular)?;
    let singular_cut = singular_cut(&r.region, &singular_points, params.thread_mm);
    let info = FieldInfo {
        ms: field_ms,
        singular_points,
        singular_ms: ms(t),
        singular_cut,
    };
    Ok((field, info))
}

/// The region's direction field (see [`region_field`]) and its background layer.
pub(crate) fn field_and_background(
    r: &DesignRegion,
    params: &PipelineParams,
    keep: bool,
) -> Result<(StrokeField, FieldInfo, LayerWork), RegionError> {
    let (field, info) = region_field(r, params)?;
    let background = background_layer(r, &field, info.singular_cut.as_ref(), params, keep)?;
    Ok((field, info, background))
}

/// The background layer: uniform density `1 / b`, the lines turned by the background
/// angle against the field.
pub(crate) fn background_layer(
    r: &DesignRegion,
    field: &StrokeField,
    cut: Option<&SingularCut>,
    params: &PipelineParams,
    keep: bool,
) -> Result<LayerWork, RegionError> {
    let (dir, den) = background_fields(field, params);
    // The background's lines are the field's turned by a constant angle: the same singular
    // points (a whirl's background is radial, a flower centre's a whirl), the same discs.
    let area = LayerArea::new(&r.region, cut, &dir, &den, params.thread_mm);
    layer(area, &dir, &den, None, params, "background", keep).map_err(|e| RegionError::Layer {
        layer: "background",
        source: Box::new(e),
    })
}

/// The background's direction and density fields.
fn background_fields<'a>(
    field: &'a StrokeField,
    params: &PipelineParams,
) -> (impl DirectionField + 'a, impl DensityField + use<>) {
    let angle = params.background_angle_deg.to_radians();
    let b = params.thread_mm;
    let dir = Rotated::new(move |p: Point| field.direction(p), angle);
    let den = move |_: Point| Some(1.0 / b);
    (dir, den)
}

/// The predicted look with threads of colours `colors`, the foreground layer (none when
/// the region is flat) and its density.
#[allow(clippy::too_many_arguments)]
pub(crate) fn foreground_layer(
    r: &DesignRegion,
    look: &RegionLook,
    field: &StrokeField,
    info: &FieldInfo,
    (bg, fg): Colors,
    transform: &PixelTransform,
    params: &PipelineParams,
    keep: bool,
) -> Result<(Prediction, Option<LayerWork>, Option<RasterDensity>), RegionError> {
    let b = params.thread_mm;
    let prediction = look.predict(bg, fg);
    let Some(fg) = fg else {
        return Ok((prediction, None, None));
    };
    let mut grid = look.tone(bg, fg);
    grid.spec.origin = transform.to_mm(grid.spec.origin);
    grid.spec.spacing *= transform.mm_per_px;
    let density = RasterDensity::from_tone(grid, b).map_err(RegionError::Density)?;
    // The foreground follows a colour change, so its start is free: no entry, the walk
    // starts at one end of its longest route, sewn once (feather region-2 `sdir_off` 4.4 %
    // -> 3.6 % against starting at the background's end, docs/stitching.md).
    let area = LayerArea::new(&r.region, info.singular_cut.as_ref(), field, &density, b);
    let work = layer(area, field, &density, None, params, "foreground", keep).map_err(|e| {
        RegionError::Layer {
            layer: "foreground",
            source: Box::new(e),
        }
    })?;
    Ok((prediction, Some(work), keep.then_some(density)))
}

/// Re-solves region `r`'s kept layers for the current [`PipelineParams::trade_off`]
/// (the slider: a numeric refactorisation, one solve, joining and planning; no tracing).
/// Returns the number of layers re-solved.
pub(crate) fn resolve_region(
    r: &DesignRegion,
    w: &mut RegionWork,
    params: &PipelineParams,
) -> Result<usize, RegionError> {
    let RegionWork {
        background,
        foreground,
        kept: Some(kept),
        field_info,
        ..
    } = w
    else {
        return Ok(0);
    };
    let (dir, den) = background_fields(&kept.field, params);
    // The layers were joined in the region with its singular points' discs cut out.
    let region = field_info
        .singular_cut
        .as_ref()
        .map_or(&r.region, |c| &c.region);
    // The two layers are independent: on two threads (a third of a slider move on the
    // feather, whose three regions are fewer than the layers).
    let (bg, fg) = rayon::join(
        || resolve_layer(region, background, &dir, &den, params, "background"),
        || match (foreground.as_mut(), kept.density.as_ref()) {
            (Some(fg), Some(density)) => {
                resolve_layer(region, fg, &kept.field, density, params, "foreground")
            }
            _ => Ok(false),
        },
    );
    Ok(usize::from(bg?) + usize::from(fg?))
}

/// One kept layer re-solved (see [`resolve_region`]); false for a layer without lines.
fn resolve_layer<V, A>(
    region: &Region,
    work: &mut LayerWork,
    dir: &V,
    den: &A,
    params: &PipelineParams,
    name: &'static str,
) -> Result<bool, RegionError>
where
    V: DirectionField + ?Sized,
    A: DensityField + ?Sized,
{
    let Some(mut kept) = work.kept.take() else {
        return Ok(false);
    };
    let wrap = |e: Error| RegionError::Layer {
        layer: name,
        source: Box::new(e),
    };
    let t = Instant::now();
    let mut report = kept.traced.clone();
    kept.regularizer
        .set_weights(&Weights::from_trade_off(params.trade_off))
        .map_err(|e| wrap(e.into()))?;
    let mut solved = kept.regularizer.solve();
    report.density_error = density_error(&solved.lines, kept.regularizer.density_edges());
    report.timings.regularize_ms = ms(t);
    solved.lines.extend(kept.dots.iter().cloned());
    let tri = kept.join_triangulation();
    *work = finish_layer(
        region,
        &solved.lines,
        tri,
        dir,
        den,
        None,
        params,
        name,
        report,
    )
    .map_err(wrap)?;
    work.kept = Some(kept);
    Ok(true)
}

/// Each run of the joined path planned on its own, with its own locks (the assembly trims
/// between runs farther apart than the trim threshold); runs that plan to nothing (too
/// short for one stitch of `min_corner_stitch_mm`, see `plan_stitches`) left out.
pub(crate) fn plan_runs(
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
pub(crate) fn stitch_report<V: DirectionField + ?Sized>(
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

/// Where a layer's lines go: the region the engine, the regulariser and the joiner keep
/// them in (with discs cut round singular points, when the field has some), and lines joined
/// as they are (the dots over those discs).
pub(crate) struct LayerArea<'a> {
    pub(crate) region: &'a Region,
    pub(crate) dots: Vec<Vec<Point>>,
}

impl<'a> LayerArea<'a> {
    /// `region`, or with `cut` the region with the discs round its singular points kept
    /// free of lines and covered by dots of the layer's thread (issue 16).
    pub(crate) fn new<V, A>(
        region: &'a Region,
        cut: Option<&'a SingularCut>,
        dir: &V,
        den: &A,
        b: f64,
    ) -> LayerArea<'a>
    where
        V: DirectionField + ?Sized,
        A: DensityField + ?Sized,
    {
        match cut {
            Some(cut) => LayerArea {
                region: &cut.region,
                dots: dot_lines(&cut.discs, dir, den, b),
            },
            None => LayerArea {
                region,
                dots: Vec::new(),
            },
        }
    }
}

/// Engine -> regulariser -> join -> plan for one layer; with `keep`, the factored
/// regulariser is kept ([`LayerWork::kept`]).
pub(crate) fn layer<V, A>(
    area: LayerArea<'_>,
    dir: &V,
    den: &A,
    entry: Option<Point>,
    params: &PipelineParams,
    name: &'static str,
    keep: bool,
) -> Result<LayerWork, Error>
where
    V: DirectionField + ?Sized,
    A: DensityField + ?Sized,
{
    let b = params.thread_mm;
    let mut timings = LayerTimings::default();
    let t = Instant::now();
    let engine = EngineParams::DEFAULT.with_thread_width_mm(b);
    let region = area.region;
    let s = streamlines(region, dir, den, &engine)?;
    timings.engine_ms = ms(t);
    let stats = s.stats;
    // Taken out of the engine's output (no copy), which goes now (issue 17).
    let lines: Vec<Vec<Point>> = s
        .lines
        .into_iter()
        .filter(|l| l.points.len() >= 2)
        .map(|l| l.points)
        .collect();
    let mut report = LayerReport::traced(name, &stats, lines.len(), timings);
    if lines.is_empty() {
        return Ok(LayerWork {
            needles: Vec::new(),
            connectors: Vec::new(),
            report,
            kept: None,
        });
    }
    // A layer without lines goes without its dots too (nothing to join them to).
    report.dots = area.dots.len();

    let t = Instant::now();
    let traced = keep.then(|| report.clone());
    let reg_params = RegularizeParams::DEFAULT
        .with_thread_width_mm(b)
        .with_weights(Weights::from_trade_off(params.trade_off))
        .with_slider(keep);
    let regularizer = Regularizer::from_lines(region, lines, dir, den, &reg_params)?;
    let mut solved = regularizer.solve();
    report.density_error = density_error(&solved.lines, regularizer.density_edges());
    solved.lines.extend(area.dots.iter().cloned());
    // Unless kept for the slider, the regulariser goes before the join but for its
    // triangulation: held through the join, its factor set the peak memory (issue 17).
    let (kept, own_tri) = match traced {
        Some(traced) => (
            Some(KeptLayer {
                regularizer,
                dots: area.dots,
                traced,
            }),
            None,
        ),
        None => {
            let tri = regularizer.into_triangulation();
            (None, area.dots.is_empty().then_some(tri))
        }
    };
    report.timings.regularize_ms = ms(t);
    let tri = own_tri
        .as_ref()
        .or_else(|| kept.as_ref().and_then(KeptLayer::join_triangulation));
    let mut work = finish_layer(
        region,
        &solved.lines,
        tri,
        dir,
        den,
        entry,
        params,
        name,
        report,
    )?;
    work.kept = kept;
    Ok(work)
}

/// Join -> plan for a layer's regularised lines, and the report's figures of both. `tri`,
/// when given, is the regulariser's triangulation of the same vertices at rest.
#[allow(clippy::too_many_arguments)]
fn finish_layer<V, A>(
    region: &Region,
    lines: &[Vec<Point>],
    tri: Option<&LineTriangulation>,
    dir: &V,
    den: &A,
    entry: Option<Point>,
    params: &PipelineParams,
    name: &'static str,
    mut report: LayerReport,
) -> Result<LayerWork, Error>
where
    V: DirectionField + ?Sized,
    A: DensityField + ?Sized,
{
    let t = Instant::now();
    let joined = join_layer(region, lines, tri, den, entry, params, name)?;
    report.timings.join_ms = ms(t);
    report.record_join(&joined);

    let t = Instant::now();
    let runs = plan_runs(&joined, params)?;
    report.timings.plan_ms = ms(t);
    stitch_report(&mut report, &runs, dir, params);
    let flat: Vec<Point> = lines.iter().flatten().copied().collect();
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
        kept: None,
    })
}

/// Joins a layer's regularised lines into one path (paper section 4.1). With `tri` (the
/// regulariser's triangulation of the same vertices before they moved), the connector
/// candidates are its cross edges rather than those of a new triangulation: the regulariser
/// moves a vertex by a fraction of the line spacing, so the neighbours across stay the same
/// and a second triangulation cost a sixth of the layer (issue 17, docs/benchmarks.md).
pub(crate) fn join_layer<A: DensityField + ?Sized>(
    region: &Region,
    lines: &[Vec<Point>],
    tri: Option<&LineTriangulation>,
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
        .with_max_connector_mm(params.max_connector_mm)
        .with_turn_reach_mm(params.turn_reach_mm);
    Ok(match tri {
        Some(tri) => join_lines_with(region, lines, tri, den, &join)?,
        None => join_lines(region, lines, den, &join)?,
    })
}
