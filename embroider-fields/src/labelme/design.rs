//! The builder of the design model: a validated [`LabelmeDesign`] in millimetres from a
//! document ([`LabelmeDocument::to_design`]), and back ([`LabelmeDesign::to_document`]).

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fmt;
use std::path::PathBuf;

use embroider_core::{BBox, Point, Region};

use super::document::{ImageSource, LabelmeDocument, Shape};
use super::labels::ShapeRole;
use super::validate::{
    DesignOptions, PixelTransform, check_outline_shape, check_stroke_shape, dedup_outline,
    reaches_into,
};
use crate::error::{Error, HoleProblem};
use crate::strokes::Stroke;

/// The document's shapes sorted by role ([`LabelmeDocument::classify`]).
struct Classified {
    /// Region number -> shape index.
    regions: BTreeMap<u32, usize>,
    /// Region number -> shape indices of its holes, in file order.
    holes: BTreeMap<u32, Vec<usize>>,
    /// (shape index, region number) of each direction stroke, in file order.
    strokes: Vec<(usize, u32)>,
    /// Shapes that are neither.
    ignored: Vec<IgnoredShape>,
}

impl LabelmeDocument {
    /// Validates the document and builds the design model in millimetres.
    ///
    /// The longest side of the bounding box of all region outlines (strokes do not count)
    /// maps to `options.size_mm`, with the box's min corner at the origin, so the design
    /// spans `[0, w] x [0, h]` mm; y points down as in the image, with no flip.
    ///
    /// Before a polygon becomes a [`Region`], exact consecutive duplicate points and closing
    /// points equal to the first are dropped (Labelme produces both). Stroke segments of
    /// zero length, and those lying entirely outside their region, are dropped and listed in
    /// [`LabelmeDesign::dropped_strokes`]. A segment counts as reaching into its region when
    /// an endpoint lies in the closed region or the segment meets the outline (touching
    /// counts); for a simple polygon that is exactly "some point of the segment lies in the
    /// region". Everything else that is wrong is an [`Error`], reported for the first
    /// offending shape in file order.
    pub fn to_design(&self, options: &DesignOptions) -> Result<LabelmeDesign, Error> {
        options.validate()?;
        let src = self.source_name();
        let shapes = self.classify()?;
        let transform = self.transform(&shapes.regions, options)?;
        let mut regions = self.regions_mm(&shapes, &transform)?;
        let dropped_strokes = self.attach_strokes(&shapes.strokes, &transform, &mut regions)?;
        Ok(LabelmeDesign {
            source_name: src.to_owned(),
            regions,
            transform,
            options: *options,
            image: self.image_source()?,
            image_path: self.image_path.clone(),
            image_file: self.image_file(),
            image_size_px: self.image_width.zip(self.image_height),
            ignored: shapes.ignored,
            dropped_strokes,
        })
    }

    /// Every shape's role, checked: region outlines by number (sorted, for a
    /// deterministic order), holes and strokes with their region number, and the shapes
    /// ignored. Errors for malformed labels and shapes, duplicate regions, no region at all
    /// and holes or strokes for a region that does not exist.
    fn classify(&self) -> Result<Classified, Error> {
        let src = self.source_name();
        // Region number -> shape index, sorted by number for a deterministic region order.
        let mut region_shapes: BTreeMap<u32, usize> = BTreeMap::new();
        let mut stroke_shapes: Vec<(usize, u32)> = Vec::new();
        let mut hole_shapes: BTreeMap<u32, Vec<usize>> = BTreeMap::new();
        let mut ignored = Vec::new();
        for (index, shape) in self.shapes.iter().enumerate() {
            let role = ShapeRole::parse(&shape.label).map_err(|reason| Error::MalformedLabel {
                source_name: src.to_owned(),
                index,
                label: shape.label.clone(),
                reason,
            })?;
            match role {
                ShapeRole::Other => ignored.push(IgnoredShape {
                    index,
                    label: shape.label.clone(),
                    shape_type: shape.shape_type.clone(),
                }),
                ShapeRole::Region(n) => {
                    check_outline_shape(src, index, shape, "region outline")?;
                    if let Some(&first) = region_shapes.get(&n) {
                        return Err(Error::DuplicateRegion {
                            source_name: src.to_owned(),
                            index,
                            label: shape.label.clone(),
                            first,
                        });
                    }
                    region_shapes.insert(n, index);
                }
                ShapeRole::Hole(n) => {
                    check_outline_shape(src, index, shape, "hole outline")?;
                    hole_shapes.entry(n).or_default().push(index);
                }
                ShapeRole::Direction(n) => {
                    check_stroke_shape(src, index, shape)?;
                    stroke_shapes.push((index, n));
                }
            }
        }
        if region_shapes.is_empty() {
            return Err(Error::NoRegions {
                source_name: src.to_owned(),
                ignored: ignored.len(),
            });
        }
        // The first orphan in file order, hole or stroke.
        let orphan_holes = hole_shapes
            .iter()
            .filter(|(n, _)| !region_shapes.contains_key(n))
            .map(|(&n, shapes)| (shapes[0], n, "hole"));
        let orphan_strokes = stroke_shapes
            .iter()
            .filter(|(_, n)| !region_shapes.contains_key(n))
            .map(|&(index, n)| (index, n, "stroke"));
        if let Some((index, region, what)) = orphan_holes.chain(orphan_strokes).min() {
            return Err(Error::MissingRegion {
                source_name: src.to_owned(),
                what,
                index,
                label: self.shapes[index].label.clone(),
                region,
            });
        }

        Ok(Classified {
            regions: region_shapes,
            holes: hole_shapes,
            strokes: stroke_shapes,
            ignored,
        })
    }

    /// The regions in millimetres, with their holes, in region-number order.
    fn regions_mm(
        &self,
        shapes: &Classified,
        transform: &PixelTransform,
    ) -> Result<Vec<DesignRegion>, Error> {
        let mut regions = Vec::with_capacity(shapes.regions.len());
        for (&number, &index) in &shapes.regions {
            let hole_shapes = shapes.holes.get(&number).map_or(&[][..], Vec::as_slice);
            let region = self.region_mm(number, index, hole_shapes, transform)?;
            regions.push(DesignRegion {
                number,
                label: self.shapes[index].label.clone(),
                shape_index: index,
                region,
                strokes: Vec::new(),
            });
        }

        Ok(regions)
    }

    /// Region `number` in millimetres: the outline of shape `index` minus the holes of shapes
    /// `hole_shapes` (in that order). The core names a hole by its position in that list;
    /// the errors here name its shape.
    fn region_mm(
        &self,
        number: u32,
        index: usize,
        hole_shapes: &[usize],
        transform: &PixelTransform,
    ) -> Result<Region, Error> {
        let src = self.source_name();
        let ring_mm = |k: usize| -> Vec<Point> {
            dedup_outline(self.shapes[k].pixel_points().collect())
                .into_iter()
                .map(|p| transform.to_mm(p))
                .collect()
        };
        let holes = hole_shapes.iter().map(|&k| ring_mm(k)).collect();
        let shape_of = |hole: usize| hole_shapes[hole];
        let outline_error = |index: usize, label: String, outline| Error::Outline {
            source_name: src.to_owned(),
            index,
            label,
            outline,
        };
        Region::with_holes(ring_mm(index), holes).map_err(|cause| {
            use embroider_core::Error as Core;
            let (hole, problem) = match cause {
                Core::HoleCrossesOutline { hole, x, y } => {
                    (hole, HoleProblem::CrossesOutline { x, y })
                }
                Core::HolesCross {
                    first,
                    second,
                    x,
                    y,
                } => {
                    let other = shape_of(second);
                    (first, HoleProblem::CrossesHole { other, x, y })
                }
                Core::HoleOutside { hole, .. } => (hole, HoleProblem::Outside),
                Core::HoleInHole { hole, other } => {
                    let other = shape_of(other);
                    (hole, HoleProblem::InsideHole { other })
                }
                Core::Hole { hole, source } => {
                    let k = shape_of(hole);
                    return outline_error(k, self.shapes[k].label.clone(), *source);
                }
                outline => return outline_error(index, self.shapes[index].label.clone(), outline),
            };
            let k = shape_of(hole);
            Error::HoleFit {
                source_name: src.to_owned(),
                index: k,
                label: self.shapes[k].label.clone(),
                region: number,
                problem,
            }
        })
    }

    /// Each stroke's segments attached to their region in millimetres; zero-length ones and
    /// those outside their region dropped (returned). Fails for a region left without a
    /// usable stroke.
    fn attach_strokes(
        &self,
        stroke_shapes: &[(usize, u32)],
        transform: &PixelTransform,
        regions: &mut [DesignRegion],
    ) -> Result<Vec<DroppedStroke>, Error> {
        let src = self.source_name();
        let mut dropped_strokes = Vec::new();
        for &(index, n) in stroke_shapes {
            let shape = &self.shapes[index];
            let Some(target) = regions.iter_mut().find(|r| r.number == n) else {
                continue; // Unreachable: missing regions were reported above.
            };
            let points: Vec<Point> = shape.pixel_points().map(|p| transform.to_mm(p)).collect();
            for (segment, w) in points.windows(2).enumerate() {
                let stroke = Stroke::new(w[0], w[1]);
                let reason = if stroke.direction().is_none() {
                    Some(DropReason::ZeroLength)
                } else if !reaches_into(&target.region, &stroke) {
                    Some(DropReason::OutsideRegion)
                } else {
                    None
                };
                match reason {
                    Some(reason) => dropped_strokes.push(DroppedStroke {
                        index,
                        label: shape.label.clone(),
                        segment,
                        region: n,
                        reason,
                    }),
                    None => target.strokes.push(stroke),
                }
            }
        }
        if let Some(r) = regions.iter().find(|r| r.strokes.is_empty()) {
            let count = |why: DropReason| {
                dropped_strokes
                    .iter()
                    .filter(|d| d.region == r.number && d.reason == why)
                    .count()
            };
            return Err(Error::NoUsableStrokes {
                source_name: src.to_owned(),
                index: r.shape_index,
                label: r.label.clone(),
                region: r.number,
                zero_length: count(DropReason::ZeroLength),
                outside: count(DropReason::OutsideRegion),
            });
        }

        Ok(dropped_strokes)
    }
}

/// A shape that [`LabelmeDocument::to_design`] ignored for its label.
#[derive(Debug, Clone, PartialEq)]
pub struct IgnoredShape {
    /// Index in `shapes`.
    pub index: usize,
    /// Its label.
    pub label: String,
    /// Its shape type.
    pub shape_type: String,
}

impl fmt::Display for IgnoredShape {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "shape {} ({}): ignored: the label is none of region-<N>, hole-<N>, direction-<N>",
            self.index,
            crate::error::shorten(&self.label)
        )
    }
}

/// Why a stroke segment was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DropReason {
    /// Its two ends coincide.
    ZeroLength,
    /// No point of it lies in its region.
    OutsideRegion,
}

/// A stroke segment that [`LabelmeDocument::to_design`] dropped.
#[derive(Debug, Clone, PartialEq)]
pub struct DroppedStroke {
    /// Index of the shape in `shapes`.
    pub index: usize,
    /// Its label.
    pub label: String,
    /// Index of the segment in the shape (0 for a `line`).
    pub segment: usize,
    /// The region it belongs to.
    pub region: u32,
    /// Why it was dropped.
    pub reason: DropReason,
}

impl fmt::Display for DroppedStroke {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let why = match self.reason {
            DropReason::ZeroLength => "has zero length".to_owned(),
            DropReason::OutsideRegion => format!("lies outside region-{}", self.region),
        };
        write!(
            f,
            "shape {} ({}): segment {} {why}; ignored",
            self.index, self.label, self.segment
        )
    }
}

/// One region of a design: outline and strokes in design mm.
#[derive(Debug, Clone)]
pub struct DesignRegion {
    /// The `N` of `region-N`.
    pub number: u32,
    /// The label (`region-N`).
    pub label: String,
    /// Index of its polygon in the document's `shapes` (for messages).
    pub shape_index: usize,
    /// The validated outline, in mm.
    pub region: Region,
    /// The usable direction strokes, in mm, in file order (a line strip gives one stroke per
    /// segment).
    pub strokes: Vec<Stroke>,
}

/// A validated design in millimetres, built by [`LabelmeDocument::to_design`].
#[derive(Debug, Clone)]
pub struct LabelmeDesign {
    /// The document's source name, for messages.
    pub source_name: String,
    /// The regions, sorted by number.
    pub regions: Vec<DesignRegion>,
    /// Pixel <-> mm.
    pub transform: PixelTransform,
    /// The options the design was built with.
    pub options: DesignOptions,
    /// The resolved image.
    pub image: ImageSource,
    /// `imagePath` as written in the document.
    pub image_path: String,
    /// Where the image file was looked for (see [`LabelmeDocument::image_file`]).
    pub image_file: Option<PathBuf>,
    /// `(imageWidth, imageHeight)` in pixels, when the document gives both.
    pub image_size_px: Option<(u32, u32)>,
    /// Shapes ignored for their label, in file order (a CLI may warn about them).
    pub ignored: Vec<IgnoredShape>,
    /// Stroke segments dropped, in file order.
    pub dropped_strokes: Vec<DroppedStroke>,
}

impl LabelmeDesign {
    /// The bounding box of all regions in mm (`[0, w] x [0, h]` for a design read from a
    /// document), or `None` without regions.
    pub fn bbox(&self) -> Option<BBox> {
        self.regions
            .iter()
            .map(|r| r.region.bbox())
            .reduce(|a, b| a.union(&b))
    }

    /// The region numbered `n`.
    pub fn region(&self, n: u32) -> Option<&DesignRegion> {
        self.regions.iter().find(|r| r.number == n)
    }

    /// The image file's bytes (PNG, JPEG, ...): read from the file, or the embedded data.
    pub fn image_bytes(&self) -> Result<Cow<'_, [u8]>, Error> {
        match &self.image {
            ImageSource::File(path) => {
                std::fs::read(path)
                    .map(Cow::Owned)
                    .map_err(|source| Error::ImageRead {
                        source_name: self.source_name.clone(),
                        path: path.clone(),
                        source,
                    })
            }
            ImageSource::Embedded(bytes) => Ok(Cow::Borrowed(bytes)),
            ImageSource::None => Err(Error::ImageMissing {
                source_name: self.source_name.clone(),
                image_path: self.image_path.clone(),
                looked_at: self.image_file.clone(),
            }),
        }
    }

    /// The design as a Labelme document in pixels: one `polygon` per region (its validated
    /// vertices, so possibly in reverse order and without repeated points), one `polygon`
    /// labelled `hole-N` per hole of region `N`, in order, and one `line` per stroke,
    /// labelled `direction-N`. Ignored shapes are not part of a design and are
    /// not written. An embedded image is written back as `imageData`. Reading the result
    /// with the same [`DesignOptions`] gives the same design, up to rounding.
    pub fn to_document(&self) -> LabelmeDocument {
        let t = &self.transform;
        let mut b = LabelmeDocument::builder();
        for r in &self.regions {
            b = b.shape(Shape::polygon(
                r.label.clone(),
                r.region.vertices().iter().map(|&p| t.to_px(p)),
            ));
            for hole in r.region.holes() {
                b = b.hole(r.number, hole.iter().map(|&p| t.to_px(p)));
            }
            for s in &r.strokes {
                b = b.line(r.number, t.to_px(s.start), t.to_px(s.end));
            }
        }
        let path = match (&self.image, self.image_path.is_empty()) {
            (ImageSource::File(p), true) => p.display().to_string(),
            _ => self.image_path.clone(),
        };
        b = b.image_path(path);
        if let ImageSource::Embedded(bytes) = &self.image {
            b = b.image_data(bytes);
        }
        if let Some((w, h)) = self.image_size_px {
            b = b.image_size(w, h);
        }
        b.build().with_source_name(self.source_name.clone())
    }
}
