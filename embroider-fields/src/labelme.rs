//! The Labelme reader: region outlines and direction strokes drawn in the image annotation
//! tool Labelme (paper section 4.3, "Regions and Direction Field": "we adopt the image
//! annotation tool Labelme [Wad21]").
//!
//! Two levels: [`LabelmeDocument`] is the file as written (pixel coordinates, every field
//! kept, unknown ones included, so it writes back unchanged), and [`LabelmeDesign`] is the
//! validated design model in millimetres that the pipeline consumes.
//!
//! # Labels
//! Matching is exact and case-sensitive, with no trimming:
//! - `region-<N>` on a `polygon` is the outline of region `N`;
//! - `direction-<N>` on a `line` (2 points) or `linestrip` (2 or more points, read as
//!   consecutive segments) is a direction stroke of region `N`.
//!
//! `<N>` is a decimal number of ASCII digits without sign that fits in a `u32`. A leading
//! zero (`region-01`) is an error rather than an alias of `region-1`, so no two spellings
//! name one region. Anything else after the dash (`region-1x`, `region-`, `Region-1`,
//! `region-1 `) is not a region label: such shapes are ignored and listed in
//! [`LabelmeDesign::ignored`], as are all shapes with other labels. So `direction-1` belongs
//! to region 1 only, never to region 10 (the authors' prototype matched by prefix).

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fmt;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::str::FromStr;

use base64::Engine as _;
use embroider_core::{BBox, Point, Region, pt, require_range};
use serde::{Deserialize, Deserializer, Serialize};
use serde_json::{Map, Value};

use crate::error::Error;
use crate::strokes::Stroke;

/// The Labelme version written by [`DocumentBuilder`] (any 4.x or 5.x file is read).
pub const LABELME_VERSION: &str = "5.4.1";

/// Coordinates farther than this from 0, in pixels, are rejected as absurd: no photograph or
/// scan is a million pixels wide, and such values usually mean a corrupt file.
pub const MAX_COORDINATE_PX: f64 = 1e6;

/// The source name used for documents read from text or a reader without a name.
pub const UNNAMED_SOURCE: &str = "<input>";

/// One shape of a Labelme document, as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Shape {
    /// The label, e.g. `region-1` or `direction-1`.
    pub label: String,
    /// The points `[x, y]` in image pixels (x right, y down).
    pub points: Vec<[f64; 2]>,
    /// Labelme's group id (`null` when ungrouped).
    #[serde(default)]
    pub group_id: Option<i64>,
    /// Labelme 5's free-text description; absent in 4.x files.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// `polygon`, `line`, `linestrip`, `rectangle`, `circle`, `point`, ...; Labelme files
    /// older than 4.x have none, which meant `polygon`.
    #[serde(default = "default_shape_type")]
    pub shape_type: String,
    /// Labelme's per-shape flags.
    #[serde(default, deserialize_with = "null_as_default")]
    pub flags: Map<String, Value>,
    /// Fields this reader does not know (`mask`, `other_data`, ...), kept for writing back.
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

fn default_shape_type() -> String {
    "polygon".to_owned()
}

/// Reads `imageWidth`/`imageHeight`: `null` or absent as `None`, else a whole number of
/// pixels from 0 to [`MAX_COORDINATE_PX`] (`800.0` is read as 800).
fn image_side<'de, D>(d: D, name: &str) -> Result<Option<u32>, D::Error>
where
    D: Deserializer<'de>,
{
    let Some(v) = Option::<Value>::deserialize(d)? else {
        return Ok(None);
    };
    let side = v
        .as_f64()
        .filter(|x| x.fract() == 0.0 && (0.0..=MAX_COORDINATE_PX).contains(x));
    match side {
        Some(x) => Ok(Some(x as u32)),
        None => {
            let mut shown = v.to_string();
            if shown.len() > 40 {
                shown = format!("{}...", shown.chars().take(40).collect::<String>());
            }
            Err(serde::de::Error::custom(format_args!(
                "{name} {shown} is not a whole number of pixels from 0 to 1000000"
            )))
        }
    }
}

fn image_width<'de, D: Deserializer<'de>>(d: D) -> Result<Option<u32>, D::Error> {
    image_side(d, "imageWidth")
}

fn image_height<'de, D: Deserializer<'de>>(d: D) -> Result<Option<u32>, D::Error> {
    image_side(d, "imageHeight")
}

/// Reads `null` as the type's default (Labelme writes `null` for some empty fields).
fn null_as_default<'de, D, T>(d: D) -> Result<T, D::Error>
where
    D: Deserializer<'de>,
    T: Default + Deserialize<'de>,
{
    Ok(Option::<T>::deserialize(d)?.unwrap_or_default())
}

impl Shape {
    /// A shape with no group, description, flags or extra fields.
    pub fn new(
        label: impl Into<String>,
        shape_type: impl Into<String>,
        points: impl IntoIterator<Item = Point>,
    ) -> Shape {
        Shape {
            label: label.into(),
            points: points.into_iter().map(|p| [p.x, p.y]).collect(),
            group_id: None,
            description: None,
            shape_type: shape_type.into(),
            flags: Map::new(),
            extra: Map::new(),
        }
    }

    /// A `polygon` shape.
    pub fn polygon(label: impl Into<String>, points: impl IntoIterator<Item = Point>) -> Shape {
        Shape::new(label, "polygon", points)
    }

    /// A `line` shape from `start` to `end`.
    pub fn line(label: impl Into<String>, start: Point, end: Point) -> Shape {
        Shape::new(label, "line", [start, end])
    }

    /// A `linestrip` shape.
    pub fn linestrip(label: impl Into<String>, points: impl IntoIterator<Item = Point>) -> Shape {
        Shape::new(label, "linestrip", points)
    }

    /// The points as [`Point`]s (pixels).
    pub fn pixel_points(&self) -> impl Iterator<Item = Point> + '_ {
        self.points.iter().map(|&[x, y]| pt(x, y))
    }
}

/// Where a document came from: the name used in error messages and the folder against which
/// a relative `imagePath` resolves. Not part of the JSON.
#[derive(Debug, Clone, PartialEq)]
struct Origin {
    source_name: String,
    base_dir: Option<PathBuf>,
}

impl Default for Origin {
    fn default() -> Origin {
        Origin {
            source_name: UNNAMED_SOURCE.to_owned(),
            base_dir: None,
        }
    }
}

/// A Labelme 4.x/5.x JSON document as written: pixel coordinates, every field kept.
///
/// Unknown fields, at the top level and in shapes, are kept in `extra` maps, so reading and
/// writing back ([`LabelmeDocument::to_json_string`]) loses nothing but key order and
/// formatting: document -> JSON -> document is the identity. Besides the JSON fields the
/// document remembers its source name and folder (see [`LabelmeDocument::with_base_dir`]);
/// they take part in `==`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LabelmeDocument {
    /// The Labelme version that wrote the file.
    #[serde(default)]
    pub version: String,
    /// Labelme's image-level flags.
    #[serde(default, deserialize_with = "null_as_default")]
    pub flags: Map<String, Value>,
    /// The shapes, in file order; error messages refer to them by index.
    pub shapes: Vec<Shape>,
    /// `imagePath`: the image file, relative to the JSON file's folder (or absolute).
    #[serde(rename = "imagePath", default, deserialize_with = "null_as_default")]
    pub image_path: String,
    /// `imageData`: the image file's bytes, base64-encoded, or `None` (`null`).
    #[serde(rename = "imageData", default)]
    pub image_data: Option<String>,
    /// `imageHeight` in pixels: a whole number from 0 to [`MAX_COORDINATE_PX`] (anything else,
    /// such as `-1`, `12.5` or `1e9`, is an error); the pipeline uses the decoded image's
    /// size and warns when this one differs.
    #[serde(rename = "imageHeight", default, deserialize_with = "image_height")]
    pub image_height: Option<u32>,
    /// `imageWidth` in pixels, as `imageHeight`.
    #[serde(rename = "imageWidth", default, deserialize_with = "image_width")]
    pub image_width: Option<u32>,
    /// Top-level fields this reader does not know, kept for writing back.
    #[serde(flatten)]
    pub extra: Map<String, Value>,
    #[serde(skip)]
    origin: Origin,
}

impl Default for LabelmeDocument {
    fn default() -> LabelmeDocument {
        LabelmeDocument {
            version: LABELME_VERSION.to_owned(),
            flags: Map::new(),
            shapes: Vec::new(),
            image_path: String::new(),
            image_data: None,
            image_height: None,
            image_width: None,
            extra: Map::new(),
            origin: Origin::default(),
        }
    }
}

/// Where the design's image comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum ImageSource {
    /// An existing file (`imagePath` resolved against the document's folder).
    File(PathBuf),
    /// The decoded `imageData` (the bytes of an image file: PNG, JPEG, ...).
    Embedded(Vec<u8>),
    /// Neither: the file is missing (or unresolvable) and nothing is embedded.
    None,
}

impl LabelmeDocument {
    /// Reads a Labelme JSON file. Errors name `path`; a relative `imagePath` resolves
    /// against the file's folder.
    pub fn from_path(path: impl AsRef<Path>) -> Result<LabelmeDocument, Error> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| Error::Io {
            source_name: name.clone(),
            reason: e.to_string(),
        })?;
        let doc = LabelmeDocument::from_slice(&bytes, &name)?;
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        Ok(doc.with_base_dir(dir))
    }

    /// Reads a document from `reader`; errors name `source_name`. No folder is known, so a
    /// relative `imagePath` only resolves after [`LabelmeDocument::with_base_dir`].
    pub fn from_reader(mut reader: impl Read, source_name: &str) -> Result<LabelmeDocument, Error> {
        let mut bytes = Vec::new();
        reader.read_to_end(&mut bytes).map_err(|e| Error::Io {
            source_name: source_name.to_owned(),
            reason: e.to_string(),
        })?;
        LabelmeDocument::from_slice(&bytes, source_name)
    }

    /// Parses a document from JSON text; errors name `source_name`. No folder is known, so a
    /// relative `imagePath` only resolves after [`LabelmeDocument::with_base_dir`].
    /// (`text.parse::<LabelmeDocument>()` does the same with the name `<input>`.)
    pub fn from_json(text: &str, source_name: &str) -> Result<LabelmeDocument, Error> {
        LabelmeDocument::from_slice(text.as_bytes(), source_name)
    }

    fn from_slice(bytes: &[u8], source_name: &str) -> Result<LabelmeDocument, Error> {
        // A UTF-8 byte-order mark (Windows editors write one) is not JSON: skip it.
        let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
        match serde_json::from_slice::<LabelmeDocument>(bytes) {
            Ok(mut doc) => {
                doc.origin.source_name = source_name.to_owned();
                Ok(doc)
            }
            Err(e) => Err(json_error(bytes, source_name, &e)),
        }
    }

    /// A builder for documents made in code (demo designs, tests).
    pub fn builder() -> DocumentBuilder {
        DocumentBuilder::default()
    }

    /// The document with its relative `imagePath` resolving against `dir`.
    pub fn with_base_dir(mut self, dir: impl Into<PathBuf>) -> LabelmeDocument {
        self.origin.base_dir = Some(dir.into());
        self
    }

    /// The document with error messages naming `name`.
    pub fn with_source_name(mut self, name: impl Into<String>) -> LabelmeDocument {
        self.origin.source_name = name.into();
        self
    }

    /// The name error messages use: the path, or `<input>`.
    pub fn source_name(&self) -> &str {
        &self.origin.source_name
    }

    /// The folder a relative `imagePath` resolves against, if known.
    pub fn base_dir(&self) -> Option<&Path> {
        self.origin.base_dir.as_deref()
    }

    /// The document as pretty-printed Labelme JSON (two-space indent, as Labelme writes).
    ///
    /// Fails only for values JSON cannot hold (a NaN or infinite coordinate).
    pub fn to_json_string(&self) -> Result<String, Error> {
        self.check_writable()?;
        serde_json::to_string_pretty(self).map_err(|e| self.write_error(e.to_string()))
    }

    /// Writes [`LabelmeDocument::to_json_string`] to `writer`.
    pub fn write_json(&self, mut writer: impl Write) -> Result<(), Error> {
        let text = self.to_json_string()?;
        writer
            .write_all(text.as_bytes())
            .map_err(|e| self.write_error(e.to_string()))
    }

    fn write_error(&self, reason: String) -> Error {
        Error::Write {
            source_name: self.origin.source_name.clone(),
            reason,
        }
    }

    /// serde_json writes NaN as `null`, which would not read back: refuse instead.
    fn check_writable(&self) -> Result<(), Error> {
        for (index, s) in self.shapes.iter().enumerate() {
            for (k, &[x, y]) in s.points.iter().enumerate() {
                if !x.is_finite() || !y.is_finite() {
                    return Err(self.write_error(format!(
                        "shape {index} ({}): point {k} ({x}, {y}) is not finite",
                        s.label
                    )));
                }
            }
        }
        Ok(())
    }

    /// Where the image file is looked for: `imagePath` joined to the document's folder (or
    /// taken as is when absolute). `None` when `imagePath` is empty, or relative with no
    /// folder known.
    pub fn image_file(&self) -> Option<PathBuf> {
        self.resolve(&self.image_path)
    }

    fn resolve(&self, image_path: &str) -> Option<PathBuf> {
        if image_path.is_empty() {
            return None;
        }
        let p = Path::new(image_path);
        if p.is_absolute() {
            Some(p.to_path_buf())
        } else {
            self.origin.base_dir.as_ref().map(|d| d.join(p))
        }
    }

    /// Resolves the image as Labelme's own loader does: the decoded `imageData` when it is
    /// present (not `null`, not empty), else the file from [`LabelmeDocument::image_file`]
    /// when it exists (a path written on Windows, with `\` separators, is also tried with
    /// `/`), else [`ImageSource::None`]. A file named by `imagePath` is not read when data is
    /// embedded: the embedded image is the one the outlines were drawn on.
    ///
    /// Fails when `imageData` is not valid base64.
    pub fn image_source(&self) -> Result<ImageSource, Error> {
        if let Some(data) = self.image_data.as_deref().filter(|d| !d.trim().is_empty()) {
            return decode_base64(data)
                .map(ImageSource::Embedded)
                .map_err(|reason| Error::ImageData {
                    source_name: self.origin.source_name.clone(),
                    reason,
                });
        }
        Ok(match self.existing_image_file() {
            Some(file) => ImageSource::File(file),
            None => ImageSource::None,
        })
    }

    /// The file `imagePath` names, when it exists (a path written on Windows, with `\`
    /// separators, is also tried with `/`), whether or not `imageData` is embedded too.
    pub fn existing_image_file(&self) -> Option<PathBuf> {
        let file = self.image_file()?;
        if file.is_file() {
            return Some(file);
        }
        if self.image_path.contains('\\') {
            let alt = self.resolve(&self.image_path.replace('\\', "/"))?;
            if alt.is_file() {
                return Some(alt);
            }
        }
        None
    }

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
        let src = self.origin.source_name.as_str();
        // Region number -> shape index, sorted by number for a deterministic region order.
        let mut region_shapes: BTreeMap<u32, usize> = BTreeMap::new();
        let mut stroke_shapes: Vec<(usize, u32)> = Vec::new();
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
                    if shape.shape_type != "polygon" {
                        return Err(wrong_type(src, index, shape, "region outline", "a polygon"));
                    }
                    check_points(src, index, shape)?;
                    if shape.points.len() < 3 {
                        return Err(point_count(src, index, shape, "a polygon needs at least 3"));
                    }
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
                ShapeRole::Direction(n) => {
                    match shape.shape_type.as_str() {
                        "line" | "linestrip" => {}
                        _ => {
                            return Err(wrong_type(
                                src,
                                index,
                                shape,
                                "direction stroke",
                                "a line or linestrip",
                            ));
                        }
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
        if let Some(&(index, region)) = stroke_shapes
            .iter()
            .find(|(_, n)| !region_shapes.contains_key(n))
        {
            return Err(Error::MissingRegion {
                source_name: src.to_owned(),
                index,
                label: self.shapes[index].label.clone(),
                region,
            });
        }

        let transform = self.transform(&region_shapes, options)?;
        let mut regions = Vec::with_capacity(region_shapes.len());
        for (&number, &index) in &region_shapes {
            let shape = &self.shapes[index];
            let px = dedup_outline(shape.pixel_points().collect());
            let mm = px.into_iter().map(|p| transform.to_mm(p)).collect();
            let region = Region::new(mm).map_err(|outline| Error::Outline {
                source_name: src.to_owned(),
                index,
                label: shape.label.clone(),
                outline,
            })?;
            regions.push(DesignRegion {
                number,
                label: shape.label.clone(),
                shape_index: index,
                region,
                strokes: Vec::new(),
            });
        }

        let mut dropped_strokes = Vec::new();
        for &(index, n) in &stroke_shapes {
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

        Ok(LabelmeDesign {
            source_name: src.to_owned(),
            regions,
            transform,
            options: *options,
            image: self.image_source()?,
            image_path: self.image_path.clone(),
            image_file: self.image_file(),
            image_size_px: self.image_width.zip(self.image_height),
            ignored,
            dropped_strokes,
        })
    }

    /// The pixel -> mm transform: longest side of the regions' bounding box -> `size_mm`.
    fn transform(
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
                source_name: self.origin.source_name.clone(),
                extent_px,
            });
        }
        Ok(PixelTransform {
            origin_px,
            mm_per_px,
        })
    }
}

impl FromStr for LabelmeDocument {
    type Err = Error;

    /// [`LabelmeDocument::from_json`] with the source name `<input>`.
    fn from_str(s: &str) -> Result<LabelmeDocument, Error> {
        LabelmeDocument::from_json(s, UNNAMED_SOURCE)
    }
}

/// Turns a serde_json failure into an [`Error`] naming the file and, for type errors inside a
/// shape, the shape.
fn json_error(bytes: &[u8], source_name: &str, e: &serde_json::Error) -> Error {
    use serde_json::error::Category;
    // Re-read untyped: a syntax error anywhere wins over a type error found before it (the
    // text is not JSON), and a valid text shows which shape is wrong.
    let value = match serde_json::from_slice::<Value>(bytes) {
        Ok(value) => value,
        Err(ve) => {
            return Error::Json {
                source_name: source_name.to_owned(),
                truncated: ve.classify() == Category::Eof,
                line: ve.line(),
                column: ve.column(),
                reason: strip_position(&ve),
            };
        }
    };
    let reason = strip_position(e);
    let position = (e.line() > 0).then(|| (e.line(), e.column()));
    if let Some(shapes) = value.get("shapes").and_then(Value::as_array) {
        for (index, s) in shapes.iter().enumerate() {
            if let Err(se) = Shape::deserialize(s) {
                let label = s
                    .get("label")
                    .and_then(Value::as_str)
                    .unwrap_or("no label")
                    .to_owned();
                let shape_reason = strip_position(&se);
                // The typed error's position belongs to this shape when it says the same.
                let position = if shape_reason == reason {
                    position
                } else {
                    None
                };
                return Error::ShapeFormat {
                    source_name: source_name.to_owned(),
                    index,
                    label,
                    reason: shape_reason,
                    position,
                };
            }
        }
    }
    Error::Format {
        source_name: source_name.to_owned(),
        reason,
        position,
    }
}

/// Longest serde message kept, in characters: serde quotes the offending value (`invalid
/// type: string "..."`), which may be a whole embedded image.
const MAX_REASON_CHARS: usize = 160;

/// serde_json's message without its " at line L column C" suffix (reported separately),
/// cut to [`MAX_REASON_CHARS`] and to one line.
fn strip_position(e: &serde_json::Error) -> String {
    let msg = e.to_string();
    let suffix = format!(" at line {} column {}", e.line(), e.column());
    let msg = msg.strip_suffix(&suffix).unwrap_or(&msg);
    let mut out: String = msg
        .chars()
        .take(MAX_REASON_CHARS)
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect();
    if msg.chars().nth(MAX_REASON_CHARS).is_some() {
        out.push_str("...");
    }
    out
}

fn decode_base64(data: &str) -> Result<Vec<u8>, String> {
    let engine = &base64::engine::general_purpose::STANDARD_PAD_INDIFFERENT;
    let result = if data.bytes().any(|b| b.is_ascii_whitespace()) {
        // Line-wrapped base64 (some writers wrap at 76 columns).
        let compact: Vec<u8> = data.bytes().filter(|b| !b.is_ascii_whitespace()).collect();
        engine.decode(compact)
    } else {
        engine.decode(data)
    };
    result.map_err(|e| e.to_string())
}

fn encode_base64(bytes: &[u8]) -> String {
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

fn wrong_type(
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

fn point_count(src: &str, index: usize, shape: &Shape, expected: &'static str) -> Error {
    Error::PointCount {
        source_name: src.to_owned(),
        index,
        label: shape.label.clone(),
        shape_type: shape.shape_type.clone(),
        count: shape.points.len(),
        expected,
    }
}

fn check_points(src: &str, index: usize, shape: &Shape) -> Result<(), Error> {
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

/// Drops exact consecutive duplicates and closing points equal to the first.
fn dedup_outline(mut points: Vec<Point>) -> Vec<Point> {
    points.dedup();
    while points.len() > 1 && points.first() == points.last() {
        points.pop();
    }
    points
}

/// Whether some point of the stroke lies in the closed region.
fn reaches_into(region: &Region, stroke: &Stroke) -> bool {
    region.contains(stroke.start)
        || region.contains(stroke.end)
        || region.first_crossing(stroke.start, stroke.end).is_some()
}

/// What a label makes of a shape (see the module docs for the exact rules).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShapeRole {
    /// `region-<N>`.
    Region(u32),
    /// `direction-<N>`.
    Direction(u32),
    /// Any other label.
    Other,
}

impl ShapeRole {
    /// Classifies a label. `Err` (with the reason) for `region-`/`direction-` followed by
    /// digits that are not a valid number: a leading zero, or a value above `u32::MAX`.
    pub fn parse(label: &str) -> Result<ShapeRole, String> {
        let (prefix, digits, make): (&str, &str, fn(u32) -> ShapeRole) =
            if let Some(d) = label.strip_prefix("region-") {
                ("region", d, ShapeRole::Region)
            } else if let Some(d) = label.strip_prefix("direction-") {
                ("direction", d, ShapeRole::Direction)
            } else {
                return Ok(ShapeRole::Other);
            };
        if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
            return Ok(ShapeRole::Other);
        }
        let trimmed = digits.trim_start_matches('0');
        if digits.len() > 1 && trimmed.len() < digits.len() {
            let canonical = if trimmed.is_empty() { "0" } else { trimmed };
            return Err(format!(
                "label number {} has a leading zero; write {prefix}-{}",
                crate::error::shorten(digits),
                crate::error::shorten(canonical)
            ));
        }
        digits.parse::<u32>().map(make).map_err(|_| {
            let digits = crate::error::shorten(digits);
            format!("label number {digits} is too large (at most {})", u32::MAX)
        })
    }

    /// The label this role is written with (`Other` has none).
    pub fn label(&self) -> Option<String> {
        match self {
            ShapeRole::Region(n) => Some(format!("region-{n}")),
            ShapeRole::Direction(n) => Some(format!("direction-{n}")),
            ShapeRole::Other => None,
        }
    }
}

/// Options for [`LabelmeDocument::to_design`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesignOptions {
    /// The longest side of the bounding box of all regions, in mm. Default: 100 mm (the
    /// authors' convention: the design is normalised to its longest side, then scaled to the
    /// physical size); allowed: 1 to 2000 mm (no hoop is larger).
    pub size_mm: f64,
}

impl Default for DesignOptions {
    fn default() -> DesignOptions {
        DesignOptions { size_mm: 100.0 }
    }
}

impl DesignOptions {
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
            "shape {} ({}): ignored: the label is neither region-<N> nor direction-<N>",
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
                    .map_err(|e| Error::ImageRead {
                        source_name: self.source_name.clone(),
                        path: path.clone(),
                        reason: e.to_string(),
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
    /// vertices, so possibly in reverse order and without repeated points) and one `line`
    /// per stroke, labelled `direction-N`. Ignored shapes are not part of a design and are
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

/// Builds a [`LabelmeDocument`] in code, in pixel coordinates.
///
/// ```
/// use embroider_core::pt;
/// use embroider_fields::{DesignOptions, LabelmeDocument};
///
/// let doc = LabelmeDocument::builder()
///     .image_size(200, 100)
///     .region(1, [pt(0.0, 0.0), pt(200.0, 0.0), pt(200.0, 100.0), pt(0.0, 100.0)])
///     .line(1, pt(20.0, 50.0), pt(180.0, 50.0))
///     .build();
/// let design = doc.to_design(&DesignOptions::default())?;
/// assert_eq!(design.regions[0].strokes.len(), 1);
/// # Ok::<(), embroider_fields::Error>(())
/// ```
#[derive(Debug, Clone, Default)]
pub struct DocumentBuilder {
    doc: LabelmeDocument,
}

impl DocumentBuilder {
    /// Sets `imagePath`.
    pub fn image_path(mut self, path: impl Into<String>) -> DocumentBuilder {
        self.doc.image_path = path.into();
        self
    }

    /// Embeds an image file's bytes as `imageData` (base64).
    pub fn image_data(mut self, bytes: &[u8]) -> DocumentBuilder {
        self.doc.image_data = Some(encode_base64(bytes));
        self
    }

    /// Sets `imageWidth` and `imageHeight`.
    pub fn image_size(mut self, width: u32, height: u32) -> DocumentBuilder {
        self.doc.image_width = Some(width);
        self.doc.image_height = Some(height);
        self
    }

    /// Adds the outline of region `n`: a `polygon` labelled `region-n`.
    pub fn region(mut self, n: u32, points: impl IntoIterator<Item = Point>) -> DocumentBuilder {
        self.doc
            .shapes
            .push(Shape::polygon(format!("region-{n}"), points));
        self
    }

    /// Adds a stroke of region `n`: a `line` labelled `direction-n`.
    pub fn line(mut self, n: u32, start: Point, end: Point) -> DocumentBuilder {
        self.doc
            .shapes
            .push(Shape::line(format!("direction-{n}"), start, end));
        self
    }

    /// Adds a stroke of region `n` as a `linestrip` labelled `direction-n`.
    pub fn linestrip(mut self, n: u32, points: impl IntoIterator<Item = Point>) -> DocumentBuilder {
        self.doc
            .shapes
            .push(Shape::linestrip(format!("direction-{n}"), points));
        self
    }

    /// Adds any shape.
    pub fn shape(mut self, shape: Shape) -> DocumentBuilder {
        self.doc.shapes.push(shape);
        self
    }

    /// The document (source name `<input>`, no folder).
    pub fn build(self) -> LabelmeDocument {
        self.doc
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn label_roles_are_exact() {
        assert_eq!(ShapeRole::parse("region-0"), Ok(ShapeRole::Region(0)));
        assert_eq!(ShapeRole::parse("region-12"), Ok(ShapeRole::Region(12)));
        assert_eq!(
            ShapeRole::parse("direction-10"),
            Ok(ShapeRole::Direction(10))
        );
        for other in [
            "region-1x",
            "region-",
            "region",
            "Region-1",
            "region-1 ",
            " region-1",
            "region--1",
            "region-+1",
            "region-1.0",
            "direction-1a",
            "eye",
            "",
        ] {
            assert_eq!(ShapeRole::parse(other), Ok(ShapeRole::Other), "{other}");
        }
        let e = ShapeRole::parse("region-01").unwrap_err();
        assert_eq!(e, "label number 01 has a leading zero; write region-1");
        let e = ShapeRole::parse("direction-00").unwrap_err();
        assert!(e.ends_with("write direction-0"), "{e}");
        assert!(
            ShapeRole::parse("region-4294967296")
                .unwrap_err()
                .contains("too large")
        );
        assert_eq!(
            ShapeRole::parse("region-4294967295"),
            Ok(ShapeRole::Region(u32::MAX))
        );
        assert_eq!(ShapeRole::Region(3).label().as_deref(), Some("region-3"));
    }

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
            let e = DesignOptions { size_mm: bad }.validate().unwrap_err();
            assert!(e.to_string().contains("size_mm"), "{e}");
        }
    }
}
