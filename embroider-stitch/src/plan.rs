//! Stitch planning: from a continuous path to needle points, and layers into a [`Design`].
//!
//! The paper adds "a stitch every time an edge is traversed" (section 3.5); real machines
//! need more care (see `docs/stitching.md`): stitches between a minimum and a maximum length,
//! chords that follow the path within a tolerance, needle points at sharp turns so the thread
//! turns there, and lock stitches where the thread starts and ends.

use embroider_core::Point;
use embroider_core::Thread;
use embroider_core::internals::{require_positive, require_range};

use crate::error::check_finite;
use crate::{Command, Design, Error};

/// Parameters of [`plan_stitches`].
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct PlanParams {
    /// Longest stitch, in mm. Default: 3 mm (Ink/Stitch's fill default; running stitches of
    /// 2 to 4 mm are usual, over about 7 mm they snag).
    pub max_stitch_mm: f64,
    /// Shortest stitch, in mm: shorter ones are merged into their neighbours. Default: 0.5 mm
    /// (stitches under about 0.3 mm break the thread and nest).
    pub min_stitch_mm: f64,
    /// Shortest stitch allowed into or out of a kept sharp corner, in mm, so the thread
    /// follows a short connector (0.4 mm between lines at 2.5 lines/mm) instead of cutting
    /// across it. Must not exceed `min_stitch_mm`. Default: 0.45 mm: machine files round
    /// both ends of a stitch to 0.1 mm, which can shorten it by up to 0.14 mm, and nothing
    /// under 0.3 mm may reach a file.
    pub min_corner_stitch_mm: f64,
    /// Largest distance between a stitch (the chord between two needle points) and the path
    /// it replaces, in mm. Default: 0.1 mm (Ink/Stitch's running-stitch tolerance).
    pub tolerance_mm: f64,
    /// A path vertex where the direction turns by more than this, in degrees, is a sharp
    /// corner and becomes a needle point (the turn-around at the end of a doubled edge turns
    /// by 180). Default: 60 degrees.
    pub corner_angle_deg: f64,
    /// Number of lock stitches at the start (tie-in) and at the end (tie-off) of the path,
    /// sewn back and forth along it; 0 disables them. Default: 3.
    pub tie_stitches: usize,
    /// Length of each lock stitch along the path, in mm (shortened to a quarter of the path on
    /// short paths; no locks on a path shorter than `4 * min_corner_stitch_mm`).
    /// Default: 0.6 mm.
    pub tie_stitch_mm: f64,
}

impl Default for PlanParams {
    fn default() -> PlanParams {
        PlanParams::DEFAULT
    }
}

embroider_core::setters!(PlanParams {
    with_max_stitch_mm => max_stitch_mm: f64,
    with_min_stitch_mm => min_stitch_mm: f64,
    with_min_corner_stitch_mm => min_corner_stitch_mm: f64,
    with_tolerance_mm => tolerance_mm: f64,
    with_corner_angle_deg => corner_angle_deg: f64,
    with_tie_stitches => tie_stitches: usize,
    with_tie_stitch_mm => tie_stitch_mm: f64,
});

impl PlanParams {
    /// The defaults written on each field.
    pub const DEFAULT: PlanParams = PlanParams {
        max_stitch_mm: 3.0,
        min_stitch_mm: 0.5,
        min_corner_stitch_mm: 0.45,
        tolerance_mm: 0.1,
        corner_angle_deg: 60.0,
        tie_stitches: 3,
        tie_stitch_mm: 0.6,
    };

    /// Rejects NaN, zero and negative values, a minimum above the maximum and a corner
    /// minimum above the minimum.
    pub fn validate(&self) -> Result<(), Error> {
        require_positive("max_stitch_mm", self.max_stitch_mm)?;
        require_positive("tolerance_mm", self.tolerance_mm)?;
        require_positive("tie_stitch_mm", self.tie_stitch_mm)?;
        require_range(
            "min_stitch_mm",
            self.min_stitch_mm,
            0.0,
            self.max_stitch_mm / 2.0,
        )?;
        require_positive("min_stitch_mm", self.min_stitch_mm)?;
        require_range(
            "min_corner_stitch_mm",
            self.min_corner_stitch_mm,
            0.0,
            self.min_stitch_mm,
        )?;
        require_positive("min_corner_stitch_mm", self.min_corner_stitch_mm)?;
        require_range("corner_angle_deg", self.corner_angle_deg, 0.0, 180.0)?;
        require_range("tie_stitches", self.tie_stitches as f64, 0.0, 20.0)?;
        Ok(())
    }
}

/// The needle points of one continuous path (the first point is the first penetration).
///
/// Between the lock stitches, every stitch is at most `max_stitch_mm` and at least
/// `min_stitch_mm` long (`min_corner_stitch_mm` into or out of a sharp corner). No stitch,
/// locks included, is ever shorter than `min_corner_stitch_mm`: a path that cannot hold one
/// stitch that long (it never gets that far from its start) gives no needle points, as
/// does a path of fewer than two distinct points. Chords follow the path within
/// `tolerance_mm` wherever stitches of at least the minimum length allow it (a bend tighter
/// than that is cut across). The lock stitches go back and forth along the first and the
/// last `tie_stitch_mm` of the path; with an odd `tie_stitches` the running stitches start
/// and end at the far end of the locks, so the locks are sewn over once more.
pub fn plan_stitches(path: &[Point], params: &PlanParams) -> Result<Vec<Point>, Error> {
    params.validate()?;
    check_finite(0, path)?;
    let mut clean: Vec<Point> = Vec::with_capacity(path.len());
    for &p in path {
        if clean.last().is_none_or(|q: &Point| (p - q).norm() > 1e-9) {
            clean.push(p);
        }
    }
    if clean.len() < 2 {
        return Ok(Vec::new());
    }
    let line = Arclength::new(&clean);
    let total = line.total();
    let k = params.tie_stitches;
    let tie = params.tie_stitch_mm.min(total / 4.0);
    // Locks need their chords, not only their arclength, to clear the corner minimum (a
    // bend inside the first or last lock length shortens them).
    let ties = k > 0
        && tie >= params.min_corner_stitch_mm
        && (line.at(tie) - line.at(0.0)).norm() >= params.min_corner_stitch_mm
        && (line.at(total) - line.at(total - tie)).norm() >= params.min_corner_stitch_mm;
    let inset = if ties && k % 2 == 1 { tie } else { 0.0 };
    let run = line.sub(inset, total - inset);
    let main = plan_run(&run, params);

    let mut out = Vec::with_capacity(main.len() + 2 * k + 2);
    if ties {
        let (p0, q) = (line.at(0.0), line.at(tie));
        for i in 0..=k {
            out.push(if i % 2 == 0 { p0 } else { q });
        }
        out.extend_from_slice(&main[1..]);
        let (e, r) = (line.at(total), line.at(total - tie));
        for i in 0..k {
            // Odd k: the run ended at r, go e, r, e; even k: it ended at e, go r, e.
            let first = if k % 2 == 1 { e } else { r };
            let second = if k % 2 == 1 { r } else { e };
            out.push(if i % 2 == 0 { first } else { second });
        }
    } else {
        out = main;
    }
    Ok(enforce_floor(out, params))
}

/// The last word on short stitches, over the whole path, locks included: every stitch at
/// least the corner minimum, whatever the path (a corner kept on both sides of a tiny
/// excursion, a path shorter than one stitch, the junction of the locks and the running
/// stitches). A needle point closer than that to the last kept one is dropped, or slid
/// along the next stitch to the corner minimum when dropping it would make a stitch longer
/// than the maximum. The last point stays: the points before it are dropped while it is too
/// close to them (or the last of them slid back, as above); needle points that all lie
/// within the corner minimum of the first give none. The floor outranks the tolerance
/// (docs/stitching.md). Given stitches of at most the maximum, the stitches out are too:
/// a slid point is at least `max - floor >= floor` from the one before (`validate` keeps
/// `max >= 2 min >= 2 floor`).
fn enforce_floor(pts: Vec<Point>, params: &PlanParams) -> Vec<Point> {
    let r = params.min_corner_stitch_mm;
    let floor = r - 1e-12;
    let max = params.max_stitch_mm + 1e-12;
    let Some(&e) = pts.last() else {
        return pts;
    };
    let n = pts.len();
    let mut out: Vec<Point> = Vec::with_capacity(n);
    out.push(pts[0]);
    for i in 1..n.saturating_sub(1) {
        let last = out[out.len() - 1];
        let p = pts[i];
        if (p - last).norm() >= floor {
            out.push(p);
        } else if (pts[i + 1] - last).norm() > max {
            out.push(point_at_distance(p, pts[i + 1], last, r));
        }
    }
    loop {
        let last = out[out.len() - 1];
        if (e - last).norm() >= floor {
            out.push(e);
            return out;
        }
        out.pop();
        let Some(&before) = out.last() else {
            return out;
        };
        if (e - before).norm() > max {
            out.push(point_at_distance(last, before, e, r));
        }
    }
}

/// Cumulative arclength of a polyline without repeated points.
struct Arclength<'a> {
    points: &'a [Point],
    cum: Vec<f64>,
}

impl<'a> Arclength<'a> {
    fn new(points: &'a [Point]) -> Arclength<'a> {
        let mut cum = Vec::with_capacity(points.len());
        let mut acc = 0.0;
        cum.push(0.0);
        for w in points.windows(2) {
            acc += (w[1] - w[0]).norm();
            cum.push(acc);
        }
        Arclength { points, cum }
    }

    fn total(&self) -> f64 {
        *self.cum.last().unwrap_or(&0.0)
    }

    /// The point at arclength `s` (clamped to the path).
    fn at(&self, s: f64) -> Point {
        let n = self.points.len();
        if n == 1 || s <= 0.0 {
            return self.points[0];
        }
        let i = self.cum.partition_point(|&c| c <= s).clamp(1, n - 1);
        let (a, b) = (self.points[i - 1], self.points[i]);
        let len = self.cum[i] - self.cum[i - 1];
        let t = if len > 0.0 {
            ((s - self.cum[i - 1]) / len).clamp(0.0, 1.0)
        } else {
            0.0
        };
        a + (b - a) * t
    }

    /// The part of the path between arclengths `s0` and `s1`.
    fn sub(&self, s0: f64, s1: f64) -> Vec<Point> {
        let mut out = vec![self.at(s0)];
        let lo = self.cum.partition_point(|&c| c <= s0);
        let hi = self.cum.partition_point(|&c| c < s1);
        out.extend_from_slice(&self.points[lo..hi.max(lo)]);
        let end = self.at(s1);
        if out.last().is_none_or(|q| (end - q).norm() > 1e-9) {
            out.push(end);
        }
        out
    }

    /// The path vertex strictly between arclengths `sa` and `sb` farthest from the chord:
    /// its distance and arclength (the first one on ties), or `None` without such vertex.
    fn farthest(&self, sa: f64, sb: f64) -> Option<(f64, f64)> {
        let (a, b) = (self.at(sa), self.at(sb));
        let lo = self.cum.partition_point(|&c| c <= sa);
        let hi = self.cum.partition_point(|&c| c < sb);
        let mut best: Option<(f64, f64)> = None;
        for i in lo..hi.max(lo) {
            let p = self.points[i];
            let d = (p - embroider_core::closest_on_segment(p, a, b).1).norm();
            if best.is_none_or(|(bd, _)| d > bd) {
                best = Some((d, self.cum[i]));
            }
        }
        best
    }
}

/// Needle points along one path without locks.
fn plan_run(points: &[Point], params: &PlanParams) -> Vec<Point> {
    if points.len() < 2 {
        return points.to_vec();
    }
    let line = Arclength::new(points);
    let m = points.len();
    let total = line.total();
    let cos_corner = params.corner_angle_deg.to_radians().cos();
    let floor = params.min_corner_stitch_mm;

    // Sharp corners, kept when the stitches into and out of them reach the corner minimum;
    // and kinks, vertices turning so much that a stitch of the minimum length across them
    // would stray beyond the tolerance (turn above 2 asin(tolerance / min)), kept as plain
    // needle points when the stitches to them reach the minimum.
    let kink = (params.tolerance_mm / params.min_stitch_mm).min(1.0).asin() * 2.0;
    let cos_kink = kink.cos();
    let mut keys: Vec<(usize, bool)> = vec![(0, false)];
    for i in 1..m - 1 {
        let (u, v) = (points[i] - points[i - 1], points[i + 1] - points[i]);
        let turn_cos = u.dot(&v) / (u.norm() * v.norm());
        let (prev, prev_corner) = keys[keys.len() - 1];
        let from_prev = line.cum[i] - line.cum[prev];
        let to_end = total - line.cum[i];
        if turn_cos < cos_corner && from_prev >= floor && to_end >= floor {
            keys.push((i, true));
        } else if turn_cos < cos_kink
            && from_prev
                >= if prev_corner {
                    floor
                } else {
                    params.min_stitch_mm
                }
            && to_end >= params.min_stitch_mm
        {
            keys.push((i, false));
        }
    }
    keys.push((m - 1, false));

    // Even arclength steps of at most max_stitch_mm per section between corners.
    let mut samples: Vec<(f64, bool)> = vec![(0.0, false)];
    for w in keys.windows(2) {
        let (sa, sb) = (line.cum[w[0].0], line.cum[w[1].0]);
        let n = ((sb - sa) / params.max_stitch_mm).ceil().max(1.0) as usize;
        for i in 1..n {
            samples.push((sa + (sb - sa) * i as f64 / n as f64, false));
        }
        samples.push((sb, w[1].1));
    }

    // Halve stitches that stray from the path while the halves stay long enough.
    let mut refined: Vec<(f64, bool)> = vec![samples[0]];
    for w in samples.windows(2) {
        refine(&line, w[0].0, w[1].0, params, &mut refined, w[1].1);
    }
    let pts: Vec<(Point, bool)> = refined.iter().map(|&(s, c)| (line.at(s), c)).collect();
    merge_short(&pts, params)
}

/// Appends the needle points after arclength `sa` up to `sb`, splitting a stitch that strays
/// more than the tolerance from the path: at the path vertex farthest from the chord (as
/// Douglas-Peucker does, so the new chords pass through it) or, when that would make a
/// stitch shorter than the minimum, at the middle.
fn refine(
    line: &Arclength<'_>,
    sa: f64,
    sb: f64,
    params: &PlanParams,
    out: &mut Vec<(f64, bool)>,
    corner: bool,
) {
    let (a, b) = (line.at(sa), line.at(sb));
    let min = params.min_stitch_mm;
    if let Some((dev, sv)) = line.farthest(sa, sb)
        && dev > params.tolerance_mm
    {
        let long_enough = |s: f64| {
            let m = line.at(s);
            (m - a).norm() >= min && (b - m).norm() >= min
        };
        // Each split either removes an interior vertex or halves the stitch, and halves of at
        // least the minimum length bound the halving: the recursion ends.
        let split = [sv, (sa + sb) / 2.0].into_iter().find(|&s| long_enough(s));
        if let Some(s) = split {
            refine(line, sa, s, params, out, false);
            refine(line, s, sb, params, out, corner);
            return;
        }
    }
    out.push((sb, corner));
}

/// Drops or moves needle points so that no stitch is shorter than the minimum (the corner
/// minimum next to a kept corner) and none longer than the maximum; see [`plan_stitches`].
fn merge_short(pts: &[(Point, bool)], params: &PlanParams) -> Vec<Point> {
    let (min, floor, max) = (
        params.min_stitch_mm,
        params.min_corner_stitch_mm,
        params.max_stitch_mm,
    );
    let n = pts.len();
    let mut kept: Vec<(Point, bool)> = vec![pts[0]];
    for i in 1..n.saturating_sub(1) {
        let (p, corner) = pts[i];
        let last = kept[kept.len() - 1];
        let thr = if corner || last.1 { floor } else { min };
        if (p - last.0).norm() >= thr {
            kept.push((p, corner));
            continue;
        }
        let next = pts[i + 1].0;
        if (next - last.0).norm() <= max {
            continue;
        }
        // Dropping p would make the next stitch too long: move p towards the next point
        // until the stitch from the last kept point is just long enough.
        kept.push((point_at_distance(p, next, last.0, thr), false));
    }
    let (e, _) = pts[n - 1];
    let last = kept[kept.len() - 1];
    let thr = if last.1 { floor } else { min };
    if kept.len() >= 2 && (e - last.0).norm() < thr {
        let before = kept[kept.len() - 2].0;
        if (e - before).norm() <= max {
            kept.pop();
        } else {
            let k = kept.len() - 1;
            kept[k] = (point_at_distance(last.0, before, e, thr), false);
        }
    }
    kept.push((e, false));
    kept.into_iter().map(|(p, _)| p).collect()
}

/// The point `x` on segment `u`-`v` with `|x - c| = r`, for `|u - c| < r <= |v - c|`.
fn point_at_distance(u: Point, v: Point, c: Point, r: f64) -> Point {
    let d = v - u;
    let a = d.norm_squared();
    if a == 0.0 {
        return v;
    }
    let w = u - c;
    let b = w.dot(&d);
    let k = w.norm_squared() - r * r;
    let t = ((-b + (b * b - a * k).max(0.0).sqrt()) / a).clamp(0.0, 1.0);
    u + d * t
}

/// Parameters of [`add_layer`].
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct LayerParams {
    /// A travel between layers of the same thread longer than this, in mm, is cut (trim
    /// before the jump); shorter travels stay jumps that later stitches cover. Default: 2 mm
    /// (our choice: a float longer than a stitch is visible, and JEF readers already treat
    /// jumps over 3 mm as trims).
    pub trim_threshold_mm: f64,
}

impl LayerParams {
    /// The defaults written on each field.
    pub const DEFAULT: LayerParams = LayerParams {
        trim_threshold_mm: 2.0,
    };
}

impl Default for LayerParams {
    fn default() -> LayerParams {
        LayerParams::DEFAULT
    }
}

embroider_core::setters!(LayerParams {
    with_trim_threshold_mm => trim_threshold_mm: f64,
});

impl LayerParams {
    /// Rejects NaN, zero and negative values.
    pub fn validate(&self) -> Result<(), Error> {
        require_positive("trim_threshold_mm", self.trim_threshold_mm)?;
        Ok(())
    }
}

/// Appends one layer, sewn with `thread`, to `design`: the needle points of one continuous
/// path (from [`plan_stitches`], locks included).
///
/// Before the layer: nothing for the first layer of a design (a jump from the origin to the
/// first needle point); a trim and a colour change when the thread differs from the
/// previous layer's; a trim when the travel from the previous layer's end is longer than
/// `trim_threshold_mm`; then a jump to the first needle point (the writers split long jumps).
/// A layer starting exactly where the previous one ended with the same thread continues
/// without a jump. No needle points add nothing. The stitches are exactly those between
/// the needle points (the first after a jump is a penetration, not a stitch), so a design
/// of [`plan_stitches`] layers has no stitch under `min_corner_stitch_mm`. The caller ends
/// the design with [`Design::end`].
pub fn add_layer(
    design: &mut Design,
    needle_points: &[Point],
    thread: &Thread,
    params: &LayerParams,
) -> Result<(), Error> {
    params.validate()?;
    let Some(&first) = needle_points.first() else {
        return Ok(());
    };
    check_finite(0, needle_points)?;
    let counts = design.counts();
    let started = design.stitches.iter().any(|s| s.command == Command::Stitch);
    let mut continue_here = false;
    if !started && counts.color_changes == 0 {
        design.threads = vec![thread.clone()];
    } else if design.threads.is_empty() {
        return Err(Error::ThreadCount {
            threads: 0,
            blocks: counts.color_blocks(),
        });
    } else if design.threads.last() != Some(thread) {
        design.trim();
        design.color_change();
        design.threads.push(thread.clone());
    } else {
        let gap = (design.position() - first).norm();
        if gap > params.trim_threshold_mm {
            design.trim();
        }
        continue_here = gap <= 1e-9;
    }
    let rest = if continue_here {
        &needle_points[1..]
    } else {
        design.jump_to(first);
        needle_points
    };
    for &p in rest {
        design.stitch_to(p);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use embroider_core::pt;

    fn no_ties() -> PlanParams {
        PlanParams {
            tie_stitches: 0,
            ..PlanParams::default()
        }
    }

    #[test]
    fn straight_line_is_split_evenly() {
        let s = plan_stitches(&[pt(0.0, 0.0), pt(10.0, 0.0)], &no_ties()).unwrap();
        assert_eq!(s.len(), 5);
        for w in s.windows(2) {
            assert!(((w[1] - w[0]).norm() - 2.5).abs() < 1e-12);
        }
    }

    #[test]
    fn turn_around_is_a_needle_point() {
        let s = plan_stitches(&[pt(0.0, 0.0), pt(4.0, 0.0), pt(0.0, 0.0)], &no_ties()).unwrap();
        assert!(s.contains(&pt(4.0, 0.0)));
        assert_eq!(s.first(), s.last());
    }

    #[test]
    fn short_connectors_are_followed_and_tiny_ones_cut() {
        // A 0.5 mm rung between two lines: kept (above the corner minimum, 0.45 mm).
        let p = [pt(0.0, 0.0), pt(3.0, 0.0), pt(3.0, 0.5), pt(0.0, 0.5)];
        let s = plan_stitches(&p, &no_ties()).unwrap();
        assert!(s.contains(&pt(3.0, 0.0)) && s.contains(&pt(3.0, 0.5)));
        // A 0.1 mm one: cut across, and no stitch under the corner minimum, so none under
        // 0.3 mm once a file rounds both ends to 0.1 mm.
        let p = [pt(0.0, 0.0), pt(3.0, 0.0), pt(3.0, 0.1), pt(0.0, 0.1)];
        let s = plan_stitches(&p, &no_ties()).unwrap();
        for w in s.windows(2) {
            assert!((w[1] - w[0]).norm() >= 0.45 - 1e-12, "{s:?}");
        }
    }

    #[test]
    fn kinks_become_needle_points() {
        // A 33 degree kink 2.4 mm along: the even split alone would put needle points 0.4 mm
        // before it and cut the kink by more than the tolerance.
        let p = [
            pt(0.0, 0.0),
            pt(-0.92, 0.0),
            pt(-2.385, 0.0),
            pt(-4.39, 1.29),
            pt(-5.43, 1.96),
        ];
        let s = plan_stitches(&p, &no_ties()).unwrap();
        assert!(s.contains(&pt(-2.385, 0.0)), "{s:?}");
    }

    #[test]
    fn locks_go_back_and_forth() {
        let s = plan_stitches(&[pt(0.0, 0.0), pt(10.0, 0.0)], &PlanParams::default()).unwrap();
        assert_eq!(
            &s[..4],
            &[pt(0.0, 0.0), pt(0.6, 0.0), pt(0.0, 0.0), pt(0.6, 0.0)]
        );
        let n = s.len();
        assert_eq!(
            &s[n - 4..],
            &[pt(9.4, 0.0), pt(10.0, 0.0), pt(9.4, 0.0), pt(10.0, 0.0)]
        );
        // Even count: back to the start, running stitches from there.
        let p = PlanParams {
            tie_stitches: 2,
            ..PlanParams::default()
        };
        let s = plan_stitches(&[pt(0.0, 0.0), pt(10.0, 0.0)], &p).unwrap();
        assert_eq!(&s[..3], &[pt(0.0, 0.0), pt(0.6, 0.0), pt(0.0, 0.0)]);
        assert_eq!(s[s.len() - 1], pt(10.0, 0.0));
        assert_eq!(s[s.len() - 2], pt(9.4, 0.0));
    }

    #[test]
    fn degenerate_paths_and_bad_params() {
        assert!(
            plan_stitches(&[], &PlanParams::default())
                .unwrap()
                .is_empty()
        );
        let one = plan_stitches(&[pt(1.0, 1.0), pt(1.0, 1.0)], &PlanParams::default()).unwrap();
        assert!(one.is_empty());
        let bad = PlanParams {
            min_stitch_mm: 5.0,
            ..PlanParams::default()
        };
        assert!(plan_stitches(&[pt(0.0, 0.0), pt(1.0, 0.0)], &bad).is_err());
        assert!(plan_stitches(&[pt(f64::NAN, 0.0)], &PlanParams::default()).is_err());
    }

    /// The shortest stitch of a plan, or infinity without stitches.
    fn shortest(s: &[Point]) -> f64 {
        s.windows(2)
            .map(|w| (w[1] - w[0]).norm())
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn paths_too_short_for_one_stitch_give_none() {
        for params in [PlanParams::default(), no_ties()] {
            // Shorter than the corner minimum; an out-and-back and a closed loop whose
            // arclength is longer but that never get that far from their start.
            let short = [pt(0.0, 0.0), pt(0.3, 0.0)];
            let back = [pt(0.0, 0.0), pt(0.3, 0.0), pt(0.0, 0.0)];
            let r = 0.2;
            let lp: Vec<Point> = (0..=12)
                .map(|i| {
                    let t = f64::from(i) / 12.0 * std::f64::consts::TAU;
                    pt(r * t.cos() - r, r * t.sin())
                })
                .collect();
            for p in [&short[..], &back[..], &lp[..]] {
                assert!(plan_stitches(p, &params).unwrap().is_empty(), "{p:?}");
            }
            // Just long enough: one stitch.
            let s = plan_stitches(&[pt(0.0, 0.0), pt(0.46, 0.0)], &params).unwrap();
            assert_eq!(s, vec![pt(0.0, 0.0), pt(0.46, 0.0)]);
        }
    }

    #[test]
    fn no_short_stitch_between_the_locks_and_the_run() {
        // A 0.3 mm U-turn: the running stitches between the locks (0.575 mm each, a quarter
        // of the path) cross it in one 0.3 mm stitch; the floor pass drops its end, so the
        // run goes straight to the path's end and the tie-off follows.
        let p = [pt(0.0, 0.0), pt(1.0, 0.0), pt(1.0, 0.3), pt(0.0, 0.3)];
        let s = plan_stitches(&p, &PlanParams::default()).unwrap();
        assert!(shortest(&s) >= 0.45 - 1e-12, "{s:?}");
        assert_eq!((s[0], s[s.len() - 1]), (p[0], p[3]));
    }

    #[test]
    fn the_floor_slides_points_rather_than_make_long_stitches() {
        let params = no_ties();
        // A 0.2 mm stitch before a 3 mm one: dropping its end would make a 3.2 mm stitch.
        let pts = vec![pt(0.0, 0.0), pt(0.2, 0.0), pt(3.2, 0.0)];
        let s = enforce_floor(pts, &params);
        assert_eq!(s.len(), 3);
        assert!(((s[1] - s[0]).norm() - 0.45).abs() < 1e-9, "{s:?}");
        assert!(shortest(&s) >= 0.45 - 1e-9 && (s[2] - s[1]).norm() <= 3.0);
        // The same at the end: the point before the last slides back.
        let pts = vec![pt(0.0, 0.0), pt(3.0, 0.0), pt(3.2, 0.0)];
        let s = enforce_floor(pts, &params);
        assert_eq!(s.len(), 3);
        assert!(((s[2] - s[1]).norm() - 0.45).abs() < 1e-9, "{s:?}");
        assert!(shortest(&s) >= 0.45 - 1e-9 && (s[1] - s[0]).norm() <= 3.0);
        // Every point within the corner minimum of the first: nothing to sew.
        let pts = vec![pt(0.0, 0.0), pt(0.3, 0.0), pt(0.1, 0.2), pt(0.0, 0.1)];
        assert!(enforce_floor(pts, &params).is_empty());
    }

    #[test]
    fn layers_jump_trim_and_change_colour() {
        let red = embroider_core::Thread {
            brand: "custom".into(),
            code: "1".into(),
            name: "red".into(),
            rgb: [200, 0, 0],
        };
        let blue = embroider_core::Thread {
            rgb: [0, 0, 200],
            name: "blue".into(),
            ..red.clone()
        };
        let lp = LayerParams::default();
        let mut d = Design::new("t", vec![]);
        add_layer(&mut d, &[pt(0.0, 0.0), pt(2.0, 0.0)], &red, &lp).unwrap();
        // Close: a jump, no trim.
        add_layer(&mut d, &[pt(3.0, 0.0), pt(5.0, 0.0)], &red, &lp).unwrap();
        // Far: trim and jump.
        add_layer(&mut d, &[pt(20.0, 0.0), pt(22.0, 0.0)], &red, &lp).unwrap();
        // Other thread: trim, colour change, jump.
        add_layer(&mut d, &[pt(22.0, 0.0), pt(24.0, 0.0)], &blue, &lp).unwrap();
        // Same place, same thread: continues.
        add_layer(&mut d, &[pt(24.0, 0.0), pt(26.0, 0.0)], &blue, &lp).unwrap();
        d.end();
        let c = d.counts();
        assert_eq!((c.jumps, c.trims, c.color_changes), (4, 2, 1));
        assert_eq!(c.stitches, 9);
        assert_eq!(d.threads, vec![red, blue]);
        assert!(d.validate().is_ok());
    }
}
