//! The built-in demo design (`embroider demo`), also the input of tests and benches.

use embroider_core::{Point, Region, Vector, pt};
use embroider_fields::LabelmeDocument;
use image::{ImageEncoder as _, Rgb, RgbImage};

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
    let png = encode_png(&img)?;
    let ring = |c: Point, a: f64, b: f64| ellipse(c, a, b, 48);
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

/// What fills the middle of [`ring_document_with`]'s ring.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum RingMiddle {
    /// A hole (`hole-1`), pure white in the image.
    WhiteHole,
    /// A hole, black in the image: the threads must not see the hole's pixels, whatever
    /// their colour.
    BlackHole,
    /// No hole: a plain disc, the gradient running through the middle too.
    Disc,
}

/// [`ring_document_with`] with a white hole: the ring design of tests and benches.
pub fn ring_document(round: bool) -> Result<LabelmeDocument, Error> {
    ring_document_with(round, RingMiddle::WhiteHole)
}

/// A one-region design with a hole: an annulus (outer radius 45 px, hole radius 18 px, a 48-
/// and a 32-gon) centred in a 120 x 120 px image shaded from dark blue on the left to light
/// sky blue on the right, with `middle` in the hole (a pixel is the hole's when its centre
/// lies in the hole's polygon, as the colour mask decides) and white around. Strokes run
/// straight across the ring (left to right, above, below and both sides of the hole) or,
/// with `round`, round it (four tangents, as the demo's disc). Embedded as `imageData` with
/// `imagePath` `ring.png`, source name `ring.json`.
pub fn ring_document_with(round: bool, middle: RingMiddle) -> Result<LabelmeDocument, Error> {
    let (w, h) = (120u32, 120u32);
    let c = pt(60.0, 60.0);
    let (outer_r, hole_r) = (45.0, 18.0);
    let outline: Vec<Point> = ellipse(c, outer_r, outer_r, 48).collect();
    let hole: Vec<Point> = ellipse(c, hole_r, hole_r, 32).collect();
    // Containment as the colour mask decides it (even-odd, pixel centres).
    let (in_outline, in_hole) = (Region::new(outline.clone())?, Region::new(hole.clone())?);
    let img = RgbImage::from_fn(w, h, |x, y| {
        let p = pt(f64::from(x) + 0.5, f64::from(y) + 0.5);
        let hole_colour = match middle {
            RingMiddle::WhiteHole => Some(Rgb([255, 255, 255])),
            RingMiddle::BlackHole => Some(Rgb([0, 0, 0])),
            RingMiddle::Disc => None,
        };
        match hole_colour {
            Some(colour) if in_hole.contains(p) => colour,
            _ if in_outline.contains(p) => lerp(
                [25.0, 45.0, 120.0],
                [150.0, 200.0, 235.0],
                (p.x - (c.x - outer_r)) / (2.0 * outer_r),
            ),
            _ => Rgb([255, 255, 255]),
        }
    });
    let png = encode_png(&img)?;
    let mut b = LabelmeDocument::builder()
        .image_path("ring.png")
        .image_data(&png)
        .image_size(w, h)
        .region(1, outline);
    if middle != RingMiddle::Disc {
        b = b.hole(1, hole);
    }
    b = if round {
        let r = (outer_r + hole_r) / 2.0;
        b.line(1, pt(c.x - 12.0, c.y - r), pt(c.x + 12.0, c.y - r))
            .line(1, pt(c.x + r, c.y - 12.0), pt(c.x + r, c.y + 12.0))
            .line(1, pt(c.x + 12.0, c.y + r), pt(c.x - 12.0, c.y + r))
            .line(1, pt(c.x - r, c.y + 12.0), pt(c.x - r, c.y - 12.0))
    } else {
        b.line(1, pt(c.x - 30.0, c.y - 30.0), pt(c.x + 30.0, c.y - 30.0))
            .line(1, pt(c.x - 30.0, c.y + 30.0), pt(c.x + 30.0, c.y + 30.0))
            .line(1, pt(c.x - 42.0, c.y), pt(c.x - 24.0, c.y))
            .line(1, pt(c.x + 24.0, c.y), pt(c.x + 42.0, c.y))
    };
    Ok(b.build().with_source_name("ring.json"))
}

/// The flow of [`flow_disc_document`]'s strokes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiscFlow {
    /// Round the centre, anticlockwise on screen: a whirl (a vortex at the centre).
    Whirl,
    /// Out of the centre: a flower's centre (a source).
    Radial,
}

impl DiscFlow {
    /// The flow's direction at `r` from the centre (unit; undefined at the centre).
    pub fn direction(self, r: Vector) -> Vector {
        let u = r / r.norm();
        match self {
            DiscFlow::Whirl => Vector::new(-u.y, u.x),
            DiscFlow::Radial => u,
        }
    }
}

/// A one-region design with a singular point (issue 16): a disc of radius 89.5 px (a
/// 96-gon) centred in a 200 x 200 px image, shaded along x from straw to dark blue (`t` from
/// 0.25 to 0.75 across the disc, the two colours mixed in sRGB), white around, with 52
/// strokes 12 px long along `flow` on circles of radius 25, 50 and 75 px (12, 16 and 24 of
/// them). Embedded as `imageData` with `imagePath` `disc.png`, source name `disc.json`.
pub fn flow_disc_document(flow: DiscFlow) -> Result<LabelmeDocument, Error> {
    let (w, h) = (200u32, 200u32);
    let c = pt(100.0, 100.0);
    let radius = 90.0;
    let img = RgbImage::from_fn(w, h, |x, y| {
        let p = pt(f64::from(x) + 0.5, f64::from(y) + 0.5);
        if (p - c).norm() > radius {
            return Rgb([255, 255, 255]);
        }
        let t = 0.25 + 0.5 * (p.x - (c.x - radius)) / (2.0 * radius);
        lerp([240.0, 220.0, 120.0], [40.0, 60.0, 150.0], t)
    });
    let png = encode_png(&img)?;
    let mut b = LabelmeDocument::builder()
        .image_path("disc.png")
        .image_data(&png)
        .image_size(w, h)
        .region(1, ellipse(c, radius - 0.5, radius - 0.5, 96));
    for (r, n, phase) in [(25.0, 12, 0.0), (50.0, 16, 0.5), (75.0, 24, 0.0)] {
        for k in 0..n {
            let a = std::f64::consts::TAU * (f64::from(k) + phase) / f64::from(n);
            let p = c + Vector::new(a.cos(), a.sin()) * r;
            let d = flow.direction(p - c) * 6.0;
            b = b.line(1, p - d, p + d);
        }
    }
    Ok(b.build().with_source_name("disc.json"))
}

/// The colour `t` of the way from `a` to `b` (clamped), rounded to 8 bits.
fn lerp(a: [f64; 3], b: [f64; 3], t: f64) -> Rgb<u8> {
    let t = t.clamp(0.0, 1.0);
    Rgb([0, 1, 2].map(|k| (a[k] + (b[k] - a[k]) * t).round() as u8))
}

/// `n` points round an ellipse with half-axes `a`, `b` (a circle when equal), from angle 0.
fn ellipse(c: Point, a: f64, b: f64, n: usize) -> impl Iterator<Item = Point> {
    (0..n).map(move |k| {
        let th = std::f64::consts::TAU * k as f64 / n as f64;
        pt(c.x + a * th.cos(), c.y + b * th.sin())
    })
}

fn encode_png(img: &RgbImage) -> Result<Vec<u8>, Error> {
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(
            img.as_raw(),
            img.width(),
            img.height(),
            image::ExtendedColorType::Rgb8,
        )
        .map_err(Error::Png)?;
    Ok(png)
}
