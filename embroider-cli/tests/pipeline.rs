//! End to end: a generated two-region design through [`convert`], written as DST and read
//! back with our reader.

use embroider_cli::{Palette, PipelineParams, SewingOrder, convert, demo_document};

use embroider_core::pt;
use embroider_fields::{DesignOptions, LabelmeDocument};
use embroider_stitch::{Command, Design, Format};
use image::{ImageEncoder, Rgb, RgbImage};

/// Lengths between consecutive `Stitch` records.
fn stitch_lengths(d: &Design) -> Vec<f64> {
    d.stitches
        .windows(2)
        .filter(|w| w[0].command == Command::Stitch && w[1].command == Command::Stitch)
        .map(|w| (w[1].pos() - w[0].pos()).norm())
        .collect()
}

/// Maximal runs of `Stitch` records (a jump, trim or colour change ends one).
fn stitch_runs(d: &Design) -> usize {
    let mut runs = 0;
    let mut inside = false;
    for s in &d.stitches {
        let st = s.command == Command::Stitch;
        runs += usize::from(st && !inside);
        inside = st;
    }
    runs
}

fn params(size_mm: f64) -> PipelineParams {
    PipelineParams::default().with_size_mm(size_mm)
}

#[test]
fn demo_design_sews_cleanly() {
    let doc = demo_document().unwrap();
    let out = convert(&doc, &params(40.0), &mut |_| {}).unwrap();
    let report = &out.report;
    assert_eq!(report.regions.len(), 2);

    let mut dst = Vec::new();
    Format::Dst.write(&out.design, &mut dst).unwrap();
    let back = Format::Dst.read(&dst[..]).unwrap();
    let lengths = stitch_lengths(&back);
    assert!(lengths.len() > 500, "{} stitches", lengths.len());
    let (min, max) = lengths
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &l| (a.min(l), b.max(l)));
    assert!(min >= 0.3 - 1e-9, "shortest stitch {min} mm");
    assert!(max <= 12.1 + 1e-9, "longest stitch {max} mm");
    assert_eq!(back.counts().color_changes, report.counts.color_changes);

    // One continuous path per layer: no jump inside a layer, and the design's runs of
    // stitches are at most one per layer.
    let layers: usize = report.regions.iter().map(|r| r.layers.len()).sum();
    for r in &report.regions {
        for l in &r.layers {
            assert_eq!(l.jumps, 0, "{} {}", r.label, l.layer);
            assert!(l.stitches > 0, "{} {}", r.label, l.layer);
            // Stitches follow their field: the foreground along the strokes, the
            // background across them.
            assert!(
                l.direction_error_deg.mean < 10.0,
                "{} {}: {:?}",
                r.label,
                l.layer,
                l.direction_error_deg
            );
        }
    }
    assert!(stitch_runs(&out.design) <= layers);
    assert!(report.threads.len() <= 10);
    let json: serde_json::Value = serde_json::to_value(report).unwrap();
    assert_eq!(json["regions"][1]["layers"][1]["layer"], "foreground");
    assert!(json["timings"]["total_ms"].as_f64().unwrap() > 0.0);

    // The strokes round the disc make one vortex at its centre (issue 16); the leaf's
    // field has none.
    let design = doc
        .to_design(&DesignOptions::DEFAULT.with_size_mm(40.0))
        .unwrap();
    assert!(report.regions[0].singular_points.is_empty());
    let s = &report.regions[1].singular_points;
    assert_eq!(s.len(), 1, "{s:?}");
    assert_eq!((s[0].index, s[0].kind), (1, "vortex"));
    let c = design.regions[1].region.centroid();
    let d = (pt(s[0].position_mm[0], s[0].position_mm[1]) - c).norm();
    assert!(d < 1.0, "{s:?}: {d:.2} mm from the disc's centre {c:?}");
    assert_eq!(json["regions"][1]["singular_points"][0]["kind"], "vortex");
}

/// A design with one flat region (a uniform square) and one shaded region (a gradient).
fn flat_and_shaded() -> LabelmeDocument {
    let (w, h) = (160u32, 80u32);
    let img = RgbImage::from_fn(w, h, |x, _| {
        if x < 80 {
            Rgb([40, 60, 160])
        } else {
            let t = f64::from(x - 80) / 79.0;
            Rgb([240, (240.0 - 200.0 * t) as u8, (240.0 - 200.0 * t) as u8])
        }
    });
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(img.as_raw(), w, h, image::ExtendedColorType::Rgb8)
        .unwrap();
    LabelmeDocument::builder()
        .image_data(&png)
        .image_size(w, h)
        .region(
            1,
            [pt(4.0, 4.0), pt(76.0, 4.0), pt(76.0, 76.0), pt(4.0, 76.0)],
        )
        .line(1, pt(10.0, 40.0), pt(70.0, 40.0))
        .region(
            2,
            [
                pt(84.0, 4.0),
                pt(156.0, 4.0),
                pt(156.0, 76.0),
                pt(84.0, 76.0),
            ],
        )
        .line(2, pt(120.0, 10.0), pt(120.0, 70.0))
        .build()
}

#[test]
fn flat_region_gets_only_its_background() {
    let doc = flat_and_shaded();
    for order in [SewingOrder::PerRegion, SewingOrder::BackgroundsFirst] {
        let p = params(30.0).with_order(order).with_palette(Palette::Exact);
        let out = convert(&doc, &p, &mut |_| {}).unwrap();
        let r = &out.report.regions;
        assert!(r[0].flat && r[0].layers.len() == 1, "{:?}", r[0]);
        assert!(!r[1].flat && r[1].layers.len() == 2, "{:?}", r[1]);
        assert_eq!(out.report.order, order.name());
        assert_eq!(
            out.design.threads.len(),
            out.report.counts.color_changes + 1
        );
        // The flat square's background runs across its horizontal stroke.
        let bg = &r[0].layers[0];
        assert!(
            bg.direction_error_deg.p90 < 20.0,
            "{:?}",
            bg.direction_error_deg
        );
        assert_eq!(bg.stitch_lengths.below_0_3_mm, 0);
    }
}

#[test]
fn bad_region_is_named() {
    // A region with no pixel of the image inside it: the image is smaller than the outline
    // says, so the tone cannot be extracted.
    let img = RgbImage::from_pixel(8, 8, Rgb([200, 10, 10]));
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(img.as_raw(), 8, 8, image::ExtendedColorType::Rgb8)
        .unwrap();
    let doc = LabelmeDocument::builder()
        .image_data(&png)
        .region(1, [pt(0.0, 0.0), pt(8.0, 0.0), pt(8.0, 8.0), pt(0.0, 8.0)])
        .line(1, pt(1.0, 4.0), pt(7.0, 4.0))
        .region(
            2,
            [
                pt(100.0, 100.0),
                pt(140.0, 100.0),
                pt(140.0, 140.0),
                pt(100.0, 140.0),
            ],
        )
        .line(2, pt(110.0, 120.0), pt(130.0, 120.0))
        .build()
        .with_source_name("tiny.json");
    let e = convert(&doc, &params(30.0), &mut |_| {}).unwrap_err();
    let msg = e.to_string();
    assert!(msg.starts_with("tiny.json: region-2: colours: "), "{msg}");
    // The cause is typed all the way down: a caller can match it.
    let embroider_cli::Error::Region { source, .. } = &e else {
        panic!("{e:?}")
    };
    assert!(
        matches!(
            **source,
            embroider_cli::RegionError::Colors(embroider_color::Error::EmptyMask { .. })
        ),
        "{e:?}"
    );
    let cause = std::error::Error::source(&e).expect("a source");
    assert!(cause.to_string().starts_with("colours: "), "{cause}");
    // Invalid parameters and unknown palettes are typed too.
    let bad = params(30.0).with_thread_mm(f64::NAN);
    let e = convert(&doc, &bad, &mut |_| {}).unwrap_err();
    assert!(
        matches!(&e, embroider_cli::Error::Params { source, .. }
        if matches!(**source, embroider_cli::Error::Core(embroider_core::Error::InvalidParameter { name: "thread_mm", .. }))),
        "{e:?}"
    );
    let unknown = params(30.0).with_palette(Palette::Builtin("nope".into()));
    let e = convert(&doc, &unknown, &mut |_| {}).unwrap_err();
    assert!(
        matches!(&e, embroider_cli::Error::UnknownPalette { name } if name == "nope"),
        "{e:?}"
    );
}

#[test]
fn shared_threads_are_sewn_backgrounds_first() {
    // Two squares with the same red-to-white blend share both threads: region by region
    // needs 3 colour changes (A B A B), backgrounds first only 1 (A A B B).
    let (w, h) = (160u32, 80u32);
    let img = RgbImage::from_fn(w, h, |x, _| {
        let t = f64::from(x % 80) / 79.0;
        Rgb([230, (30.0 + 200.0 * t) as u8, (40.0 + 190.0 * t) as u8])
    });
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(img.as_raw(), w, h, image::ExtendedColorType::Rgb8)
        .unwrap();
    let doc = LabelmeDocument::builder()
        .image_data(&png)
        .region(
            1,
            [pt(4.0, 4.0), pt(76.0, 4.0), pt(76.0, 76.0), pt(4.0, 76.0)],
        )
        .line(1, pt(40.0, 10.0), pt(40.0, 70.0))
        .region(
            2,
            [
                pt(84.0, 4.0),
                pt(156.0, 4.0),
                pt(156.0, 76.0),
                pt(84.0, 76.0),
            ],
        )
        .line(2, pt(120.0, 10.0), pt(120.0, 70.0))
        .build();
    let out = convert(&doc, &params(30.0), &mut |_| {}).unwrap();
    let r = &out.report;
    assert_eq!(
        r.regions[0].background_thread,
        r.regions[1].background_thread
    );
    assert_eq!(
        r.regions[0].foreground_thread,
        r.regions[1].foreground_thread
    );
    assert_eq!(r.order, "backgrounds-first");
    assert_eq!(r.counts.color_changes, 1);
    assert_eq!(out.design.threads.len(), 2);
}

/// A 40 x 40 px flat image as PNG.
fn flat_png() -> Vec<u8> {
    let img = RgbImage::from_pixel(40, 40, Rgb([40, 60, 160]));
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(img.as_raw(), 40, 40, image::ExtendedColorType::Rgb8)
        .unwrap();
    png
}

/// Two regions: a square inside the image and one that overlaps it and runs out of the
/// image; `imageWidth`/`imageHeight` say 800 x 800, the image is 40 x 40.
fn wrong_but_accepted(image_data: Option<&[u8]>) -> LabelmeDocument {
    let mut b = LabelmeDocument::builder()
        .image_path("img.png")
        .image_size(800, 800)
        .region(
            1,
            [pt(2.0, 2.0), pt(38.0, 2.0), pt(38.0, 38.0), pt(2.0, 38.0)],
        )
        .line(1, pt(5.0, 20.0), pt(35.0, 20.0))
        .region(
            2,
            [
                pt(20.0, 20.0),
                pt(60.0, 20.0),
                pt(60.0, 60.0),
                pt(20.0, 60.0),
            ],
        )
        .line(2, pt(22.0, 30.0), pt(38.0, 30.0));
    if let Some(d) = image_data {
        b = b.image_data(d);
    }
    b.build()
}

#[test]
fn labelme_inputs_that_look_wrong_warn_and_embedded_data_wins() {
    let dir = std::env::temp_dir().join(format!("embroider-i12-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // imagePath names a file that is not an image: with imageData embedded it is not read.
    std::fs::write(dir.join("img.png"), b"not an image").unwrap();
    let json = dir.join("d.json");
    let png = flat_png();
    let doc = wrong_but_accepted(Some(&png));
    std::fs::write(&json, doc.to_json_string().unwrap()).unwrap();
    let doc = LabelmeDocument::from_path(&json).unwrap();
    let out = convert(&doc, &params(10.0), &mut |_| {}).unwrap();
    let w = &out.report.warnings;
    assert_eq!(w.len(), 3, "{w:?}");
    assert_eq!(
        w[0],
        "imageWidth x imageHeight 800 x 800 px differ from the image's 40 x 40 px; the image's size is used"
    );
    // 18 x 18 px shared, 30 x 40 of region-2's 40 x 40 px outside; 10 mm / 58 px.
    assert_eq!(
        w[1],
        "region-1 and region-2 overlap by 9.6 mm^2 (25 % of the smaller); the overlap is sewn twice"
    );
    assert_eq!(
        w[2],
        "region-2: 75 % of its area (35.7 mm^2) lies outside the 40 x 40 px image; the design's size is the regions' bounding box"
    );
    let json_report = serde_json::to_value(&out.report).unwrap();
    assert_eq!(json_report["warnings"].as_array().unwrap().len(), 3);

    // Without imageData the file is read, and it is not an image.
    let doc = wrong_but_accepted(None);
    std::fs::write(&json, doc.to_json_string().unwrap()).unwrap();
    let doc = LabelmeDocument::from_path(&json).unwrap();
    let e = convert(&doc, &params(10.0), &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(&format!(
            "cannot decode image {}: not a PNG or JPEG",
            dir.join("img.png").display()
        )),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn truncated_embedded_jpeg_is_an_error() {
    let img = RgbImage::from_fn(40, 40, |x, y| Rgb([(x * 6) as u8, (y * 6) as u8, 90]));
    let mut jpeg = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 90)
        .encode_image(&img)
        .unwrap();
    let doc = wrong_but_accepted(Some(&jpeg[..jpeg.len() / 2])).with_source_name("cut.json");
    let e = convert(&doc, &params(10.0), &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("cut.json: cannot decode image imageData: truncated JPEG file: "),
        "{e}"
    );
    assert!(!e.contains('\n'));
}
