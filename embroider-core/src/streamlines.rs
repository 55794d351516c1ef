//! The streamline engine (paper sections 3.1 to 3.3) in one call: divergence, interior and
//! boundary sources, interior sinks, tracing, optimal sink assignment and trimming.

use crate::assign::{AssignParams, assign_sinks, trim};
use crate::divergence::Divergence;
use crate::error::{Error, require_positive};
use crate::field::{DensityField, DirectionField};
use crate::geom::Point;
use crate::laps::add_laps;
use crate::region::Region;
use crate::sampling::{sample_boundary, sample_interior};
use crate::trace::{EndReason, SourceKind, TraceParams, trace};

/// Settings of the engine. Lengths are in mm; the defaults scale with the thread width so a
/// design gives the same pattern at any physical size.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct EngineParams {
    /// Thread width `b` in mm; sets the scale of the defaults below. Default:
    /// [`crate::DEFAULT_THREAD_WIDTH_MM`], 0.4 mm (industry practice and the authors'
    /// prototype; the paper leaves it a parameter).
    pub thread_width_mm: f64,
    /// Divergence grid spacing; `None` means one thread width. Default: `None`.
    pub grid_spacing_mm: Option<f64>,
    /// Runge-Kutta step; `None` means half a thread width. Default: `None`.
    pub step_mm: Option<f64>,
    /// Longest streamline; `None` means four times the outline's length. Default: `None`.
    pub max_length_mm: Option<f64>,
    /// Sink assignment settings. Default: 16 candidates, 5 mm reach.
    pub assign: AssignParams,
}

impl Default for EngineParams {
    fn default() -> Self {
        EngineParams::DEFAULT
    }
}

crate::setters!(EngineParams {
    with_thread_width_mm => thread_width_mm: f64,
    with_grid_spacing_mm => grid_spacing_mm: Option<f64>,
    with_step_mm => step_mm: Option<f64>,
    with_max_length_mm => max_length_mm: Option<f64>,
    with_assign => assign: AssignParams,
});

impl EngineParams {
    /// The defaults written on each field.
    pub const DEFAULT: EngineParams = EngineParams {
        thread_width_mm: crate::DEFAULT_THREAD_WIDTH_MM,
        grid_spacing_mm: None,
        step_mm: None,
        max_length_mm: None,
        assign: AssignParams::DEFAULT,
    };

    /// Rejects NaN, zero and negative values.
    pub fn validate(&self) -> Result<(), Error> {
        require_positive("thread_width_mm", self.thread_width_mm)?;
        for (name, v) in [
            ("grid_spacing_mm", self.grid_spacing_mm),
            ("step_mm", self.step_mm),
            ("max_length_mm", self.max_length_mm),
        ] {
            if let Some(v) = v {
                require_positive(name, v)?;
            }
        }
        require_positive("assign.reach_mm", self.assign.reach_mm)?;
        require_positive("assign.candidates", self.assign.candidates as f64)
    }

    /// The grid spacing in effect.
    pub fn grid_spacing(&self) -> f64 {
        self.grid_spacing_mm.unwrap_or(self.thread_width_mm)
    }

    /// The step in effect.
    pub fn step(&self) -> f64 {
        self.step_mm.unwrap_or(0.5 * self.thread_width_mm)
    }
}

/// One streamline: vertices in mm, where it started and how it ended.
#[derive(Debug, Clone, PartialEq)]
pub struct Streamline {
    /// The vertices, from the source onwards; at least two.
    pub points: Vec<Point>,
    /// Interior or boundary source.
    pub source: SourceKind,
    /// Why it ends.
    pub end: EndReason,
}

/// Counts and integrals for reports and checks.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EngineStats {
    /// Integral of `div Z` over `Omega+` (before rounding).
    pub positive_divergence: f64,
    /// Integral of `-div Z` over `Omega-` (before rounding).
    pub negative_divergence: f64,
    /// Inflow flux through the outline: expected boundary sources.
    pub inflow: f64,
    /// Outflow flux through the outline: expected lines leaving.
    pub outflow: f64,
    /// Interior sources placed.
    pub interior_sources: usize,
    /// Boundary sources placed.
    pub boundary_sources: usize,
    /// Interior sinks placed.
    pub sinks: usize,
    /// Sinks that trimmed a line.
    pub assigned_sinks: usize,
    /// Total distance from assigned sinks to their trim points, mm.
    pub assignment_distance: f64,
    /// Lines ending on the outline (the measured counterpart of `outflow`).
    pub lines_leaving: usize,
    /// Lines dropped because a sink trimmed them to nothing or they never left their source.
    pub dropped_lines: usize,
    /// Lines seeded on a cut from a hole for flow circling it ([`SourceKind::Lap`]).
    pub lap_lines: usize,
}

impl EngineStats {
    /// Sources minus sinks minus lines leaving: zero when every line ends at a sink or on the
    /// outline, as Eq. (1) says it should.
    pub fn imbalance(&self) -> f64 {
        (self.interior_sources + self.boundary_sources) as f64
            - self.assigned_sinks as f64
            - self.lines_leaving as f64
    }
}

/// The engine's output.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Streamlines {
    /// The trimmed streamlines.
    pub lines: Vec<Streamline>,
    /// Interior sources.
    pub interior_sources: Vec<Point>,
    /// Boundary sources.
    pub boundary_sources: Vec<Point>,
    /// Interior sinks.
    pub sinks: Vec<Point>,
    /// Counts and integrals.
    pub stats: EngineStats,
}

/// Runs sections 3.1 to 3.3 on one region.
pub fn streamlines<V, A>(
    region: &Region,
    direction: &V,
    density: &A,
    params: &EngineParams,
) -> Result<Streamlines, Error>
where
    V: DirectionField + ?Sized,
    A: DensityField + ?Sized,
{
    params.validate()?;
    let h = params.grid_spacing();
    let div = Divergence::compute(region, direction, density, h)?;
    let sources = sample_interior(&div, region, 1.0);
    let sinks = sample_interior(&div, region, -1.0);
    let boundary = sample_boundary(region, direction, density, h);

    let tp = TraceParams {
        step_mm: params.step(),
        max_length_mm: params.max_length_mm.unwrap_or(4.0 * region.perimeter()),
    };
    let mut lines: Vec<Streamline> =
        Vec::with_capacity(sources.points.len() + boundary.points.len());
    let mut dropped = 0;
    let starts = boundary
        .points
        .iter()
        .map(|b| (b.point, SourceKind::Boundary))
        .chain(sources.points.iter().map(|&p| (p, SourceKind::Interior)));
    for (p, kind) in starts {
        let (points, end) = trace(region, direction, p, kind == SourceKind::Boundary, &tp);
        if points.len() < 2 {
            dropped += 1;
            continue;
        }
        lines.push(Streamline {
            points,
            source: kind,
            end,
        });
    }

    let polylines: Vec<Vec<Point>> = lines.iter().map(|l| l.points.clone()).collect();
    let assignment = assign_sinks(&polylines, &sinks.points, &params.assign);
    for (line, proj) in assignment.pairs.iter().flatten() {
        let l = &mut lines[*line];
        trim(&mut l.points, proj);
        l.end = EndReason::Sink;
    }
    let before = lines.len();
    lines.retain(|l| l.points.len() >= 2);
    dropped += before - lines.len();
    let laps = add_laps(region, direction, density, h, &tp, &mut lines);

    let stats = EngineStats {
        positive_divergence: sources.integral,
        negative_divergence: sinks.integral,
        inflow: boundary.inflow,
        outflow: boundary.outflow,
        interior_sources: sources.points.len(),
        boundary_sources: boundary.points.len(),
        sinks: sinks.points.len(),
        assigned_sinks: sinks.points.len() - assignment.unassigned,
        assignment_distance: assignment.total_distance,
        lines_leaving: lines.iter().filter(|l| l.end == EndReason::Outline).count(),
        dropped_lines: dropped,
        lap_lines: laps,
    };
    Ok(Streamlines {
        lines,
        interior_sources: sources.points,
        boundary_sources: boundary.points.iter().map(|b| b.point).collect(),
        sinks: sinks.points,
        stats,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::{Vector, pt};

    fn rect(w: f64, h: f64) -> Region {
        Region::new(vec![pt(0.0, 0.0), pt(w, 0.0), pt(w, h), pt(0.0, h)]).unwrap()
    }

    #[test]
    fn ramp_along_the_flow_spawns_sources_only() {
        // alpha rises from 0.5 to 2.5 lines/mm over 40 mm, 20 mm across: 40 sources.
        let r = rect(40.0, 20.0);
        let v = |_: Point| Some(Vector::new(1.0, 0.0));
        let a = |p: Point| Some(0.5 + 0.05 * p.x);
        let s = streamlines(&r, &v, &a, &EngineParams::default()).unwrap();
        assert!(s.sinks.is_empty());
        assert!(
            (s.stats.positive_divergence - 40.0).abs() < 0.5,
            "{}",
            s.stats.positive_divergence
        );
        assert_eq!(s.interior_sources.len(), 40);
        assert_eq!(s.boundary_sources.len(), 10);
        assert_eq!(s.lines.len(), 50);
        assert!(s.lines.iter().all(|l| l.end == EndReason::Outline));
        assert_eq!(s.stats.imbalance(), 0.0);
        for l in &s.lines {
            assert!(l.points.iter().all(|&p| r.contains(p)));
        }
    }

    #[test]
    fn falling_ramp_makes_sinks_only() {
        let r = rect(40.0, 20.0);
        let v = |_: Point| Some(Vector::new(1.0, 0.0));
        let a = |p: Point| Some(2.5 - 0.05 * p.x);
        let s = streamlines(&r, &v, &a, &EngineParams::default()).unwrap();
        assert!(s.interior_sources.is_empty());
        assert_eq!(s.sinks.len(), 40);
        assert_eq!(s.boundary_sources.len(), 50);
        assert_eq!(s.stats.assigned_sinks, 40);
        assert_eq!(s.stats.lines_leaving, 10);
        assert_eq!(s.stats.imbalance(), 0.0);
    }

    #[test]
    fn density_across_the_flow_needs_no_interior_points() {
        let r = rect(40.0, 20.0);
        let v = |_: Point| Some(Vector::new(1.0, 0.0));
        let a = |p: Point| Some(0.5 + 0.1 * p.y);
        let s = streamlines(&r, &v, &a, &EngineParams::default()).unwrap();
        assert!(s.interior_sources.is_empty() && s.sinks.is_empty());
        // Inflow: integral of 0.5 + 0.1 y over 20 mm = 10 + 20 = 30 lines.
        assert_eq!(s.boundary_sources.len(), 30);
        // Denser where the density is higher: more lines in the lower half (larger y).
        let low = s.boundary_sources.iter().filter(|p| p.y < 10.0).count();
        assert!(low < 15, "{low}");
    }

    #[test]
    fn rejects_bad_params() {
        let r = rect(10.0, 10.0);
        let v = |_: Point| Some(Vector::new(1.0, 0.0));
        let a = |_: Point| Some(1.0);
        let p = EngineParams {
            thread_width_mm: f64::NAN,
            ..EngineParams::default()
        };
        assert!(streamlines(&r, &v, &a, &p).is_err());
    }
}
