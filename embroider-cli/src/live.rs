//! A design kept in memory between edits: the engine of `embroider serve`'s page.
//!
//! [`LiveDesign`] holds a document, its options and the last [`PipelineOutput`]. Changing the
//! options ([`LiveDesign::set_params`]) or the document ([`LiveDesign::set_document`]) brings
//! the output up to date; a change that fails (an invalid outline, a NaN option) leaves
//! everything as it was, so an editor can refuse the edit and lose nothing.
//!
//! ```
//! use embroider_cli::{LiveDesign, PipelineParams, demo_document};
//!
//! let doc = demo_document()?;
//! let mut live = LiveDesign::new(doc, PipelineParams::default().with_size_mm(20.0))?;
//! let before = live.output().design.clone();
//! let params = live.params().clone().with_trade_off(0.0);
//! live.set_params(params)?;
//! assert_ne!(live.output().design, before);
//! # Ok::<(), embroider_cli::Error>(())
//! ```

use std::time::Instant;

use embroider_core::Point;
use embroider_fields::{DesignOptions, LabelmeDocument};
use rayon::prelude::*;

use crate::metrics::Timings;
use crate::pipeline::region::{
    Colors, FieldInfo, KeptRegion, LayerWork, RegionWork, background_layer, field_and_background,
    foreground_layer, region_colors, region_look, resolve_region,
};
use crate::pipeline::{Session, check_work, design_threads, design_warnings, ms, run};
use crate::{Error, PipelineOutput, PipelineParams, RegionError};

/// What a change re-ran.
#[derive(Debug, Clone, PartialEq, Default)]
#[non_exhaustive]
pub struct Rerun {
    /// Numbers of the regions traced again, in region order: their outline or strokes
    /// changed, or an option every region depends on.
    pub traced: Vec<u32>,
    /// Layers traced again (engine, regulariser and all after it).
    pub traced_layers: usize,
    /// Layers re-solved from their cached streamlines (the regulariser's refactorisation,
    /// one solve, joining and planning): what a move of the trade-off slider costs.
    pub resolved: usize,
    /// Wall time of the change, ms.
    pub ms: f64,
}

/// A design and its output, brought up to date on every change (see the module docs).
///
/// It keeps every layer's factored regulariser (the traced lines it was built on, in
/// the form the solve needs), so a new trade-off only refactors and solves; and every
/// region's look, field and foreground density, so an edit re-traces only the regions it
/// touches. The output is the same, bit for bit, as [`crate::convert`] of the same
/// document and options.
pub struct LiveDesign {
    doc: LabelmeDocument,
    params: PipelineParams,
    image: Vec<u8>,
    session: Session,
    output: PipelineOutput,
}

impl std::fmt::Debug for LiveDesign {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveDesign")
            .field("source", &self.doc.source_name())
            .field("regions", &self.session.work.len())
            .field("params", &self.params)
            .finish_non_exhaustive()
    }
}

impl LiveDesign {
    /// Runs the whole pipeline on `doc` with `params`.
    pub fn new(doc: LabelmeDocument, params: PipelineParams) -> Result<LiveDesign, Error> {
        let (output, mut session) = run(&doc, &params, &mut |_| {}, true)?;
        let image = session
            .inputs
            .image_bytes
            .take()
            .expect("a live run keeps the image bytes");
        Ok(LiveDesign {
            doc,
            params,
            image,
            session,
            output,
        })
    }

    /// The document, as last set.
    pub fn document(&self) -> &LabelmeDocument {
        &self.doc
    }

    /// The options, as last set.
    pub fn params(&self) -> &PipelineParams {
        &self.params
    }

    /// The design, its report and connectors for the current document and options.
    pub fn output(&self) -> &PipelineOutput {
        &self.output
    }

    /// The image file's bytes (PNG, JPEG, ...), as read when the design was opened.
    pub fn image_bytes(&self) -> &[u8] {
        &self.image
    }

    /// A point of the output's design (mm, centred) in the image's pixels.
    pub fn design_to_px(&self, p: Point) -> Point {
        self.session
            .inputs
            .design
            .transform
            .to_px(p - self.output.shift)
    }

    /// Pixels per mm of the design.
    pub fn px_per_mm(&self) -> f64 {
        1.0 / self.session.inputs.design.transform.mm_per_px
    }

    /// New options; an error leaves the design as it was.
    ///
    /// What re-runs depends on what changed: the size, thread width, look, tone, field or
    /// memory budget re-run everything; the background angle every background; the
    /// palette or thread budget the threads, and the foregrounds whose colours changed;
    /// the trade-off, stitch planning or connector limit re-solve every layer from its
    /// cached lines; the sewing order only the assembly.
    pub fn set_params(&mut self, params: PipelineParams) -> Result<Rerun, Error> {
        let t = Instant::now();
        let src = self.doc.source_name().to_owned();
        params.validate().map_err(|e| Error::Params {
            source_name: src.clone(),
            source: Box::new(e),
        })?;
        let old = &self.params;
        let everything = old.size_mm != params.size_mm
            || old.thread_mm != params.thread_mm
            || old.tone != params.tone
            || old.look_mm != params.look_mm
            || old.look != params.look
            || old.field != params.field
            || old.memory_budget_bytes != params.memory_budget_bytes;
        if everything {
            let doc = self.doc.clone();
            *self = LiveDesign::new(doc, params)?;
            return Ok(self.rerun_all(t));
        }
        let backgrounds = old.background_angle_deg != params.background_angle_deg;
        let threads = old.palette != params.palette || old.max_threads != params.max_threads;
        let resolve = old.trade_off != params.trade_off
            || old.plan != params.plan
            || old.layer != params.layer
            || old.max_connector_mm != params.max_connector_mm
            || old.turn_reach_mm != params.turn_reach_mm;
        let catalogue = if threads {
            params.palette.catalogue()?
        } else {
            self.session.inputs.catalogue.clone()
        };
        let retrace = (0..self.session.work.len())
            .map(|k| Retrace {
                from: Some(k),
                background: backgrounds,
                ..Retrace::default()
            })
            .collect();
        let plan = Plan {
            retrace,
            threads,
            catalogue,
        };
        self.update(plan, &params, resolve, t)
            .inspect(|_| self.params = params)
    }

    /// A new document (the same design edited); an error leaves the design as it was.
    ///
    /// Regions whose outline and strokes are unchanged keep their layers; a region whose
    /// strokes changed keeps its look; the threads are chosen again for all regions, and
    /// a foreground whose colours changed is traced again.
    pub fn set_document(&mut self, doc: LabelmeDocument) -> Result<Rerun, Error> {
        let t = Instant::now();
        let same_image = doc.image_path == self.doc.image_path
            && doc.image_data == self.doc.image_data
            && doc.base_dir() == self.doc.base_dir();
        let design = doc.to_design(&DesignOptions::DEFAULT.with_size_mm(self.params.size_mm))?;
        if !same_image {
            let live = LiveDesign::new(doc, self.params.clone())?;
            *self = live;
            return Ok(self.rerun_all(t));
        }
        check_work(&design, &self.params, doc.source_name())?;
        let old = &self.session.inputs.design;
        let same_frame = old.transform == design.transform;
        let retrace: Vec<Retrace> = design
            .regions
            .iter()
            .map(|r| {
                let before = old.regions.iter().position(|o| o.number == r.number);
                match before {
                    Some(k) if same_frame && old.regions[k].region.rings().eq(r.region.rings()) => {
                        Retrace {
                            from: Some(k),
                            look: false,
                            field: old.regions[k].strokes != r.strokes,
                            background: false,
                        }
                    }
                    _ => Retrace {
                        from: None,
                        look: true,
                        field: true,
                        background: false,
                    },
                }
            })
            .collect();
        // The threads are a function of the looks (in region order), the catalogue and
        // the budget: chosen again only when a look changed or regions came or went.
        let threads = retrace
            .iter()
            .enumerate()
            .any(|(k, rt)| rt.look || rt.from != Some(k))
            || retrace.len() != self.session.work.len();
        let plan = Plan {
            retrace,
            threads,
            catalogue: self.session.inputs.catalogue.clone(),
        };
        let warnings = design_warnings(&design, &self.session.inputs.image);
        let design = std::mem::replace(&mut self.session.inputs.design, design);
        let warnings = std::mem::replace(&mut self.session.inputs.warnings, warnings);
        let params = self.params.clone();
        match self.update(plan, &params, false, t) {
            Ok(rerun) => {
                self.doc = doc;
                Ok(rerun)
            }
            Err(e) => {
                self.session.inputs.design = design;
                self.session.inputs.warnings = warnings;
                Err(e)
            }
        }
    }

    fn rerun_all(&self, t: Instant) -> Rerun {
        let traced = self
            .session
            .inputs
            .design
            .regions
            .iter()
            .map(|r| r.number)
            .collect();
        let traced_layers = self
            .session
            .work
            .iter()
            .map(|w| 1 + usize::from(w.foreground.is_some()))
            .sum();
        Rerun {
            traced,
            traced_layers,
            resolved: 0,
            ms: ms(t),
        }
    }

    /// Carries out `plan` on the session's design (already the new one) with `params`:
    /// the new pieces are made first, from the old ones, and only moved in when all
    /// succeeded; then, with `resolve`, the layers not traced again are re-solved.
    fn update(
        &mut self,
        plan: Plan,
        params: &PipelineParams,
        resolve: bool,
        t: Instant,
    ) -> Result<Rerun, Error> {
        let src = self.doc.source_name().to_owned();
        let design = &self.session.inputs.design;
        let image = &self.session.inputs.image;
        let old = &self.session.work;
        let region_error = |k: usize| {
            let label = design.regions[k].label.clone();
            let src = src.clone();
            move |source: RegionError| Error::Region {
                source_name: src,
                label,
                source: Box::new(source),
            }
        };
        // 1. Looks, fields and backgrounds of the regions that need them.
        let fresh: Vec<Fresh> = plan
            .retrace
            .par_iter()
            .enumerate()
            .map(|(k, rt)| fresh_region(k, rt, design, image, old, params).map_err(region_error(k)))
            .collect::<Vec<_>>()
            .into_iter()
            .collect::<Result<_, _>>()?;
        // 2. The threads, chosen for all regions jointly from their looks.
        let looks: Vec<_> = fresh
            .iter()
            .zip(&plan.retrace)
            .map(|(f, rt)| match (&f.look, rt.from) {
                (Some((look, _)), _) => look,
                (None, Some(k)) => &kept(&old[k]).look,
                (None, None) => unreachable!("a new region has a fresh look"),
            })
            .collect();
        let assignment = if plan.threads {
            design_threads(&looks, plan.catalogue.as_ref(), params, &src)?
        } else {
            self.session.assignment.clone()
        };
        // 3. Foregrounds whose region, field or colours changed.
        let foregrounds: Vec<Option<Foreground>> = fresh
            .par_iter()
            .zip(&plan.retrace)
            .enumerate()
            .map(|(k, (f, rt))| {
                let colors = region_colors(&assignment, k);
                let kept_region = rt.from.map(|k| kept(&old[k]));
                let same =
                    !rt.look && !rt.field && kept_region.is_some_and(|kr| kr.colors == colors);
                if same {
                    return Ok(None);
                }
                let look = looks[k];
                let (field, info) = match (&f.field, rt.from) {
                    (Some((field, info)), _) => (field, info),
                    (None, Some(k)) => (&kept(&old[k]).field, &old[k].field_info),
                    (None, None) => unreachable!("a new region has a fresh field"),
                };
                let (prediction, layer, density) = foreground_layer(
                    &design.regions[k],
                    look,
                    field,
                    info,
                    colors,
                    &design.transform,
                    params,
                    true,
                )
                .map_err(region_error(k))?;
                Ok(Some(Foreground {
                    prediction,
                    layer,
                    density,
                    colors,
                }))
            })
            .collect::<Vec<Result<_, Error>>>()
            .into_iter()
            .collect::<Result<_, _>>()?;

        // Everything that could fail on the input has succeeded: move the new pieces in.
        let mut rerun = Rerun::default();
        let mut old: Vec<Option<RegionWork>> = std::mem::take(&mut self.session.work)
            .into_iter()
            .map(Some)
            .collect();
        let mut work = Vec::with_capacity(fresh.len());
        for (k, ((f, fg), rt)) in fresh
            .into_iter()
            .zip(foregrounds)
            .zip(&plan.retrace)
            .enumerate()
        {
            let (w, traced) = merge(rt, f, fg, &mut old, &mut rerun);
            if traced {
                rerun.traced.push(design.regions[k].number);
            }
            work.push(w);
        }
        self.session.work = work;
        self.session.assignment = assignment;
        self.session.inputs.catalogue = plan.catalogue;

        // 4. The slider: every layer not traced again re-solved for the new weights.
        if resolve {
            let regions = &self.session.inputs.design.regions;
            let counts: Vec<Result<usize, Error>> = self
                .session
                .work
                .par_iter_mut()
                .zip(regions)
                .map(|(w, r)| {
                    resolve_region(r, w, params).map_err(|source| Error::Region {
                        source_name: src.clone(),
                        label: r.label.clone(),
                        source: Box::new(source),
                    })
                })
                .collect();
            for c in counts {
                match c {
                    Ok(n) => rerun.resolved += n,
                    // A refactorisation failed half-way: rebuild the old state, which
                    // succeeded before and is deterministic.
                    Err(e) => {
                        let live = LiveDesign::new(self.doc.clone(), self.params.clone())?;
                        *self = live;
                        return Err(e);
                    }
                }
            }
        }
        let timings = Timings {
            regions_ms: ms(t),
            ..Timings::default()
        };
        self.output = self.session.output(params, timings, t, &mut |_| {})?;
        rerun.ms = ms(t);
        Ok(rerun)
    }
}

/// What a change re-runs, per region of the new design.
struct Plan {
    retrace: Vec<Retrace>,
    /// Choose the threads again.
    threads: bool,
    /// The catalogue to choose from (the palette's).
    catalogue: Option<embroider_color::Catalogue>,
}

/// What one region re-runs.
#[derive(Debug, Clone, Copy, Default)]
struct Retrace {
    /// The region's index in the old work, when it was there with the same outline.
    from: Option<usize>,
    /// Its look (its outline changed, or it is new).
    look: bool,
    /// Its field, background and foreground (its strokes or outline changed).
    field: bool,
    /// Its background (the background angle changed).
    background: bool,
}

/// A region's fresh pieces (step 1 of [`LiveDesign::update`]).
#[derive(Default)]
struct Fresh {
    look: Option<(embroider_color::RegionLook, f64)>,
    field: Option<(embroider_fields::StrokeField, FieldInfo)>,
    background: Option<LayerWork>,
}

/// A region's fresh foreground (step 3).
struct Foreground {
    prediction: embroider_color::Prediction,
    layer: Option<LayerWork>,
    density: Option<embroider_fields::RasterDensity>,
    colors: Colors,
}

/// The kept parts of a live region (every region of a live design has them).
fn kept(w: &RegionWork) -> &KeptRegion {
    w.kept.as_ref().expect("a live design keeps every region")
}

/// Step 1 for region `k`: a new look, field and background as `rt` asks.
fn fresh_region(
    k: usize,
    rt: &Retrace,
    design: &embroider_fields::LabelmeDesign,
    image: &embroider_color::RgbImage,
    old: &[RegionWork],
    params: &PipelineParams,
) -> Result<Fresh, RegionError> {
    let r = &design.regions[k];
    let mut f = Fresh::default();
    if rt.look {
        f.look = Some(region_look(r, image, &design.transform, params)?);
    }
    if rt.field {
        let (field, field_info, background) = field_and_background(r, params, true)?;
        f.field = Some((field, field_info));
        f.background = Some(background);
    } else if rt.background {
        let from = &old[rt.from.expect("checked")];
        let cut = from.field_info.singular_cut.as_ref();
        f.background = Some(background_layer(r, &kept(from).field, cut, params, true)?);
    }
    Ok(f)
}

/// Moves a region's new pieces and the old ones it keeps into one [`RegionWork`]; true
/// when any of its layers was traced again.
fn merge(
    rt: &Retrace,
    fresh: Fresh,
    fg: Option<Foreground>,
    old: &mut [Option<RegionWork>],
    rerun: &mut Rerun,
) -> (RegionWork, bool) {
    let traced = fresh.background.is_some() || fg.is_some();
    let o = rt
        .from
        .and_then(|i| old[i].take())
        .map_or_else(Parts::default, Parts::of);
    // Every piece missing from `fresh` comes from the old region: a region without one
    // (new, or its outline changed) has all of them fresh (see `Retrace`).
    const KEPT: &str = "a region without fresh pieces has old ones";
    rerun.traced_layers += usize::from(fresh.background.is_some());
    let background = fresh.background.or(o.background).expect(KEPT);
    let (look, look_ms) = fresh.look.or(o.look).expect(KEPT);
    let (field, field_info) = fresh.field.or(o.field).expect(KEPT);
    let (prediction, foreground, density, colors) = match fg {
        Some(f) => {
            rerun.traced_layers += usize::from(f.layer.is_some());
            (f.prediction, f.layer, f.density, f.colors)
        }
        None => (
            o.prediction.expect(KEPT),
            o.foreground.expect(KEPT),
            o.density.expect(KEPT),
            o.colors.expect(KEPT),
        ),
    };
    let w = RegionWork {
        prediction,
        background,
        foreground,
        look_ms,
        field_info,
        kept: Some(KeptRegion {
            look,
            field,
            density,
            colors,
        }),
    };
    (w, traced)
}

/// An old region taken apart, so that each piece can be moved on its own.
#[derive(Default)]
struct Parts {
    prediction: Option<embroider_color::Prediction>,
    background: Option<LayerWork>,
    foreground: Option<Option<LayerWork>>,
    look: Option<(embroider_color::RegionLook, f64)>,
    field: Option<(embroider_fields::StrokeField, FieldInfo)>,
    density: Option<Option<embroider_fields::RasterDensity>>,
    colors: Option<Colors>,
}

impl Parts {
    fn of(w: RegionWork) -> Parts {
        let kr = w.kept.expect("a live design keeps every region");
        Parts {
            prediction: Some(w.prediction),
            background: Some(w.background),
            foreground: Some(w.foreground),
            look: Some((kr.look, w.look_ms)),
            field: Some((kr.field, w.field_info)),
            density: Some(kr.density),
            colors: Some(kr.colors),
        }
    }
}
