//! End to end: a generated two-region design through [`convert`], written as DST and read
//! back with our reader.

use embroider_core::pt;
use embroider_fields::LabelmeDocument;
use embroider_stitch::{
    Command, Design, Format, Palette, PipelineParams, SewingOrder, convert, demo_document,
};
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
    PipelineParams {
        size_mm,
        ..PipelineParams::default()
    }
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
        let p = PipelineParams {
            order,
            palette: Palette::Exact,
            ..params(30.0)
        };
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
