//! The page's API: the state as JSON, options, edits as small operations on the document,
//! save and downloads (`docs/serve.md`).

use std::sync::Arc;

use axum::body::{Body, Bytes};
use axum::extract::rejection::BytesRejection;
use axum::extract::{Path, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use embroider_core::pt;
use embroider_fields::serde_json::{self, Value, json};
use embroider_fields::{LabelmeDocument, MAX_COORDINATE_PX, Shape, ShapeRole};
use embroider_stitch::{Command, Format};
use serde::Deserialize;

use super::{STITCHES_PER_MINUTE, Session, Shared};
use crate::{Palette, ThreadReport, one_line};

/// An answer other than 200: a status and a one-line message, sent as `{"error": "..."}`.
#[derive(Debug)]
pub(super) struct ApiError {
    status: StatusCode,
    message: String,
}

impl ApiError {
    pub(super) fn new(status: StatusCode, message: impl Into<String>) -> ApiError {
        ApiError {
            status,
            message: message.into(),
        }
    }

    pub(super) fn internal(message: &str) -> ApiError {
        ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, message)
    }

    /// A well-formed request the design refuses (an invalid outline, an unknown palette):
    /// 422 with the CLI's one-line message.
    fn refused(e: &(dyn std::error::Error + 'static)) -> ApiError {
        ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, one_line(e))
    }

    fn edit(message: impl Into<String>) -> ApiError {
        ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, message)
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = json!({ "error": self.message }).to_string();
        (
            self.status,
            [(header::CONTENT_TYPE, HeaderValue::from_static(JSON))],
            body,
        )
            .into_response()
    }
}

const JSON: &str = "application/json";

fn json_response(v: &Value) -> Response {
    (
        [(header::CONTENT_TYPE, HeaderValue::from_static(JSON))],
        v.to_string(),
    )
        .into_response()
}

/// The body as `T`: 413 past the limit, 400 for anything that is not `T` in JSON (`NaN`
/// is not JSON; a string where a number goes names the field's type).
fn parse<T: serde::de::DeserializeOwned>(
    body: Result<Bytes, BytesRejection>,
) -> Result<T, ApiError> {
    let bytes = body.map_err(|r| {
        let status = r.status();
        let message = if status == StatusCode::PAYLOAD_TOO_LARGE {
            "request body too large".to_owned()
        } else {
            format!("request body: {}", r.body_text())
        };
        ApiError::new(status, message)
    })?;
    serde_json::from_slice(&bytes)
        .map_err(|e| ApiError::new(StatusCode::BAD_REQUEST, format!("request body: {e}")))
}

/// `GET /image`: the image bytes the design was opened with.
pub(super) async fn image(State(shared): State<Arc<Shared>>) -> Result<Response, ApiError> {
    let bytes = shared
        .with(|_, s| Ok(s.live.image_bytes().to_vec()))
        .await?;
    let kind = image_type(&bytes);
    Ok((
        [(header::CONTENT_TYPE, HeaderValue::from_static(kind))],
        Body::from(bytes),
    )
        .into_response())
}

/// The media type from the file's first bytes (the page is told `nosniff`).
fn image_type(b: &[u8]) -> &'static str {
    if b.starts_with(b"\x89PNG") {
        "image/png"
    } else if b.starts_with(&[0xff, 0xd8, 0xff]) {
        "image/jpeg"
    } else if b.starts_with(b"GIF8") {
        "image/gif"
    } else if b.len() > 12 && &b[..4] == b"RIFF" && &b[8..12] == b"WEBP" {
        "image/webp"
    } else if b.starts_with(b"BM") {
        "image/bmp"
    } else {
        "application/octet-stream"
    }
}

/// `GET /api/state`.
pub(super) async fn state(State(shared): State<Arc<Shared>>) -> Result<Response, ApiError> {
    let v = shared.with(|sh, s| Ok(state_json(sh, s))).await?;
    Ok(json_response(&v))
}

/// The options `POST /api/options` may set; absent ones stay.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct OptionsBody {
    trade_off: Option<f64>,
    thread_mm: Option<f64>,
    size_mm: Option<f64>,
    /// A built-in chart's name or `exact`.
    palette: Option<String>,
    max_threads: Option<usize>,
    background_angle_deg: Option<f64>,
}

/// `POST /api/options`: new options; the answer is the new state.
pub(super) async fn options(
    State(shared): State<Arc<Shared>>,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    let o: OptionsBody = parse(body)?;
    let v = shared
        .with(move |sh, s| {
            let mut p = s.live.params().clone();
            if let Some(x) = o.trade_off {
                p.trade_off = x;
            }
            if let Some(x) = o.thread_mm {
                p.thread_mm = x;
            }
            if let Some(x) = o.size_mm {
                p.size_mm = x;
            }
            if let Some(name) = o.palette {
                p.palette = match name.as_str() {
                    "exact" => Palette::Exact,
                    _ => Palette::Builtin(name),
                };
            }
            if let Some(x) = o.max_threads {
                p.max_threads = x;
            }
            if let Some(x) = o.background_angle_deg {
                p.background_angle_deg = x;
            }
            let rerun = s.live.set_params(p).map_err(|e| ApiError::refused(&e))?;
            s.last = Some(rerun);
            Ok(state_json(sh, s))
        })
        .await?;
    Ok(json_response(&v))
}

/// One edit of the document (`POST /api/edit`, `{"op": "...", ...}`). Shapes are named by
/// their index in the document, points by their index in the shape; coordinates are image
/// pixels.
#[derive(Debug, Deserialize)]
#[serde(tag = "op", rename_all = "snake_case")]
enum Edit {
    /// Move a stroke end or a vertex of an outline or a hole.
    MovePoint {
        shape: usize,
        point: usize,
        to: [f64; 2],
    },
    /// A new vertex of an outline or a hole before vertex `before` (`before` = the vertex
    /// count appends).
    InsertPoint {
        shape: usize,
        before: usize,
        at: [f64; 2],
    },
    /// Delete a vertex of an outline or a hole.
    DeletePoint { shape: usize, point: usize },
    /// A new stroke `direction-N`; `region` N, or the region containing its first point.
    AddStroke {
        region: Option<u32>,
        points: Vec<[f64; 2]>,
    },
    /// Delete a shape (a stroke, a hole, or a region's outline alone).
    DeleteShape { shape: usize },
    /// Delete `region-N` with its holes `hole-N` and strokes `direction-N`.
    DeleteRegion { region: u32 },
    /// A new region `region-N`, N the next free number, with a first stroke `direction-N`
    /// (the pipeline needs one per region): `stroke`, or across the outline's longest
    /// extent.
    AddRegion {
        points: Vec<[f64; 2]>,
        stroke: Option<Vec<[f64; 2]>>,
    },
}

/// `POST /api/edit`: the edit on a copy of the document; the pipeline's refusal (422, its
/// one-line message) keeps the previous document.
pub(super) async fn edit(
    State(shared): State<Arc<Shared>>,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    let e: Edit = parse(body)?;
    let v = shared
        .with(move |sh, s| {
            let doc = apply(s.live.document(), e)?;
            let rerun = s
                .live
                .set_document(doc)
                .map_err(|e| ApiError::refused(&e))?;
            s.last = Some(rerun);
            s.dirty = true;
            Ok(state_json(sh, s))
        })
        .await?;
    Ok(json_response(&v))
}

/// `POST /api/save`: the document written back over the design file (see `save.rs`).
pub(super) async fn save(State(shared): State<Arc<Shared>>) -> Result<Response, ApiError> {
    let v = shared
        .with(|sh, s| {
            let text = s
                .live
                .document()
                .to_json_string()
                .map_err(|e| ApiError::refused(&e))?;
            super::save::write_atomically(&sh.file, text.as_bytes())
                .map_err(|e| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, one_line(&e)))?;
            s.dirty = false;
            Ok(json!({
                "saved": sh.file.display().to_string(),
                "backup": super::save::backup_path(&sh.file).display().to_string(),
            }))
        })
        .await?;
    Ok(json_response(&v))
}

/// `GET /download/{dst,exp,pes,jef}`: the design in that machine format, as an attachment.
pub(super) async fn download(
    State(shared): State<Arc<Shared>>,
    Path(format): Path<String>,
) -> Result<Response, ApiError> {
    let (format, ext) = match format.as_str() {
        "dst" => (Format::Dst, "dst"),
        "exp" => (Format::Exp, "exp"),
        "pes" => (Format::Pes, "pes"),
        "jef" => (Format::Jef, "jef"),
        _ => return Err(ApiError::new(StatusCode::NOT_FOUND, "not found")),
    };
    let (bytes, stem) = shared
        .with(move |sh, s| {
            let mut out = Vec::new();
            format
                .write(&s.live.output().design, &mut out)
                .map_err(|e| ApiError::refused(&e))?;
            Ok((out, file_stem(&sh.file)))
        })
        .await?;
    let disposition = format!("attachment; filename=\"{stem}.{ext}\"");
    let disposition =
        HeaderValue::from_str(&disposition).map_err(|_| ApiError::internal("bad file name"))?;
    Ok((
        [
            (
                header::CONTENT_TYPE,
                HeaderValue::from_static("application/octet-stream"),
            ),
            (header::CONTENT_DISPOSITION, disposition),
        ],
        Body::from(bytes),
    )
        .into_response())
}

/// The design file's stem, in characters safe inside a quoted header value.
fn file_stem(file: &std::path::Path) -> String {
    let stem = file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let safe: String = stem
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    if safe.is_empty() {
        "design".to_owned()
    } else {
        safe
    }
}

/// The document with `edit` made, or why it cannot be made (the pipeline checks the rest).
fn apply(doc: &LabelmeDocument, edit: Edit) -> Result<LabelmeDocument, ApiError> {
    let mut doc = doc.clone();
    match edit {
        Edit::MovePoint { shape, point, to } => {
            let to = coordinate(to)?;
            let s = shape_mut(&mut doc, shape)?;
            let n = s.points.len();
            *s.points
                .get_mut(point)
                .ok_or_else(|| no_point(shape, point, n))? = to;
        }
        Edit::InsertPoint { shape, before, at } => {
            let at = coordinate(at)?;
            let s = outline_mut(&mut doc, shape)?;
            if before > s.points.len() {
                return Err(no_point(shape, before, s.points.len()));
            }
            s.points.insert(before, at);
        }
        Edit::DeletePoint { shape, point } => {
            let s = outline_mut(&mut doc, shape)?;
            let n = s.points.len();
            if point >= n {
                return Err(no_point(shape, point, n));
            }
            if n <= 3 {
                let instead = match ShapeRole::parse(&s.label) {
                    Ok(ShapeRole::Hole(_)) => "hole",
                    _ => "region",
                };
                return Err(ApiError::edit(format!(
                    "shape {shape} ({}): an outline keeps at least 3 vertices; delete the {instead} instead",
                    s.label
                )));
            }
            s.points.remove(point);
        }
        Edit::AddStroke { region, points } => {
            let points = coordinates(points, 2, "a stroke")?;
            let start = points[0];
            let number = match region {
                Some(n) => {
                    region_outline(&doc, n)
                        .ok_or_else(|| ApiError::edit(format!("region-{n}: no such region")))?;
                    if !in_region(&doc, n, start) {
                        return Err(ApiError::edit(format!(
                            "the stroke starts at ({:.1}, {:.1}) px, outside region-{n}",
                            start[0], start[1]
                        )));
                    }
                    n
                }
                None => regions(&doc)
                    .map(|(n, _)| n)
                    .find(|&n| in_region(&doc, n, start))
                    .ok_or_else(|| {
                        ApiError::edit(format!(
                            "the stroke starts at ({:.1}, {:.1}) px, outside every region",
                            start[0], start[1]
                        ))
                    })?,
            };
            doc.shapes.push(stroke_shape(number, &points));
        }
        Edit::DeleteShape { shape } => {
            shape_mut(&mut doc, shape)?;
            doc.shapes.remove(shape);
        }
        Edit::DeleteRegion { region } => {
            region_outline(&doc, region)
                .ok_or_else(|| ApiError::edit(format!("region-{region}: no such region")))?;
            doc.shapes.retain(|s| {
                !matches!(ShapeRole::parse(&s.label),
                    Ok(ShapeRole::Region(n) | ShapeRole::Hole(n) | ShapeRole::Direction(n)) if n == region)
            });
        }
        Edit::AddRegion { points, stroke } => {
            let points = coordinates(points, 3, "an outline")?;
            let stroke = match stroke {
                Some(s) => coordinates(s, 2, "a stroke")?,
                None => longest_extent(&points),
            };
            let next = regions(&doc).map(|(n, _)| n).max().map_or(1, |n| n + 1);
            doc.shapes.push(Shape::polygon(
                format!("region-{next}"),
                pixel_points(&points),
            ));
            doc.shapes.push(stroke_shape(next, &stroke));
        }
    }
    Ok(doc)
}

/// A stroke across the outline along its longer side: from the leftmost to the rightmost
/// vertex (or topmost to bottommost), pulled a fifth of the way towards the middle so that it
/// lies inside a convex outline. Linear in the vertices, whatever the body holds.
fn longest_extent(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let extreme = |axis: usize| {
        let cmp = |a: &&[f64; 2], b: &&[f64; 2]| a[axis].total_cmp(&b[axis]);
        let lo = *points.iter().min_by(cmp).unwrap_or(&points[0]);
        let hi = *points.iter().max_by(cmp).unwrap_or(&points[0]);
        (hi[axis] - lo[axis], lo, hi)
    };
    let (wx, ax, bx) = extreme(0);
    let (wy, ay, by) = extreme(1);
    let (a, b) = if wx >= wy { (ax, bx) } else { (ay, by) };
    let mid = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
    let pull = |p: [f64; 2]| {
        let q = [p[0] + (mid[0] - p[0]) * 0.2, p[1] + (mid[1] - p[1]) * 0.2];
        [px(q[0]), px(q[1])]
    };
    vec![pull(a), pull(b)]
}

/// A stroke `direction-{number}`: a `line` of two points, a `linestrip` of more.
fn stroke_shape(number: u32, points: &[[f64; 2]]) -> Shape {
    let kind = if points.len() == 2 {
        "line"
    } else {
        "linestrip"
    };
    Shape::new(format!("direction-{number}"), kind, pixel_points(points))
}

fn pixel_points(points: &[[f64; 2]]) -> impl Iterator<Item = embroider_core::Point> + '_ {
    points.iter().map(|&[x, y]| pt(x, y))
}

fn shape_mut(doc: &mut LabelmeDocument, shape: usize) -> Result<&mut Shape, ApiError> {
    let n = doc.shapes.len();
    doc.shapes
        .get_mut(shape)
        .ok_or_else(|| ApiError::edit(format!("shape {shape}: no such shape ({n} shapes)")))
}

/// A region's outline or a hole: vertices are inserted and deleted only there (a stroke keeps
/// its two ends).
fn outline_mut(doc: &mut LabelmeDocument, shape: usize) -> Result<&mut Shape, ApiError> {
    let s = shape_mut(doc, shape)?;
    match ShapeRole::parse(&s.label) {
        Ok(ShapeRole::Region(_) | ShapeRole::Hole(_)) => Ok(s),
        _ => Err(ApiError::edit(format!(
            "shape {shape} ({}): vertices are added and deleted on region outlines and holes only",
            s.label
        ))),
    }
}

fn no_point(shape: usize, point: usize, n: usize) -> ApiError {
    ApiError::edit(format!("shape {shape}: no point {point} ({n} points)"))
}

/// A finite pixel coordinate within the reader's bounds.
fn coordinate(p: [f64; 2]) -> Result<[f64; 2], ApiError> {
    if p.iter()
        .all(|v| v.is_finite() && v.abs() <= MAX_COORDINATE_PX)
    {
        Ok(p)
    } else {
        Err(ApiError::edit(format!(
            "point ({}, {}) is not a pixel coordinate (finite, at most {MAX_COORDINATE_PX} in size)",
            p[0], p[1]
        )))
    }
}

fn coordinates(points: Vec<[f64; 2]>, min: usize, what: &str) -> Result<Vec<[f64; 2]>, ApiError> {
    if points.len() < min {
        return Err(ApiError::edit(format!(
            "{what} needs at least {min} points, got {}",
            points.len()
        )));
    }
    points.into_iter().map(coordinate).collect()
}

/// The regions' numbers and outlines, in document order.
fn regions(doc: &LabelmeDocument) -> impl Iterator<Item = (u32, &[[f64; 2]])> {
    doc.shapes
        .iter()
        .filter_map(|s| match ShapeRole::parse(&s.label) {
            Ok(ShapeRole::Region(n)) => Some((n, s.points.as_slice())),
            _ => None,
        })
}

fn region_outline(doc: &LabelmeDocument, n: u32) -> Option<&[[f64; 2]]> {
    regions(doc).find(|&(m, _)| m == n).map(|(_, o)| o)
}

/// Whether `p` is inside region `n`: inside its outline and outside its holes.
fn in_region(doc: &LabelmeDocument, n: u32, p: [f64; 2]) -> bool {
    let in_hole = || {
        doc.shapes.iter().any(|s| {
            matches!(ShapeRole::parse(&s.label), Ok(ShapeRole::Hole(m)) if m == n)
                && contains(&s.points, p)
        })
    };
    region_outline(doc, n).is_some_and(|o| contains(o, p)) && !in_hole()
}

/// Whether `p` is inside the polygon (even-odd rule).
fn contains(polygon: &[[f64; 2]], p: [f64; 2]) -> bool {
    let mut inside = false;
    let mut j = polygon.len().wrapping_sub(1);
    for (i, a) in polygon.iter().enumerate() {
        let b = polygon[j];
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

/// Pixel coordinates rounded to 0.01 px: the page draws at most at that precision and the
/// state stays a fraction of the size.
fn px(v: f64) -> f64 {
    (v * 100.0).round() / 100.0
}

/// Everything the page draws (see `docs/serve.md`).
fn state_json(shared: &Shared, s: &Session) -> Value {
    let live = &s.live;
    let doc = live.document();
    let out = live.output();
    let report = &out.report;
    let params = live.params();
    let shapes: Vec<Value> = doc
        .shapes
        .iter()
        .enumerate()
        .map(|(index, sh)| {
            let (role, number) = match ShapeRole::parse(&sh.label) {
                Ok(ShapeRole::Region(n)) => ("region", Some(n)),
                Ok(ShapeRole::Hole(n)) => ("hole", Some(n)),
                Ok(ShapeRole::Direction(n)) => ("direction", Some(n)),
                _ => ("other", None),
            };
            json!({
                "index": index, "label": sh.label, "role": role, "number": number,
                "shape_type": sh.shape_type, "points": sh.points,
            })
        })
        .collect();
    let width_px = params.thread_mm * live.px_per_mm();
    let design = &out.design;
    let layers: Vec<Value> = design
        .color_blocks()
        .map(|block| {
            let mut runs: Vec<Vec<f64>> = Vec::new();
            let mut run: Vec<f64> = Vec::new();
            let mut at = None;
            for st in block.stitches {
                match st.command {
                    Command::Stitch => {
                        if run.is_empty()
                            && let Some(a) = at
                        {
                            let q = live.design_to_px(a);
                            run.extend([px(q.x), px(q.y)]);
                        }
                        let q = live.design_to_px(pt(st.x, st.y));
                        run.extend([px(q.x), px(q.y)]);
                        at = Some(st.pos());
                    }
                    Command::Jump => {
                        runs.extend((run.len() >= 4).then(|| std::mem::take(&mut run)));
                        run.clear();
                        at = Some(st.pos());
                    }
                    _ => {
                        runs.extend((run.len() >= 4).then(|| std::mem::take(&mut run)));
                        run.clear();
                    }
                }
            }
            runs.extend((run.len() >= 4).then_some(run));
            json!({
                "thread": block.thread.map(ThreadReport::of),
                "width_px": width_px,
                "runs": runs,
            })
        })
        .collect();
    let regions: Vec<Value> = report
        .regions
        .iter()
        .map(|r| {
            json!({
                "number": r.number,
                "label": r.label,
                "flat": r.flat,
                "background": report.threads.get(r.background_thread),
                "foreground": r.foreground_thread.and_then(|i| report.threads.get(i)),
                "predicted_delta_e": r.predicted_delta_e,
                "stitches": r.layers.iter().map(|l| l.stitches).sum::<usize>(),
            })
        })
        .collect();
    let palette = match &params.palette {
        Palette::Builtin(name) => name.clone(),
        Palette::Exact => "exact".to_owned(),
        Palette::Custom(c) => c.name.clone(),
    };
    let mut palettes: Vec<&str> = embroider_color::BUILTIN_CATALOGUES.to_vec();
    palettes.push("exact");
    let (image_w, image_h) = image_size(live.image_bytes())
        .unwrap_or((doc.image_width.unwrap_or(0), doc.image_height.unwrap_or(0)));
    let c = &report.counts;
    json!({
        "file": shared.file.file_name().map(|n| n.to_string_lossy().into_owned()),
        "dirty": s.dirty,
        "image": { "url": "/image", "width": image_w, "height": image_h },
        "px_per_mm": live.px_per_mm(),
        "shapes": shapes,
        "options": {
            "trade_off": params.trade_off,
            "thread_mm": params.thread_mm,
            "size_mm": params.size_mm,
            "palette": palette,
            "max_threads": params.max_threads,
            "background_angle_deg": params.background_angle_deg,
        },
        "palettes": palettes,
        "layers": layers,
        "regions": regions,
        "totals": {
            "stitches": c.stitches,
            "color_changes": c.color_changes,
            "trims": c.trims,
            "jumps": c.jumps,
            "threads": report.threads.len(),
            "thread_length_mm": report.thread_length_mm,
            "size_mm": report.size_mm,
            "stitches_per_minute": STITCHES_PER_MINUTE,
            "sewing_minutes": c.stitches as f64 / STITCHES_PER_MINUTE,
        },
        "rerun": s.last.as_ref().map(|r| json!({
            "traced": r.traced, "resolved": r.resolved, "ms": r.ms,
        })),
        "pipeline_ms": report.timings.total_ms,
        "warnings": report.warnings,
    })
}

/// The image's pixel size, from its header.
fn image_size(bytes: &[u8]) -> Option<(u32, u32)> {
    image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .ok()?
        .into_dimensions()
        .ok()
}

#[cfg(test)]
mod tests {
    use super::contains;

    #[test]
    fn even_odd_containment() {
        let square = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]];
        assert!(contains(&square, [5.0, 5.0]));
        assert!(!contains(&square, [15.0, 5.0]));
        assert!(!contains(&[], [0.0, 0.0]));
    }
}
