//! Previews of a [`Design`]: SVG (vector, in mm) and PNG (raster, on a fabric colour), so a
//! person can judge the density and the direction of the stitches before sewing.
//!
//! Threads are drawn in stitching order, later stitches on top, with their real width. In
//! the SVG, jumps are thin dashed grey lines on top of everything; the PNG leaves them out
//! (they are not sewn; a trim cuts them away).

use std::io::Write;

use embroider_core::{BBox, Point, pt};

use embroider_core::internals::require_positive;
use image::{ImageEncoder, RgbImage};
use tiny_skia::{PathBuilder, Pixmap, Transform};

use crate::error::check_finite;
use crate::{Command, Design, Error, placeholder_thread};

/// Largest PNG preview, in pixels (about 200 MB while it is drawn in RGBA, 150 MB of RGB
/// after).
pub const MAX_PREVIEW_PIXELS: u64 = 50_000_000;

/// Parameters of [`render_svg`] and [`render_png`].
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct PreviewParams {
    /// Drawn width of a thread, in mm. Default: [`embroider_core::DEFAULT_THREAD_WIDTH_MM`],
    /// 0.4 mm; draw with the width the design was planned for.
    pub thread_width_mm: f64,
    /// PNG scale, in pixels per mm. Default: 10 px/mm.
    pub px_per_mm: f64,
    /// Fabric (background) colour as 8-bit sRGB. Default: ivory `#F4EFE1`.
    pub fabric: [u8; 3],
    /// Empty border around the stitches, in mm. Default: 2 mm.
    pub margin_mm: f64,
    /// Whether the SVG shows jumps (thin, dashed, grey). Default: true.
    pub show_jumps: bool,
}

impl Default for PreviewParams {
    fn default() -> PreviewParams {
        PreviewParams::DEFAULT
    }
}

embroider_core::setters!(PreviewParams {
    with_thread_width_mm => thread_width_mm: f64,
    with_px_per_mm => px_per_mm: f64,
    with_fabric => fabric: [u8; 3],
    with_margin_mm => margin_mm: f64,
    with_show_jumps => show_jumps: bool,
});

impl PreviewParams {
    /// The defaults written on each field.
    pub const DEFAULT: PreviewParams = PreviewParams {
        thread_width_mm: embroider_core::DEFAULT_THREAD_WIDTH_MM,
        px_per_mm: 10.0,
        fabric: [0xF4, 0xEF, 0xE1],
        margin_mm: 2.0,
        show_jumps: true,
    };

    /// Rejects NaN, zero and negative values (the margin may be zero).
    pub fn validate(&self) -> Result<(), Error> {
        require_positive("thread_width_mm", self.thread_width_mm)?;
        require_positive("px_per_mm", self.px_per_mm)?;
        embroider_core::internals::require_range("margin_mm", self.margin_mm, 0.0, 1e4)?;
        Ok(())
    }
}

/// A polyline to draw: a run of consecutive stitches of one colour, or one jump.
struct Stroke {
    points: Vec<Point>,
    rgb: [u8; 3],
    jump: bool,
}

/// The design as strokes in stitching order.
fn strokes(design: &Design) -> Vec<Stroke> {
    let color = |block: usize| {
        design
            .threads
            .get(block)
            .map_or_else(|| placeholder_thread(block).rgb, |t| t.rgb)
    };
    let mut out = Vec::new();
    let mut block = 0;
    let mut run: Vec<Point> = Vec::new();
    // The last penetration of the current run, and the last position the frame moved to.
    let mut last: Option<Point> = None;
    let mut pos = pt(0.0, 0.0);
    let flush = |run: &mut Vec<Point>, out: &mut Vec<Stroke>, block: usize| {
        if !run.is_empty() {
            out.push(Stroke {
                points: std::mem::take(run),
                rgb: color(block),
                jump: false,
            });
        }
    };
    for s in &design.stitches {
        match s.command {
            Command::Stitch => {
                if run.is_empty()
                    && let Some(p) = last
                {
                    // The thread runs from the last penetration of this block.
                    run.push(p);
                }
                run.push(s.pos());
                last = Some(s.pos());
                pos = s.pos();
            }
            Command::Jump => {
                flush(&mut run, &mut out, block);
                out.push(Stroke {
                    points: vec![pos, s.pos()],
                    rgb: [128, 128, 128],
                    jump: true,
                });
                last = None;
                pos = s.pos();
            }
            Command::Trim | Command::End => {
                flush(&mut run, &mut out, block);
                last = None;
            }
            Command::ColorChange => {
                flush(&mut run, &mut out, block);
                block += 1;
                last = None;
            }
        }
    }
    flush(&mut run, &mut out, block);
    // Jumps that do not move (a jump to the origin first) draw nothing.
    out.retain(|s| !(s.jump && s.points[0] == s.points[1]));
    out
}

/// The box drawn: the stitches' bounds (or a point at the origin) with the margin.
fn view_box(design: &Design, params: &PreviewParams) -> BBox {
    let b = design
        .stitches
        .iter()
        .filter(|s| s.command == Command::Stitch)
        .map(|s| s.pos())
        .fold(None::<BBox>, |acc, p| {
            Some(match acc {
                Some(mut b) => {
                    b.include(p);
                    b
                }
                None => BBox::new(p, p),
            })
        })
        .unwrap_or_else(|| BBox::new(pt(0.0, 0.0), pt(0.0, 0.0)));
    b.inflate(params.margin_mm + params.thread_width_mm / 2.0)
}

fn hex(rgb: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", rgb[0], rgb[1], rgb[2])
}

/// Writes an SVG preview: a `viewBox` in design millimetres (y down, as the design), the
/// fabric as background, each run of stitches as a polyline of its thread's colour and
/// width, in stitching order. Numbers are written with 3 decimals, so the output is
/// byte-for-byte deterministic. Jumps (outside the design's stitch bounds too) are clipped
/// to the view.
pub fn render_svg(design: &Design, params: &PreviewParams, w: impl Write) -> Result<(), Error> {
    render_svg_with_connectors(design, &[], params, w)
}

/// [`render_svg`], with `connectors` (segments in the design's coordinates, such as
/// `embroider_cli::PipelineOutput::connectors`) drawn over the stitches in their own group,
/// `<g id="connectors">`, a thin magenta line each, so a viewer can show or hide them
/// (the hops that join lines, which a viewer looks for first). No group without connectors.
pub fn render_svg_with_connectors(
    design: &Design,
    connectors: &[[Point; 2]],
    params: &PreviewParams,
    mut w: impl Write,
) -> Result<(), Error> {
    params.validate()?;
    for (i, c) in connectors.iter().enumerate() {
        check_finite(i, c)?;
    }
    let vb = view_box(design, params);
    let (x0, y0, vw, vh) = (vb.min.x, vb.min.y, vb.width(), vb.height());
    let mut s = String::new();
    s.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    s.push_str(&format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{vw:.3}mm\" height=\"{vh:.3}mm\" viewBox=\"{x0:.3} {y0:.3} {vw:.3} {vh:.3}\">\n"
    ));
    s.push_str(&format!(
        "<rect x=\"{x0:.3}\" y=\"{y0:.3}\" width=\"{vw:.3}\" height=\"{vh:.3}\" fill=\"{}\"/>\n",
        hex(params.fabric)
    ));
    let all = strokes(design);
    s.push_str(&format!(
        "<g fill=\"none\" stroke-linecap=\"round\" stroke-linejoin=\"round\" stroke-width=\"{:.3}\">\n",
        params.thread_width_mm
    ));
    for st in all.iter().filter(|st| !st.jump) {
        s.push_str(&format!("<polyline stroke=\"{}\" points=\"", hex(st.rgb)));
        for (i, p) in st.points.iter().enumerate() {
            if i > 0 {
                s.push(' ');
            }
            s.push_str(&format!("{:.3},{:.3}", p.x, p.y));
        }
        s.push_str("\"/>\n");
    }
    s.push_str("</g>\n");
    if params.show_jumps {
        let width = params.thread_width_mm / 4.0;
        s.push_str(&format!(
            "<g fill=\"none\" stroke=\"#808080\" stroke-width=\"{width:.3}\" stroke-dasharray=\"{:.3} {:.3}\">\n",
            4.0 * width,
            4.0 * width
        ));
        for st in all.iter().filter(|st| st.jump) {
            let (a, b) = (st.points[0], st.points[1]);
            s.push_str(&format!(
                "<line x1=\"{:.3}\" y1=\"{:.3}\" x2=\"{:.3}\" y2=\"{:.3}\"/>\n",
                a.x, a.y, b.x, b.y
            ));
        }
        s.push_str("</g>\n");
    }
    if !connectors.is_empty() {
        s.push_str(&format!(
            "<g id=\"connectors\" fill=\"none\" stroke=\"#ff00ff\" stroke-linecap=\"round\" stroke-width=\"{:.3}\">\n",
            params.thread_width_mm / 3.0
        ));
        for [a, b] in connectors {
            s.push_str(&format!(
                "<line x1=\"{:.3}\" y1=\"{:.3}\" x2=\"{:.3}\" y2=\"{:.3}\"/>\n",
                a.x, a.y, b.x, b.y
            ));
        }
        s.push_str("</g>\n");
    }
    s.push_str("</svg>\n");
    w.write_all(s.as_bytes())?;
    Ok(())
}

/// Renders a PNG-ready preview at `px_per_mm`, on the fabric colour: each run of
/// consecutive stitches of one thread is one anti-aliased stroked path (tiny-skia) of the
/// thread's width with round caps and joins, drawn in stitching order, so a joint between
/// two stitches is covered once. Jumps are not drawn. The result is deterministic (the same
/// bytes for the same design and parameters).
pub fn render_png(design: &Design, params: &PreviewParams) -> Result<RgbImage, Error> {
    params.validate()?;
    let vb = view_box(design, params);
    let s = params.px_per_mm;
    let width = (vb.width() * s).ceil().max(1.0);
    let height = (vb.height() * s).ceil().max(1.0);
    if width * height > MAX_PREVIEW_PIXELS as f64 {
        return Err(Error::PreviewTooLarge {
            width: width as u64,
            height: height as u64,
            limit: MAX_PREVIEW_PIXELS,
        });
    }
    let (w, h) = (width as u32, height as u32);
    let mut pixmap = Pixmap::new(w, h)
        .ok_or_else(|| Error::Image(format!("cannot allocate a {w} x {h} pixel preview")))?;
    let [r, g, b] = params.fabric;
    pixmap.fill(tiny_skia::Color::from_rgba8(r, g, b, 255));
    let stroke = tiny_skia::Stroke {
        width: (params.thread_width_mm * s) as f32,
        line_cap: tiny_skia::LineCap::Round,
        line_join: tiny_skia::LineJoin::Round,
        ..tiny_skia::Stroke::default()
    };
    // Pixel coordinates (f32, as tiny-skia draws), relative to the view box.
    let to_px = |p: Point| (((p.x - vb.min.x) * s) as f32, ((p.y - vb.min.y) * s) as f32);
    let mut paint = tiny_skia::Paint {
        anti_alias: true,
        ..tiny_skia::Paint::default()
    };
    for st in strokes(design).iter().filter(|st| !st.jump) {
        let mut path = PathBuilder::new();
        let (x, y) = to_px(st.points[0]);
        path.move_to(x, y);
        if st.points.len() == 1 {
            // A lone penetration: a zero-length line, which the round caps draw as a dot.
            path.line_to(x, y);
        }
        for &p in &st.points[1..] {
            let (x, y) = to_px(p);
            path.line_to(x, y);
        }
        let Some(path) = path.finish() else {
            continue;
        };
        let [r, g, b] = st.rgb;
        paint.set_color_rgba8(r, g, b, 255);
        pixmap.stroke_path(&path, &paint, &stroke, Transform::identity(), None);
    }
    // The fabric is opaque, so every pixel is: premultiplied RGBA is plain RGBA, and
    // dropping the alpha gives the RGB image (compacted in place, no second buffer).
    let mut data = pixmap.take();
    for i in 0..(w as usize * h as usize) {
        data.copy_within(4 * i..4 * i + 3, 3 * i);
    }
    data.truncate(3 * w as usize * h as usize);
    data.shrink_to_fit();
    RgbImage::from_raw(w, h, data)
        .ok_or_else(|| Error::Image("preview buffer of the wrong size".to_string()))
}

/// Renders the PNG preview ([`render_png`]) and encodes it to `w`.
pub fn write_png(design: &Design, params: &PreviewParams, w: impl Write) -> Result<(), Error> {
    encode_png(&render_png(design, params)?, w)
}

/// The picture `image` (cropped to `crop` = `(x0, y0, x1, y1)` in pixels, clamped to the
/// image) scaled to the preview's height, and the PNG preview of `design` to its right:
/// the picture and what will be sewn, side by side, in the threads' own colours.
pub fn render_compare(
    design: &Design,
    image: &RgbImage,
    crop: (u32, u32, u32, u32),
    params: &PreviewParams,
) -> Result<RgbImage, Error> {
    let right = render_png(design, params)?;
    let (x0, y0) = (
        crop.0.min(image.width() - 1),
        crop.1.min(image.height() - 1),
    );
    let (x1, y1) = (
        crop.2.clamp(x0 + 1, image.width()),
        crop.3.clamp(y0 + 1, image.height()),
    );
    let part = image::imageops::crop_imm(image, x0, y0, x1 - x0, y1 - y0).to_image();
    let h = right.height();
    let w =
        ((f64::from(part.width()) * f64::from(h) / f64::from(part.height())).round() as u32).max(1);
    if (f64::from(w) + f64::from(right.width())) * f64::from(h) > MAX_PREVIEW_PIXELS as f64 {
        return Err(Error::PreviewTooLarge {
            width: u64::from(w) + u64::from(right.width()),
            height: u64::from(h),
            limit: MAX_PREVIEW_PIXELS,
        });
    }
    let left = image::imageops::resize(&part, w, h, image::imageops::FilterType::Triangle);
    let mut out = RgbImage::from_pixel(w + right.width(), h, image::Rgb(params.fabric));
    image::imageops::replace(&mut out, &left, 0, 0);
    image::imageops::replace(&mut out, &right, i64::from(w), 0);
    Ok(out)
}

/// Encodes an RGB image as PNG.
pub fn encode_png(img: &RgbImage, w: impl Write) -> Result<(), Error> {
    image::codecs::png::PngEncoder::new(w)
        .write_image(
            img.as_raw(),
            img.width(),
            img.height(),
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| match e {
            image::ImageError::IoError(io) => Error::Io(io),
            other => Error::Image(other.to_string()),
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny() -> Design {
        let mut d = Design::default();
        d.jump_to(pt(0.0, 0.0));
        d.stitch_to(pt(0.0, 0.0));
        d.stitch_to(pt(5.0, 0.0));
        d.stitch_to(pt(5.0, 5.0));
        d.trim();
        d.jump_to(pt(10.0, 5.0));
        d.stitch_to(pt(10.0, 5.0));
        d.stitch_to(pt(10.0, 8.0));
        d.end();
        d
    }

    #[test]
    fn strokes_follow_runs() {
        let s = strokes(&tiny());
        let runs: Vec<usize> = s
            .iter()
            .filter(|s| !s.jump)
            .map(|s| s.points.len())
            .collect();
        assert_eq!(runs, vec![3, 2]);
        // The first jump starts and ends at the origin: dropped; the second starts where
        // the trim was.
        let jumps: Vec<&Stroke> = s.iter().filter(|s| s.jump).collect();
        assert_eq!(jumps.len(), 1);
        assert_eq!(jumps[0].points, vec![pt(5.0, 5.0), pt(10.0, 5.0)]);
    }

    #[test]
    fn png_draws_threads_where_stitches_are() {
        let p = PreviewParams::default();
        let img = render_png(&tiny(), &p).unwrap();
        // Margin 2 mm + half a thread: the stitch (0, 0)-(5, 0) is at y = 2.2 mm = 22 px.
        assert_eq!((img.width(), img.height()), (144, 124));
        assert_eq!(img.get_pixel(40, 22).0, [0, 0, 0]);
        assert_eq!(img.get_pixel(40, 60).0, p.fabric);
        // Anti-aliased edge of a 0.45 mm thread (its edge at 24.25 px): neither fabric nor
        // thread.
        let thick = PreviewParams {
            thread_width_mm: 0.45,
            margin_mm: 2.0 - 0.025,
            ..PreviewParams::default()
        };
        let img = render_png(&tiny(), &thick).unwrap();
        assert_eq!(img.get_pixel(40, 23).0, [0, 0, 0]);
        let edge = img.get_pixel(40, 24).0;
        assert!(edge != [0, 0, 0] && edge != p.fabric, "{edge:?}");
    }

    #[test]
    fn png_covers_a_joint_once_and_draws_a_lone_stitch() {
        // Edges mid-pixel (a 0.45 mm thread), where a joint blended twice came out darker:
        // one stitch of 5 mm and two of 2.5 mm along the same line draw the same pixels.
        let p = PreviewParams {
            thread_width_mm: 0.45,
            ..PreviewParams::default()
        };
        let line = |points: &[Point]| {
            let mut d = Design::default();
            d.jump_to(points[0]);
            for &q in points {
                d.stitch_to(q);
            }
            d.end();
            render_png(&d, &p).unwrap()
        };
        let one = line(&[pt(0.0, 0.0), pt(5.0, 0.0)]);
        let two = line(&[pt(0.0, 0.0), pt(2.5, 0.0), pt(5.0, 0.0)]);
        let most = one
            .pixels()
            .zip(two.pixels())
            .flat_map(|(a, b)| a.0.iter().zip(b.0).map(|(x, y)| x.abs_diff(y)))
            .max();
        assert!(most <= Some(1), "{most:?}");
        // A lone penetration is a dot of the thread's width.
        let dot = line(&[pt(1.0, 1.0)]);
        assert_eq!(dot.get_pixel(22, 22).0, [0, 0, 0]);
        assert_eq!(dot.get_pixel(2, 2).0, p.fabric);
    }
}
