//! `embroider serve`'s HTTP API, against a server on port 0 on the demo design in a temp
//! folder: each endpoint, refused edits (the CLI's message, the file unchanged), the body
//! limit, the Host check, paths that try to leave the fixed routes.

#[path = "support/design.rs"]
mod design;
#[path = "support/http.rs"]
mod http;

use std::path::{Path, PathBuf};

use embroider_cli::embroider_fields::LabelmeDocument;
use embroider_cli::embroider_stitch::Format;
use embroider_cli::serve::{Running, ServeOptions, Server};
use embroider_cli::{PipelineParams, convert, one_line};
use serde_json::{Value, json};

struct Fixture {
    server: Running,
    file: PathBuf,
    dir: PathBuf,
}

impl Fixture {
    fn new(name: &str) -> Fixture {
        let dir = design::temp_dir(name);
        let file = design::write_demo(&dir);
        Fixture::on(dir, file)
    }

    fn on(dir: PathBuf, file: PathBuf) -> Fixture {
        let server = Server::open(ServeOptions::new(&file).with_params(params()))
            .expect("open")
            .spawn()
            .expect("spawn");
        Fixture { server, file, dir }
    }

    fn host(&self) -> String {
        self.server.addr().to_string()
    }

    fn get(&self, path: &str) -> http::Response {
        http::request(self.server.addr(), "GET", path, Some(&self.host()), None)
    }

    fn post(&self, path: &str, body: &str) -> http::Response {
        http::request(
            self.server.addr(),
            "POST",
            path,
            Some(&self.host()),
            Some(body.as_bytes()),
        )
    }

    /// `POST /api/edit` with `body`, which must succeed: the new state.
    fn edit(&self, body: &str) -> Value {
        let r = self.post("/api/edit", body);
        assert_eq!(
            r.status,
            200,
            "{body}: {}",
            String::from_utf8_lossy(&r.body)
        );
        r.json()
    }

    /// Moves point `point` of shape `shape` to `to`, which the server must refuse (422)
    /// with the message `embroider convert` gives for the document so edited: that message.
    fn refused_move(&self, shape: usize, point: usize, to: [f64; 2]) -> String {
        let body = json!({"op": "move_point", "shape": shape, "point": point, "to": to});
        let r = self.post("/api/edit", &body.to_string());
        assert_eq!(r.status, 422);
        let mut edited = read(&self.file);
        edited.shapes[shape].points[point] = to;
        assert_eq!(r.error(), cli_message(&edited));
        r.error()
    }

    fn state(&self) -> Value {
        let r = self.get("/api/state");
        assert_eq!(r.status, 200);
        r.json()
    }

    fn on_disk(&self) -> Vec<u8> {
        std::fs::read(&self.file).expect("design file")
    }
}

/// Small enough to re-run in a moment in a debug build.
fn params() -> PipelineParams {
    PipelineParams::default().with_size_mm(30.0)
}

/// The one-line message the CLI gives for `doc` (what `embroider convert` prints after
/// `embroider: `).
fn cli_message(doc: &LabelmeDocument) -> String {
    let e = convert(doc, &params(), &mut |_| {}).expect_err("the CLI refuses it too");
    one_line(&e)
}

fn read(file: &Path) -> LabelmeDocument {
    LabelmeDocument::from_path(file).expect("read design")
}

#[test]
fn state_describes_shapes_stitches_regions_and_totals() {
    let f = Fixture::new("state");
    let s = f.state();
    assert_eq!(s["file"], "demo.json");
    assert_eq!(s["dirty"], false);
    assert_eq!(s["image"]["width"], 240);
    assert_eq!(s["image"]["height"], 160);
    let shapes = s["shapes"].as_array().unwrap();
    assert_eq!(shapes.len(), 7);
    assert_eq!(shapes[0]["label"], "region-1");
    assert_eq!(shapes[0]["role"], "region");
    assert_eq!(shapes[1]["role"], "direction");
    assert_eq!(shapes[1]["number"], 1);
    assert_eq!(shapes[1]["points"], json!([[20.0, 84.0], [130.0, 76.0]]));
    let layers = s["layers"].as_array().unwrap();
    assert!(!layers.is_empty());
    for l in layers {
        assert!(l["thread"]["hex"].as_str().unwrap().starts_with('#'));
        assert!(l["width_px"].as_f64().unwrap() > 0.0);
    }
    // The runs lie over the image (pixels, not centred millimetres).
    let run = layers[0]["runs"][0].as_array().unwrap();
    assert!(run.len() >= 4 && run.len().is_multiple_of(2));
    let (x, y) = (run[0].as_f64().unwrap(), run[1].as_f64().unwrap());
    assert!(
        (0.0..240.0).contains(&x) && (0.0..160.0).contains(&y),
        "{x} {y}"
    );
    let regions = s["regions"].as_array().unwrap();
    assert_eq!(regions.len(), 2);
    for r in regions {
        assert!(r["predicted_delta_e"].as_f64().unwrap() >= 0.0);
        assert!(r["stitches"].as_u64().unwrap() > 0);
        assert!(r["background"]["code"].is_string());
    }
    let t = &s["totals"];
    assert!(t["stitches"].as_u64().unwrap() > 100);
    assert_eq!(t["stitches_per_minute"], 600.0);
    let minutes = t["stitches"].as_f64().unwrap() / 600.0;
    assert!((t["sewing_minutes"].as_f64().unwrap() - minutes).abs() < 1e-9);
    assert!(t["thread_length_mm"].as_f64().unwrap() > 0.0);
    assert!(t["color_changes"].is_u64() && t["trims"].is_u64());
    assert_eq!(s["options"]["trade_off"], 0.5);
    assert!(s["palettes"].as_array().unwrap().contains(&json!("exact")));
    assert!(s["rerun"].is_null());
}

#[test]
fn assets_and_image_are_served_from_memory() {
    let f = Fixture::new("assets");
    let page = f.get("/");
    assert_eq!(page.status, 200);
    assert!(
        page.header("content-type")
            .unwrap()
            .starts_with("text/html")
    );
    assert!(String::from_utf8_lossy(&page.body).contains("trade-off"));
    assert!(
        page.header("content-security-policy")
            .unwrap()
            .contains("default-src 'none'")
    );
    for (path, kind) in [("/app.js", "text/javascript"), ("/style.css", "text/css")] {
        let r = f.get(path);
        assert_eq!(r.status, 200, "{path}");
        assert!(
            r.header("content-type").unwrap().starts_with(kind),
            "{path}"
        );
    }
    let image = f.get("/image");
    assert_eq!(image.status, 200);
    assert_eq!(image.header("content-type"), Some("image/png"));
    let doc = read(&f.file);
    let embedded = doc
        .to_design(&Default::default())
        .unwrap()
        .image_bytes()
        .unwrap()
        .into_owned();
    assert_eq!(image.body, embedded);
}

#[test]
fn options_rerun_and_bad_values_are_refused() {
    let f = Fixture::new("options");
    let before = f.state();
    let r = f.post("/api/options", r#"{"trade_off": 0.0}"#);
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    let after = r.json();
    assert_eq!(after["options"]["trade_off"], 0.0);
    assert_ne!(
        after["layers"], before["layers"],
        "the stitches follow the slider"
    );
    assert!(after["rerun"]["ms"].as_f64().unwrap() > 0.0);
    // The slider re-solves the layers from their kept lines; nothing is traced again.
    assert_eq!(after["rerun"]["traced"], json!([]), "{}", after["rerun"]);
    assert!(after["rerun"]["resolved"].as_u64().unwrap() > 0);
    let r = f.post(
        "/api/options",
        r#"{"thread_mm": 0.5, "palette": "exact", "max_threads": 4, "background_angle_deg": 60, "size_mm": 25}"#,
    );
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    let o = &r.json()["options"];
    assert_eq!(
        (
            o["thread_mm"].as_f64(),
            o["palette"].as_str(),
            o["max_threads"].as_u64()
        ),
        (Some(0.5), Some("exact"), Some(4))
    );

    let refused = f.post("/api/options", r#"{"trade_off": 2}"#);
    assert_eq!(refused.status, 422);
    assert!(refused.error().contains("trade_off"), "{}", refused.error());
    assert!(refused.error().starts_with(&f.file.display().to_string()));
    let unknown = f.post("/api/options", r#"{"palette": "no-such-chart"}"#);
    assert_eq!(unknown.status, 422);
    assert!(
        unknown.error().contains("unknown palette"),
        "{}",
        unknown.error()
    );
    for body in [
        r#"{"trade_off": NaN}"#,
        r#"{"trade_off": "0.3"}"#,
        r#"{"trade_off": 1e999}"#,
        r#"{"colour": "red"}"#,
        r#"{"max_threads": -1}"#,
        "not json",
    ] {
        let r = f.post("/api/options", body);
        assert_eq!(r.status, 400, "{body}");
        assert!(r.error().starts_with("request body: "), "{}", r.error());
    }
    // Nothing refused changed the options.
    assert_eq!(f.state()["options"]["trade_off"], 0.0);
    assert_eq!(f.state()["options"]["max_threads"], 4);
}

#[test]
fn a_stroke_edit_reruns_its_region_and_stays_unsaved() {
    let f = Fixture::new("edit");
    let disk = f.on_disk();
    let r = f.post(
        "/api/edit",
        r#"{"op": "move_point", "shape": 1, "point": 1, "to": [125.5, 90.25]}"#,
    );
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    let s = r.json();
    assert_eq!(s["shapes"][1]["points"][1], json!([125.5, 90.25]));
    assert_eq!(s["rerun"]["traced"], json!([1]), "only its region");
    assert_eq!(s["dirty"], true);
    assert_eq!(f.on_disk(), disk, "an edit does not write the file");
}

#[test]
fn strokes_vertices_and_regions_are_added_and_deleted() {
    let f = Fixture::new("ops");
    let ok = |body: &str| f.edit(body);
    // A stroke inside the disc: the page names the region, or the server finds it.
    let s = ok(r#"{"op": "add_stroke", "region": 2, "points": [[160, 60], [200, 100]]}"#);
    assert_eq!(s["shapes"][7]["label"], "direction-2");
    let s = ok(r#"{"op": "add_stroke", "points": [[60, 70], [90, 75]]}"#);
    assert_eq!(s["shapes"][8]["label"], "direction-1");
    let s = ok(r#"{"op": "delete_shape", "shape": 8}"#);
    assert_eq!(s["shapes"].as_array().unwrap().len(), 8);
    // Outline vertices.
    let n = s["shapes"][2]["points"].as_array().unwrap().len();
    let s = ok(r#"{"op": "insert_point", "shape": 2, "before": 1, "at": [229.5, 84]}"#);
    assert_eq!(s["shapes"][2]["points"].as_array().unwrap().len(), n + 1);
    assert_eq!(s["shapes"][2]["points"][1], json!([229.5, 84.0]));
    let s = ok(r#"{"op": "delete_point", "shape": 2, "point": 1}"#);
    assert_eq!(s["shapes"][2]["points"].as_array().unwrap().len(), n);
    // A new region in the white corner, with a first stroke of its own.
    let s = ok(r#"{"op": "add_region", "points": [[4, 4], [40, 4], [40, 30], [4, 30]]}"#);
    let shapes = s["shapes"].as_array().unwrap();
    assert_eq!(shapes[8]["label"], "region-3");
    assert_eq!(shapes[9]["label"], "direction-3");
    assert_eq!(s["regions"].as_array().unwrap().len(), 3);
    assert!(s["rerun"]["traced"].as_array().unwrap().contains(&json!(3)));
    // And deleted again, with its stroke.
    let s = ok(r#"{"op": "delete_region", "region": 3}"#);
    assert_eq!(s["shapes"].as_array().unwrap().len(), 8);
    assert_eq!(s["regions"].as_array().unwrap().len(), 2);
}

#[test]
fn bad_edits_are_refused_with_the_cli_message_and_nothing_changes() {
    let f = Fixture::new("refused");
    let disk = f.on_disk();
    let before = f.state();

    // Vertex 0 of the leaf (its right tip) moved past its left tip: the outline crosses
    // itself. The message is the one `embroider convert` gives for that document.
    let e = f.refused_move(0, 0, [10.0, 80.0]);
    assert!(e.contains("region-1"), "{e}");

    // A stroke outside every region, and outside the region it names.
    let r = f.post(
        "/api/edit",
        r#"{"op": "add_stroke", "points": [[2, 2], [20, 3]]}"#,
    );
    assert_eq!(r.status, 422);
    assert!(r.error().contains("outside every region"), "{}", r.error());
    let r = f.post(
        "/api/edit",
        r#"{"op": "add_stroke", "region": 1, "points": [[180, 80], [190, 80]]}"#,
    );
    assert_eq!(r.status, 422);
    assert!(r.error().contains("outside region-1"), "{}", r.error());

    // The last stroke of a region: the CLI's message again.
    let r = f.post("/api/edit", r#"{"op": "delete_shape", "shape": 1}"#);
    assert_eq!(r.status, 422);
    let mut bare = read(&f.file);
    bare.shapes.remove(1);
    assert_eq!(r.error(), cli_message(&bare));

    // Not numbers, no such shape or point, vertices on a stroke.
    for (body, status) in [
        (
            r#"{"op": "move_point", "shape": 1, "point": 0, "to": [NaN, 3]}"#,
            400,
        ),
        (
            r#"{"op": "move_point", "shape": 1, "point": 0, "to": ["10", 3]}"#,
            400,
        ),
        (
            r#"{"op": "move_point", "shape": 1, "point": 0, "to": [1e999, 3]}"#,
            400,
        ),
        (r#"{"op": "move_point", "shape": 1, "point": 0}"#, 400),
        (r#"{"op": "explode"}"#, 400),
        (
            r#"{"op": "move_point", "shape": 1, "point": 0, "to": [1e300, 3]}"#,
            422,
        ),
        (
            r#"{"op": "move_point", "shape": 99, "point": 0, "to": [1, 3]}"#,
            422,
        ),
        (
            r#"{"op": "move_point", "shape": 1, "point": 7, "to": [1, 3]}"#,
            422,
        ),
        (
            r#"{"op": "insert_point", "shape": 1, "before": 1, "at": [1, 3]}"#,
            422,
        ),
        (r#"{"op": "add_region", "points": [[1, 1], [2, 2]]}"#, 422),
    ] {
        let r = f.post("/api/edit", body);
        assert_eq!(
            r.status,
            status,
            "{body}: {}",
            String::from_utf8_lossy(&r.body)
        );
        assert!(!r.error().is_empty());
    }

    let after = f.state();
    assert_eq!(after["shapes"], before["shapes"]);
    assert_eq!(after["layers"], before["layers"]);
    assert_eq!(after["dirty"], false);
    assert_eq!(f.on_disk(), disk);
}

#[test]
fn oversize_bodies_get_413() {
    let f = Fixture::new("oversize");
    let disk = f.on_disk();
    let big = format!(
        r#"{{"op": "add_region", "points": [{}[0, 0]]}}"#,
        "[1, 1], ".repeat(200_000)
    );
    assert!(big.len() > 1 << 20);
    let r = f.post("/api/edit", &big);
    assert_eq!(r.status, 413);
    assert_eq!(r.error(), "request body too large");
    assert_eq!(f.on_disk(), disk);
    assert_eq!(f.state()["shapes"].as_array().unwrap().len(), 7);
}

/// Another site's page cannot drive the server through the user's browser (the Host is
/// right, since the browser sends the request to 127.0.0.1): a request whose `Origin` is
/// not the page's, or that the browser marks as cross-site, is refused before it runs.
#[test]
fn cross_site_requests_get_403() {
    let f = Fixture::new("cross-site");
    let host = f.host();
    let disk = f.on_disk();
    let own = format!("http://{host}");
    let delete = br#"{"op":"delete_shape","shape":1}"#;
    for headers in [
        vec![("Origin", "http://evil.example")],
        vec![("Origin", "null")],
        vec![("Origin", "http://localhost")],
        vec![("Sec-Fetch-Site", "cross-site")],
        vec![("Sec-Fetch-Site", "same-site")],
        vec![("Origin", own.as_str()), ("Sec-Fetch-Site", "cross-site")],
    ] {
        for (method, path, body) in [
            ("POST", "/api/edit", Some(&delete[..])),
            ("POST", "/api/save", None),
            ("GET", "/image", None),
            ("GET", "/download/dst", None),
        ] {
            let r = http::request_with(f.server.addr(), method, path, Some(&host), &headers, body);
            assert_eq!(r.status, 403, "{headers:?} {method} {path}");
            assert!(r.error().contains("cross-site"), "{}", r.error());
        }
    }
    assert_eq!(f.on_disk(), disk);
    assert!(!f.dir.join("demo.json.bak").exists());
    assert_eq!(f.state()["shapes"].as_array().unwrap().len(), 7);
    // The page's own requests pass: same origin, or typed into the address bar.
    for headers in [
        vec![("Origin", own.as_str()), ("Sec-Fetch-Site", "same-origin")],
        vec![("Sec-Fetch-Site", "none")],
    ] {
        let r = http::request_with(
            f.server.addr(),
            "GET",
            "/api/state",
            Some(&host),
            &headers,
            None,
        );
        assert_eq!(r.status, 200, "{headers:?}");
    }
}

#[test]
fn a_wrong_host_gets_403() {
    let f = Fixture::new("host");
    let port = f.server.addr().port();
    for host in [
        Some("evil.example".to_owned()),
        Some(format!("evil.example:{port}")),
        Some(format!("localhost:{port}")),
        Some("127.0.0.1".to_owned()),
        Some(format!("127.0.0.1:{}", port.wrapping_add(1))),
        None,
    ] {
        for (method, path) in [("GET", "/api/state"), ("GET", "/"), ("POST", "/api/save")] {
            let body = (method == "POST").then_some(&b"{}"[..]);
            let r = http::request(f.server.addr(), method, path, host.as_deref(), body);
            assert_eq!(r.status, 403, "{host:?} {path}");
            assert!(
                r.error()
                    .contains(&format!("only requests to http://127.0.0.1:{port}")),
                "{}",
                r.error()
            );
        }
    }
    assert!(
        !f.dir.join("demo.json.bak").exists(),
        "the refused save wrote nothing"
    );
}

#[test]
fn paths_outside_the_routes_get_404_and_read_nothing() {
    let dir = design::temp_dir("traversal");
    // A secret beside the design and one above its folder.
    std::fs::write(dir.join("secret.txt"), "next to the design").unwrap();
    let file = design::write_demo(&dir);
    let f = Fixture::on(dir, file);
    for path in [
        "/secret.txt",
        "/demo.json",
        "/../secret.txt",
        "/image/../secret.txt",
        "/%2e%2e/secret.txt",
        "/%2E%2E%2Fsecret.txt",
        "/..%2fsecret.txt",
        "/static/..%5c..%5csecret.txt",
        "/download/..%2fsecret.txt",
        "/download/..%2F..%2Fetc%2Fpasswd",
        "/download/txt",
        "/download/dst/../../secret.txt",
        "/api/../../../../etc/passwd",
        "//etc/passwd",
        "/app.js/..",
    ] {
        let r = f.get(path);
        assert!(r.status == 404 || r.status == 400, "{path}: {}", r.status);
        let text = String::from_utf8_lossy(&r.body);
        assert!(!text.contains("next to the design"), "{path}");
        assert!(!text.contains("root:"), "{path}");
    }
    // A query string on the image route is ignored: it is always the design's image.
    let r = f.get("/image?path=secret.txt");
    assert_eq!(r.status, 200);
    assert!(r.body.starts_with(b"\x89PNG"));
}

#[test]
fn save_writes_the_document_with_unknown_fields_and_a_backup() {
    let f = Fixture::new("save");
    let original = f.on_disk();
    let r = f.post(
        "/api/edit",
        r#"{"op": "move_point", "shape": 1, "point": 0, "to": [24, 86.5]}"#,
    );
    assert_eq!(r.status, 200);
    let r = f.post("/api/save", "");
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    assert_eq!(r.json()["saved"], f.file.display().to_string());
    assert_eq!(f.state()["dirty"], false);
    let bak = f.dir.join("demo.json.bak");
    assert_eq!(
        std::fs::read(&bak).unwrap(),
        original,
        "the backup is the previous file"
    );
    let saved: Value = serde_json::from_slice(&f.on_disk()).unwrap();
    assert_eq!(saved["x-embroider-test"], json!({ "kept": true }));
    assert_eq!(saved["shapes"][0]["x-shape-note"], "kept too");
    assert_eq!(saved["shapes"][1]["points"][0], json!([24.0, 86.5]));
    assert_eq!(read(&f.file).shapes.len(), 7);
    // Nothing else was left in the folder (no temporary file).
    let mut names: Vec<String> = std::fs::read_dir(&f.dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["demo.json", "demo.json.bak"]);
}

#[test]
fn downloads_read_back_with_our_readers() {
    let f = Fixture::new("downloads");
    let stitches = f.state()["totals"]["stitches"].as_u64().unwrap() as usize;
    for (ext, format) in [
        ("dst", Format::Dst),
        ("exp", Format::Exp),
        ("pes", Format::Pes),
        ("jef", Format::Jef),
    ] {
        let r = f.get(&format!("/download/{ext}"));
        assert_eq!(r.status, 200, "{ext}");
        assert_eq!(
            r.header("content-disposition"),
            Some(format!("attachment; filename=\"demo.{ext}\"").as_str())
        );
        let design = format
            .read(&r.body[..])
            .unwrap_or_else(|e| panic!("{ext}: {e}"));
        assert!(
            design.counts().stitches >= stitches,
            "{ext}: {} of {stitches} stitches",
            design.counts().stitches
        );
    }
    let names: Vec<_> = std::fs::read_dir(&f.dir).unwrap().collect();
    assert_eq!(names.len(), 1, "downloads write nothing");
}

/// Kills the child on drop (a failed assertion must not leave a server running).
struct Child(std::process::Child);

impl Drop for Child {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn the_binary_prints_the_url_and_serves() {
    use std::io::BufRead;
    let dir = design::temp_dir("binary-serves");
    design::write_demo(&dir);
    let mut child = Child(
        std::process::Command::new(env!("CARGO_BIN_EXE_embroider"))
            .args(["serve", "demo.json", "--size-mm", "30", "--quiet"])
            .current_dir(&dir)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap(),
    );
    let mut line = String::new();
    std::io::BufReader::new(child.0.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let host = line
        .trim()
        .strip_prefix("http://")
        .and_then(|r| r.strip_suffix('/'))
        .unwrap_or_else(|| panic!("not a URL: {line:?}"))
        .to_owned();
    assert!(host.starts_with("127.0.0.1:"), "{host}");
    let addr = host.parse().unwrap();
    let r = http::request(addr, "GET", "/api/state", Some(&host), None);
    assert_eq!(r.status, 200);
    assert_eq!(r.json()["file"], "demo.json");
}

#[test]
fn the_binary_refuses_a_bad_design() {
    let dir = design::temp_dir("binary");
    std::fs::write(dir.join("broken.json"), "{").unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_embroider"))
        .args(["serve", "broken.json"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("embroider: broken.json: "), "{err}");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_embroider"))
        .args(["serve", "x.json", "--palette", "nope.gpl"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

/// A design with a hole: drawn as a shape of role `hole`, its vertices edited as an
/// outline's, a vertex dragged across its region's outline refused with the CLI's message,
/// a stroke starting in it outside its region, and gone with its region.
#[test]
fn holes_are_shapes_edited_like_outlines() {
    let dir = design::temp_dir("holes");
    let file = design::write_demo(&dir);
    let mut doc = read(&file);
    // The demo's disc (region-2) is centred at (180, 80) px with radius 49.
    doc.shapes
        .push(embroider_cli::embroider_fields::Shape::polygon(
            "hole-2",
            [[170.0, 70.0], [190.0, 70.0], [190.0, 90.0], [170.0, 90.0]]
                .map(|[x, y]| embroider_cli::embroider_core::pt(x, y)),
        ));
    std::fs::write(&file, doc.to_json_string().unwrap()).unwrap();
    let f = Fixture::on(dir, file);
    let s = f.state();
    assert_eq!(s["shapes"][7]["role"], "hole");
    assert_eq!(s["shapes"][7]["number"], 2);
    let ok = |body: &str| f.edit(body);
    let s = ok(r#"{"op": "insert_point", "shape": 7, "before": 1, "at": [180, 66]}"#);
    assert_eq!(s["shapes"][7]["points"].as_array().unwrap().len(), 5);
    let s = ok(r#"{"op": "delete_point", "shape": 7, "point": 1}"#);
    assert_eq!(s["shapes"][7]["points"].as_array().unwrap().len(), 4);

    let e = f.refused_move(7, 1, [240.0, 70.0]);
    assert!(
        e.contains("shape 7 (hole-2): hole crosses the outline of region-2 at ("),
        "{e}"
    );
    assert_eq!(f.state()["shapes"][7]["points"][1], json!([190.0, 70.0]));
    let s = ok(r#"{"op": "move_point", "shape": 7, "point": 0, "to": [168, 68]}"#);
    assert_eq!(s["shapes"][7]["points"][0], json!([168.0, 68.0]));
    let r = f.post(
        "/api/edit",
        r#"{"op": "add_stroke", "region": 2, "points": [[180, 80], [185, 80]]}"#,
    );
    assert_eq!(r.status, 422);
    assert!(r.error().contains("outside region-2"), "{}", r.error());

    let s = ok(r#"{"op": "delete_region", "region": 2}"#);
    let shapes = s["shapes"].as_array().unwrap();
    assert!(shapes.iter().all(|sh| sh["number"] != 2), "{shapes:?}");
}
