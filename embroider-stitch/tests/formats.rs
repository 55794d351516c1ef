//! Machine formats end to end: round trips, splitting of long moves, golden bytes, files
//! written by other software, and property tests over random designs.

use std::path::{Path, PathBuf};

use embroider_stitch::{Catalogue, Command, Design, Error, Format, Thread, pt};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(rel)
}

fn thread(name: &str, rgb: [u8; 3]) -> Thread {
    Thread {
        brand: "custom".into(),
        code: String::new(),
        name: name.into(),
        rgb,
    }
}

fn write(format: Format, d: &Design) -> Vec<u8> {
    let mut out = Vec::new();
    format.write(d, &mut out).unwrap();
    out
}

/// Machine units of a coordinate in mm.
fn units(mm: f64) -> i64 {
    (mm * 10.0).round() as i64
}

/// The design of the golden files: two colours, a stitch long enough to be split by
/// DST/EXP/JEF, a trim, jumps, negative coordinates and an end.
fn tiny() -> Design {
    let mut d = Design::new(
        "tiny",
        vec![thread("red", [230, 20, 20]), thread("blue", [20, 40, 220])],
    );
    d.jump_to(pt(-2.0, -1.5));
    d.stitch_to(pt(-2.0, -1.5));
    d.stitch_to(pt(1.0, -1.5));
    d.stitch_to(pt(1.0, 1.25));
    d.stitch_to(pt(-14.0, 1.25));
    d.trim();
    d.color_change();
    d.jump_to(pt(3.0, 2.0));
    d.stitch_to(pt(3.0, 2.0));
    d.stitch_to(pt(3.04, 4.96));
    d.trim();
    d.end();
    d
}

/// A larger hand-made design with every command and moves at and beyond each limit.
fn varied() -> Design {
    let mut d = Design::new(
        "varied design",
        vec![
            thread("a", [10, 10, 10]),
            thread("b", [250, 250, 250]),
            thread("c", [255, 200, 0]),
        ],
    );
    d.jump_to(pt(-60.0, -40.0));
    for k in 0..50 {
        d.stitch_to(pt(
            -60.0 + 0.9 * f64::from(k),
            -40.0 + if k % 2 == 0 { 5.0 } else { 0.0 },
        ));
    }
    d.stitch_to(pt(-60.0, -40.0)); // a 44 mm stitch
    d.jump_to(pt(-48.0, -40.0)); // 12.0 mm: one DST record
    d.stitch_to(pt(-48.0, -27.3)); // exactly 12.7 mm: one EXP/JEF record
    d.trim();
    d.trim();
    d.jump_to(pt(70.0, 60.0)); // long jump after trims
    d.stitch_to(pt(70.0, 60.0));
    d.color_change();
    d.jump_to(pt(70.0, 60.0)); // zero-length jump: dropped
    d.stitch_to(pt(69.96, 60.04)); // rounds to the same point: a zero-length stitch
    d.stitch_to(pt(-80.0, 60.0)); // 150 mm stitch
    d.color_change();
    d.stitch_to(pt(-80.0, -75.0));
    d.trim();
    d
}

#[test]
fn write_read_write_is_byte_identical_and_read_equals_quantized() {
    for d in [tiny(), varied()] {
        for f in Format::ALL {
            let bytes = write(f, &d);
            let read = f.read(&bytes[..]).unwrap();
            assert_eq!(write(f, &read), bytes, "{f}: second write differs");
            let q = f.quantize(&d).unwrap();
            assert_eq!(read.stitches, q.stitches, "{f}");
            assert_eq!(read.threads.len(), d.threads.len(), "{f}");
            if f == Format::Pes {
                assert_eq!(read.threads, d.threads);
                assert_eq!(read.name, d.name);
            }
            assert_eq!(read.stitches.last().map(|s| s.command), Some(Command::End));
            assert!(read.validate().is_ok());
        }
    }
}

#[test]
fn long_moves_are_split_within_each_limit() {
    let mut d = Design::default();
    d.stitch_to(pt(0.0, 0.0));
    d.stitch_to(pt(100.0, 0.0)); // 1000 units
    d.jump_to(pt(100.0, -150.0)); // 1500 units up
    d.stitch_to(pt(100.0, -150.0));
    // (Format, stitch records for 1000 units, jump records for 1500 units)
    for (f, n_stitch, n_jump) in [
        (Format::Dst, 9, 13),
        (Format::Exp, 8, 12),
        (Format::Jef, 8, 12),
        (Format::Pes, 1, 1),
    ] {
        let r = f.read(&write(f, &d)[..]).unwrap();
        let c = r.counts();
        assert_eq!(c.stitches, 1 + n_stitch + 1, "{f}");
        assert_eq!(c.jumps, n_jump, "{f}");
        let limit = units(f.max_step_mm());
        let mut prev = (0, 0);
        for s in r.stitches.iter().filter(|s| s.command.moves()) {
            let p = (units(s.x), units(s.y));
            assert!(
                (p.0 - prev.0).abs() <= limit && (p.1 - prev.1).abs() <= limit,
                "{f}"
            );
            prev = p;
        }
        // Split stitches stay on the straight line.
        assert!(r.stitches.iter().all(|s| s.y == 0.0 || s.x == 100.0), "{f}");
        assert_eq!(r.position(), pt(100.0, -150.0));
    }
}

#[test]
fn golden_bytes() {
    let bless = std::env::var_os("EMBROIDER_BLESS").is_some_and(|v| v == "1");
    for f in Format::ALL {
        let path = fixture(&format!("golden/tiny.{}", f.extension()));
        let bytes = write(f, &tiny());
        if bless {
            std::fs::write(&path, &bytes).unwrap();
            continue;
        }
        let golden = std::fs::read(&path).unwrap_or_else(|e| {
            panic!(
                "{}: {e} (regenerate with EMBROIDER_BLESS=1)",
                path.display()
            )
        });
        assert!(
            golden == bytes,
            "{f} output differs from {} (if intended, regenerate with EMBROIDER_BLESS=1)",
            path.display()
        );
        // The golden files are also readable as what they are.
        let r = f.read(&golden[..]).unwrap();
        assert_eq!(r.stitches, f.quantize(&tiny()).unwrap().stitches);
    }
}

#[test]
fn reads_pes_version_1_and_bare_pec() {
    // What our writer wrote before version 6 (see the fixture's README): palette threads.
    let v1 = std::fs::read(fixture("golden/tiny-v1.pes")).unwrap();
    assert_eq!(&v1[..8], b"#PES0001");
    let r = Format::Pes.read(&v1[..]).unwrap();
    assert_eq!(r.stitches, Format::Pes.quantize(&tiny()).unwrap().stitches);
    assert_eq!(r.name, "tiny");
    let chart = Catalogue::brother_pec();
    for (got, want) in r.threads.iter().zip(&tiny().threads) {
        assert_eq!(got, &chart.threads[chart.nearest_rgb(want.rgb).unwrap()]);
    }
    // The PEC block of a version 6 file on its own is a PEC file: same stitches, palette
    // threads.
    let v6 = write(Format::Pes, &tiny());
    let pec = u32::from_le_bytes([v6[8], v6[9], v6[10], v6[11]]) as usize;
    let mut bare = b"#PEC0001".to_vec();
    bare.extend_from_slice(&v6[pec..]);
    let p = Format::Pes.read(&bare[..]).unwrap();
    assert_eq!(p.stitches, r.stitches);
    assert_eq!(p.threads, r.threads);
    // Written again, both are version 6 files with the palette threads.
    assert_eq!(write(Format::Pes, &p), write(Format::Pes, &r));
}

/// A thread of a maker's chart that the Brother palette does not have, with a name outside
/// ASCII.
fn polyneon() -> Thread {
    Thread {
        brand: "Madeira Polyneon".into(),
        code: "1681".into(),
        name: "Crème Brûlée".into(),
        rgb: [233, 190, 142],
    }
}

#[test]
fn pes_keeps_threads_outside_the_pec_chart() {
    let chart = Catalogue::brother_pec();
    let nearest = &chart.threads[chart.nearest_rgb(polyneon().rgb).unwrap()];
    assert_ne!(
        nearest.rgb,
        polyneon().rgb,
        "the test thread must be off the chart"
    );
    let mut d = tiny();
    d.threads[1] = polyneon();
    let bytes = write(Format::Pes, &d);
    let r = Format::Pes.read(&bytes[..]).unwrap();
    assert_eq!(r.threads, d.threads);
    assert_eq!(r.threads[1].rgb, [233, 190, 142]);
    assert_eq!(r.threads[1].brand, "Madeira Polyneon");
    assert_eq!(r.threads[1].code, "1681");
    assert_eq!(r.threads[1].name, "Crème Brûlée");
    assert_eq!(write(Format::Pes, &r), bytes);
    // The PEC block still names the nearest palette colour for the machines.
    let pec = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize;
    let k = chart.threads.iter().position(|t| t == nearest).unwrap();
    assert_eq!(bytes[pec + 50], chart.indices[k].unwrap());
    // Strings longer than the format's 255 bytes are cut at a character boundary.
    let mut long = polyneon();
    long.name = "é".repeat(200); // 400 bytes
    long.code = "7".repeat(300);
    d.threads[1] = long;
    let r = Format::Pes.read(&write(Format::Pes, &d)[..]).unwrap();
    assert_eq!(r.threads[1].name, "é".repeat(127));
    assert_eq!(r.threads[1].code, "7".repeat(255));
    assert_eq!(write(Format::Pes, &r), write(Format::Pes, &d));
}

#[test]
fn truncated_pes_v6_headers_are_errors() {
    let bytes = write(Format::Pes, &tiny());
    let pec = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize;
    // Every cut inside the design header or the thread list names what it cut. They end at
    // byte 137: 92 bytes up to the thread count ("tiny" is 5), 2 for it, then 21 and 22 for
    // the threads (empty code, colour, 5 fixed bytes, name, "custom", empty chart).
    assert_eq!(&bytes[92..94], &[2, 0]);
    assert_eq!(&bytes[137..143], &[1, 0, 0xFF, 0xFF, 0, 0]);
    for n in 12..137 {
        match Format::Pes.read(&bytes[..n]) {
            Err(Error::Truncated { what, len, .. }) => {
                assert!(what.starts_with("PES "), "{n}: {what}");
                assert_eq!(len as usize, n);
            }
            other => panic!("{n}: {other:?}"),
        }
    }
    let e = Format::Pes.read(&bytes[..100]).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("PES: file ends at byte 100 but PES "),
        "{e}"
    );
    // Cuts after the list, up to the PEC header, fail at the PEC header.
    for n in 137..pec + 528 {
        assert!(
            matches!(Format::Pes.read(&bytes[..n]), Err(Error::Truncated { .. })),
            "{n}"
        );
    }
}

#[test]
fn reads_pes_v6_written_by_pyembroidery() {
    let d = Format::Pes
        .read(&std::fs::read(fixture("pyembroidery/sample-v6.pes")).unwrap()[..])
        .unwrap();
    let v1 = Format::Pes
        .read(&std::fs::read(fixture("pyembroidery/sample.pes")).unwrap()[..])
        .unwrap();
    assert_eq!(d.stitches, v1.stitches);
    // pyembroidery's threads: colour, description and catalogue number, no brand.
    let got: Vec<(String, &str, &str, &str)> = d
        .threads
        .iter()
        .map(|t| {
            let hex = format!("#{:02x}{:02x}{:02x}", t.rgb[0], t.rgb[1], t.rgb[2]);
            (hex, t.name.as_str(), t.code.as_str(), t.brand.as_str())
        })
        .collect();
    assert_eq!(
        got,
        [
            ("#e01e1e".to_string(), "red", "1", ""),
            ("#1ea03c".to_string(), "green", "2", ""),
            ("#1e3cc8".to_string(), "blue", "3", ""),
        ]
    );
    // Our version 6 file of what we read keeps it.
    let again = Format::Pes.read(&write(Format::Pes, &d)[..]).unwrap();
    assert_eq!(again.threads, d.threads);
    assert_eq!(again.stitches, Format::Pes.quantize(&d).unwrap().stitches);
}

#[test]
fn dst_y_axis_points_up() {
    // A stitch 5 mm up the screen (y = -5 mm) and 2 mm to the right.
    let mut d = Design::default();
    d.stitch_to(pt(2.0, -5.0));
    let bytes = write(Format::Dst, &d);
    let header = String::from_utf8_lossy(&bytes[..125]).to_string();
    assert!(header.contains("\r+Y:   50\r-Y:    0\r"), "{header:?}");
    assert!(header.contains("\rAX:+   20\rAY:+   50\r"), "{header:?}");
    // 20 = 27 - 9 + 3 - 1 on x, +50 = 81 - 27 - 3 - 1 on y (up).
    assert_eq!(&bytes[512..515], &[0x4A, 0x55, 0x23]);
}

#[test]
fn reads_a_real_exp_file() {
    let bytes = std::fs::read(fixture("real/flower.exp")).unwrap();
    let d = Format::Exp.read(&bytes[..]).unwrap();
    let c = d.counts();
    // pyembroidery: 3,837 stitches, 1 trim, 3,839 records with its END. We count the same:
    // stitches and trims as records, plus our End record.
    assert_eq!(
        (c.stitches, c.trims, c.jumps, c.color_changes),
        (3837, 1, 0, 0)
    );
    assert_eq!(d.stitches.len(), 3839);
    let b = d.bounds().unwrap();
    assert_eq!(
        (
            units(b.min.x),
            units(b.min.y),
            units(b.max.x),
            units(b.max.y)
        ),
        (-509, -508, 507, 508)
    );
    assert_eq!(d.threads.len(), 1);
    // Written again by us, it reads back the same.
    let again = Format::Exp.read(&write(Format::Exp, &d)[..]).unwrap();
    assert_eq!(again.stitches, d.stitches);
}

/// What pyembroidery 1.5.1 reads from the files it wrote (see the folder's README).
struct Theirs {
    file: &'static str,
    stitches: usize,
    color_changes: usize,
    bounds: (i64, i64, i64, i64),
    /// Our count of trims, with pyembroidery's in the comment.
    our_trims: usize,
}

#[test]
fn reads_files_written_by_pyembroidery() {
    let bounds = (-300, -100, 177, 200);
    for t in [
        // pyembroidery 3 trims (inferred from the same three-jump sequences).
        Theirs {
            file: "sample.dst",
            stitches: 156,
            color_changes: 2,
            bounds,
            our_trims: 3,
        },
        Theirs {
            file: "sample.exp",
            stitches: 156,
            color_changes: 2,
            bounds,
            our_trims: 3,
        },
        // pyembroidery 5 trims: it reads every trim-flagged jump record as one.
        Theirs {
            file: "sample.pes",
            stitches: 156,
            color_changes: 2,
            bounds,
            our_trims: 5,
        },
        // pyembroidery 2 trims, inferred from jumps over 3 mm; its JEF writer stores none.
        Theirs {
            file: "sample.jef",
            stitches: 156,
            color_changes: 2,
            bounds,
            our_trims: 0,
        },
    ] {
        let path = fixture(&format!("pyembroidery/{}", t.file));
        let f = Format::from_path(&path).unwrap();
        let d = f.read(&std::fs::read(&path).unwrap()[..]).unwrap();
        let c = d.counts();
        assert_eq!(c.stitches, t.stitches, "{}", t.file);
        assert_eq!(c.color_changes, t.color_changes, "{}", t.file);
        assert_eq!(c.trims, t.our_trims, "{}", t.file);
        let b = d.bounds().unwrap();
        let b = (
            units(b.min.x),
            units(b.min.y),
            units(b.max.x),
            units(b.max.y),
        );
        assert_eq!(b, t.bounds, "{}", t.file);
        assert_eq!(d.threads.len(), 3);
        // And we write back exactly what we read.
        let again = f.read(&write(f, &d)[..]).unwrap();
        assert_eq!(
            again.stitches,
            f.quantize(&d).unwrap().stitches,
            "{}",
            t.file
        );
    }
    // Palette colours agree with pyembroidery's reading of the same files.
    let hex = |d: &Design| -> Vec<String> {
        d.threads
            .iter()
            .map(|t| format!("#{:02x}{:02x}{:02x}", t.rgb[0], t.rgb[1], t.rgb[2]))
            .collect()
    };
    let pes = Format::Pes
        .read(&std::fs::read(fixture("pyembroidery/sample.pes")).unwrap()[..])
        .unwrap();
    assert_eq!(hex(&pes), ["#ed171f", "#2f7e20", "#0a55a3"]);
    let jef = Format::Jef
        .read(&std::fs::read(fixture("pyembroidery/sample.jef")).unwrap()[..])
        .unwrap();
    assert_eq!(hex(&jef), ["#e3311f", "#1a842d", "#386cae"]);
    // DST's implied trims reproduce pyembroidery's count for its own files.
    let dst = Format::Dst
        .read(&std::fs::read(fixture("pyembroidery/sample.dst")).unwrap()[..])
        .unwrap();
    assert_eq!(dst.with_implied_trims(3).counts().trims, 3);
}

#[test]
fn palette_formats_return_chart_threads() {
    let d = varied();
    let chart = Catalogue::janome_jef();
    let r = Format::Jef.read(&write(Format::Jef, &d)[..]).unwrap();
    for (got, want) in r.threads.iter().zip(&d.threads) {
        let k = chart.nearest_rgb(want.rgb).unwrap();
        assert_eq!(got, &chart.threads[k]);
    }
    // PES version 6 stores the threads themselves.
    let r = Format::Pes.read(&write(Format::Pes, &d)[..]).unwrap();
    assert_eq!(r.threads, d.threads);
    for f in [Format::Dst, Format::Exp] {
        let r = f.read(&write(f, &d)[..]).unwrap();
        assert_eq!(r.threads.len(), 3);
        assert!(r.threads.iter().all(|t| t.brand == "unknown"), "{f}");
    }
}

#[test]
fn designs_without_threads_or_stitches_are_written() {
    let mut d = tiny();
    d.threads.clear();
    for f in Format::ALL {
        let r = f.read(&write(f, &d)[..]).unwrap();
        assert_eq!(r.threads.len(), 2, "{f}");
        if f == Format::Pes {
            // The thread list names what the PEC block does: black.
            assert!(
                r.threads.iter().all(|t| t.name == "Black"),
                "{:?}",
                r.threads
            );
        }
        let empty = f.read(&write(f, &Design::default())[..]).unwrap();
        assert_eq!(empty.stitches.len(), 1, "{f}");
        assert_eq!(empty.threads.len(), 1, "{f}");
    }
}

#[test]
fn invalid_designs_are_errors() {
    let mut d = tiny();
    d.stitches[2].x = f64::NAN;
    for f in Format::ALL {
        assert!(matches!(
            f.write(&d, Vec::new()),
            Err(Error::NonFinite { index: 2, .. })
        ));
    }
    let mut d = tiny();
    d.threads.push(thread("extra", [0, 0, 0]));
    assert!(matches!(
        Format::Pes.write(&d, Vec::new()),
        Err(Error::ThreadCount { .. })
    ));
    for f in Format::ALL {
        let mut d = Design::default();
        d.jump_to(pt(f.max_coordinate_mm() + 0.06, 0.0));
        let e = f.write(&d, Vec::new()).unwrap_err();
        assert!(matches!(e, Error::OutOfRange { index: 0, .. }), "{f}: {e}");
        assert!(e.to_string().contains(f.name()), "{e}");
        let mut d = Design::default();
        d.jump_to(pt(0.0, -f.max_coordinate_mm()));
        assert!(f.write(&d, Vec::new()).is_ok(), "{f}");
    }
    let mut d = Design::new("", vec![thread("x", [0, 0, 0]); 256]);
    for _ in 0..255 {
        d.color_change();
    }
    let e = Format::Pes.write(&d, Vec::new()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "PES: colour blocks is 256, above the format's maximum of 255"
    );
}

#[test]
fn io_errors_are_reported() {
    struct Broken;
    impl std::io::Write for Broken {
        fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
            Err(std::io::Error::other("disk full"))
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    for f in Format::ALL {
        let e = f.write(&tiny(), Broken).unwrap_err();
        assert_eq!(e.to_string(), "i/o error: disk full");
    }
}

// ---- property tests -------------------------------------------------------------------

#[derive(Debug, Clone)]
enum Op {
    /// A stitch by a relative move, mm.
    Stitch(f64, f64),
    /// A long stitch by a relative move, mm.
    Long(f64, f64),
    /// A jump to an absolute position, mm.
    Jump(f64, f64),
    Trim,
    Color,
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        12 => (-6.0..6.0f64, -6.0..6.0f64).prop_map(|(x, y)| Op::Stitch(x, y)),
        1 => (-80.0..80.0f64, -80.0..80.0f64).prop_map(|(x, y)| Op::Long(x, y)),
        2 => (-150.0..150.0f64, -150.0..150.0f64).prop_map(|(x, y)| Op::Jump(x, y)),
        1 => Just(Op::Trim),
        1 => Just(Op::Color),
    ]
}

fn build(ops: &[Op], colors: &[[u8; 3]], end: bool) -> Design {
    let mut d = Design::new("random", Vec::new());
    let clamp = |v: f64| v.clamp(-150.0, 150.0);
    for o in ops {
        let p = d.position();
        match *o {
            Op::Stitch(x, y) | Op::Long(x, y) => d.stitch_to(pt(clamp(p.x + x), clamp(p.y + y))),
            Op::Jump(x, y) => d.jump_to(pt(x, y)),
            Op::Trim => d.trim(),
            Op::Color => d.color_change(),
        }
    }
    if end {
        d.end();
    }
    d.threads = (0..d.counts().color_blocks())
        .map(|i| thread("t", colors[i % colors.len()]))
        .collect();
    d
}

fn design() -> impl Strategy<Value = Design> {
    (
        prop::collection::vec(op(), 0..160),
        prop::collection::vec(any::<[u8; 3]>(), 1..8),
        any::<bool>(),
    )
        .prop_map(|(ops, colors, end)| build(&ops, &colors, end))
}

/// What a machine file must preserve, derived from the design independently of the
/// library: per `Stitch` record the number of records a format with `limit` needs and the
/// rounded target (the last of them), trims and colour changes in order; jumps only move.
#[derive(Debug, PartialEq)]
enum Event {
    /// A stitch record: `Some(target)` for the last of a split stitch, `None` before it.
    Stitch(Option<(i64, i64)>),
    Trim,
    Color,
}

fn expected_events(d: &Design, limit: i64) -> Vec<Event> {
    let mut out = Vec::new();
    let mut cur = (0i64, 0i64);
    for s in &d.stitches {
        match s.command {
            Command::Stitch => {
                let p = (units(s.x), units(s.y));
                let (dx, dy) = ((p.0 - cur.0).abs(), (p.1 - cur.1).abs());
                let n = ((dx + limit - 1) / limit)
                    .max((dy + limit - 1) / limit)
                    .max(1);
                for _ in 1..n {
                    out.push(Event::Stitch(None));
                }
                out.push(Event::Stitch(Some(p)));
                cur = p;
            }
            Command::Jump => cur = (units(s.x), units(s.y)),
            Command::Trim => out.push(Event::Trim),
            Command::ColorChange => out.push(Event::Color),
            Command::End => {}
        }
    }
    out
}

fn read_events(d: &Design, expected: &[Event]) -> Vec<Event> {
    d.stitches
        .iter()
        .filter_map(|s| match s.command {
            Command::Stitch => Some(Event::Stitch(Some((units(s.x), units(s.y))))),
            Command::Trim => Some(Event::Trim),
            Command::ColorChange => Some(Event::Color),
            _ => None,
        })
        .zip(expected)
        // Intermediate stitches of a split are not pinned down; blank them like `expected`.
        .map(|(got, want)| match (got, want) {
            (Event::Stitch(_), Event::Stitch(None)) => Event::Stitch(None),
            (g, _) => g,
        })
        .collect()
}

fn config(seed: u64) -> Config {
    Config {
        cases: 96,
        rng_seed: RngSeed::Fixed(seed),
        ..Config::default()
    }
}

/// `s` cut to the 255 bytes a PES string holds, at a character boundary.
fn pes_string(s: &str) -> &str {
    let mut n = s.len().min(255);
    while !s.is_char_boundary(n) {
        n -= 1;
    }
    &s[..n]
}

fn any_thread() -> impl Strategy<Value = Thread> {
    (".{0,40}", ".{0,300}", ".{0,300}", any::<[u8; 3]>()).prop_map(|(brand, code, name, rgb)| {
        Thread {
            brand,
            code,
            name,
            rgb,
        }
    })
}

proptest! {
    #![proptest_config(config(0x5eed_f0a7))]

    #[test]
    fn pes_keeps_any_thread(
        threads in prop::collection::vec(any_thread(), 1..6),
        name in ".{0,300}",
    ) {
        let mut d = Design::new(name, threads.clone());
        for k in 0..threads.len() {
            if k > 0 {
                d.color_change();
            }
            d.stitch_to(pt(k as f64, 1.0));
        }
        let bytes = write(Format::Pes, &d);
        let r = Format::Pes.read(&bytes[..]).unwrap();
        prop_assert_eq!(&write(Format::Pes, &r), &bytes);
        prop_assert_eq!(r.threads.len(), threads.len());
        for (got, want) in r.threads.iter().zip(&threads) {
            prop_assert_eq!(got.rgb, want.rgb);
            prop_assert_eq!(got.brand.as_str(), pes_string(&want.brand));
            prop_assert_eq!(got.code.as_str(), pes_string(&want.code));
            prop_assert_eq!(got.name.as_str(), pes_string(&want.name));
        }
        prop_assert!(r.name.len() <= 255 && r.name.chars().all(|c| (' '..='~').contains(&c)));
    }

    #[test]
    fn pes_reader_never_panics_on_damaged_headers(
        d in design(),
        edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8),
        cut in any::<prop::sample::Index>(),
    ) {
        let mut bytes = write(Format::Pes, &d);
        let pec = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize;
        // Edits in the PES section only (after the signature and the PEC offset), where the
        // thread list is.
        for (i, v) in &edits {
            bytes[12 + i.index(pec - 12)] = *v;
        }
        for input in [&bytes[..], &bytes[..12 + cut.index(pec - 12)]] {
            match Format::Pes.read(input) {
                Ok(r) => prop_assert!(r.validate().is_ok()),
                Err(e) => prop_assert!(!matches!(e, Error::Io(_)), "{}", e),
            }
        }
    }

    #[test]
    fn random_designs_round_trip_through_every_format(d in design()) {
        for f in Format::ALL {
            let bytes = write(f, &d);
            let r = f.read(&bytes[..]).unwrap();
            // write -> read -> write is byte-identical.
            prop_assert_eq!(&write(f, &r), &bytes, "{}", f);
            // read(write(d)) is the quantised, split design.
            prop_assert_eq!(&r.stitches, &f.quantize(&d).unwrap().stitches, "{}", f);
            // Every record within the format's limit.
            let limit = units(f.max_step_mm());
            let mut prev = (0, 0);
            for s in r.stitches.iter().filter(|s| s.command.moves()) {
                let p = (units(s.x), units(s.y));
                prop_assert!((p.0 - prev.0).abs() <= limit && (p.1 - prev.1).abs() <= limit);
                prev = p;
            }
            // Independently derived events: stitch targets, splits, trims, colour changes.
            let want = expected_events(&d, limit);
            let got = read_events(&r, &want);
            prop_assert_eq!(r.stitches.iter().filter(|s| !s.command.moves() && s.command != Command::End).count()
                + r.counts().stitches, want.len(), "{}", f);
            prop_assert_eq!(got, want, "{}", f);
            // No drift: the final position is the rounded final input position, exactly.
            let end = d.position();
            prop_assert_eq!(
                r.position(),
                pt((end.x * 10.0).round() / 10.0, (end.y * 10.0).round() / 10.0)
            );
            prop_assert_eq!(r.threads.len(), d.counts().color_blocks());
        }
        // Header counts agree with the records actually written.
        let dst = write(Format::Dst, &d);
        let st: usize = String::from_utf8_lossy(&dst[23..30]).trim().parse().unwrap();
        prop_assert_eq!(512 + 3 * st, dst.len());
        let jef = write(Format::Jef, &d);
        let u = |at: usize| u32::from_le_bytes([jef[at], jef[at + 1], jef[at + 2], jef[at + 3]]) as usize;
        prop_assert_eq!(u(0) + 2 * u(28), jef.len());
        prop_assert_eq!(u(24), d.counts().color_blocks());
    }

    #[test]
    fn readers_never_panic_on_damaged_files(
        d in design(),
        edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..12),
        cut in any::<prop::sample::Index>(),
    ) {
        for f in Format::ALL {
            let mut bytes = write(f, &d);
            for (i, v) in &edits {
                let k = i.index(bytes.len());
                bytes[k] = *v;
            }
            let _ = f.read(&bytes[..]);
            let n = cut.index(bytes.len() + 1);
            if let Ok(r) = f.read(&bytes[..n]) {
                prop_assert!(r.validate().is_ok());
            }
        }
    }

    #[test]
    fn readers_never_panic_on_noise(bytes in prop::collection::vec(any::<u8>(), 0..1200)) {
        let mut dst = vec![b' '; 512];
        dst.extend_from_slice(&bytes);
        for (f, input) in [
            (Format::Dst, &bytes),
            (Format::Dst, &dst),
            (Format::Exp, &bytes),
            (Format::Pes, &bytes),
            (Format::Jef, &bytes),
        ] {
            // A valid design or a format error, never a panic or an i/o error.
            match f.read(&input[..]) {
                Ok(d) => prop_assert!(d.validate().is_ok()),
                Err(e) => prop_assert!(!matches!(e, Error::Io(_)), "{}", e),
            }
        }
        // Any body after a DST header is readable: every 3 bytes are some record.
        prop_assert!(Format::Dst.read(&dst[..]).is_ok());
    }
}
