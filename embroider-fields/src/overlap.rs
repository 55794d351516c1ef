//! Checks of a design against itself and its image: regions that overlap (sewn twice) and
//! regions reaching outside the image (the design's size is the regions' bounding box, so
//! one stray vertex shrinks everything else).
//!
//! Both are warnings, not errors: overlapping outlines can be intended (a patch sewn on top
//! of its surround), and a region may run off a cropped photograph.

use std::fmt;

use embroider_core::{BBox, Point, Region};

use crate::labelme::LabelmeDesign;

/// Row spacing, in mm, of the scanlines that measure overlaps: a quarter of a millimetre,
/// below the default thread width of 0.4 mm (finer for small designs, see
/// `MIN_OVERLAP_ROWS`).
pub const OVERLAP_ROW_MM: f64 = 0.25;

/// At least this many scanlines over the whole design, so small designs (a 10 mm badge)
/// are measured finer than `OVERLAP_ROW_MM`.
pub const MIN_OVERLAP_ROWS: usize = 1024;

/// At most this many scanlines over the whole design (the spacing grows beyond
/// `OVERLAP_ROW_MM` for designs over 1 m tall), so the cost is bounded by the total number
/// of outline vertices times this.
pub const MAX_OVERLAP_ROWS: usize = 4096;

/// Overlaps smaller than this share of the smaller region are not reported: neighbouring
/// outlines drawn by hand always overlap a little along their common border (the built-in
/// demo's leaf tip runs 1.1 % into its disc).
pub const MIN_OVERLAP_SHARE: f64 = 0.02;

/// Parts outside the image smaller than this share of the region are not reported (a
/// vertex placed a pixel beyond the border).
pub const MIN_OUTSIDE_SHARE: f64 = 0.01;

/// Two regions whose outlines overlap: the common part is sewn twice.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionOverlap {
    /// The label of the first region (lower number).
    pub first: String,
    /// The label of the second region.
    pub second: String,
    /// The area they share, in mm^2 (measured on scanlines, see [`LabelmeDesign::overlaps`]).
    pub area_mm2: f64,
    /// That area as a share of the smaller region, 0 to 1.
    pub share_of_smaller: f64,
}

impl fmt::Display for RegionOverlap {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} and {} overlap by {:.1} mm^2 ({:.0} % of the smaller); the overlap is sewn twice",
            self.first,
            self.second,
            self.area_mm2,
            100.0 * self.share_of_smaller
        )
    }
}

/// A region partly outside the image.
#[derive(Debug, Clone, PartialEq)]
pub struct OutsideImage {
    /// The region's label.
    pub label: String,
    /// The part of its area outside the image, 0 to 1.
    pub share: f64,
    /// That part in mm^2.
    pub area_mm2: f64,
    /// The image's size in pixels.
    pub image_px: (u32, u32),
}

impl fmt::Display for OutsideImage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: {:.0} % of its area ({:.1} mm^2) lies outside the {} x {} px image; the design's size is the regions' bounding box",
            self.label,
            100.0 * self.share,
            self.area_mm2,
            self.image_px.0,
            self.image_px.1
        )
    }
}

impl LabelmeDesign {
    /// Pairs of regions that overlap by at least [`MIN_OVERLAP_SHARE`] of the smaller one,
    /// in region order.
    ///
    /// Areas are measured on horizontal scanlines [`OVERLAP_ROW_MM`] apart (at least
    /// [`MIN_OVERLAP_ROWS`] and at most [`MAX_OVERLAP_ROWS`] over the design), exactly along each line: the error is of the
    /// order of the row spacing times the overlap's outline length. Each region's spans are
    /// found once; pairs whose bounding boxes do not overlap are skipped.
    pub fn overlaps(&self) -> Vec<RegionOverlap> {
        let Some(bbox) = self.bbox() else {
            return Vec::new();
        };
        let height = bbox.max.y - bbox.min.y;
        let rows =
            ((height / OVERLAP_ROW_MM).ceil() as usize).clamp(MIN_OVERLAP_ROWS, MAX_OVERLAP_ROWS);
        let dy = height / rows as f64;
        let grid = Rows {
            y0: bbox.min.y,
            dy,
            rows,
        };
        let spans: Vec<RegionSpans> = self
            .regions
            .iter()
            .map(|r| RegionSpans::of(&r.region, &grid))
            .collect();
        let boxes: Vec<BBox> = self.regions.iter().map(|r| r.region.bbox()).collect();
        let mut out = Vec::new();
        for i in 0..self.regions.len() {
            for j in i + 1..self.regions.len() {
                let (a, b) = (&boxes[i], &boxes[j]);
                if a.max.x <= b.min.x
                    || b.max.x <= a.min.x
                    || a.max.y <= b.min.y
                    || b.max.y <= a.min.y
                {
                    continue;
                }
                let area = spans[i].common_length(&spans[j]) * dy;
                let smaller = self.regions[i]
                    .region
                    .area()
                    .min(self.regions[j].region.area());
                let share = if smaller > 0.0 { area / smaller } else { 0.0 };
                if area > 0.0 && share >= MIN_OVERLAP_SHARE {
                    out.push(RegionOverlap {
                        first: self.regions[i].label.clone(),
                        second: self.regions[j].label.clone(),
                        area_mm2: area,
                        share_of_smaller: share.min(1.0),
                    });
                }
            }
        }
        out
    }

    /// Regions with at least [`MIN_OUTSIDE_SHARE`] of their area outside an image of
    /// `width` x `height` pixels (the outline is clipped exactly to the image rectangle).
    pub fn outside_image(&self, width: u32, height: u32) -> Vec<OutsideImage> {
        let (w, h) = (f64::from(width), f64::from(height));
        let mm2_per_px2 = self.transform.mm_per_px * self.transform.mm_per_px;
        self.regions
            .iter()
            .filter_map(|r| {
                // Holes lie inside the outline and apart, so their areas subtract, clipped
                // or not.
                let (mut total, mut inside) = (0.0, 0.0);
                for (k, ring) in r.region.rings().enumerate() {
                    let px: Vec<Point> = ring.iter().map(|&p| self.transform.to_px(p)).collect();
                    let sign = if k == 0 { 1.0 } else { -1.0 };
                    total += sign * polygon_area(&px);
                    inside += sign * polygon_area(&clip_to_rect(px, w, h));
                }
                if total <= 0.0 {
                    return None;
                }
                let outside = (total - inside).max(0.0);
                let share = outside / total;
                (share >= MIN_OUTSIDE_SHARE).then(|| OutsideImage {
                    label: r.label.clone(),
                    share: share.min(1.0),
                    area_mm2: outside * mm2_per_px2,
                    image_px: (width, height),
                })
            })
            .collect()
    }
}

/// Horizontal scanlines at `y0 + (k + 1/2) dy`, `k < rows`.
struct Rows {
    y0: f64,
    dy: f64,
    rows: usize,
}

/// A region's inside intervals on the scanlines its bounding box covers.
struct RegionSpans {
    /// Index of the first scanline in `spans`.
    first: usize,
    /// Per scanline, sorted disjoint `(x0, x1)` intervals inside the region.
    spans: Vec<Vec<(f64, f64)>>,
}

impl RegionSpans {
    fn of(region: &Region, grid: &Rows) -> RegionSpans {
        let b = region.bbox();
        let row = |y: f64| ((y - grid.y0) / grid.dy - 0.5).max(0.0);
        let first = (row(b.min.y).ceil() as usize).min(grid.rows);
        let last = (row(b.max.y).floor() as usize + 1)
            .min(grid.rows)
            .max(first);
        let mut xs = Vec::new();
        let spans = (first..last)
            .map(|k| {
                let y = grid.y0 + (k as f64 + 0.5) * grid.dy;
                xs.clear();
                for (p, q) in region.edges() {
                    if (p.y > y) != (q.y > y) {
                        xs.push(p.x + (y - p.y) * (q.x - p.x) / (q.y - p.y));
                    }
                }
                xs.sort_by(f64::total_cmp);
                xs.chunks_exact(2).map(|c| (c[0], c[1])).collect()
            })
            .collect();
        RegionSpans { first, spans }
    }

    fn row(&self, k: usize) -> &[(f64, f64)] {
        k.checked_sub(self.first)
            .and_then(|i| self.spans.get(i))
            .map_or(&[], Vec::as_slice)
    }

    /// Total length of the intervals both regions have inside, over all scanlines.
    fn common_length(&self, other: &RegionSpans) -> f64 {
        let from = self.first.max(other.first);
        let to = (self.first + self.spans.len()).min(other.first + other.spans.len());
        (from..to)
            .map(|k| {
                let (a, b) = (self.row(k), other.row(k));
                let (mut i, mut j, mut len) = (0, 0, 0.0);
                while i < a.len() && j < b.len() {
                    let lo = a[i].0.max(b[j].0);
                    let hi = a[i].1.min(b[j].1);
                    if hi > lo {
                        len += hi - lo;
                    }
                    if a[i].1 < b[j].1 {
                        i += 1;
                    } else {
                        j += 1;
                    }
                }
                len
            })
            .sum()
    }
}

/// Unsigned shoelace area.
fn polygon_area(p: &[Point]) -> f64 {
    let n = p.len();
    let twice: f64 = (0..n)
        .map(|i| {
            let (a, b) = (p[i], p[(i + 1) % n]);
            a.x * b.y - b.x * a.y
        })
        .sum();
    twice.abs() / 2.0
}

/// Sutherland-Hodgman clipping to `[0, w] x [0, h]`. The clip window is convex, so the
/// result's area is exact for any simple polygon (a concave one may come back with
/// zero-width bridges along the border, which add no area).
fn clip_to_rect(mut poly: Vec<Point>, w: f64, h: f64) -> Vec<Point> {
    // Each side as (inside test, intersection of segment a-b with the side's line).
    type Side = (
        fn(Point, f64, f64) -> bool,
        fn(Point, Point, f64, f64) -> Point,
    );
    let sides: [Side; 4] = [
        (|p, _, _| p.x >= 0.0, |a, b, _, _| cut_x(a, b, 0.0)),
        (|p, w, _| p.x <= w, |a, b, w, _| cut_x(a, b, w)),
        (|p, _, _| p.y >= 0.0, |a, b, _, _| cut_y(a, b, 0.0)),
        (|p, _, h| p.y <= h, |a, b, _, h| cut_y(a, b, h)),
    ];
    for (inside, cut) in sides {
        if poly.is_empty() {
            break;
        }
        let mut out = Vec::with_capacity(poly.len() + 4);
        for i in 0..poly.len() {
            let cur = poly[i];
            let prev = poly[(i + poly.len() - 1) % poly.len()];
            match (inside(prev, w, h), inside(cur, w, h)) {
                (true, true) => out.push(cur),
                (true, false) => out.push(cut(prev, cur, w, h)),
                (false, true) => {
                    out.push(cut(prev, cur, w, h));
                    out.push(cur);
                }
                (false, false) => {}
            }
        }
        poly = out;
    }
    poly
}

fn cut_x(a: Point, b: Point, x: f64) -> Point {
    let t = (x - a.x) / (b.x - a.x);
    embroider_core::pt(x, a.y + t * (b.y - a.y))
}

fn cut_y(a: Point, b: Point, y: f64) -> Point {
    let t = (y - a.y) / (b.y - a.y);
    embroider_core::pt(a.x + t * (b.x - a.x), y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use embroider_core::pt;

    fn square(x: f64, y: f64, s: f64) -> Vec<Point> {
        vec![pt(x, y), pt(x + s, y), pt(x + s, y + s), pt(x, y + s)]
    }

    #[test]
    fn clipping_measures_the_part_inside() {
        let inside = polygon_area(&clip_to_rect(square(-5.0, -5.0, 10.0), 100.0, 100.0));
        assert!((inside - 25.0).abs() < 1e-9, "{inside}");
        let all = polygon_area(&clip_to_rect(square(10.0, 10.0, 10.0), 100.0, 100.0));
        assert!((all - 100.0).abs() < 1e-9);
        assert!(clip_to_rect(square(200.0, 0.0, 10.0), 100.0, 100.0).len() < 3);
        // A concave L half outside on the right.
        let l = vec![
            pt(50.0, 0.0),
            pt(150.0, 0.0),
            pt(150.0, 10.0),
            pt(60.0, 10.0),
            pt(60.0, 50.0),
            pt(50.0, 50.0),
        ];
        let a = polygon_area(&clip_to_rect(l, 100.0, 100.0));
        assert!((a - (500.0 + 400.0)).abs() < 1e-9, "{a}");
    }

    #[test]
    fn spans_intersect() {
        let grid = Rows {
            y0: 0.0,
            dy: 0.25,
            rows: 80,
        };
        let a = RegionSpans::of(&Region::new(square(0.0, 0.0, 10.0)).unwrap(), &grid);
        let b = RegionSpans::of(&Region::new(square(5.0, 5.0, 10.0)).unwrap(), &grid);
        let area = a.common_length(&b) * grid.dy;
        assert!((area - 25.0).abs() < 1e-9, "{area}");
        assert!((a.common_length(&a) * grid.dy - 100.0).abs() < 1e-9);
    }

    #[test]
    fn spans_leave_out_holes() {
        let grid = Rows {
            y0: 0.0,
            dy: 0.25,
            rows: 160,
        };
        let ring = Region::with_holes(square(0.0, 0.0, 40.0), vec![square(10.0, 10.0, 20.0)]);
        let ring = RegionSpans::of(&ring.unwrap(), &grid);
        let area = |r: &RegionSpans, s: &RegionSpans| r.common_length(s) * grid.dy;
        assert!((area(&ring, &ring) - 1200.0).abs() < 1e-9);
        // A region inside the hole shares nothing with the ring; one over the hole's edge
        // shares only the part outside the hole.
        let island = RegionSpans::of(&Region::new(square(12.0, 12.0, 16.0)).unwrap(), &grid);
        assert_eq!(area(&ring, &island), 0.0);
        let across = RegionSpans::of(&Region::new(square(20.0, 0.0, 20.0)).unwrap(), &grid);
        assert!((area(&ring, &across) - 300.0).abs() < 1e-9);
    }
}
