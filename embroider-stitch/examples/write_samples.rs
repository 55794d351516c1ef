//! Writes a deterministic sample design in every machine format and prints what our own
//! readers find in the files, as JSON, so that an independent reader can be compared:
//!
//! ```text
//! cargo run -p embroider-stitch --example write_samples -- /tmp/samples > ours.json
//! python3 .ci/pyembroidery_check.py --compare ours.json /tmp/samples/sample.*
//! ```
//!
//! Counts are records of each command; bounds are `[min_x, min_y, max_x, max_y]` of the
//! stitch and jump positions in 0.1 mm, y down (pyembroidery's convention).

use std::fmt::Write as _;
use std::path::PathBuf;

use embroider_stitch::{Design, Format, Thread, pt};

/// Three colour blocks: a satin-like zigzag band, a running-stitch circle with one stitch
/// long enough to be split by DST/EXP/JEF, and a small spiral; trims before long jumps, a
/// short untrimmed jump inside a block, a jump long enough to be split everywhere but PES.
fn sample() -> Design {
    let thread = |name: &str, rgb| Thread {
        brand: "custom".into(),
        code: String::new(),
        name: name.into(),
        rgb,
    };
    let mut d = Design::new(
        "sample",
        vec![
            thread("red", [220, 20, 30]),
            thread("green", [20, 160, 60]),
            thread("blue", [20, 60, 200]),
        ],
    );
    // Block 1: zigzag band 40 mm x 6 mm, then a second band after a short jump.
    d.jump_to(pt(0.0, 0.0));
    d.stitch_to(pt(0.0, 0.0));
    for k in 0..100 {
        let x = 0.4 * f64::from(k);
        d.stitch_to(pt(x, if k % 2 == 0 { 6.0 } else { 0.0 }));
    }
    d.jump_to(pt(41.5, 0.0));
    for k in 0..20 {
        d.stitch_to(pt(
            41.5 + 0.35 * f64::from(k),
            if k % 2 == 0 { 6.0 } else { 0.0 },
        ));
    }
    d.trim();
    // Same colour elsewhere: a long jump (split into several records by DST/EXP/JEF).
    d.jump_to(pt(10.0, 40.0));
    d.stitch_to(pt(10.0, 40.0));
    d.stitch_to(pt(12.0, 41.0));
    d.trim();
    d.color_change();
    // Block 2: circle of radius 15 mm around (20, 25), then one 35 mm stitch.
    d.jump_to(pt(35.0, 25.0));
    for k in 0..=120 {
        let a = std::f64::consts::TAU * f64::from(k) / 120.0;
        d.stitch_to(pt(20.0 + 15.0 * a.cos(), 25.0 + 15.0 * a.sin()));
    }
    d.stitch_to(pt(0.0, 25.0));
    d.trim();
    d.color_change();
    // Block 3: a spiral far to the left.
    d.jump_to(pt(-30.0, 20.0));
    for k in 0..200 {
        let t = f64::from(k) * 0.1;
        d.stitch_to(pt(-30.0 + t * 0.5 * t.cos(), 20.0 + t * 0.5 * t.sin()));
    }
    d.trim();
    d.end();
    d.centered()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = PathBuf::from(
        std::env::args()
            .nth(1)
            .ok_or("usage: write_samples <output directory>")?,
    );
    std::fs::create_dir_all(&dir)?;
    let design = sample();
    let mut json = String::from("[\n");
    for (k, format) in Format::ALL.into_iter().enumerate() {
        let path = dir.join(format!("sample.{}", format.extension()));
        let mut bytes = Vec::new();
        format.write(&design, &mut bytes)?;
        std::fs::write(&path, &bytes)?;
        let read = format.read(&bytes[..])?;
        let c = read.counts();
        let b = read.bounds().ok_or("sample has no stitches")?;
        let u = |v: f64| (v * 10.0).round() as i64;
        // PES carries the threads (version 6 header): the checker compares them too.
        let threads = if format == Format::Pes {
            let hex: Vec<String> = design
                .threads
                .iter()
                .map(|t| format!("\"#{:02x}{:02x}{:02x}\"", t.rgb[0], t.rgb[1], t.rgb[2]))
                .collect();
            format!(", \"threads\": [{}]", hex.join(", "))
        } else {
            String::new()
        };
        writeln!(
            json,
            "  {{\"file\": \"{}\", \"format\": \"{}\", \"records\": {}, \"stitches\": {}, \"jumps\": {}, \"trims\": {}, \"color_changes\": {}, \"bounds\": [{}, {}, {}, {}]{}}}{}",
            path.file_name().and_then(|n| n.to_str()).unwrap_or(""),
            format.name(),
            read.stitches.len(),
            c.stitches,
            c.jumps,
            c.trims,
            c.color_changes,
            u(b.min.x),
            u(b.min.y),
            u(b.max.x),
            u(b.max.y),
            threads,
            if k + 1 < Format::ALL.len() { "," } else { "" },
        )?;
    }
    json.push(']');
    println!("{json}");
    Ok(())
}
