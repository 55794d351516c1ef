//! The whole-design pipeline: a Labelme document and its image in, a [`Design`]
//! and its quality [`Report`] out.
//!
//! Per region (paper section 4.3): the tone and the two colours `s1`, `s2` from the image;
//! the direction field from the strokes; a background layer in `s1` at uniform density
//! `1 / b`, its lines turned by [`PipelineParams::background_angle_deg`] against the field;
//! and, unless the tone is flat, a foreground layer in `s2` at density `alpha = t / b`
//! along the field. Each layer runs the engine (sections 3.1 to 3.3), the regulariser
//! (section 3.4), joining (section 3.5) and stitch planning. The regions are independent
//! (section 4.5 computes them separately), so they run in parallel with rayon; results are
//! collected in region order, so the output does not depend on the number of threads.
//! Threads are then chosen for all regions jointly within the machine's budget
//! ([`assign_threads`]), and the layers are sewn in the order that needs fewer colour
//! changes (see [`SewingOrder`]).

use std::time::Instant;

use embroider_color::{
    BudgetParams, Catalogue, LookParams, RegionLook, RgbImage, ThreadAssignment, ThreadSource,
    ToneParams, choose_threads, decode_image_named,
};
use embroider_core::internals::{require_positive, require_range};
use embroider_core::{Point, Vector};
use embroider_fields::{
    DesignOptions, DesignRegion, ImageSource, LabelmeDesign, LabelmeDocument, StrokeFieldParams,
};

use embroider_stitch::{Design, LayerParams, PlanParams};

use crate::Error;
use crate::metrics::{Report, Timings};

mod assemble;
pub(crate) mod region;
mod report;
mod singular;

use assemble::{assemble, sewing_order};
use region::{Lanes, RegionWork, large_background, region_firsts, run_lanes};
use report::build_report;
pub(crate) use report::design_warnings;

/// The built-in chart [`Palette::default`] names: the one that gave the lowest predicted
/// colour error on the test designs (table in `docs/color.md`).
pub const DEFAULT_PALETTE: &str = "isacord";

/// Where the threads come from.
#[derive(Debug, Clone, PartialEq)]
pub enum Palette {
    /// A built-in chart by name (see [`embroider_color::BUILTIN_CATALOGUES`]); the default
    /// is [`DEFAULT_PALETTE`].
    Builtin(String),
    /// The image's own colours, two per region fitted to its pixels (DST and EXP store no
    /// colour; PES stores the colour itself, JEF the nearest of its chart).
    Exact,
    /// A user palette (see [`embroider_color::read_palette_path`]).
    Custom(Catalogue),
}

impl Default for Palette {
    fn default() -> Palette {
        Palette::Builtin(DEFAULT_PALETTE.to_owned())
    }
}

impl Palette {
    /// The catalogue, or `None` for [`Palette::Exact`]; an unknown built-in name is an
    /// error naming the known ones.
    pub fn catalogue(&self) -> Result<Option<Catalogue>, Error> {
        match self {
            Palette::Builtin(name) => Catalogue::builtin(name)
                .map(Some)
                .ok_or_else(|| Error::UnknownPalette { name: name.clone() }),
            Palette::Exact => Ok(None),
            Palette::Custom(c) => Ok(Some(c.clone())),
        }
    }
}

/// In which order the layers are sewn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SewingOrder {
    /// Whichever of the two below needs fewer colour changes, [`SewingOrder::PerRegion`]
    /// on a tie (consecutive layers of one region start near each other, so travel is
    /// short). The default.
    #[default]
    Auto,
    /// Region by region, each background then its foreground.
    PerRegion,
    /// Every background (in region order), then every foreground: fewer colour changes
    /// when many regions share their background or foreground thread. Each foreground is
    /// still sewn after its own background, as the paper requires.
    BackgroundsFirst,
}

impl SewingOrder {
    /// `per-region` or `backgrounds-first` (`auto` before the choice).
    pub fn name(self) -> &'static str {
        match self {
            SewingOrder::Auto => "auto",
            SewingOrder::PerRegion => "per-region",
            SewingOrder::BackgroundsFirst => "backgrounds-first",
        }
    }
}

/// The pipeline's regulariser slider, [`PipelineParams::trade_off`]: 1/2, `w_den / w_dir =
/// 1000`. Measured with `../shared/tools/score.py` at the paper's 1/6 and here (feather
/// 99 mm, `dE00_lin` region-2 / region-3): 4.57 / 3.88 against 3.03 / 3.09, with the
/// share of foreground stitch length more than 30 degrees off the strokes' direction
/// unchanged (5.2 % / 5.6 % against 5.1 % / 5.5 %). See `docs/color.md`.
pub const DEFAULT_TRADE_OFF: f64 = 0.5;

/// The memory [`convert`] may expect to need, in bytes: 1 GiB, the default of
/// [`PipelineParams::memory_budget_bytes`]. A design whose [`WorkEstimate`] is larger is
/// refused before any work ([`Error::TooMuchWork`]) instead of running for minutes and
/// aborting when an allocation fails (the feather at `--size-mm 2000` needed 8.9 GiB and
/// 363 s before this check). At 1 GiB the feather can be sewn up to about 600 mm at the default
/// 0.4 mm thread, beyond the largest machine hoops (about 400 mm), and down to about 0.065 mm
/// thread at 100 mm; the measured peaks are in `docs/benchmarks.md`.
pub const MEMORY_BUDGET_BYTES: u64 = 1 << 30;

/// Peak bytes per thread cell (a square of side `b`, the thread width) of the regions'
/// area: the streamlines (a vertex every `b / 2`, lines `b` apart), the regulariser's
/// unknowns and the joiner's graph all grow as `area / b^2`. With
/// [`BYTES_PER_GRID_CELL`], fitted to peaks measured with `/usr/bin/time -f %M`: the
/// feather at 0.05 mm thread (100 mm) 1.68 GB, the built-in demo 1.26 GB; checked on the
/// feather at 400 mm (452 MB, estimate 412 MB) and 2000 mm (8.9 GiB, estimate 9.6 GiB).
pub const BYTES_PER_AREA_CELL: f64 = 850.0;

/// Peak bytes per cell of the engine's grids (spacing `b`, over each region's bounding
/// box: the divergence grid, the density and direction rasters). See
/// [`BYTES_PER_AREA_CELL`].
pub const BYTES_PER_GRID_CELL: f64 = 220.0;

/// The work a design will take, estimated from its outlines and the options before any
/// is done ([`estimate_work`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct WorkEstimate {
    /// Thread cells of the regions' area, summed over regions: area / `b^2`.
    pub area_cells: f64,
    /// Cells of the engine's grids, summed over regions: bounding-box area / `b^2`.
    pub grid_cells: f64,
    /// Thread length, mm: about 3 area / `b` (background at spacing `b`, the foreground at
    /// most as much again, the connectors sewn out and back; the feather measures 2.8).
    pub thread_mm: f64,
    /// Stitches: the thread length over 80 % of the longest stitch (the feather measures an
    /// average stitch of 2.5 mm at the 3 mm default).
    pub stitches: f64,
    /// Peak memory, bytes.
    pub bytes: f64,
}

/// Estimates the work of converting `design` with `params` (see [`WorkEstimate`]).
pub fn estimate_work(
    design: &embroider_fields::LabelmeDesign,
    params: &PipelineParams,
) -> WorkEstimate {
    let b = params.thread_mm;
    let (mut grid_cells, mut area) = (0.0, 0.0);
    for r in &design.regions {
        let bb = r.region.bbox();
        grid_cells += (bb.width() / b + 1.0) * (bb.height() / b + 1.0);
        area += r.region.area();
    }
    let area_cells = area / (b * b);
    let thread_mm = 3.0 * area / b;
    WorkEstimate {
        area_cells,
        grid_cells,
        thread_mm,
        stitches: thread_mm / (0.8 * params.plan.max_stitch_mm),
        bytes: BYTES_PER_AREA_CELL * area_cells + BYTES_PER_GRID_CELL * grid_cells,
    }
}

/// Parameters of [`convert`].
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct PipelineParams {
    /// Longest side of the regions' bounding box, in mm. Default: 100 mm (the authors'
    /// convention); allowed 1 to 2000 mm.
    pub size_mm: f64,
    /// Thread width `b`, in mm: the background's line spacing and the scale of the
    /// foreground's density `alpha = t / b`. Default:
    /// [`embroider_core::DEFAULT_THREAD_WIDTH_MM`], 0.4 mm (industry practice and the
    /// authors' prototype; the paper leaves it a parameter); allowed 0.05 to 5 mm.
    pub thread_mm: f64,
    /// The regulariser's slider (paper §3.4, Figure 7), 0 favouring direction, 1 density.
    /// Default: [`DEFAULT_TRADE_OFF`], 1/2 (`w_den / w_dir = 1000`, Figure 7's second
    /// panel), not the paper's 1/6: lines spaced as the density asks are what makes the
    /// sewn colour match the picture, and the direction barely moves (`docs/color.md`).
    pub trade_off: f64,
    /// Thread source. Default: [`Palette::default`], the chart [`DEFAULT_PALETTE`].
    pub palette: Palette,
    /// Most distinct threads in the design. Default: 10 (paper §3: machines load about 10).
    pub max_threads: usize,
    /// Angle between the background's lines and the direction field, in degrees.
    /// Default: 90 degrees (the background runs across the foreground).
    pub background_angle_deg: f64,
    /// Sewing order. Default: [`SewingOrder::Auto`].
    pub order: SewingOrder,
    /// Denoising and border handling of the region's pixels. Default:
    /// [`ToneParams::default`] (its PCA settings are not used: the tone comes from the
    /// chosen threads).
    pub tone: ToneParams,
    /// The scale, in mm, at which neighbouring threads mix for the eye: the image is
    /// blurred by a Gaussian of this standard deviation before threads are chosen.
    /// Default: 1 mm (the scale `../shared/tools/score.py` compares a design with its
    /// image at; thread lines are 0.4 to 4 mm apart).
    pub look_mm: f64,
    /// Thread choice by the predicted look. Default: [`LookParams::default`] (its
    /// `blur_px` is set from [`PipelineParams::look_mm`]).
    pub look: LookParams,
    /// Direction field interpolation. Default: [`StrokeFieldParams::default`].
    pub field: StrokeFieldParams,
    /// Stitch planning. Default: [`PlanParams::default`].
    pub plan: PlanParams,
    /// Layers into the design. Default: [`LayerParams::default`].
    pub layer: LayerParams,
    /// The largest [`WorkEstimate::bytes`] [`convert`] accepts. Default:
    /// [`MEMORY_BUDGET_BYTES`], 1 GiB.
    pub memory_budget_bytes: u64,
    /// Connectors longer than this, in mm, are cut: the layer's path ties off, trims and
    /// starts again
    /// ([`JoinParams::max_connector_mm`](embroider_stitch::JoinParams::max_connector_mm)).
    /// 0 never cuts. Default: [`MAX_CONNECTOR_MM`].
    pub max_connector_mm: f64,
    /// Where the foreground's lines end on the outline, its path may turn from one line's
    /// end into another's at most this far away, in mm, so that both are sewn once
    /// ([`JoinParams::turn_reach_mm`](embroider_stitch::JoinParams::turn_reach_mm)).
    /// 0 never turns: every line off the single route is sewn out and back. Default:
    /// [`TURN_REACH_MM`](embroider_stitch::TURN_REACH_MM).
    pub turn_reach_mm: f64,
}

/// The default [`PipelineParams::max_connector_mm`]: 0, never cut (measured in
/// `docs/stitching.md`: on the feather and the eagle the longest foreground connectors are
/// about the lines' spacing, and cutting them costs more trims than the checks allow before
/// it lowers the off-direction thread).
pub const MAX_CONNECTOR_MM: f64 = 0.0;

impl Default for PipelineParams {
    fn default() -> PipelineParams {
        PipelineParams {
            size_mm: 100.0,
            thread_mm: embroider_core::DEFAULT_THREAD_WIDTH_MM,
            trade_off: DEFAULT_TRADE_OFF,
            palette: Palette::default(),
            max_threads: 10,
            background_angle_deg: 90.0,
            order: SewingOrder::Auto,
            tone: ToneParams::default(),
            look_mm: 1.0,
            look: LookParams::default(),
            field: StrokeFieldParams::default(),
            plan: PlanParams::default(),
            layer: LayerParams::default(),
            memory_budget_bytes: MEMORY_BUDGET_BYTES,
            max_connector_mm: MAX_CONNECTOR_MM,
            turn_reach_mm: embroider_stitch::TURN_REACH_MM,
        }
    }
}

embroider_core::setters!(non_const PipelineParams {
    with_size_mm => size_mm: f64,
    with_thread_mm => thread_mm: f64,
    with_trade_off => trade_off: f64,
    with_palette => palette: Palette,
    with_max_threads => max_threads: usize,
    with_background_angle_deg => background_angle_deg: f64,
    with_order => order: SewingOrder,
    with_tone => tone: ToneParams,
    with_look_mm => look_mm: f64,
    with_look => look: LookParams,
    with_field => field: StrokeFieldParams,
    with_plan => plan: PlanParams,
    with_layer => layer: LayerParams,
    with_memory_budget_bytes => memory_budget_bytes: u64,
    with_max_connector_mm => max_connector_mm: f64,
    with_turn_reach_mm => turn_reach_mm: f64,
});

impl PipelineParams {
    /// Rejects NaN, zero, negative and absurd values.
    pub fn validate(&self) -> Result<(), Error> {
        DesignOptions::DEFAULT
            .with_size_mm(self.size_mm)
            .validate()
            .map_err(|e| match e {
                embroider_fields::Error::Parameter(c) => Error::Core(c),
                other => Error::Fields(other),
            })?;
        require_positive("thread_mm", self.thread_mm)?;
        require_range("thread_mm", self.thread_mm, 0.05, 5.0)?;
        require_range("trade_off", self.trade_off, 0.0, 1.0)?;
        require_range("max_threads", self.max_threads as f64, 1.0, 255.0)?;
        require_range("look_mm", self.look_mm, 0.0, 20.0)?;
        require_range(
            "background_angle_deg",
            self.background_angle_deg,
            -360.0,
            360.0,
        )?;
        self.plan.validate()?;
        self.layer.validate()?;
        require_positive("memory_budget_bytes", self.memory_budget_bytes as f64)?;
        require_range("max_connector_mm", self.max_connector_mm, 0.0, 1000.0)?;
        require_range("turn_reach_mm", self.turn_reach_mm, 0.0, 1000.0)?;
        Ok(())
    }
}

/// What [`convert`] reports while it works (the CLI draws it; the library never prints).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Progress {
    /// The document is valid and the image decoded; `regions` regions follow.
    Started {
        /// Number of regions.
        regions: usize,
    },
    /// A region's layers are done. Regions finish in parallel, in any order.
    RegionDone {
        /// The region's number.
        number: u32,
        /// Regions done so far, this one included.
        done: usize,
        /// Number of regions.
        total: usize,
    },
    /// Threads are chosen: before any region is done (a foreground needs its threads).
    ThreadsChosen {
        /// Distinct threads in the design.
        threads: usize,
    },
    /// The design is assembled.
    Finished,
}

/// The result of [`convert`].
#[derive(Debug, Clone)]
pub struct PipelineOutput {
    /// The design, centred on the origin, ready for [`Format::write`](embroider_stitch::Format::write).
    pub design: Design,
    /// The quality report.
    pub report: Report,
    /// Every layer's connectors (the hops between neighbouring lines, section 3.5), as
    /// segments in the design's coordinates (centred like it), in sewing order: for
    /// [`render_svg_with_connectors`](embroider_stitch::render_svg_with_connectors).
    pub connectors: Vec<[Point; 2]>,
    /// The design's coordinates minus those of the document's frame
    /// ([`LabelmeDesign`]'s mm, origin at the regions' bounding-box corner): the shift that
    /// centred the design, to map its stitches back onto the image.
    pub shift: Vector,
}

/// Milliseconds since `t`, for the report's timings.
pub(crate) fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Converts a Labelme document (outlines, strokes and the image) into a design.
///
/// Errors name the document and, where one region is at fault, its label.
pub fn convert(
    doc: &LabelmeDocument,
    params: &PipelineParams,
    progress: &mut dyn FnMut(Progress),
) -> Result<PipelineOutput, Error> {
    Ok(run(doc, params, progress, false)?.0)
}

/// The state of a conversion that a live design ([`crate::LiveDesign`]) re-uses: the
/// inputs, every region's work (with `keep`, the factored regularisers and fields too)
/// and the threads.
pub(crate) struct Session {
    pub(crate) inputs: Inputs,
    pub(crate) work: Vec<RegionWork>,
    pub(crate) assignment: ThreadAssignment,
}

/// [`convert`], keeping what a live design needs with `keep`.
pub(crate) fn run(
    doc: &LabelmeDocument,
    params: &PipelineParams,
    progress: &mut dyn FnMut(Progress),
    keep: bool,
) -> Result<(PipelineOutput, Session), Error> {
    run_with(doc, params, progress, keep, &|r| {
        large_background(r, params)
    })
}

/// [`run`], with the backgrounds that go one at a time chosen by `large`.
fn run_with(
    doc: &LabelmeDocument,
    params: &PipelineParams,
    progress: &mut dyn FnMut(Progress),
    keep: bool,
    large: &(dyn Fn(&DesignRegion) -> bool + Sync),
) -> Result<(PipelineOutput, Session), Error> {
    let start = Instant::now();
    let src = doc.source_name().to_owned();
    let inputs = read_inputs(doc, params, &src, keep)?;
    let read_ms = ms(start);
    let design = &inputs.design;
    progress(Progress::Started {
        regions: design.regions.len(),
    });

    // Phase 1: every region's colours and field, in parallel. Phase 2: lanes side by side,
    // the large backgrounds one after another (each parallel inside), the others, and the
    // threads then every foreground (whose tone comes from its threads). The backgrounds
    // are the largest layers (140,000 unknowns for one at 400 mm): two factored at once
    // set the peak memory (issue 17).
    let t = Instant::now();
    let firsts = region_firsts(design, &inputs.image, params);
    let threads = |looks: &[&RegionLook]| {
        let t = Instant::now();
        design_threads(looks, inputs.catalogue.as_ref(), params, &src).map(|a| (a, ms(t)))
    };
    let lanes = Lanes {
        src: &src,
        params,
        keep,
        large,
    };
    let (work, assignment, threads_ms) = run_lanes(design, firsts, progress, &lanes, threads)?;
    let regions_ms = ms(t);

    let session = Session {
        inputs,
        work,
        assignment,
    };
    let timings = Timings {
        read_ms,
        regions_ms,
        threads_ms,
        ..Timings::default()
    };
    let out = session.output(params, timings, start, progress)?;
    Ok((out, session))
}

impl Session {
    /// The layers in sewing order into one design, and its report.
    pub(crate) fn output(
        &self,
        params: &PipelineParams,
        mut timings: Timings,
        start: Instant,
        progress: &mut dyn FnMut(Progress),
    ) -> Result<PipelineOutput, Error> {
        let t = Instant::now();
        let src = &self.inputs.design.source_name;
        let (order, layers) = sewing_order(&self.work, &self.assignment, params.order);
        let (out, connectors, shift) =
            assemble(src, &layers, &self.work, &self.assignment, params)?;
        progress(Progress::Finished);
        timings.assemble_ms = ms(t);
        timings.total_ms = ms(start);
        let report = build_report(
            src,
            params,
            &self.inputs.design.regions,
            &self.work,
            &self.assignment,
            order,
            &out,
            self.inputs.warnings.clone(),
            timings,
        );
        Ok(PipelineOutput {
            design: out,
            report,
            connectors,
            shift,
        })
    }
}

/// What [`convert`] reads before any work: the design in mm, the palette, the decoded image and
/// the warnings about how the regions meet the image.
pub(crate) struct Inputs {
    pub(crate) design: LabelmeDesign,
    pub(crate) catalogue: Option<Catalogue>,
    pub(crate) image: RgbImage,
    /// The image file's bytes, kept only for a live design (which serves them).
    pub(crate) image_bytes: Option<Vec<u8>>,
    pub(crate) warnings: Vec<String>,
}

/// Validates the parameters, converts the document to mm, resolves the palette (a misspelt
/// name or a bad file fails at once), refuses work over the memory budget and decodes the
/// image: everything that can fail on the user's input before a region is touched. With
/// `keep`, the image file's bytes are kept too.
pub(crate) fn read_inputs(
    doc: &LabelmeDocument,
    params: &PipelineParams,
    src: &str,
    keep: bool,
) -> Result<Inputs, Error> {
    params.validate().map_err(|e| Error::Params {
        source_name: src.to_owned(),
        source: Box::new(e),
    })?;
    let design = doc.to_design(&DesignOptions::DEFAULT.with_size_mm(params.size_mm))?;
    let catalogue = params.palette.catalogue()?;
    check_work(&design, params, src)?;
    let bytes = design.image_bytes()?;
    let what = match &design.image {
        ImageSource::File(p) => p.display().to_string(),
        _ => "imageData".to_owned(),
    };
    let image = decode_image_named(&bytes, &what).map_err(|source| Error::Image {
        source_name: src.to_owned(),
        source: Box::new(source),
    })?;
    let image_bytes = keep.then(|| bytes.into_owned());
    let warnings = design_warnings(&design, &image);
    Ok(Inputs {
        design,
        catalogue,
        image,
        image_bytes,
        warnings,
    })
}

/// Refuses a design whose [`WorkEstimate`] is over the memory budget.
pub(crate) fn check_work(
    design: &LabelmeDesign,
    params: &PipelineParams,
    src: &str,
) -> Result<(), Error> {
    let work = estimate_work(design, params);
    if work.bytes > params.memory_budget_bytes as f64 {
        return Err(Error::TooMuchWork {
            source_name: src.to_owned(),
            bytes: work.bytes,
            stitches: work.stitches,
            budget_bytes: params.memory_budget_bytes,
        });
    }
    Ok(())
}

/// The threads of all regions ([`convert`]'s second lane) chosen jointly by their predicted look,
/// within the thread budget.
pub(crate) fn design_threads(
    looks: &[&RegionLook],
    catalogue: Option<&Catalogue>,
    params: &PipelineParams,
    src: &str,
) -> Result<ThreadAssignment, Error> {
    let source = match catalogue {
        Some(c) => ThreadSource::Catalogue(c),
        None => ThreadSource::Exact,
    };
    let budget = BudgetParams::DEFAULT.with_max_threads(params.max_threads);
    let looks: Vec<RegionLook> = looks.iter().map(|&l| l.clone()).collect();
    choose_threads(&looks, source, &budget).map_err(|source| Error::Threads {
        source_name: src.to_owned(),
        source: Box::new(source),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::demo_document;

    #[test]
    fn params_reject_absurd_values() {
        let ok = PipelineParams::default();
        assert!(ok.validate().is_ok());
        assert_eq!(ok.trade_off, DEFAULT_TRADE_OFF);
        for bad in [
            PipelineParams {
                thread_mm: 0.0,
                ..ok.clone()
            },
            PipelineParams {
                thread_mm: f64::NAN,
                ..ok.clone()
            },
            PipelineParams {
                size_mm: -5.0,
                ..ok.clone()
            },
            PipelineParams {
                size_mm: 1e9,
                ..ok.clone()
            },
            PipelineParams {
                trade_off: 2.0,
                ..ok.clone()
            },
            PipelineParams {
                max_threads: 0,
                ..ok.clone()
            },
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
    }

    /// The demo at 30 mm, with its options.
    fn demo_30mm() -> (LabelmeDocument, PipelineParams) {
        let params = PipelineParams {
            size_mm: 30.0,
            ..PipelineParams::default()
        };
        (demo_document().unwrap(), params)
    }

    #[test]
    fn demo_converts_deterministically() {
        let (doc, params) = demo_30mm();
        let mut events = Vec::new();
        let a = convert(&doc, &params, &mut |p| events.push(p)).unwrap();
        // Started, the threads, every region done once (counted up), finished: in that
        // order whichever lane finishes a region's layers last.
        assert_eq!(events.first(), Some(&Progress::Started { regions: 2 }));
        assert_eq!(events.last(), Some(&Progress::Finished));
        assert!(matches!(events[1], Progress::ThreadsChosen { threads } if threads >= 2));
        let mut numbers: Vec<u32> = events[2..events.len() - 1]
            .iter()
            .enumerate()
            .map(|(i, e)| match *e {
                Progress::RegionDone {
                    number,
                    done,
                    total,
                } => {
                    assert_eq!((done, total), (i + 1, 2), "{events:?}");
                    number
                }
                _ => panic!("{events:?}"),
            })
            .collect();
        numbers.sort_unstable();
        assert_eq!(numbers, [1, 2], "{events:?}");
        assert_eq!(a.report.regions.len(), 2);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let b = pool
            .install(|| convert(&doc, &params, &mut |_| {}))
            .unwrap();
        assert_eq!(a.design, b.design);
    }

    /// The lanes change when layers run, never what they make: every background one at
    /// a time, or all in parallel, gives the same design and progress.
    #[test]
    fn the_lanes_do_not_change_the_design() {
        let (doc, params) = demo_30mm();
        let design = |large: &(dyn Fn(&DesignRegion) -> bool + Sync)| {
            let mut done = 0;
            let (out, _) = run_with(
                &doc,
                &params,
                &mut |p| done += usize::from(matches!(p, Progress::RegionDone { .. })),
                false,
                large,
            )
            .unwrap();
            assert_eq!(done, 2);
            out.design
        };
        let all = design(&|_| true);
        assert_eq!(all, design(&|_| false));
        assert_eq!(all, convert(&doc, &params, &mut |_| {}).unwrap().design);
        // At the default 0.4 mm thread a background of 8,000 mm^2 (50,000 vertices) is
        // large; the demo's regions at 30 mm are not.
        let at = |size_mm: f64| {
            let d = doc
                .to_design(&DesignOptions::DEFAULT.with_size_mm(size_mm))
                .unwrap();
            d.regions
                .iter()
                .map(|r| large_background(r, &params))
                .collect::<Vec<_>>()
        };
        assert_eq!(at(30.0), [false, false]);
        assert_eq!(at(400.0), [true, true]);
    }

    /// The estimate grows as size^2 and 1 / b^2, and a design above the budget is
    /// refused with the estimate in the message.
    #[test]
    fn work_above_the_budget_is_refused() {
        let doc = demo_document().unwrap();
        let at = |size_mm: f64, thread_mm: f64| {
            let params = PipelineParams {
                size_mm,
                thread_mm,
                ..PipelineParams::default()
            };
            let design = doc
                .to_design(&DesignOptions::DEFAULT.with_size_mm(size_mm))
                .unwrap();
            (estimate_work(&design, &params), params)
        };
        let (base, _) = at(100.0, 0.4);
        let (big, params) = at(2000.0, 0.4);
        assert!((big.area_cells / base.area_cells - 400.0).abs() < 1e-6);
        assert!((big.stitches / base.stitches - 400.0).abs() < 1e-6);
        assert!(base.bytes < 0.1 * MEMORY_BUDGET_BYTES as f64, "{base:?}");
        let (fine, _) = at(100.0, 0.05);
        assert!(fine.bytes > MEMORY_BUDGET_BYTES as f64, "{fine:?}");
        let err = convert(&doc, &params, &mut |_| {}).unwrap_err();
        assert!(matches!(err, Error::TooMuchWork { .. }), "{err}");
        let msg = err.to_string();
        assert!(
            msg.contains("the design would need about ")
                && msg.contains("M stitches")
                && msg.ends_with("lower --size-mm or raise --thread-mm"),
            "{msg}"
        );
    }
}
