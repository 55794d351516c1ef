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

use embroider_core::{Point, Vector};
use embroider_fields::{DesignOptions, LabelmeDocument, PixelTransform};

use crate::{Error, PipelineOutput, PipelineParams, convert};

/// What a change re-ran.
#[derive(Debug, Clone, PartialEq, Default)]
#[non_exhaustive]
pub struct Rerun {
    /// Numbers of the regions traced again (engine, regulariser and all after).
    pub traced: Vec<u32>,
    /// Layers re-solved from their cached streamlines (the regulariser and all after it):
    /// what a move of the trade-off slider costs.
    pub resolved: usize,
    /// Wall time of the change, ms.
    pub ms: f64,
}

/// A design and its output, brought up to date on every change (see the module docs).
#[derive(Debug)]
pub struct LiveDesign {
    doc: LabelmeDocument,
    params: PipelineParams,
    image: Vec<u8>,
    transform: PixelTransform,
    /// Design mm (as in the output, centred) minus the mm of the document's frame.
    shift: Vector,
    output: PipelineOutput,
}

impl LiveDesign {
    /// Runs the whole pipeline on `doc` with `params`.
    pub fn new(doc: LabelmeDocument, params: PipelineParams) -> Result<LiveDesign, Error> {
        let (output, image, transform, shift) = run(&doc, &params)?;
        Ok(LiveDesign {
            doc,
            params,
            image,
            transform,
            shift,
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
        self.transform.to_px(p - self.shift)
    }

    /// Pixels per mm of the design.
    pub fn px_per_mm(&self) -> f64 {
        1.0 / self.transform.mm_per_px
    }

    /// New options; an error leaves the design as it was.
    pub fn set_params(&mut self, params: PipelineParams) -> Result<Rerun, Error> {
        let t = Instant::now();
        let (output, image, transform, shift) = run(&self.doc, &params)?;
        let traced = output.report.regions.iter().map(|r| r.number).collect();
        *self = LiveDesign {
            doc: std::mem::take(&mut self.doc),
            params,
            image,
            transform,
            shift,
            output,
        };
        Ok(Rerun {
            traced,
            resolved: 0,
            ms: t.elapsed().as_secs_f64() * 1e3,
        })
    }

    /// A new document (the same design edited); an error leaves the design as it was.
    pub fn set_document(&mut self, doc: LabelmeDocument) -> Result<Rerun, Error> {
        let t = Instant::now();
        let (output, image, transform, shift) = run(&doc, &self.params)?;
        let traced = output.report.regions.iter().map(|r| r.number).collect();
        self.doc = doc;
        self.image = image;
        self.transform = transform;
        self.shift = shift;
        self.output = output;
        Ok(Rerun {
            traced,
            resolved: 0,
            ms: t.elapsed().as_secs_f64() * 1e3,
        })
    }
}

type Run = (PipelineOutput, Vec<u8>, PixelTransform, Vector);

fn run(doc: &LabelmeDocument, params: &PipelineParams) -> Result<Run, Error> {
    let output = convert(doc, params, &mut |_| {})?;
    let design = doc.to_design(&DesignOptions::DEFAULT.with_size_mm(params.size_mm))?;
    let image = design.image_bytes()?.into_owned();
    let shift = output.shift;
    Ok((output, image, design.transform, shift))
}
