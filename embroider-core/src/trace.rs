//! Tracing streamlines (paper section 3.3): second-order Runge-Kutta through the direction
//! field from a source until the outline, an undefined direction, a length limit, or the line
//! closing on itself.

use crate::field::DirectionField;
use crate::geom::{Point, Vector, closest_on_segment, segment_intersection};
use crate::region::Region;

/// Where a streamline starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SourceKind {
    /// An interior source (Algorithm 1).
    Interior,
    /// A source on the outline where the flow enters (Algorithm 2).
    Boundary,
    /// A seed on a cut from a hole to the outline, for flow that circles the hole (closed
    /// streamlines no source or sink makes; beyond the paper, see `laps`).
    Lap,
}

/// Why a streamline ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EndReason {
    /// It reached the outline; its last vertex lies on it.
    Outline,
    /// A sink trimmed it (section 3.3).
    Sink,
    /// The direction field is undefined beyond its last vertex.
    Undefined,
    /// It reached the maximum length.
    MaxLength,
    /// It came back to its start (closed flow, e.g. a circular field); its last vertex lies
    /// within half a step of its first.
    Loop,
}

/// How to trace. Both values are the caller's (the engine derives them from the thread
/// width and the outline, [`crate::EngineParams`]): there is no default.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct TraceParams {
    /// Step length in mm.
    pub step_mm: f64,
    /// Longest line in mm.
    pub max_length_mm: f64,
}

impl TraceParams {
    /// Steps of `step_mm`, lines of at most `max_length_mm`.
    pub const fn new(step_mm: f64, max_length_mm: f64) -> TraceParams {
        TraceParams {
            step_mm,
            max_length_mm,
        }
    }
}

/// Traces from `start` along the field, returning the vertices (starting with `start`) and
/// why the line ended. Every vertex lies in the (closed) region: the last step is cut where it
/// meets the outline. `start_on_outline` says the start lies on the outline (a boundary
/// source), so touching it at the very start does not end the line.
pub fn trace<V: DirectionField + ?Sized>(
    region: &Region,
    field: &V,
    start: Point,
    start_on_outline: bool,
    params: &TraceParams,
) -> (Vec<Point>, EndReason) {
    trace_to(region, field, start, start_on_outline, params, None)
}

/// A segment a lap ends on: the line stops where it next crosses `a -> b` moving along
/// `normal` (a unit normal of the segment), with [`EndReason::Loop`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Cut {
    pub(crate) a: Point,
    pub(crate) b: Point,
    pub(crate) normal: Vector,
}

/// [`trace`], also stopping on `cut` after the first few steps.
pub(crate) fn trace_to<V: DirectionField + ?Sized>(
    region: &Region,
    field: &V,
    start: Point,
    start_on_outline: bool,
    params: &TraceParams,
    cut: Option<&Cut>,
) -> (Vec<Point>, EndReason) {
    let h = params.step_mm;
    let mut pts = vec![start];
    let mut p = start;
    let mut travelled = 0.0;
    let Some(v0) = field.direction(start) else {
        return (pts, EndReason::Undefined);
    };
    let mut v = v0;
    loop {
        // RK2, midpoint rule. Off the field's support the midpoint falls back to Euler.
        let mid = p + v * (0.5 * h);
        let vm = field.direction(mid).unwrap_or(v);
        let mut q = p + vm * h;
        let step = (q - p).norm();
        let mut end = None;
        if let Some(hit) = region.clip_step(p, q) {
            let ignore = start_on_outline && pts.len() == 1 && hit.t * step <= 1e-9 * (1.0 + h);
            if !ignore {
                q = hit.at.point;
                end = Some(EndReason::Outline);
            } else if !region.contains(q) {
                // Leaving straight away from a boundary source: the flow does not enter here.
                return (pts, EndReason::Outline);
            }
        }
        // Back on the cut a lap started from, going the same way round.
        if let Some(cut) = cut
            && travelled > 4.0 * h
            && (q - p).dot(&cut.normal) > 0.0
            && let Some((s, _)) = segment_intersection(p, q, cut.a, cut.b)
        {
            let c = p + (q - p) * s;
            if (c - p).norm() > 0.0 {
                pts.push(c);
            }
            return (pts, EndReason::Loop);
        }
        // Closed flow: the step passes by the start again after a real lap.
        if cut.is_none() && end.is_none() && travelled > 8.0 * h {
            let (_, c) = closest_on_segment(start, p, q);
            if (c - start).norm() < 0.5 * h && vm.dot(&v0) > 0.5 {
                // Stop where the step passes the start, so the last segment still follows
                // the field; the gap to the first vertex is under half a step.
                if (c - p).norm() > 0.0 {
                    pts.push(c);
                }
                return (pts, EndReason::Loop);
            }
        }
        let d = (q - p).norm();
        if d > 0.0 {
            pts.push(q);
            travelled += d;
        }
        if let Some(e) = end {
            return (pts, e);
        }
        if travelled >= params.max_length_mm {
            return (pts, EndReason::MaxLength);
        }
        p = q;
        match field.direction(p) {
            Some(w) => v = w,
            None => return (pts, EndReason::Undefined),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::{Vector, pt};

    fn square(s: f64) -> Region {
        Region::new(vec![pt(0.0, 0.0), pt(s, 0.0), pt(s, s), pt(0.0, s)]).unwrap()
    }

    #[test]
    fn stops_exactly_on_the_outline() {
        let r = square(10.0);
        let f = |_: Point| Some(Vector::new(1.0, 0.0));
        let p = TraceParams {
            step_mm: 0.3,
            max_length_mm: 100.0,
        };
        let (pts, end) = trace(&r, &f, pt(1.0, 5.0), false, &p);
        assert_eq!(end, EndReason::Outline);
        assert_eq!(*pts.last().unwrap(), pt(10.0, 5.0));
        assert!(pts.iter().all(|&q| r.contains(q)));
        // From a boundary source on the left edge.
        let (pts, end) = trace(&r, &f, pt(0.0, 5.0), true, &p);
        assert_eq!(end, EndReason::Outline);
        assert_eq!(pts[0], pt(0.0, 5.0));
        assert_eq!(*pts.last().unwrap(), pt(10.0, 5.0));
    }

    #[test]
    fn closes_loops_and_respects_limits() {
        let r = square(20.0);
        let c = pt(10.0, 10.0);
        let f = move |p: Point| {
            let d = p - c;
            (d.norm() > 1e-9).then(|| Vector::new(-d.y, d.x) / d.norm())
        };
        let p = TraceParams {
            step_mm: 0.1,
            max_length_mm: 1000.0,
        };
        let (pts, end) = trace(&r, &f, pt(15.0, 10.0), false, &p);
        assert_eq!(end, EndReason::Loop);
        let len: f64 = pts.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        assert!(
            (len - 2.0 * std::f64::consts::PI * 5.0).abs() < 0.2,
            "{len}"
        );
        let short = TraceParams {
            step_mm: 0.1,
            max_length_mm: 3.0,
        };
        let (_, end) = trace(&r, &f, pt(15.0, 10.0), false, &short);
        assert_eq!(end, EndReason::MaxLength);
        let undefined = |p: Point| (p.x < 5.0).then(|| Vector::new(1.0, 0.0));
        let (pts, end) = trace(&r, &undefined, pt(1.0, 1.0), false, &p);
        assert_eq!(end, EndReason::Undefined);
        assert!(pts.last().unwrap().x >= 4.9);
    }
}
