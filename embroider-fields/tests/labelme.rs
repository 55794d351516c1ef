//! The Labelme reader on hand-written fixtures (`tests/fixtures/labelme/`, see the README
//! there) and inline documents: the design model, exact label matching, the pixel -> mm
//! transform, image resolution and every error case.

use std::path::{Path, PathBuf};

use embroider_core::pt;
use embroider_fields::{
    DesignOptions, DropReason, Error, HoleProblem, ImageSource, LabelmeDocument, Shape, ShapeRole,
};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/labelme")
        .join(name)
}

fn tiny_png() -> Vec<u8> {
    std::fs::read(fixture("images/tiny.png")).unwrap()
}

/// A document around the given shapes, no image.
fn doc_json(shapes: &[String]) -> String {
    format!(
        r#"{{"version": "5.4.1", "flags": {{}}, "shapes": [{}], "imagePath": "",
            "imageData": null, "imageHeight": 100, "imageWidth": 100}}"#,
        shapes.join(",\n")
    )
}

fn shape(label: &str, shape_type: &str, points: &str) -> String {
    format!(
        r#"{{"label": "{label}", "points": {points}, "group_id": null,
            "shape_type": "{shape_type}", "flags": {{}}}}"#
    )
}

const SQUARE: &str = "[[0, 0], [100, 0], [100, 100], [0, 100]]";
const LINE: &str = "[[10, 50], [90, 50]]";

fn region(n: &str) -> String {
    shape(&format!("region-{n}"), "polygon", SQUARE)
}

fn stroke(n: &str) -> String {
    shape(&format!("direction-{n}"), "line", LINE)
}

fn parse(shapes: &[String]) -> Result<LabelmeDocument, Error> {
    LabelmeDocument::from_json(&doc_json(shapes), "t.json")
}

/// The message of the error reading and validating `shapes`.
fn design_error(shapes: &[String]) -> String {
    match parse(shapes).and_then(|d| d.to_design(&DesignOptions::default())) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
}

#[test]
fn two_region_fixture() {
    let doc = LabelmeDocument::from_path(fixture("two_regions.json")).unwrap();
    assert_eq!(doc.shapes.len(), 7);
    assert_eq!(doc.version, "5.4.1");
    assert_eq!(doc.image_path, "images/tiny.png");
    assert_eq!(doc.shapes[2].group_id, Some(3));
    assert_eq!(
        doc.shapes[2].description.as_deref(),
        Some("the left square")
    );
    assert_eq!(doc.shapes[2].flags["done"], serde_json::json!(true));
    assert_eq!(doc.shapes[0].extra["mask"], serde_json::Value::Null);
    assert_eq!(doc.extra["otherData"]["annotator"], "fixture");
    assert!(doc.source_name().ends_with("two_regions.json"));

    let design = doc.to_design(&DesignOptions::default()).unwrap();
    // Sorted by number although region-2 comes first in the file.
    let numbers: Vec<u32> = design.regions.iter().map(|r| r.number).collect();
    assert_eq!(numbers, [1, 2]);
    let (r1, r2) = (&design.regions[0], &design.regions[1]);
    assert_eq!((r1.label.as_str(), r1.shape_index), ("region-1", 2));
    assert_eq!((r2.label.as_str(), r2.shape_index), ("region-2", 0));
    // Repeated points dropped: both are squares of 4 vertices.
    assert_eq!(r1.region.len(), 4);
    assert_eq!(r2.region.len(), 4);

    // The regions' box is 260 x 160 px from (20, 20): 260 px -> 100 mm.
    let t = design.transform;
    assert_eq!(t.origin_px, pt(20.0, 20.0));
    assert!(close(t.mm_per_px, 100.0 / 260.0));
    let bbox = design.bbox().unwrap();
    assert!(close(bbox.min.x, 0.0) && close(bbox.min.y, 0.0));
    assert!(close(bbox.max.x, 100.0));
    assert!(close(bbox.max.y, 160.0 * 100.0 / 260.0));
    let s = 100.0 / 260.0;
    assert!(close(r1.region.area(), (120.0 * s) * (120.0 * s)));

    // region-1: one usable line; the stroke in region 2's area and the click are dropped.
    assert_eq!(r1.strokes.len(), 1);
    assert!(close(r1.strokes[0].start.x, 10.0 * s) && close(r1.strokes[0].start.y, 60.0 * s));
    assert!(close(r1.strokes[0].length(), 100.0 * s));
    // region-2: the line strip gives two strokes, in order.
    assert_eq!(r2.strokes.len(), 2);
    assert_eq!(r2.strokes[0].end, r2.strokes[1].start);
    assert!(close(r2.strokes[1].end.x, 250.0 * s));

    let dropped: Vec<(usize, DropReason)> = design
        .dropped_strokes
        .iter()
        .map(|d| (d.index, d.reason))
        .collect();
    assert_eq!(
        dropped,
        [(5, DropReason::OutsideRegion), (6, DropReason::ZeroLength)]
    );
    assert_eq!(
        design.dropped_strokes[0].to_string(),
        "shape 5 (direction-1): segment 0 lies outside region-1; ignored"
    );
    assert_eq!(design.ignored.len(), 1);
    assert_eq!(
        (design.ignored[0].index, design.ignored[0].label.as_str()),
        (4, "eye")
    );
    assert_eq!(
        design.ignored[0].to_string(),
        "shape 4 (eye): ignored: the label is none of region-<N>, hole-<N>, direction-<N>"
    );

    // The image resolves against the JSON file's folder.
    assert_eq!(
        design.image,
        ImageSource::File(
            fixture("two_regions.json")
                .parent()
                .unwrap()
                .join("images/tiny.png")
        )
    );
    assert_eq!(
        design.image_bytes().unwrap().as_ref(),
        tiny_png().as_slice()
    );
    assert_eq!(design.image_size_px, Some((300, 200)));
}

#[test]
fn size_option_scales_the_longest_side() {
    let doc = LabelmeDocument::from_path(fixture("two_regions.json")).unwrap();
    for size in [1.0, 37.5, 250.0, 2000.0] {
        let d = doc
            .to_design(&DesignOptions::DEFAULT.with_size_mm(size))
            .unwrap();
        let b = d.bbox().unwrap();
        assert!(close(b.longest_side(), size), "{size}");
        assert!(close(b.width(), size) && close(b.height(), size * 160.0 / 260.0));
        for r in &d.regions {
            for &v in r.region.vertices() {
                let back = d.transform.to_px(v);
                assert!(close(d.transform.to_mm(back).x, v.x));
            }
        }
    }
    // A tall design: the height is the longest side.
    let tall = parse(&[
        shape(
            "region-1",
            "polygon",
            "[[10, 10], [60, 10], [60, 410], [10, 410]]",
        ),
        shape("direction-1", "line", "[[20, 20], [20, 400]]"),
    ])
    .unwrap()
    .to_design(&DesignOptions::DEFAULT.with_size_mm(80.0))
    .unwrap();
    let b = tall.bbox().unwrap();
    assert!(close(b.height(), 80.0) && close(b.width(), 10.0));
}

#[test]
fn invalid_options_are_rejected() {
    let doc = parse(&[region("1"), stroke("1")]).unwrap();
    for bad in [f64::NAN, 0.0, -10.0, 0.5, 2500.0, f64::INFINITY] {
        let e = doc
            .to_design(&DesignOptions::DEFAULT.with_size_mm(bad))
            .unwrap_err();
        assert!(
            e.to_string()
                .starts_with(&format!("parameter size_mm = {bad} is outside [1, 2000]")),
            "{e}"
        );
    }
}

#[test]
fn labels_match_exactly() {
    // direction-1 belongs to region-1 only, direction-10 to region-10 only.
    let doc = parse(&[
        shape(
            "region-10",
            "polygon",
            "[[200, 0], [300, 0], [300, 100], [200, 100]]",
        ),
        region("1"),
        stroke("1"),
        shape("direction-10", "line", "[[210, 50], [290, 50]]"),
        shape("direction-10", "line", "[[210, 60], [290, 60]]"),
        shape("region-1x", "polygon", SQUARE),
        shape("Region-1", "polygon", SQUARE),
        shape("direction-1 ", "line", LINE),
    ])
    .unwrap();
    let design = doc.to_design(&DesignOptions::default()).unwrap();
    assert_eq!(design.region(1).unwrap().strokes.len(), 1);
    assert_eq!(design.region(10).unwrap().strokes.len(), 2);
    let ignored: Vec<&str> = design.ignored.iter().map(|s| s.label.as_str()).collect();
    assert_eq!(ignored, ["region-1x", "Region-1", "direction-1 "]);

    // region-1 with a direction-10 and no region-10: an error, not a stroke of region 1.
    let e = LabelmeDocument::from_path(fixture("missing_region.json"))
        .unwrap()
        .to_design(&DesignOptions::default())
        .unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.ends_with(
            "missing_region.json: shape 2 (direction-10): stroke for region 10, but no polygon is labelled region-10"
        ),
        "{msg}"
    );
    assert!(matches!(
        e,
        Error::MissingRegion {
            index: 2,
            region: 10,
            ..
        }
    ));

    assert_eq!(ShapeRole::parse("direction-7"), Ok(ShapeRole::Direction(7)));
}

#[test]
fn leading_zeros_are_errors() {
    let msg = design_error(&[shape("region-01", "polygon", SQUARE), stroke("1")]);
    assert_eq!(
        msg,
        "t.json: shape 0 (region-01): label number 01 has a leading zero; write region-1"
    );
    let msg = design_error(&[region("1"), stroke("001")]);
    assert_eq!(
        msg,
        "t.json: shape 1 (direction-001): label number 001 has a leading zero; write direction-1"
    );
    let msg = design_error(&[region("99999999999")]);
    assert!(
        msg.contains("label number 99999999999 is too large"),
        "{msg}"
    );
}

#[test]
fn not_json_and_truncated() {
    let e = LabelmeDocument::from_json("hello", "x.json").unwrap_err();
    assert_eq!(
        e.to_string(),
        "x.json: not valid JSON at line 1, column 1: expected value"
    );
    let e = LabelmeDocument::from_json("{\n  \"shapes\": [1,,]\n}", "x.json").unwrap_err();
    assert!(
        e.to_string()
            .starts_with("x.json: not valid JSON at line 2, column 16: "),
        "{e}"
    );
    let e = LabelmeDocument::from_path(fixture("truncated.json")).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("truncated.json: truncated JSON at line "),
        "{msg}"
    );
    assert!(msg.contains("EOF while parsing"), "{msg}");
    assert!(matches!(
        e,
        Error::Json {
            truncated: true,
            ..
        }
    ));
    // JSON cannot hold infinity; serde_json rejects numbers that overflow to it.
    let e = parse(&[shape("region-1", "polygon", "[[0, 0], [1e400, 0], [0, 1]]")]).unwrap_err();
    let msg = e.to_string();
    assert!(msg.starts_with("t.json: not valid JSON at line "), "{msg}");
    assert!(msg.ends_with("number out of range"), "{msg}");
    let e = LabelmeDocument::from_path(fixture("does-not-exist.json")).unwrap_err();
    assert!(
        e.to_string().contains("does-not-exist.json: cannot read: "),
        "{e}"
    );
}

#[test]
fn wrong_types() {
    let e = parse(&[
        region("1"),
        shape("direction-1", "line", r#"[["a", 1], [2, 3]]"#),
    ])
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        r#"t.json: shape 1 (direction-1): invalid type: string "a", expected f64 at line 3, column 40"#
    );
    let e = parse(&[shape("region-1", "polygon", "[[0, 0, 1], [1, 0], [0, 1]]")]).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("t.json: shape 0 (region-1): invalid length 3"),
        "{e}"
    );
    let e = parse(&[r#"{"points": [[0, 0]]}"#.to_owned()]).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("t.json: shape 0 (no label): missing field `label`"),
        "{e}"
    );
    let e = LabelmeDocument::from_json(r#"{"version": "5.0.0"}"#, "x.json").unwrap_err();
    assert_eq!(
        e.to_string(),
        "x.json: not a labelme document: missing field `shapes` at line 1, column 20"
    );
    let e = LabelmeDocument::from_json("[1, 2]", "x.json").unwrap_err();
    assert!(
        e.to_string()
            .starts_with("x.json: not a labelme document: invalid type: sequence"),
        "{e}"
    );
    let bad_group =
        shape("region-1", "polygon", "[[0, 0], [1, 0], [0, 1]]").replace("null", "\"g\"");
    let e = parse(&[bad_group]).unwrap_err();
    assert!(
        e.to_string().starts_with(
            r#"t.json: shape 0 (region-1): invalid type: string "g", expected i64 at line"#
        ),
        "{e}"
    );
    let e = LabelmeDocument::from_json(r#"{"shapes": [], "imageHeight": "tall"}"#, "x.json")
        .unwrap_err();
    assert!(
        e.to_string()
            .starts_with(r#"x.json: not a labelme document: imageHeight "tall" is not a whole"#),
        "{e}"
    );
}

#[test]
fn nulls_and_missing_optional_fields_are_tolerated() {
    let json = r#"{"shapes": [
        {"label": "region-1", "points": [[0, 0], [10, 0], [10, 10]], "flags": null},
        {"label": "direction-1", "points": [[1, 1], [9, 1]], "shape_type": "line",
         "group_id": 2, "other_data": {"x": 1}}
    ], "imagePath": null, "flags": null}"#;
    let doc: LabelmeDocument = json.parse().unwrap();
    assert_eq!(doc.source_name(), "<input>");
    assert_eq!(doc.shapes[0].shape_type, "polygon");
    assert_eq!(doc.shapes[1].extra["other_data"]["x"], 1);
    assert_eq!(doc.image_path, "");
    assert_eq!(doc.image_width, None);
    let design = doc.to_design(&DesignOptions::default()).unwrap();
    assert_eq!(design.regions.len(), 1);
    assert_eq!(design.image, ImageSource::None);
    assert_eq!(design.image_size_px, None);
}

#[test]
fn region_and_stroke_errors() {
    assert_eq!(
        design_error(&[
            shape("eye", "polygon", SQUARE),
            shape("mouth", "line", LINE)
        ]),
        "t.json: no regions: no polygon is labelled region-<N> (2 other shapes ignored)"
    );
    assert_eq!(
        design_error(&[region("1"), stroke("1"), region("1")]),
        "t.json: shape 2 (region-1): duplicate region label, shape 0 has it too"
    );
    assert_eq!(
        design_error(&[
            region("1"),
            shape("direction-1", "line", "[[5, 5], [5, 5]]"),
            shape("direction-1", "line", "[[150, 50], [190, 50]]"),
        ]),
        "t.json: shape 0 (region-1): region has no usable direction stroke (1 of zero length, 1 outside the region); draw a line labelled direction-1 inside it"
    );
    assert_eq!(
        design_error(&[region("1"), stroke("1"), region("2")]),
        "t.json: shape 2 (region-2): region has no usable direction stroke (0 of zero length, 0 outside the region); draw a line labelled direction-2 inside it"
    );
    assert_eq!(
        design_error(&[shape("region-1", "polygon", "[[0, 0], [10, 0]]")]),
        "t.json: shape 0 (region-1): polygon has 2 points; a polygon needs at least 3"
    );
    assert_eq!(
        design_error(&[
            region("1"),
            shape("direction-1", "line", "[[0, 0], [1, 1], [2, 0]]")
        ]),
        "t.json: shape 1 (direction-1): line has 3 points; a line needs exactly 2"
    );
    assert_eq!(
        design_error(&[region("1"), shape("direction-1", "linestrip", "[[0, 0]]")]),
        "t.json: shape 1 (direction-1): linestrip has 1 point; a linestrip needs at least 2"
    );
    assert_eq!(
        design_error(&[region("1"), shape("direction-1", "polygon", SQUARE)]),
        r#"t.json: shape 1 (direction-1): a direction stroke must be drawn as a line or linestrip, not as shape_type "polygon""#
    );
    assert_eq!(
        design_error(&[shape("region-1", "line", LINE)]),
        r#"t.json: shape 0 (region-1): a region outline must be drawn as a polygon, not as shape_type "line""#
    );
    assert_eq!(
        design_error(&[shape("region-1", "rectangle", "[[0, 0], [10, 10]]")]),
        r#"t.json: shape 0 (region-1): a region outline must be drawn as a polygon, not as shape_type "rectangle""#
    );
    assert_eq!(
        design_error(&[shape(
            "region-1",
            "polygon",
            "[[0, 0], [10, 0], [10000000, 0]]"
        )]),
        "t.json: shape 0 (region-1): point 2 (10000000, 0) px is not a finite coordinate within 1e6 px"
    );
    assert_eq!(
        design_error(&[
            region("1"),
            shape("direction-1", "line", "[[0, 0], [0, -2e6]]")
        ]),
        "t.json: shape 1 (direction-1): point 1 (0, -2000000) px is not a finite coordinate within 1e6 px"
    );
    // Only the repeated points differ: after dropping them two vertices are left.
    assert_eq!(
        design_error(&[
            shape("region-1", "polygon", "[[0, 0], [10, 0], [10, 0], [0, 0]]"),
            stroke("1")
        ]),
        "t.json: shape 0 (region-1): outline has 2 distinct vertices; a region needs at least 3"
    );
    assert_eq!(
        design_error(&[
            shape("region-1", "polygon", "[[5, 5], [5, 5], [5, 5]]"),
            stroke("1")
        ]),
        "t.json: the regions span 0 px; nothing to scale to the design size"
    );
}

#[test]
fn self_crossing_outline_names_mm_coordinates() {
    let e = LabelmeDocument::from_path(fixture("bow_tie.json"))
        .unwrap()
        .to_design(&DesignOptions::default())
        .unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.ends_with(
            "bow_tie.json: shape 1 (region-3): outline crosses itself at (50.000, 50.000) mm (edges 0 and 2)"
        ),
        "{msg}"
    );
    assert!(matches!(
        e,
        Error::Outline {
            index: 1,
            outline: embroider_core::Error::SelfIntersection { .. },
            ..
        }
    ));
    // At 200 mm the same crossing sits at (100, 100) mm.
    let e = LabelmeDocument::from_path(fixture("bow_tie.json"))
        .unwrap()
        .to_design(&DesignOptions::DEFAULT.with_size_mm(200.0))
        .unwrap_err();
    assert!(e.to_string().contains("at (100.000, 100.000) mm"), "{e}");
}

#[test]
fn stroke_partly_inside_counts() {
    // Both ends outside, the middle crossing the square: usable. Ends outside on one side
    // only, not crossing: dropped.
    let design = parse(&[
        region("1"),
        shape("direction-1", "line", "[[-50, 50], [150, 50]]"),
        shape(
            "direction-1",
            "linestrip",
            "[[-50, -50], [150, -50], [150, 20], [90, 20]]",
        ),
    ])
    .unwrap()
    .to_design(&DesignOptions::default())
    .unwrap();
    let r = design.region(1).unwrap();
    assert_eq!(r.strokes.len(), 2);
    assert_eq!(r.strokes[1].end, pt(90.0, 20.0));
    let segments: Vec<usize> = design.dropped_strokes.iter().map(|d| d.segment).collect();
    assert_eq!(segments, [0, 1]);
}

#[test]
fn embedded_image_is_decoded() {
    let doc = LabelmeDocument::from_path(fixture("embedded.json")).unwrap();
    assert_eq!(doc.version, "4.5.6");
    assert_eq!(doc.shapes[0].description, None);
    let design = doc.to_design(&DesignOptions::default()).unwrap();
    assert_eq!(design.image, ImageSource::Embedded(tiny_png()));
    assert_eq!(
        design.image_bytes().unwrap().as_ref(),
        tiny_png().as_slice()
    );
}

/// Labelme's own loader (`LabelFile.load`) reads `imageData` when it is not null and the
/// file only otherwise: the embedded image is the one the outlines were drawn on.
#[test]
fn embedded_data_is_preferred_over_the_file() {
    let text = std::fs::read_to_string(fixture("embedded.json")).unwrap();
    let text = text.replace("missing.png", "images/tiny.png");
    let dir = fixture("");
    let doc = LabelmeDocument::from_json(&text, "e.json")
        .unwrap()
        .with_base_dir(&dir);
    // The file exists, but the embedded data wins.
    assert_eq!(doc.image_file(), Some(dir.join("images/tiny.png")));
    assert_eq!(
        doc.image_source().unwrap(),
        ImageSource::Embedded(tiny_png())
    );
    // Without data (null, absent or empty), the file is used.
    for data in [r#""imageData": null"#, r#""imageData": """#, r#""x": 0"#] {
        let start = text.find(r#""imageData""#).unwrap();
        let end = start + text[start..].find(',').unwrap();
        let without = format!("{}{data}{}", &text[..start], &text[end..]);
        let doc = LabelmeDocument::from_json(&without, "e.json")
            .unwrap()
            .with_base_dir(&dir);
        assert_eq!(
            doc.image_source().unwrap(),
            ImageSource::File(dir.join("images/tiny.png")),
            "{data}"
        );
    }
    // Invalid base64 is an error even when the file exists.
    let start = text.find(r#""imageData": ""#).unwrap() + r#""imageData": ""#.len();
    let bad = format!("{}!!{}", &text[..start], &text[start + 2..]);
    let e = LabelmeDocument::from_json(&bad, "e.json")
        .unwrap()
        .with_base_dir(&dir)
        .to_design(&DesignOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("e.json: imageData is not valid base64: "),
        "{e}"
    );
    assert!(!e.contains('\n'), "{e}");
}

#[test]
fn a_byte_order_mark_is_skipped() {
    let text = doc_json(&[region("1"), stroke("1")]);
    let with_bom = format!("\u{feff}{text}");
    let doc = LabelmeDocument::from_json(&with_bom, "t.json").unwrap();
    assert_eq!(doc, LabelmeDocument::from_json(&text, "t.json").unwrap());
    let doc = LabelmeDocument::from_reader(with_bom.as_bytes(), "t.json").unwrap();
    assert_eq!(doc.shapes.len(), 2);
    // Only one, and only at the start.
    let e = LabelmeDocument::from_json(&format!("\u{feff}{with_bom}"), "t.json").unwrap_err();
    assert!(e.to_string().contains("not valid JSON at line 1"), "{e}");
}

#[test]
fn image_size_must_be_a_sane_whole_number() {
    let with_size = |w: &str, h: &str| {
        doc_json(&[region("1"), stroke("1")])
            .replace(r#""imageWidth": 100"#, &format!(r#""imageWidth": {w}"#))
            .replace(r#""imageHeight": 100"#, &format!(r#""imageHeight": {h}"#))
    };
    for (w, h, size) in [
        ("800", "600", Some((800, 600))),
        ("0", "0", Some((0, 0))),
        ("800.0", "1e3", Some((800, 1000))),
        ("1000000", "null", None),
    ] {
        let design = LabelmeDocument::from_json(&with_size(w, h), "t.json")
            .unwrap()
            .to_design(&DesignOptions::default())
            .unwrap();
        assert_eq!(design.image_size_px, size, "{w} x {h}");
    }
    for (w, h, bad) in [
        ("-3", "100", "imageWidth -3"),
        ("100", "12.5", "imageHeight 12.5"),
        ("1e9", "100", "imageWidth 1000000000.0"),
        ("1000000000", "100", "imageWidth 1000000000 "),
        ("1000001", "100", "imageWidth 1000001 "),
        ("true", "100", "imageWidth true"),
    ] {
        let e = LabelmeDocument::from_json(&with_size(w, h), "t.json")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("t.json: not a labelme document: ")
                && e.contains(
                    &format!("{bad} is not a whole number of pixels from 0 to 1000000")
                        .replace("  ", " ")
                ),
            "{w} x {h}: {e}"
        );
    }
}

fn design_of(shapes: &[String]) -> embroider_fields::LabelmeDesign {
    parse(shapes)
        .unwrap()
        .to_design(&DesignOptions::default())
        .unwrap()
}

#[test]
fn overlapping_regions_are_found() {
    // Two identical squares: the whole area is shared.
    let d = design_of(&[region("1"), stroke("1"), region("2"), stroke("2")]);
    let o = d.overlaps();
    assert_eq!(o.len(), 1);
    assert_eq!(
        (o[0].first.as_str(), o[0].second.as_str()),
        ("region-1", "region-2")
    );
    assert!((o[0].area_mm2 - 10000.0).abs() < 1.0, "{:?}", o[0]);
    assert!((o[0].share_of_smaller - 1.0).abs() < 1e-3);
    assert_eq!(
        o[0].to_string(),
        "region-1 and region-2 overlap by 10000.0 mm^2 (100 % of the smaller); the overlap is sewn twice"
    );
    // A quarter overlap (50 x 50 px of 100 x 100 px; the design is 150 px = 100 mm wide).
    let shifted = shape(
        "region-2",
        "polygon",
        "[[50, 50], [150, 50], [150, 150], [50, 150]]",
    );
    let line2 = shape("direction-2", "line", "[[60, 100], [140, 100]]");
    let d = design_of(&[region("1"), stroke("1"), shifted, line2]);
    let o = d.overlaps();
    let expected = 50.0 * 50.0 * (100.0f64 / 150.0).powi(2);
    assert_eq!(o.len(), 1);
    // Rows 0.25 mm apart: within a row's height times the overlap's width.
    assert!(
        (o[0].area_mm2 - expected).abs() < 0.25 * 34.0,
        "{} vs {expected}",
        o[0].area_mm2
    );
    // Neighbours sharing an edge, and an L whose box overlaps the square's: no overlap.
    let next = shape(
        "region-2",
        "polygon",
        "[[100, 0], [200, 0], [200, 100], [100, 100]]",
    );
    let line2 = shape("direction-2", "line", "[[110, 50], [190, 50]]");
    assert!(
        design_of(&[region("1"), stroke("1"), next, line2])
            .overlaps()
            .is_empty()
    );
    let l = shape(
        "region-2",
        "polygon",
        "[[110, -50], [120, -50], [120, 110], [-50, 110], [-50, 100], [110, 100]]",
    );
    let line2 = shape("direction-2", "line", "[[115, -40], [115, 100]]");
    assert!(
        design_of(&[region("1"), stroke("1"), l, line2])
            .overlaps()
            .is_empty()
    );
}

#[test]
fn many_regions_overlap_check_is_bounded() {
    // 400 small squares in a grid, each overlapping its right neighbour by 1 px of 10.
    let mut shapes = Vec::new();
    for k in 0..400 {
        let (x, y) = (f64::from(k % 20) * 9.0, f64::from(k / 20) * 11.0);
        let sq = format!(
            "[[{x}, {y}], [{}, {y}], [{}, {}], [{x}, {}]]",
            x + 10.0,
            x + 10.0,
            y + 10.0,
            y + 10.0
        );
        shapes.push(shape(&format!("region-{k}"), "polygon", &sq));
        let l = format!("[[{}, {}], [{}, {}]]", x + 2.0, y + 5.0, x + 8.0, y + 5.0);
        shapes.push(shape(&format!("direction-{k}"), "line", &l));
    }
    let d = design_of(&shapes);
    let t = std::time::Instant::now();
    let o = d.overlaps();
    assert_eq!(o.len(), 19 * 20);
    assert!(
        o.iter().all(|o| (o.share_of_smaller - 0.1).abs() < 0.01),
        "{:?}",
        o[0]
    );
    assert!(t.elapsed().as_secs_f64() < 5.0, "{:?}", t.elapsed());
}

#[test]
fn regions_outside_the_image_are_found() {
    // The square lies half outside a 50 x 100 px image.
    let d = design_of(&[region("1"), stroke("1")]);
    assert!(d.outside_image(100, 100).is_empty());
    let out = d.outside_image(50, 100);
    assert_eq!(out.len(), 1);
    assert!((out[0].share - 0.5).abs() < 1e-9);
    assert!((out[0].area_mm2 - 5000.0).abs() < 1e-6);
    assert_eq!(
        out[0].to_string(),
        "region-1: 50 % of its area (5000.0 mm^2) lies outside the 50 x 100 px image; the design's size is the regions' bounding box"
    );
    // A region far outside the image shrinks the rest: reported with its share.
    let far = shape(
        "region-2",
        "polygon",
        "[[5000, 5000], [5010, 5000], [5010, 5010]]",
    );
    let line2 = shape("direction-2", "line", "[[5002, 5001], [5008, 5001]]");
    let d = design_of(&[region("1"), stroke("1"), far, line2]);
    let out = d.outside_image(100, 100);
    assert_eq!(out.len(), 1);
    assert_eq!(out[0].label, "region-2");
    assert_eq!(out[0].share, 1.0);
}

#[test]
fn windows_separators_resolve() {
    let doc = LabelmeDocument::from_path(fixture("windows_path.json")).unwrap();
    let src = doc.image_source().unwrap();
    assert_eq!(
        src,
        ImageSource::File(
            fixture("windows_path.json")
                .parent()
                .unwrap()
                .join("images/tiny.png")
        )
    );
}

#[test]
fn missing_image_is_reported_when_asked_for() {
    let design = LabelmeDocument::from_path(fixture("no_image.json"))
        .unwrap()
        .to_design(&DesignOptions::default())
        .unwrap();
    assert_eq!(design.image, ImageSource::None);
    let msg = design.image_bytes().unwrap_err().to_string();
    let looked = fixture("no_image.json")
        .parent()
        .unwrap()
        .join("missing.png");
    assert!(
        msg.ends_with(&format!(
            "no_image.json: no image: missing.png not found at {} and no imageData is embedded",
            looked.display()
        )),
        "{msg}"
    );
    // An empty imagePath without data.
    let design = parse(&[region("1"), stroke("1")])
        .unwrap()
        .to_design(&DesignOptions::default())
        .unwrap();
    assert_eq!(
        design.image_bytes().unwrap_err().to_string(),
        "t.json: no image: imagePath is empty and no imageData is embedded"
    );
    // A relative path with no folder known.
    let doc = LabelmeDocument::from_json(
        &doc_json(&[region("1"), stroke("1")])
            .replace(r#""imagePath": """#, r#""imagePath": "a.png""#),
        "t.json",
    )
    .unwrap();
    let msg = doc
        .to_design(&DesignOptions::default())
        .unwrap()
        .image_bytes()
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("a.png cannot be resolved (no folder known"),
        "{msg}"
    );
}

#[test]
fn invalid_base64_is_an_error() {
    let json = doc_json(&[region("1"), stroke("1")])
        .replace(r#""imageData": null"#, r#""imageData": "not base64!""#);
    let e = LabelmeDocument::from_json(&json, "t.json")
        .unwrap()
        .to_design(&DesignOptions::default())
        .unwrap_err();
    assert!(
        e.to_string()
            .starts_with("t.json: imageData is not valid base64: "),
        "{e}"
    );
}

#[test]
fn fixture_round_trips() {
    for name in ["two_regions.json", "embedded.json", "bow_tie.json"] {
        let path = fixture(name);
        let doc = LabelmeDocument::from_path(&path).unwrap();
        let text = doc.to_json_string().unwrap();
        let back = LabelmeDocument::from_json(&text, doc.source_name())
            .unwrap()
            .with_base_dir(path.parent().unwrap());
        assert_eq!(back, doc, "{name}");
        // The unknown fields are written back.
        if name == "two_regions.json" {
            assert!(text.contains("\"otherData\""));
            assert!(text.contains("\"mask\": null"));
        }
        let mut bytes = Vec::new();
        doc.write_json(&mut bytes).unwrap();
        assert_eq!(String::from_utf8(bytes).unwrap(), text);
    }
}

#[test]
fn non_finite_points_do_not_write() {
    let doc = LabelmeDocument::builder()
        .region(1, [pt(0.0, 0.0), pt(f64::NAN, 0.0), pt(0.0, 1.0)])
        .build();
    let e = doc.to_json_string().unwrap_err();
    assert!(
        e.to_string()
            .starts_with("<input>: cannot write JSON: shape 0 (region-1): point 1"),
        "{e}"
    );
    let e = doc.to_design(&DesignOptions::default()).unwrap_err();
    assert!(
        e.to_string()
            .contains("point 1 (NaN, 0) px is not a finite"),
        "{e}"
    );
}

#[test]
fn builder_and_design_round_trip() {
    let doc = LabelmeDocument::builder()
        .image_size(400, 300)
        .image_path("demo.png")
        .image_data(&tiny_png())
        .region(
            2,
            [
                pt(210.0, 10.0),
                pt(390.0, 10.0),
                pt(390.0, 290.0),
                pt(210.0, 290.0),
            ],
        )
        .region(1, [pt(10.0, 10.0), pt(190.0, 150.0), pt(10.0, 290.0)])
        .line(1, pt(20.0, 150.0), pt(150.0, 150.0))
        .linestrip(2, [pt(220.0, 50.0), pt(300.0, 150.0), pt(380.0, 50.0)])
        .shape(Shape::polygon(
            "note",
            [pt(0.0, 0.0), pt(1.0, 0.0), pt(0.0, 1.0)],
        ))
        .build();
    assert_eq!(doc.shapes[0].label, "region-2");
    assert_eq!(doc.shapes[2].shape_type, "line");
    assert_eq!(doc.shapes[3].shape_type, "linestrip");
    let opts = DesignOptions::DEFAULT.with_size_mm(150.0);
    let design = doc.to_design(&opts).unwrap();
    // No folder known, so `demo.png` does not resolve: the embedded data is used.
    assert_eq!(design.image, ImageSource::Embedded(tiny_png()));
    let again = design.to_document();
    assert!(again.shapes.iter().all(|s| s.label != "note"));
    let redesign = again.to_design(&opts).unwrap();
    assert_eq!(redesign.transform.origin_px, design.transform.origin_px);
    assert!(close(
        redesign.transform.mm_per_px,
        design.transform.mm_per_px
    ));
    assert_eq!(redesign.regions.len(), design.regions.len());
    for (a, b) in design.regions.iter().zip(&redesign.regions) {
        assert_eq!(a.number, b.number);
        assert_eq!(a.region.len(), b.region.len());
        for (p, q) in a.region.vertices().iter().zip(b.region.vertices()) {
            assert!((p - q).norm() < 1e-9);
        }
        assert_eq!(a.strokes.len(), b.strokes.len());
        for (s, t) in a.strokes.iter().zip(&b.strokes) {
            assert!((s.start - t.start).norm() < 1e-9 && (s.end - t.end).norm() < 1e-9);
        }
    }
    assert_eq!(redesign.image, design.image);
    assert_eq!(redesign.image_size_px, Some((400, 300)));
    assert_eq!(again.image_path, "demo.png");
}

/// A `hole-N` polygon with the given points.
fn hole(n: &str, points: &str) -> String {
    shape(&format!("hole-{n}"), "polygon", points)
}

/// The square 30..70 px: a hole in the middle of `SQUARE`.
const MIDDLE: &str = "[[30, 30], [70, 30], [70, 70], [30, 70]]";

#[test]
fn holes_cut_their_region() {
    let d = design_of(&[region("1"), hole("1", MIDDLE), stroke("1")]);
    let r = &d.region(1).unwrap().region;
    assert_eq!(r.hole_count(), 1);
    assert!(close(r.area(), 10000.0 - 1600.0), "{}", r.area());
    assert!(!r.contains(pt(50.0, 50.0)) && r.contains(pt(10.0, 50.0)));
    // The stroke crosses the hole: kept whole (the field is interpolated over the region).
    assert_eq!(d.region(1).unwrap().strokes.len(), 1);
    // Two holes of one region, in file order, and the other region untouched.
    let left = "[[10, 10], [40, 10], [40, 40], [10, 40]]";
    let right = "[[60, 60], [90, 60], [90, 90], [60, 90]]";
    let d = design_of(&[
        hole("1", left),
        region("1"),
        stroke("1"),
        region("2"),
        stroke("2"),
        hole("1", right),
    ]);
    let r = &d.region(1).unwrap().region;
    assert_eq!(r.hole_count(), 2);
    let first: Vec<_> = r.holes().map(|h| h[0].x.min(h[1].x)).collect();
    assert!(first[0] < 40.0 && first[1] >= 60.0, "{first:?}");
    assert_eq!(d.region(2).unwrap().region.hole_count(), 0);
}

#[test]
fn strokes_inside_a_hole_are_dropped() {
    let d = design_of(&[
        region("1"),
        hole("1", MIDDLE),
        shape("direction-1", "line", "[[40, 50], [60, 50]]"),
        stroke("1"),
    ]);
    assert_eq!(d.region(1).unwrap().strokes.len(), 1);
    assert_eq!(d.dropped_strokes.len(), 1);
    assert_eq!(d.dropped_strokes[0].index, 2);
    assert_eq!(d.dropped_strokes[0].reason, DropReason::OutsideRegion);
    // A stroke from the hole into the material reaches into the region.
    let d = design_of(&[
        region("1"),
        hole("1", MIDDLE),
        shape("direction-1", "line", "[[50, 50], [90, 50]]"),
    ]);
    assert_eq!(d.region(1).unwrap().strokes.len(), 1);
    // Only strokes inside the hole: the region has no usable stroke.
    assert_eq!(
        design_error(&[
            region("1"),
            hole("1", MIDDLE),
            shape("direction-1", "line", "[[40, 50], [60, 50]]"),
        ]),
        "t.json: shape 0 (region-1): region has no usable direction stroke (0 of zero length, 1 outside the region); draw a line labelled direction-1 inside it"
    );
}

#[test]
fn hole_errors_name_the_shapes() {
    assert_eq!(
        design_error(&[
            region("1"),
            stroke("1"),
            hole("1", "[[80, 40], [120, 40], [120, 60], [80, 60]]"),
        ]),
        "t.json: shape 2 (hole-1): hole crosses the outline of region-1 at (100.000, 60.000) mm"
    );
    assert_eq!(
        design_error(&[
            region("1"),
            stroke("1"),
            hole("1", "[[150, 40], [170, 40], [170, 60]]"),
        ]),
        "t.json: shape 2 (hole-1): hole lies outside region-1"
    );
    let e = design_error(&[
        region("1"),
        hole("1", MIDDLE),
        stroke("1"),
        hole("1", "[[60, 40], [80, 40], [80, 60], [60, 60]]"),
    ]);
    assert!(
        e.starts_with("t.json: shape 1 (hole-1): hole crosses shape 3 (hole-1) at (")
            && e.ends_with(") mm"),
        "{e}"
    );
    assert_eq!(
        design_error(&[
            region("1"),
            hole("1", "[[20, 20], [80, 20], [80, 80], [20, 80]]"),
            hole("1", "[[40, 40], [60, 40], [60, 60], [40, 60]]"),
            stroke("1"),
        ]),
        "t.json: shape 2 (hole-1): hole lies inside shape 1 (hole-1)"
    );
    assert_eq!(
        design_error(&[
            region("1"),
            stroke("1"),
            hole("1", "[[30, 30], [70, 70], [70, 30], [30, 70]]"),
        ]),
        "t.json: shape 2 (hole-1): outline crosses itself at (50.000, 50.000) mm (edges 0 and 2)"
    );
    assert_eq!(
        design_error(&[region("1"), stroke("1"), hole("2", MIDDLE)]),
        "t.json: shape 2 (hole-2): hole for region 2, but no polygon is labelled region-2"
    );
    // The first orphan in file order, hole or stroke.
    assert_eq!(
        design_error(&[region("1"), stroke("3"), hole("2", MIDDLE)]),
        "t.json: shape 1 (direction-3): stroke for region 3, but no polygon is labelled region-3"
    );
    assert_eq!(
        design_error(&[region("1"), stroke("1"), shape("hole-1", "line", LINE)]),
        r#"t.json: shape 2 (hole-1): a hole outline must be drawn as a polygon, not as shape_type "line""#
    );
    assert_eq!(
        design_error(&[
            region("1"),
            stroke("1"),
            shape("hole-1", "polygon", "[[30, 30], [60, 30]]")
        ]),
        "t.json: shape 2 (hole-1): polygon has 2 points; a polygon needs at least 3"
    );
    assert_eq!(
        design_error(&[region("1"), stroke("1"), hole("01", MIDDLE)]),
        "t.json: shape 2 (hole-01): label number 01 has a leading zero; write hole-1"
    );
    // Typed: the problem can be matched.
    let e = parse(&[
        region("1"),
        stroke("1"),
        hole("1", "[[150, 40], [170, 40], [170, 60]]"),
    ])
    .unwrap()
    .to_design(&DesignOptions::default())
    .unwrap_err();
    assert!(matches!(
        e,
        Error::HoleFit {
            index: 2,
            region: 1,
            problem: HoleProblem::Outside,
            ..
        }
    ));
}

#[test]
fn holes_round_trip_through_the_document() {
    let doc = LabelmeDocument::builder()
        .image_size(100, 100)
        .region(
            1,
            [
                pt(0.0, 0.0),
                pt(100.0, 0.0),
                pt(100.0, 100.0),
                pt(0.0, 100.0),
            ],
        )
        .hole(1, [pt(10.0, 10.0), pt(40.0, 10.0), pt(25.0, 40.0)])
        .hole(
            1,
            [
                pt(60.0, 60.0),
                pt(90.0, 60.0),
                pt(90.0, 90.0),
                pt(60.0, 90.0),
            ],
        )
        .line(1, pt(5.0, 50.0), pt(95.0, 50.0))
        .build();
    assert_eq!(doc.shapes[1].label, "hole-1");
    let opts = DesignOptions::default();
    let design = doc.to_design(&opts).unwrap();
    let again = design.to_document();
    let labels: Vec<&str> = again.shapes.iter().map(|s| s.label.as_str()).collect();
    assert_eq!(labels, ["region-1", "hole-1", "hole-1", "direction-1"]);
    let redesign = again.to_design(&opts).unwrap();
    let (a, b) = (&design.regions[0].region, &redesign.regions[0].region);
    assert_eq!(a.rings().len(), b.rings().len());
    for (p, q) in a.rings().zip(b.rings()) {
        assert_eq!(p.len(), q.len());
        assert!(p.iter().zip(q).all(|(p, q)| (p - q).norm() < 1e-9));
    }
}

#[test]
fn a_region_in_a_hole_does_not_overlap_it() {
    let island = shape(
        "region-2",
        "polygon",
        "[[35, 35], [65, 35], [65, 65], [35, 65]]",
    );
    let line2 = shape("direction-2", "line", "[[40, 50], [60, 50]]");
    let d = design_of(&[region("1"), hole("1", MIDDLE), stroke("1"), island, line2]);
    assert!(d.overlaps().is_empty(), "{:?}", d.overlaps());
    // Without the hole the island is covered all over.
    let island = shape(
        "region-2",
        "polygon",
        "[[35, 35], [65, 35], [65, 65], [35, 65]]",
    );
    let line2 = shape("direction-2", "line", "[[40, 50], [60, 50]]");
    let d = design_of(&[region("1"), stroke("1"), island, line2]);
    assert_eq!(d.overlaps().len(), 1);
}

#[test]
fn holes_do_not_count_outside_the_image() {
    // The square with a hole of 40 x 40 px, on an image 70 px wide: outside are 30 x 100
    // px minus the hole's 0, of 10000 - 1600.
    let d = design_of(&[region("1"), hole("1", MIDDLE), stroke("1")]);
    let out = d.outside_image(70, 100);
    assert_eq!(out.len(), 1);
    assert!(
        (out[0].share - 3000.0 / 8400.0).abs() < 1e-9,
        "{}",
        out[0].share
    );
    // Cut through the hole: 50 x 100 px outside minus the hole's right half.
    let out = d.outside_image(50, 100);
    assert!((out[0].share - (5000.0 - 800.0) / 8400.0).abs() < 1e-9);
}
