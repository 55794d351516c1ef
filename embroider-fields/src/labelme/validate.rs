//! Validation of shapes and the conversion from image pixels to design millimetres.

use std::collections::BTreeMap;

use embroider_core::{BBox, Point, Region, pt};

use embroider_core::internals::require_range;

use super::MAX_COORDINATE_PX;
use super::document::{LabelmeDocument, Shape};
use crate::error::Error;
use crate::strokes::Stroke;

pub(super) fn wrong_type(
    src: &str,
    index: usize,
    shape: &Shape,
    role: &'static str,
    expected: &'static str,
) -> Error {
    Error::WrongShapeType {
        source_name: src.to_owned(),
        index,
        label: shape.label.clone(),
        role,
        shape_type: shape.shape_type.clone(),
        expected,
    }
}

pub(super) fn point_count(src: &str, index: usize, shape: &Shape, expected: &'static str) -> Error {
    Error::PointCount {
        source_name: src.to_owned(),
        index,
        label: shape.label.clone(),
        shape_type: shape.shape_type.clone(),
        count: shape.points.len(),
        expected,
    }
}

pub(super) fn check_points(src: &str, index: usize, shape: &Shape) -> Result<(), Error> {
    let ok = |c: f64| c.is_finite() && c.abs() <= MAX_COORDINATE_PX;
    match shape
        .points
        .iter()
        .enumerate()
        .find(|(_, [x, y])| !ok(*x) || !ok(*y))
    {
        Some((point, &[x, y])) => Err(Error::BadCoordinate {
            source_name: src.to_owned(),
            index,
            label: shape.label.clone(),
            point,
            x,
            y,
        }),
        None => Ok(()),
    }
}

/// A region outline or a hole (`role`: `region outline`, `hole outline`) must be a polygon
/// of at least 3 finite points.
pub(super) fn check_outline_shape(
    src: &str,
    index: usize,
    shape: &Shape,
    role: &'static str,
) -> Result<(), Error> {
    if shape.shape_type != "polygon" {
        return Err(wrong_type(src, index, shape, role, "a polygon"));
    }
    check_points(src, index, shape)?;
    if shape.points.len() < 3 {
        return Err(point_count(src, index, shape, "a polygon needs at least 3"));
    }
    Ok(())
}

/// A direction stroke must be a line of exactly 2 finite points or a linestrip of at least 2.
pub(super) fn check_stroke_shape(src: &str, index: usize, shape: &Shape) -> Result<(), Error> {
    if !matches!(shape.shape_type.as_str(), "line" | "linestrip") {
        return Err(wrong_type(
            src,
            index,
            shape,
            "direction stroke",
            "a line or linestrip",
        ));
    }
    check_points(src, index, shape)?;
    let count = shape.points.len();
    if shape.shape_type == "line" && count != 2 {
        return Err(point_count(src, index, shape, "a line needs exactly 2"));
    }
    if count < 2 {
        return Err(point_count(
            src,
            index,
            shape,
            "a linestrip needs at least 2",
        ));
    }
    Ok(())
}

/// Drops exact consecutive duplicates and closing points equal to the first.
pub(super) fn dedup_outline(mut points: Vec<Point>) -> Vec<Point> {
    points.dedup();
    while points.len() > 1 && points.first() == points.last() {
        points.pop();
    }
    points
}

/// Whether some point of the stroke lies in the closed region. A stroke entirely inside a
/// hole has neither end in the region (containment is even-odd over all rings) and meets no
/// ring, so it does not.
pub(super) fn reaches_into(region: &Region, stroke: &Stroke) -> bool {
    region.contains(stroke.start)
        || region.contains(stroke.end)
        || region.first_crossing(stroke.start, stroke.end).is_some()
}

/// Options for [`LabelmeDocument::to_design`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct DesignOptions {
    /// The longest side of the bounding box of all regions, in mm. Default: 100 mm (the
    /// authors' convention: the design is normalised to its longest side, then scaled to the
    /// physical size); allowed: 1 to 2000 mm (no hoop is larger).
    pub size_mm: f64,
}

impl Default for DesignOptions {
    fn default() -> DesignOptions {
        DesignOptions::DEFAULT
    }
}

embroider_core::setters!(DesignOptions {
    with_size_mm => size_mm: f64,
});

impl DesignOptions {
    /// The defaults written on each field.
    pub const DEFAULT: DesignOptions = DesignOptions { size_mm: 100.0 };

    /// Rejects a NaN, infinite or absurd size (outside 1 to 2000 mm).
    pub fn validate(&self) -> Result<(), Error> {
        require_range("size_mm", self.size_mm, 1.0, 2000.0)?;
        Ok(())
    }
}

/// The similarity from image pixels to design millimetres (uniform scale, no flip: both
/// have y down).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelTransform {
    /// The pixel position that maps to (0, 0) mm: the min corner of the regions' box.
    pub origin_px: Point,
    /// Millimetres per pixel.
    pub mm_per_px: f64,
}

impl PixelTransform {
    /// Pixel position -> design mm.
    pub fn to_mm(&self, p: Point) -> Point {
        Point::from((p - self.origin_px) * self.mm_per_px)
    }

    /// Design mm -> pixel position.
    pub fn to_px(&self, p: Point) -> Point {
        self.origin_px + p.coords / self.mm_per_px
    }
}

impl LabelmeDocument {
    /// The pixel -> mm transform: longest side of the regions' bounding box -> `size_mm`.
    pub(super) fn transform(
        &self,
        region_shapes: &BTreeMap<u32, usize>,
        options: &DesignOptions,
    ) -> Result<PixelTransform, Error> {
        let mut bbox: Option<BBox> = None;
        for &index in region_shapes.values() {
            for p in self.shapes[index].pixel_points() {
                match bbox.as_mut() {
                    Some(b) => b.include(p),
                    None => bbox = Some(BBox::new(p, p)),
                }
            }
        }
        let (origin_px, extent_px) = match bbox {
            Some(b) => (b.min, b.longest_side()),
            None => (pt(0.0, 0.0), 0.0),
        };
        let mm_per_px = options.size_mm / extent_px;
        if !(extent_px > 0.0 && mm_per_px.is_finite()) {
            return Err(Error::Degenerate {
                source_name: self.source_name().to_owned(),
                extent_px,
            });
        }
        Ok(PixelTransform {
            origin_px,
            mm_per_px,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dedup_drops_repeats_and_closing_points() {
        let p = |x: f64| pt(x, 0.0);
        let v = dedup_outline(vec![p(0.0), p(1.0), p(1.0), p(2.0), p(0.0), p(0.0)]);
        assert_eq!(v, vec![p(0.0), p(1.0), p(2.0)]);
        assert_eq!(dedup_outline(vec![p(0.0), p(0.0)]), vec![p(0.0)]);
    }

    #[test]
    fn transform_round_trips() {
        let t = PixelTransform {
            origin_px: pt(10.0, 20.0),
            mm_per_px: 0.25,
        };
        assert_eq!(t.to_mm(pt(14.0, 28.0)), pt(1.0, 2.0));
        assert_eq!(t.to_px(pt(1.0, 2.0)), pt(14.0, 28.0));
    }

    #[test]
    fn options_validation() {
        assert!(DesignOptions::default().validate().is_ok());
        for bad in [f64::NAN, 0.0, -5.0, 0.5, 2000.5, f64::INFINITY] {
            let e = DesignOptions::DEFAULT
                .with_size_mm(bad)
                .validate()
                .unwrap_err();
            assert!(e.to_string().contains("size_mm"), "{e}");
        }
    }
}
