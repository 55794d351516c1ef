//! The layers of all regions into one design: the sewing order (fewer colour changes) and
//! the design's threads and stitches.

use embroider_core::{Point, Vector};

use embroider_stitch::{Design, add_layer};

use crate::Error;

use super::region::RegionWork;
use super::{PipelineParams, SewingOrder};

/// A layer to sew: (region index, whether it is the foreground, catalogue thread).
pub(super) type LayerRef = (usize, bool, usize);

/// The layers in sewing order: per region (background, then foreground), or all
/// backgrounds first; [`SewingOrder::Auto`] takes the order with fewer colour changes.
pub(super) fn sewing_order(
    work: &[RegionWork],
    assignment: &embroider_color::ThreadAssignment,
    order: SewingOrder,
) -> (SewingOrder, Vec<LayerRef>) {
    let per_region: Vec<LayerRef> = work
        .iter()
        .enumerate()
        .flat_map(|(r, w)| {
            let a = &assignment.regions[r];
            let fg = match (&w.foreground, a.foreground) {
                (Some(_), Some(f)) => Some((r, true, f)),
                _ => None,
            };
            std::iter::once((r, false, a.background)).chain(fg)
        })
        .collect();
    let mut backgrounds_first: Vec<LayerRef> = per_region.clone();
    backgrounds_first.sort_by_key(|&(r, fg, _)| (fg, r));
    let order = match order {
        SewingOrder::Auto => {
            if changes(&backgrounds_first, work) < changes(&per_region, work) {
                SewingOrder::BackgroundsFirst
            } else {
                SewingOrder::PerRegion
            }
        }
        o => o,
    };
    if order == SewingOrder::BackgroundsFirst {
        (order, backgrounds_first)
    } else {
        (order, per_region)
    }
}

/// The design: every layer's needle runs in `layers` order with its thread, centred on
/// the origin, and the connectors moved with it (for the SVG preview).
pub(super) fn assemble(
    src: &str,
    layers: &[LayerRef],
    work: &[RegionWork],
    assignment: &embroider_color::ThreadAssignment,
    params: &PipelineParams,
) -> Result<(Design, Vec<[Point; 2]>, Vector), Error> {
    let name = std::path::Path::new(src).file_stem().map_or_else(
        || "embroider".to_owned(),
        |s| s.to_string_lossy().into_owned(),
    );
    let mut out = Design::new(name, Vec::new());
    let mut connectors: Vec<[Point; 2]> = Vec::new();
    for &(r, fg, thread) in layers {
        let layer = if fg {
            work[r].foreground.as_ref()
        } else {
            Some(&work[r].background)
        };
        let Some(layer) = layer else { continue };
        connectors.extend_from_slice(&layer.connectors);
        for run in &layer.needles {
            add_layer(
                &mut out,
                run,
                &assignment.catalogue.threads[thread],
                &params.layer,
            )?;
        }
    }
    out.end();
    let before = out.stitches.first().map(|s| s.pos());
    let out = out.centered();
    let shift = match (before, out.stitches.first().map(|s| s.pos())) {
        (Some(a), Some(b)) => b - a,
        _ => Vector::zeros(),
    };
    for c in &mut connectors {
        *c = [c[0] + shift, c[1] + shift];
    }
    Ok((out, connectors, shift))
}

/// Colour changes of a layer order (empty layers sew nothing and do not count).
pub(super) fn changes(order: &[LayerRef], work: &[RegionWork]) -> usize {
    let threads: Vec<usize> = order
        .iter()
        .filter(|&&(r, fg, _)| {
            let l = if fg {
                work[r].foreground.as_ref()
            } else {
                Some(&work[r].background)
            };
            l.is_some_and(|l| !l.needles.is_empty())
        })
        .map(|&(_, _, t)| t)
        .collect();
    threads.windows(2).filter(|w| w[0] != w[1]).count()
}
