//! The built-in demo design (`embroider demo`), also the input of tests and benches.

use embroider_core::{Point, pt};
use embroider_fields::LabelmeDocument;
use image::{ImageEncoder as _, RgbImage};

use crate::Error;

/// A built-in two-region design for demos and tests: a 240 x 160 px image (a leaf shaded
/// from dark to light green along its axis, and a disc shaded from white at the centre to
/// red at the rim, on white) embedded as `imageData` with `imagePath` `demo.png`, the two
/// outlines and direction strokes (along the leaf; round the disc).
pub fn demo_document() -> Result<LabelmeDocument, Error> {
    let (w, h) = (240u32, 160u32);
    let leaf_c = pt(75.0, 80.0);
    let (leaf_a, leaf_b) = (62.0, 34.0);
    let disc_c = pt(180.0, 80.0);
    let disc_r = 50.0;
    let img = RgbImage::from_fn(w, h, |x, y| {
        let p = pt(f64::from(x) + 0.5, f64::from(y) + 0.5);
        let lerp = |a: [f64; 3], b: [f64; 3], t: f64| {
            let t = t.clamp(0.0, 1.0);
            image::Rgb([0, 1, 2].map(|k| (a[k] + (b[k] - a[k]) * t).round() as u8))
        };
        let (dx, dy) = ((p.x - leaf_c.x) / leaf_a, (p.y - leaf_c.y) / leaf_b);
        if dx * dx + dy * dy <= 1.0 {
            return lerp([20.0, 90.0, 40.0], [190.0, 230.0, 150.0], (dx + 1.0) / 2.0);
        }
        let d = (p - disc_c).norm() / disc_r;
        if d <= 1.0 {
            return lerp([250.0, 240.0, 235.0], [200.0, 30.0, 40.0], d);
        }
        image::Rgb([255, 255, 255])
    });
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(img.as_raw(), w, h, image::ExtendedColorType::Rgb8)
        .map_err(Error::Png)?;
    let n = 48;
    let ring = |c: Point, a: f64, b: f64| {
        (0..n).map(move |k| {
            let th = std::f64::consts::TAU * k as f64 / n as f64;
            pt(c.x + a * th.cos(), c.y + b * th.sin())
        })
    };
    Ok(LabelmeDocument::builder()
        .image_path("demo.png")
        .image_data(&png)
        .image_size(w, h)
        .region(1, ring(leaf_c, leaf_a - 1.0, leaf_b - 1.0))
        .line(1, pt(20.0, 84.0), pt(130.0, 76.0))
        .region(2, ring(disc_c, disc_r - 1.0, disc_r - 1.0))
        .line(2, pt(150.0, 45.0), pt(210.0, 45.0))
        .line(2, pt(215.0, 80.0), pt(215.0, 82.0))
        .line(2, pt(210.0, 115.0), pt(150.0, 115.0))
        .line(2, pt(145.0, 80.0), pt(145.0, 78.0))
        .build()
        .with_source_name("demo.json"))
}
