//! `embroider serve`'s page in a real browser: headless Chromium driven through the DevTools
//! protocol (tests/support/cdp.rs). Skipped, with a notice, where Chromium cannot be had
//! (`.ci/run` installs Debian's package when it is missing).
//!
//! Two more, `#[ignore]`d, run by hand on the real feather (`docs/serve.md`):
//! `feather_screenshot` writes docs/images/serve.png and `feather_timings` measures the
//! round trips for docs/benchmarks.md.

#[path = "support/cdp.rs"]
mod cdp;
#[path = "support/design.rs"]
mod design;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use embroider_cli::PipelineParams;
use embroider_cli::embroider_stitch::Format;
use embroider_cli::serve::{Running, ServeOptions, Server};
use serde_json::{Value, json};

const READY: &str = "window.embroiderReady !== undefined && window.embroiderReady";

fn serve(file: &Path, params: PipelineParams) -> Running {
    Server::open(ServeOptions::new(file).with_params(params))
        .expect("open")
        .spawn()
        .expect("spawn")
}

fn idle(b: &mut cdp::Browser) {
    b.eval("window.embroider.idle()");
}

fn state(b: &mut cdp::Browser) -> Value {
    b.eval("window.embroider.state")
}

fn pos(v: &Value) -> (f64, f64) {
    (v["x"].as_f64().unwrap(), v["y"].as_f64().unwrap())
}

/// Drags the trade-off slider's thumb to `value` with the mouse.
fn slide(b: &mut cdp::Browser, value: f64) {
    let r = b.eval(
        "(() => { const s = document.getElementById('trade-off'); const r = s.getBoundingClientRect(); \
         return { x: r.x, y: r.y + r.height / 2, w: r.width, v: Number(s.value) }; })()",
    );
    let (x, y, w) = (
        r["x"].as_f64().unwrap(),
        r["y"].as_f64().unwrap(),
        r["w"].as_f64().unwrap(),
    );
    // The thumb's centre runs from half a thumb in from each end (about 8 px).
    let at = |v: f64| x + 8.0 + (w - 16.0) * v;
    b.drag((at(r["v"].as_f64().unwrap()), y), (at(value), y), 8);
}

#[test]
fn the_page_steers_edits_saves_and_downloads_the_demo() {
    let Some(mut b) = cdp::Browser::launch("demo", 1280, 800) else {
        return;
    };
    let dir = design::temp_dir("browser");
    let file = design::write_demo(&dir);
    let server = serve(&file, PipelineParams::default().with_size_mm(30.0));
    b.open(server.url(), READY);
    let shown = b.eval(
        "[document.querySelectorAll('#stitches polyline').length, document.getElementById('error').textContent]",
    );
    assert!(
        shown[0].as_u64().unwrap() >= 2,
        "{shown} {:?}",
        b.exceptions
    );

    // The slider: the stitches change, and the page timed the round trip.
    let before = b.eval("window.embroider.stitchDigest()");
    slide(&mut b, 0.0);
    idle(&mut b);
    let s = state(&mut b);
    assert!(
        s["options"]["trade_off"].as_f64().unwrap() < 0.05,
        "{}",
        s["options"]
    );
    assert_ne!(
        b.eval("window.embroider.stitchDigest()"),
        before,
        "the stitches changed"
    );
    let timing = b.eval("window.embroiderTimings.at(-1)");
    assert_eq!(timing["kind"], "slider");
    assert!(timing["ms"].as_f64().unwrap() > 0.0);

    // Drag the end of direction-1 (shape 1): region 1 re-runs.
    let from = pos(&b.eval("window.embroider.clientPos(1, 1)"));
    let old = s["shapes"][1]["points"][1].clone();
    b.drag(from, (from.0 - 30.0, from.1 + 25.0), 10);
    idle(&mut b);
    let s = state(&mut b);
    assert_ne!(s["shapes"][1]["points"][1], old, "the stroke end moved");
    assert_eq!(s["rerun"]["traced"], json!([1]), "only region 1 re-ran");
    assert_eq!(b.eval("window.embroiderTimings.at(-1).kind"), "stroke");
    assert_eq!(
        b.eval("document.getElementById('error').hidden"),
        json!(true)
    );
    assert_eq!(
        b.eval("!document.getElementById('dirty').hidden"),
        json!(true)
    );

    // A vertex dragged across the leaf is refused: the message shows, the outline snaps
    // back. A click on the outline selects the region and shows its vertices.
    let from = pos(&b.eval("window.embroider.clientPos(0, 0)"));
    b.click_at(from.0, from.1);
    assert_eq!(
        b.eval("document.querySelectorAll('#handles .vertex').length"),
        json!(48)
    );
    let to = pos(&b.eval("window.embroider.clientPos(0, 24)"));
    b.drag(from, (to.0 - 20.0, to.1), 10);
    idle(&mut b);
    let error = b.eval("document.getElementById('error').textContent");
    assert!(error.as_str().unwrap().contains("region-1"), "{error}");
    assert_eq!(state(&mut b)["shapes"][0], s["shapes"][0]);
    let drawn = b.eval(
        "document.querySelector('#handles [data-shape=\"0\"][data-point=\"0\"]').getAttribute('cx')",
    );
    assert_eq!(
        drawn.as_str().unwrap().parse::<f64>().unwrap(),
        s["shapes"][0]["points"][0][0].as_f64().unwrap()
    );

    // Save: the file on disk holds the moved end, the previous one is the backup.
    b.click("#save");
    b.wait_for("window.embroiderSaved === 1", Duration::from_secs(30));
    let saved: Value = serde_json::from_slice(&std::fs::read(&file).unwrap()).unwrap();
    assert_eq!(saved["shapes"][1]["points"][1], s["shapes"][1]["points"][1]);
    assert_eq!(saved["x-embroider-test"], json!({ "kept": true }));
    assert!(dir.join("demo.json.bak").exists());

    // Download DST and read it back.
    let downloads = dir.join("downloads");
    std::fs::create_dir_all(&downloads).unwrap();
    b.download_to(&downloads);
    b.click("#dl-dst");
    let dst = wait_for_file(&downloads.join("demo.dst"));
    let design = Format::Dst
        .read(&std::fs::read(dst).unwrap()[..])
        .expect("DST reads back");
    let stitches = s["totals"]["stitches"].as_u64().unwrap() as usize;
    assert!(
        design.counts().stitches >= stitches,
        "{} < {stitches}",
        design.counts().stitches
    );

    assert!(
        b.exceptions.is_empty(),
        "the page threw: {:?}",
        b.exceptions
    );
    drop(server);
}

/// Waits until Chromium has finished writing `path` (no `.crdownload` beside it).
fn wait_for_file(path: &Path) -> PathBuf {
    let t = Instant::now();
    let partial = path.with_extension("dst.crdownload");
    while !path.is_file() || partial.exists() {
        assert!(
            t.elapsed() < Duration::from_secs(60),
            "no {}",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    path.to_path_buf()
}

/// The real feather (`../shared/fixtures/feather`), copied to a temp folder so that a save
/// cannot touch the original; `None` where the fixture is missing.
fn feather() -> Option<PathBuf> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/fixtures/feather");
    let src = if src.is_dir() {
        src
    } else {
        PathBuf::from("/work/shared/fixtures/feather")
    };
    if !src.join("feather.json").is_file() {
        eprintln!("NOTICE: skipping: no feather fixture at {}", src.display());
        return None;
    }
    let dir = design::temp_dir("feather");
    for name in ["feather.json", "feather.jpg"] {
        std::fs::copy(src.join(name), dir.join(name)).expect("copy the feather");
    }
    Some(dir.join("feather.json"))
}

/// Writes docs/images/serve.png: the page on the feather. Run by hand:
/// `cargo test --release -p embroider-cli --test browser -- --ignored feather_screenshot`.
#[test]
#[ignore = "writes docs/images/serve.png; run by hand"]
fn feather_screenshot() {
    let Some(file) = feather() else { return };
    let Some(mut b) = cdp::Browser::launch("shot", 1440, 900) else {
        return;
    };
    let server = serve(&file, PipelineParams::default());
    b.open(server.url(), READY);
    // A selected outline with its vertices, as a user sees it while editing: a click on the
    // outline of the largest region.
    let at = b.eval(
        "(() => { const s = window.embroider.state.shapes.filter((s) => s.role === 'region')\
         .sort((a, b) => b.points.length - a.points.length)[0]; \
         return window.embroider.clientPos(s.index, Math.floor(s.points.length / 3)); })()",
    );
    let (x, y) = pos(&at);
    b.click_at(x, y);
    // And one slider move, so that the header shows its round trip.
    slide(&mut b, 0.4);
    idle(&mut b);
    let png = b.screenshot();
    let out = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/images/serve.png");
    std::fs::write(&out, png).expect("write the screenshot");
    eprintln!("wrote {}", out.display());
    assert!(
        b.exceptions.is_empty(),
        "the page threw: {:?}",
        b.exceptions
    );
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The round trips on the feather, for docs/benchmarks.md ("serve"): slider release to new
/// stitches drawn, and a stroke end's release to the redrawn region, from the page's own
/// timings and the server's `Rerun.ms`. Run by hand (release build, nothing else running):
/// `cargo test --release -p embroider-cli --test browser -- --ignored --nocapture feather_timings`.
#[test]
#[ignore = "a benchmark; run by hand"]
fn feather_timings() {
    let Some(file) = feather() else { return };
    let Some(mut b) = cdp::Browser::launch("timings", 1440, 900) else {
        return;
    };
    let moves: usize = 10;
    let server = serve(&file, PipelineParams::default());
    b.open(server.url(), READY);
    for i in 0..moves {
        slide(&mut b, if i % 2 == 0 { 0.3 } else { 0.7 });
        idle(&mut b);
    }
    // Drag the end of each region's first stroke in turn, back and forth by 12 screen
    // pixels (regions differ: the feather's spine is small, its two vanes large).
    let strokes = b.eval(
        "(() => { const seen = new Map(); for (const s of window.embroider.state.shapes) \
         if (s.role === 'direction' && !seen.has(s.number)) seen.set(s.number, s.index); \
         return [...seen.values()]; })()",
    );
    let strokes: Vec<u64> = strokes
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    let rounds = moves.div_ceil(strokes.len()) * strokes.len();
    for i in 0..rounds {
        let shape = strokes[i % strokes.len()];
        let from = pos(&b.eval(&format!("window.embroider.clientPos({shape}, 1)")));
        let dx = if (i / strokes.len()).is_multiple_of(2) {
            12.0
        } else {
            -12.0
        };
        b.drag(from, (from.0 + dx, from.1), 6);
        idle(&mut b);
    }
    let t = b.eval("window.embroiderTimings");
    let of = |kind: &str, key: &str| -> Vec<f64> {
        t.as_array()
            .unwrap()
            .iter()
            .filter(|x| x["kind"] == kind)
            .map(|x| x[key].as_f64().unwrap())
            .collect()
    };
    let s = state(&mut b);
    println!(
        "feather: {} stitches, {} regions",
        s["totals"]["stitches"],
        s["regions"].as_array().unwrap().len()
    );
    println!(
        "| round trip | page median (ms) | of which request (ms) | of which SVG rebuilt (ms) | server median (ms) | n |"
    );
    println!("| --- | ---: | ---: | ---: | ---: | ---: |");
    for (kind, what, n) in [
        ("slider", "slider release -> new stitches drawn", moves),
        ("stroke", "stroke end release -> region redrawn", rounds),
    ] {
        let page = of(kind, "ms");
        let server_ms = of(kind, "server_ms");
        assert_eq!(page.len(), n, "{kind}: {t}");
        println!(
            "| {what} | {:.0} | {:.0} | {:.0} | {:.0} | {} |",
            median(page),
            median(of(kind, "request_ms")),
            median(of(kind, "draw_ms")),
            median(server_ms),
            n
        );
    }
    // Per region, the stroke edits' medians.
    let mut regions: Vec<u64> = t
        .as_array()
        .unwrap()
        .iter()
        .filter(|x| x["kind"] == "stroke")
        .map(|x| x["traced"][0].as_u64().unwrap())
        .collect();
    regions.sort_unstable();
    regions.dedup();
    for r in regions {
        let pick = |key: &str| -> Vec<f64> {
            t.as_array()
                .unwrap()
                .iter()
                .filter(|x| x["kind"] == "stroke" && x["traced"][0] == json!(r))
                .map(|x| x[key].as_f64().unwrap())
                .collect()
        };
        println!(
            "| stroke edit in region-{r} | {:.0} | {:.0} | {:.0} | {:.0} | {} |",
            median(pick("ms")),
            median(pick("request_ms")),
            median(pick("draw_ms")),
            median(pick("server_ms")),
            pick("ms").len()
        );
    }
    println!("last rerun: {}", s["rerun"]);
}
