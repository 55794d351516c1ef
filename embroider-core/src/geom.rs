//! Points, vectors, boxes and polylines in design millimetres (y down).

use nalgebra::{Point2, Vector2};

/// A position in design millimetres; x to the right, y down (image convention).
pub type Point = Point2<f64>;

/// A displacement or direction in design millimetres.
pub type Vector = Vector2<f64>;

/// The default thread width `b`, in mm: 0.4 mm, the usual width of a 40-weight embroidery
/// thread and the value of the authors' prototype (the paper leaves `b` a parameter). The
/// one default every crate's options use (engine, regulariser, pipeline, previews).
pub const DEFAULT_THREAD_WIDTH_MM: f64 = 0.4;

/// Shorthand for [`Point::new`].
#[inline]
pub fn pt(x: f64, y: f64) -> Point {
    Point::new(x, y)
}

/// The 2-D cross product `a.x * b.y - a.y * b.x` (positive when `b` turns counter-clockwise
/// from `a` in x-right/y-up terms; on screen, with y down, that is clockwise).
#[inline]
pub fn cross(a: Vector, b: Vector) -> f64 {
    a.x * b.y - a.y * b.x
}

/// `v` turned by +90 degrees in the mathematical sense: `(-v.y, v.x)`.
#[inline]
pub fn perp(v: Vector) -> Vector {
    Vector::new(-v.y, v.x)
}

/// An axis-aligned bounding box. `min <= max` on both axes for a non-empty box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BBox {
    /// Smallest x and y.
    pub min: Point,
    /// Largest x and y.
    pub max: Point,
}

impl BBox {
    /// The box spanned by two corners, in any order.
    pub fn new(a: Point, b: Point) -> BBox {
        BBox {
            min: pt(a.x.min(b.x), a.y.min(b.y)),
            max: pt(a.x.max(b.x), a.y.max(b.y)),
        }
    }

    /// The smallest box holding every point, or `None` for an empty iterator.
    pub fn from_points<'a>(points: impl IntoIterator<Item = &'a Point>) -> Option<BBox> {
        let mut it = points.into_iter();
        let first = *it.next()?;
        let mut b = BBox {
            min: first,
            max: first,
        };
        for p in it {
            b.include(*p);
        }
        Some(b)
    }

    /// Grows the box to hold `p`.
    pub fn include(&mut self, p: Point) {
        self.min.x = self.min.x.min(p.x);
        self.min.y = self.min.y.min(p.y);
        self.max.x = self.max.x.max(p.x);
        self.max.y = self.max.y.max(p.y);
    }

    /// The smallest box holding both boxes.
    pub fn union(&self, other: &BBox) -> BBox {
        BBox {
            min: pt(self.min.x.min(other.min.x), self.min.y.min(other.min.y)),
            max: pt(self.max.x.max(other.max.x), self.max.y.max(other.max.y)),
        }
    }

    /// The box grown by `margin` on every side.
    pub fn inflate(&self, margin: f64) -> BBox {
        BBox {
            min: pt(self.min.x - margin, self.min.y - margin),
            max: pt(self.max.x + margin, self.max.y + margin),
        }
    }

    /// Extent along x.
    pub fn width(&self) -> f64 {
        self.max.x - self.min.x
    }

    /// Extent along y.
    pub fn height(&self) -> f64 {
        self.max.y - self.min.y
    }

    /// The larger of width and height.
    pub fn longest_side(&self) -> f64 {
        self.width().max(self.height())
    }

    /// The centre point.
    pub fn center(&self) -> Point {
        nalgebra::center(&self.min, &self.max)
    }

    /// Whether `p` lies in the closed box.
    pub fn contains(&self, p: Point) -> bool {
        p.x >= self.min.x && p.x <= self.max.x && p.y >= self.min.y && p.y <= self.max.y
    }

    /// Whether the two closed boxes share a point.
    pub fn intersects(&self, other: &BBox) -> bool {
        self.min.x <= other.max.x
            && other.min.x <= self.max.x
            && self.min.y <= other.max.y
            && other.min.y <= self.max.y
    }
}

/// The point of segment `a`-`b` closest to `p`, as the parameter `t` in `[0, 1]` and the point.
pub fn closest_on_segment(p: Point, a: Point, b: Point) -> (f64, Point) {
    let ab = b - a;
    let len2 = ab.norm_squared();
    if len2 == 0.0 {
        return (0.0, a);
    }
    let t = ((p - a).dot(&ab) / len2).clamp(0.0, 1.0);
    (t, a + ab * t)
}

/// Where segments `p0`-`p1` and `q0`-`q1` cross, as parameters `(s, t)` along each (both in
/// `[0, 1]`). Parallel segments, collinear overlaps included, give `None`: callers that must
/// see overlaps test them separately.
pub fn segment_intersection(p0: Point, p1: Point, q0: Point, q1: Point) -> Option<(f64, f64)> {
    let r = p1 - p0;
    let s = q1 - q0;
    let denom = cross(r, s);
    if denom == 0.0 {
        return None;
    }
    let qp = q0 - p0;
    let t_p = cross(qp, s) / denom;
    let t_q = cross(qp, r) / denom;
    if (0.0..=1.0).contains(&t_p) && (0.0..=1.0).contains(&t_q) {
        Some((t_p, t_q))
    } else {
        None
    }
}

/// Orientation of the triangle `a`, `b`, `c`: twice its signed area.
#[inline]
pub fn orient(a: Point, b: Point, c: Point) -> f64 {
    cross(b - a, c - a)
}

/// The closest point of a polyline to a query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PolylineProjection {
    /// The closest point.
    pub point: Point,
    /// Index of the segment `points[segment]`-`points[segment + 1]` holding it.
    pub segment: usize,
    /// Parameter along that segment, in `[0, 1]`.
    pub t: f64,
    /// Distance from the query point, in mm.
    pub distance: f64,
}

/// An open polyline in design millimetres.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Polyline {
    /// The vertices, in order.
    pub points: Vec<Point>,
}

impl Polyline {
    /// A polyline through `points`.
    pub fn new(points: Vec<Point>) -> Polyline {
        Polyline { points }
    }

    /// Number of vertices.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether the polyline has no vertex.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The segments as `(start, end)` pairs.
    pub fn segments(&self) -> impl Iterator<Item = (Point, Point)> + '_ {
        self.points.windows(2).map(|w| (w[0], w[1]))
    }

    /// Total length in mm.
    pub fn length(&self) -> f64 {
        self.segments().map(|(a, b)| (b - a).norm()).sum()
    }

    /// The bounding box, or `None` when empty.
    pub fn bbox(&self) -> Option<BBox> {
        BBox::from_points(&self.points)
    }

    /// The closest point to `p`, or `None` for an empty polyline. A single vertex counts as
    /// a degenerate segment 0.
    pub fn project(&self, p: Point) -> Option<PolylineProjection> {
        match self.points.len() {
            0 => None,
            1 => Some(PolylineProjection {
                point: self.points[0],
                segment: 0,
                t: 0.0,
                distance: (p - self.points[0]).norm(),
            }),
            _ => {
                let mut best: Option<PolylineProjection> = None;
                for (i, (a, b)) in self.segments().enumerate() {
                    let (t, q) = closest_on_segment(p, a, b);
                    let d = (p - q).norm();
                    if best.is_none_or(|b| d < b.distance) {
                        best = Some(PolylineProjection {
                            point: q,
                            segment: i,
                            t,
                            distance: d,
                        });
                    }
                }
                best
            }
        }
    }

    /// Vertices at most `spacing` mm apart along the same path: every original vertex is kept
    /// and long segments get evenly spaced extra vertices.
    ///
    /// # Panics
    /// Never; a non-positive or NaN `spacing` returns a copy.
    pub fn densify(&self, spacing: f64) -> Polyline {
        if !(spacing > 0.0) || self.points.len() < 2 {
            return self.clone();
        }
        let mut out = Vec::with_capacity(self.points.len());
        out.push(self.points[0]);
        for (a, b) in self.segments() {
            let n = ((b - a).norm() / spacing).ceil().max(1.0) as usize;
            for k in 1..=n {
                out.push(a + (b - a) * (k as f64 / n as f64));
            }
        }
        Polyline { points: out }
    }

    /// The polyline resampled at (nearly) uniform arclength: `ceil(length / spacing)` segments
    /// of equal length, first and last vertex kept.
    pub fn resample(&self, spacing: f64) -> Polyline {
        let total = self.length();
        if !(spacing > 0.0) || self.points.len() < 2 || total == 0.0 {
            return self.clone();
        }
        let n = (total / spacing).ceil().max(1.0) as usize;
        let step = total / n as f64;
        let mut out = Vec::with_capacity(n + 1);
        out.push(self.points[0]);
        let mut seg = 0;
        let mut seg_start = 0.0;
        let mut seg_len = (self.points[1] - self.points[0]).norm();
        for k in 1..n {
            let s = k as f64 * step;
            while seg_start + seg_len < s && seg + 2 < self.points.len() {
                seg_start += seg_len;
                seg += 1;
                seg_len = (self.points[seg + 1] - self.points[seg]).norm();
            }
            let t = if seg_len > 0.0 {
                ((s - seg_start) / seg_len).clamp(0.0, 1.0)
            } else {
                0.0
            };
            out.push(self.points[seg] + (self.points[seg + 1] - self.points[seg]) * t);
        }
        out.push(*self.points.last().expect("at least two points"));
        Polyline { points: out }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_crossing() {
        let r = segment_intersection(pt(0.0, 0.0), pt(2.0, 2.0), pt(0.0, 2.0), pt(2.0, 0.0));
        let (s, t) = r.unwrap();
        assert!((s - 0.5).abs() < 1e-12 && (t - 0.5).abs() < 1e-12);
        assert!(
            segment_intersection(pt(0.0, 0.0), pt(1.0, 0.0), pt(0.0, 1.0), pt(1.0, 1.0)).is_none()
        );
        assert!(
            segment_intersection(pt(0.0, 0.0), pt(1.0, 0.0), pt(2.0, -1.0), pt(2.0, 1.0)).is_none()
        );
    }

    #[test]
    fn polyline_projection_and_resampling() {
        let l = Polyline::new(vec![pt(0.0, 0.0), pt(10.0, 0.0), pt(10.0, 10.0)]);
        assert_eq!(l.length(), 20.0);
        let p = l.project(pt(12.0, 5.0)).unwrap();
        assert_eq!(p.segment, 1);
        assert!((p.distance - 2.0).abs() < 1e-12);
        assert_eq!(p.point, pt(10.0, 5.0));
        let r = l.resample(3.0);
        assert_eq!(r.len(), 8);
        for (a, b) in r.segments() {
            assert!((b - a).norm() <= 20.0 / 7.0 + 1e-9);
        }
        assert_eq!(r.points[7], pt(10.0, 10.0));
        let d = l.densify(4.0);
        assert_eq!(d.len(), 7);
        assert!(d.points.contains(&pt(10.0, 0.0)));
    }

    #[test]
    fn bbox_basics() {
        let b = BBox::from_points(&[pt(1.0, 5.0), pt(-2.0, 3.0), pt(4.0, 4.0)]).unwrap();
        assert_eq!(b.min, pt(-2.0, 3.0));
        assert_eq!(b.max, pt(4.0, 5.0));
        assert_eq!(b.longest_side(), 6.0);
        assert!(b.contains(pt(0.0, 4.0)));
        assert!(!b.contains(pt(0.0, 6.0)));
        assert!(BBox::from_points(&[]).is_none());
    }
}
