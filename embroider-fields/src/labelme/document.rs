//! The Labelme file as written: the serde model, reading and writing JSON, `imageData`, and
//! a builder for documents made in code.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::str::FromStr;

use base64::Engine as _;
use embroider_core::{Point, pt};
use serde::{Deserialize, Deserializer, Serialize};
use serde_json::{Map, Value};

use super::{LABELME_VERSION, MAX_COORDINATE_PX, UNNAMED_SOURCE};
use crate::error::Error;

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
        let bytes = std::fs::read(path).map_err(|source| Error::Io {
            source_name: name.clone(),
            source,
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
        reader.read_to_end(&mut bytes).map_err(|source| Error::Io {
            source_name: source_name.to_owned(),
            source,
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
        serde_json::to_string_pretty(self).map_err(|e| self.write_failed(e.into()))
    }

    /// Writes [`LabelmeDocument::to_json_string`] to `writer`.
    pub fn write_json(&self, mut writer: impl Write) -> Result<(), Error> {
        let text = self.to_json_string()?;
        writer
            .write_all(text.as_bytes())
            .map_err(|e| self.write_failed(e.into()))
    }

    fn write_failed(&self, source: Box<dyn std::error::Error + Send + Sync>) -> Error {
        Error::WriteFailed {
            source_name: self.origin.source_name.clone(),
            source,
        }
    }

    /// serde_json writes NaN as `null`, which would not read back: refuse instead.
    fn check_writable(&self) -> Result<(), Error> {
        for (index, s) in self.shapes.iter().enumerate() {
            for (k, &[x, y]) in s.points.iter().enumerate() {
                if !x.is_finite() || !y.is_finite() {
                    return Err(Error::Write {
                        source_name: self.origin.source_name.clone(),
                        reason: format!(
                            "shape {index} ({}): point {k} ({x}, {y}) is not finite",
                            s.label
                        ),
                    });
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
                .map_err(|source| Error::ImageData {
                    source_name: self.origin.source_name.clone(),
                    source,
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

fn decode_base64(data: &str) -> Result<Vec<u8>, base64::DecodeError> {
    let engine = &base64::engine::general_purpose::STANDARD_PAD_INDIFFERENT;
    if data.bytes().any(|b| b.is_ascii_whitespace()) {
        // Line-wrapped base64 (some writers wrap at 76 columns).
        let compact: Vec<u8> = data.bytes().filter(|b| !b.is_ascii_whitespace()).collect();
        engine.decode(compact)
    } else {
        engine.decode(data)
    }
}

fn encode_base64(bytes: &[u8]) -> String {
    base64::engine::general_purpose::STANDARD.encode(bytes)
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

    /// Adds a hole of region `n`: a `polygon` labelled `hole-n` (one per call; a region may
    /// have several).
    pub fn hole(mut self, n: u32, points: impl IntoIterator<Item = Point>) -> DocumentBuilder {
        self.doc
            .shapes
            .push(Shape::polygon(format!("hole-{n}"), points));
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
