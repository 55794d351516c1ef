//! The quality report of a converted design, and the warnings about how its regions meet
//! the image.

use embroider_color::RgbImage;
use embroider_fields::{DesignRegion, LabelmeDesign};

use embroider_stitch::Design;

use crate::metrics::{
    CountsReport, RegionReport, Report, SingularPointReport, StitchHistogram, ThreadReport, Timings,
};

use super::region::RegionWork;
use super::{PipelineParams, SewingOrder};

#[allow(clippy::too_many_arguments)]
pub(super) fn build_report(
    src: &str,
    params: &PipelineParams,
    regions: &[DesignRegion],
    work: &[RegionWork],
    assignment: &embroider_color::ThreadAssignment,
    order: SewingOrder,
    design: &Design,
    warnings: Vec<String>,
    timings: Timings,
) -> Report {
    let cat = &assignment.catalogue;
    // Report threads in the order they are sewn first.
    let mut used: Vec<usize> = Vec::new();
    for t in &design.threads {
        if let Some(i) = cat.threads.iter().position(|c| c == t)
            && !used.contains(&i)
        {
            used.push(i);
        }
    }
    for &i in &assignment.threads {
        if !used.contains(&i) {
            used.push(i);
        }
    }
    let threads: Vec<ThreadReport> = used
        .iter()
        .map(|&i| ThreadReport::of(&cat.threads[i]))
        .collect();
    let slot = |i: usize| used.iter().position(|&u| u == i).unwrap_or(0);
    let mut region_reports = Vec::with_capacity(work.len());
    for ((r, w), a) in regions.iter().zip(work).zip(&assignment.regions) {
        let mut layers = vec![w.background.report.clone()];
        layers.extend(w.foreground.as_ref().map(|f| f.report.clone()));
        region_reports.push(RegionReport {
            number: r.number,
            label: r.label.clone(),
            area_mm2: r.region.area(),
            holes: r.region.hole_count(),
            flat: a.foreground.is_none(),
            background_thread: slot(a.background),
            foreground_thread: a.foreground.map(slot),
            predicted_delta_e: w.prediction.mean,
            predicted_delta_e_p90: w.prediction.p90,
            foreground_share: w.prediction.foreground_share,
            layers,
            look_ms: w.look_ms,
            field_ms: w.field_info.ms,
            singular_points: w
                .field_info
                .singular_points
                .iter()
                .map(SingularPointReport::from)
                .collect(),
            singular_ms: w.field_info.singular_ms,
        });
    }
    let size = design
        .bounds()
        .map_or([0.0, 0.0], |b| [b.max.x - b.min.x, b.max.y - b.min.y]);
    let stitch_lengths = StitchHistogram::from_design(design);
    let thread_length_mm = design.stitch_lengths().map_or(0.0, |s| s.total);
    Report {
        source: src.to_owned(),
        size_mm: size,
        thread_mm: params.thread_mm,
        order: order.name(),
        regions: region_reports,
        threads,
        catalogue: cat.name.clone(),
        budget_loss: assignment.loss(),
        counts: CountsReport::of(design),
        stitch_lengths,
        thread_length_mm,
        timings,
        warnings,
    }
}

/// The design's warnings (see [`Report::warnings`]): the image's own size wins over
/// `imageWidth`/`imageHeight`, since the outlines' pixels are read from the image.
pub(crate) fn design_warnings(design: &LabelmeDesign, image: &RgbImage) -> Vec<String> {
    let (w, h) = image.dimensions();
    let mut out = Vec::new();
    if let Some((dw, dh)) = design.image_size_px
        && (dw, dh) != (w, h)
    {
        out.push(format!(
            "imageWidth x imageHeight {dw} x {dh} px differ from the image's {w} x {h} px; the image's size is used"
        ));
    }
    out.extend(design.overlaps().iter().map(ToString::to_string));
    out.extend(design.outside_image(w, h).iter().map(ToString::to_string));
    out
}
