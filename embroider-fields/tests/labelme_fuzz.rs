//! A seeded mutation fuzz loop over the Labelme reader: a small valid design is mutated
//! (byte flips, truncation, deletions, duplications, insertions of huge numbers, NaN, very
//! long strings and deep nesting) and read. Whatever the input, the reader must not panic,
//! and a failure must be one short line.

use std::panic::{AssertUnwindSafe, catch_unwind};

use embroider_fields::{DesignOptions, LabelmeDocument};

/// Longest error message accepted, in characters.
const MAX_MESSAGE: usize = 300;

const CASES: usize = 20_000;

/// xorshift64*: tiny, seeded, good enough to pick mutations.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

fn base() -> String {
    // A 2 x 2 PNG as imageData (the fixture tests/fixtures/labelme/images/tiny.png).
    r#"{
  "version": "5.4.1",
  "flags": {},
  "shapes": [
    {"label": "region-1", "points": [[0, 0], [100, 0], [100, 80], [0, 80]],
     "group_id": null, "shape_type": "polygon", "flags": {}},
    {"label": "direction-1", "points": [[10, 40], [90, 40]],
     "group_id": null, "shape_type": "line", "flags": {}},
    {"label": "region-2", "points": [[50, 50], [150, 50], [120, 120]],
     "group_id": 3, "description": "", "shape_type": "polygon", "flags": null},
    {"label": "direction-2", "points": [[60, 60], [110, 70], [115, 100]],
     "group_id": null, "shape_type": "linestrip", "flags": {}},
    {"label": "eye", "points": [[5, 5]], "shape_type": "point"}
  ],
  "imagePath": "tiny.png",
  "imageData": "iVBORw0KGgoAAAANSUhEUgAAAAIAAAACCAIAAAD91JpzAAAAEklEQVR42mP4z8DAAMIM/4EAAB/uBfvxq7p3AAAAAElFTkSuQmCC",
  "imageHeight": 120,
  "imageWidth": 160
}"#
    .to_owned()
}

/// Things to insert: huge and invalid numbers, long strings, deep nesting, odd tokens.
fn insertion(rng: &mut Rng) -> Vec<u8> {
    let long = "x".repeat(20_000);
    let choices: Vec<String> = vec![
        "1e308".into(),
        "-1e308".into(),
        "1e400".into(),
        "NaN".into(),
        "-Infinity".into(),
        "99999999999999999999999999".into(),
        "-0".into(),
        "4294967296".into(),
        "0.000000000000000000001".into(),
        format!("\"{long}\""),
        long.clone(),
        format!("\"label\": \"{long}\", "),
        "[".repeat(10_000),
        "{\"a\":".repeat(5_000),
        format!("{}1{}", "[".repeat(127), "]".repeat(127)),
        format!("{}1{}", "[".repeat(200), "]".repeat(200)),
        "null".into(),
        "\"\\u0000\"".into(),
        "\"\\ud800\"".into(),
        "\u{feff}".into(),
        ",".into(),
        "]".into(),
        "}".into(),
        "\"".into(),
        "\n".into(),
        "[1e300, 1e300], ".into(),
        "[-1e7, 5], ".into(),
        "[0, 0], ".into(),
    ];
    let pick = &choices[rng.below(choices.len())];
    let mut out = pick.clone().into_bytes();
    if rng.below(8) == 0 {
        // Invalid UTF-8 too.
        out.push(0xC3);
    }
    out
}

fn mutate(text: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut b = text.to_vec();
    for _ in 0..1 + rng.below(3) {
        let at = rng.below(b.len() + 1);
        match rng.below(8) {
            0 if !b.is_empty() => {
                let i = at.min(b.len() - 1);
                b[i] ^= 1 << rng.below(8);
            }
            1 => b.truncate(at),
            2 => {
                let len = rng.below(40).min(b.len() - at);
                b.drain(at..at + len);
            }
            3 => {
                let len = rng.below(200).min(b.len() - at);
                let piece = b[at..at + len].to_vec();
                b.splice(at..at, piece);
            }
            4 | 5 => {
                let ins = insertion(rng);
                b.splice(at..at, ins);
            }
            _ => {
                // Replace the next number with something odd: the JSON often stays valid,
                // so the checks after parsing see the value.
                let Some(start) = b[at..].iter().position(u8::is_ascii_digit) else {
                    continue;
                };
                let start = at + start;
                let len = b[start..]
                    .iter()
                    .position(|c| !(c.is_ascii_digit() || b".eE+-".contains(c)))
                    .unwrap_or(b.len() - start);
                let ins = insertion(rng);
                b.splice(start..start + len, ins);
            }
        }
    }
    b
}

/// Reads `bytes` as far as the pipeline would: the document, the design, its checks and
/// writing it back. Returns the first error's message.
fn exercise(bytes: &[u8]) -> Result<(), String> {
    let doc = LabelmeDocument::from_reader(bytes, "fuzz.json").map_err(|e| e.to_string())?;
    let _ = doc.to_json_string();
    let _ = doc.image_source();
    let design = doc
        .to_design(&DesignOptions::default())
        .map_err(|e| e.to_string())?;
    let (w, h) = design.image_size_px.unwrap_or((160, 120));
    let _ = design.overlaps();
    let _ = design.outside_image(w, h);
    let _ = design.to_document().to_json_string();
    Ok(())
}

#[test]
fn mutated_documents_never_panic_and_fail_in_one_short_line() {
    let text = base();
    exercise(text.as_bytes()).expect("the base document is valid");
    let mut rng = Rng(0x5EED_1234_ABCD_0001);
    let (mut ok, mut err) = (0, 0);
    for case in 0..CASES {
        let bytes = mutate(text.as_bytes(), &mut rng);
        let result = catch_unwind(AssertUnwindSafe(|| exercise(&bytes)));
        let shown = || String::from_utf8_lossy(&bytes[..bytes.len().min(400)]).into_owned();
        match result {
            Err(_) => panic!("case {case} panicked on:\n{}", shown()),
            Ok(Ok(())) => ok += 1,
            Ok(Err(msg)) => {
                err += 1;
                let head: String = msg.chars().take(2 * MAX_MESSAGE).collect();
                assert!(
                    msg.chars().count() < MAX_MESSAGE && !msg.contains(['\n', '\r']),
                    "case {case}: message of {} chars: {head}\ninput: {}",
                    msg.chars().count(),
                    shown()
                );
            }
        }
    }
    // The mutations must reach both outcomes, or the loop tests little.
    assert!(ok > CASES / 50 && err > CASES / 4, "{ok} ok, {err} errors");
}

#[test]
fn deep_nesting_is_an_error_not_a_stack_overflow() {
    // serde_json stops at 128 levels; the reader's second, untyped parse (for the message)
    // must stop too.
    for depth in [129, 1_000, 100_000] {
        let text = format!(
            r#"{{"shapes": [], "extra": {}1{}}}"#,
            "[".repeat(depth),
            "]".repeat(depth)
        );
        let e = LabelmeDocument::from_json(&text, "deep.json")
            .unwrap_err()
            .to_string();
        assert!(e.contains("recursion limit exceeded"), "{depth}: {e}");
        assert!(e.len() < MAX_MESSAGE, "{e}");
    }
    // 100 levels are fine (kept as an unknown field).
    let text = format!(
        r#"{{"shapes": [], "extra": {}1{}}}"#,
        "[".repeat(100),
        "]".repeat(100)
    );
    assert!(LabelmeDocument::from_json(&text, "deep.json").is_ok());
}
