//! Machine formats end to end: round trips, splitting of long moves, golden bytes, files
//! written by other software, and property tests over random designs.

use std::path::{Path, PathBuf};

use embroider_color::{Catalogue, Thread};
use embroider_core::pt;
use embroider_stitch::{Command, Design, Error, Format};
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
    for (f, chart) in [
        (Format::Pes, Catalogue::brother_pec()),
        (Format::Jef, Catalogue::janome_jef()),
    ] {
        let r = f.read(&write(f, &d)[..]).unwrap();
        for (got, want) in r.threads.iter().zip(&d.threads) {
            let k = chart.nearest_rgb(want.rgb).unwrap();
            assert_eq!(got, &chart.threads[k], "{f}");
        }
    }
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

proptest! {
    #![proptest_config(config(0x5eed_f0a7))]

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
