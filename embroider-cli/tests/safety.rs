//! Issue 12, "never lose a file": outputs that are inputs, unwritable folders, closed or full
//! stdout, inputs that are not regular files, and messages that stay one short line.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_embroider");

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("embroider-safety-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Runs the binary with a deadline (a FIFO opened for reading would block forever).
fn run_in(dir: &Path, args: &[&str]) -> Output {
    let mut child = Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("{args:?} did not finish within 60 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// The demo design in a fresh folder (image file `demo.png` beside it, and embedded).
fn demo(name: &str) -> PathBuf {
    let dir = scratch(name);
    let out = run_in(&dir, &["demo", "--out", ".", "--size-mm", "30", "--quiet"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    dir
}

fn entries(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            let bytes = if e.file_type().unwrap().is_file() {
                std::fs::read(e.path()).unwrap()
            } else {
                Vec::new()
            };
            (e.file_name().to_string_lossy().into_owned(), bytes)
        })
        .collect();
    v.sort();
    v
}

/// Runs `args` in `dir` and checks: exit `code`, one stderr line starting `embroider: `
/// holding every needle, and no file in `dir` created, changed or removed.
fn refused(dir: &Path, args: &[&str], code: i32, needles: &[&str]) {
    let before = entries(dir);
    let out = run_in(dir, args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "{args:?}: {err}");
    assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
    assert!(err.starts_with("embroider: "), "{err}");
    for n in needles {
        assert!(err.contains(n), "{n:?} not in {err}");
    }
    assert!(entries(dir) == before, "{args:?} changed the folder");
}

#[test]
fn an_output_may_not_be_an_input() {
    let dir = demo("inputs");
    fn c<'a>(extra: &[&'a str]) -> Vec<&'a str> {
        let mut v = vec!["convert", "demo.json", "--size-mm", "30"];
        v.extend_from_slice(extra);
        v
    }
    refused(
        &dir,
        &c(&["-o", "a.dst", "--report", "demo.json"]),
        2,
        &["--report demo.json is the input design"],
    );
    refused(
        &dir,
        &c(&["-o", "a.dst", "--preview", "demo.png"]),
        2,
        &["--preview demo.png is the design's image"],
    );
    refused(
        &dir,
        &c(&["-o", "a.dst", "--preview-compare", "./sub/../demo.png"]),
        2,
        &["--preview-compare ./sub/../demo.png is the design's image"],
    );
    // A design whose name has a machine extension, written over by `-o`.
    std::fs::copy(dir.join("demo.json"), dir.join("x.dst")).unwrap();
    refused(
        &dir,
        &["convert", "x.dst", "-o", "x.dst"],
        2,
        &["-o x.dst is the input design"],
    );
    // Hard links and symlinks are the same file.
    std::fs::hard_link(dir.join("demo.json"), dir.join("hard.json")).unwrap();
    std::os::unix::fs::symlink("demo.json", dir.join("soft.json")).unwrap();
    for name in ["hard.json", "soft.json", &format!("{}/demo.json", s(&dir))] {
        refused(
            &dir,
            &c(&["-o", "a.dst", "--report", name]),
            2,
            &["is the input design"],
        );
    }
    // A palette file.
    std::fs::write(dir.join("threads.json"), "code,name,hex\n1,red,#ff0000\n").unwrap();
    refused(
        &dir,
        &c(&[
            "-o",
            "a.dst",
            "--palette",
            "threads.json",
            "--report",
            "threads.json",
        ]),
        2,
        &["--report threads.json is the --palette file"],
    );
}

#[test]
fn an_output_may_not_be_written_twice() {
    let dir = demo("twice");
    refused(
        &dir,
        &["convert", "demo.json", "-o", "a.dst", "-o", "a.dst"],
        2,
        &["-o a.dst is the same file as -o a.dst"],
    );
    refused(
        &dir,
        &["convert", "demo.json", "-o", "a.dst", "-o", "./a.dst"],
        2,
        &["-o ./a.dst is the same file as -o a.dst"],
    );
    refused(
        &dir,
        &[
            "convert",
            "demo.json",
            "-o",
            "a.dst",
            "--preview",
            "a.png",
            "--preview-compare",
            "a.png",
        ],
        2,
        &["--preview-compare a.png is the same file as --preview a.png"],
    );
}

#[test]
fn an_unwritable_folder_fails_before_any_work() {
    let dir = demo("unwritable");
    // /proc takes no new file, even from root.
    refused(
        &dir,
        &["convert", "demo.json", "-o", "a.dst", "-o", "/proc/out.dst"],
        1,
        &["/proc/out.dst: cannot write: folder /proc is not writable"],
    );
    std::fs::create_dir(dir.join("folder.svg")).unwrap();
    refused(
        &dir,
        &["convert", "demo.json", "-o", "a.dst", "--svg", "folder.svg"],
        1,
        &["folder.svg: cannot write: it is a folder"],
    );
    refused(
        &dir,
        &[
            "convert",
            "demo.json",
            "-o",
            "a.dst",
            "--report",
            "nowhere/r.json",
        ],
        1,
        &["nowhere/r.json: cannot write: folder nowhere does not exist"],
    );
}

/// Spawns the binary with stdout on /dev/full: one line on stderr, exit 1, no panic.
fn full_stdout(dir: &Path, args: &[&str]) {
    let out = Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .stdout(std::fs::File::create("/dev/full").unwrap())
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
    assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
    assert!(
        err.starts_with("embroider: cannot write to stdout: "),
        "{args:?}: {err}"
    );
}

/// Spawns the binary with a pipe on stdout that is closed before it writes: exit 0, quiet.
fn closed_stdout(dir: &Path, args: &[&str]) {
    let mut child = Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{args:?}: {err}");
    assert!(err.is_empty(), "{args:?}: {err}");
}

#[test]
fn a_full_or_closed_stdout_does_not_panic() {
    let dir = demo("stdout");
    let runs: [&[&str]; 8] = [
        &["--help"],
        &["convert", "--help"],
        &["palettes"],
        &["palettes", "--json"],
        &["inspect", "demo.dst"],
        &["inspect", "demo.json", "--json"],
        &["convert", "demo.json", "-o", "a.dst", "--size-mm", "30"],
        &[
            "convert",
            "demo.json",
            "-o",
            "b.dst",
            "--size-mm",
            "30",
            "--json",
        ],
    ];
    for args in runs {
        full_stdout(&dir, args);
        closed_stdout(&dir, args);
    }
}

#[test]
fn inputs_must_be_regular_files() {
    let dir = demo("regular");
    let fifo = dir.join("pipe.json");
    let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success());
    std::os::unix::fs::symlink("pipe.json", dir.join("pipe.dst")).unwrap();
    std::os::unix::fs::symlink("/dev/zero", dir.join("zero.json")).unwrap();
    std::os::unix::fs::symlink("/dev/urandom", dir.join("random.pes")).unwrap();
    let named_pipe = ["not a regular file (a named pipe)"];
    let device = ["not a regular file (a device)"];
    refused(&dir, &["inspect", "pipe.json"], 1, &named_pipe);
    refused(&dir, &["inspect", "pipe.dst"], 1, &named_pipe);
    refused(&dir, &["inspect", "zero.json"], 1, &device);
    refused(&dir, &["inspect", "random.pes"], 1, &device);
    refused(
        &dir,
        &["convert", "pipe.json", "-o", "a.dst"],
        1,
        &named_pipe,
    );
    refused(&dir, &["convert", "zero.json", "-o", "a.dst"], 1, &device);
    for palette in ["/dev/zero", "pipe.json", "."] {
        refused(
            &dir,
            &["convert", "demo.json", "-o", "a.dst", "--palette", palette],
            1,
            &["not a regular file"],
        );
    }
    // Size caps, read from the metadata (sparse files: nothing is written to disk).
    let big = |name: &str, len: u64| {
        std::fs::File::create(dir.join(name))
            .unwrap()
            .set_len(len)
            .unwrap();
    };
    big("big.json", (256 << 20) + 1);
    big("big.dst", (64 << 20) + 1);
    big("big.csv", (16 << 20) + 1);
    refused(&dir, &["inspect", "big.json"], 1, &["256 MiB limit"]);
    refused(
        &dir,
        &["convert", "big.json", "-o", "a.dst"],
        1,
        &["256 MiB limit"],
    );
    refused(&dir, &["inspect", "big.dst"], 1, &["64 MiB limit"]);
    refused(
        &dir,
        &[
            "convert",
            "demo.json",
            "-o",
            "a.dst",
            "--palette",
            "big.csv",
        ],
        1,
        &["16 MiB limit"],
    );
}

fn edit_design(dir: &Path, name: &str, f: impl Fn(&mut serde_json::Value)) {
    let mut v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("demo.json")).unwrap()).unwrap();
    f(&mut v);
    std::fs::write(dir.join(name), serde_json::to_vec(&v).unwrap()).unwrap();
}

#[test]
fn messages_say_each_cause_once_and_stay_short() {
    let dir = demo("messages");
    edit_design(&dir, "dot.json", |v| {
        v["imagePath"] = ".".into();
        v["imageData"] = serde_json::Value::Null;
    });
    refused(
        &dir,
        &["convert", "dot.json", "-o", "a.dst"],
        1,
        &["no image: imagePath '.' is a directory"],
    );
    // A regular file whose read fails: the OS reason once, not twice.
    let out = run_in(
        &dir,
        &[
            "convert",
            "demo.json",
            "-o",
            "a.dst",
            "--palette",
            "/proc/self/mem",
        ],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert_eq!(err.matches("os error").count(), 1, "{err}");
    // A 100,000-character label is cut in the message.
    let label = format!("region-{}1", "0".repeat(100_000));
    edit_design(&dir, "long.json", |v| {
        v["shapes"][0]["label"] = label.clone().into()
    });
    let out = run_in(&dir, &["convert", "long.json", "-o", "a.dst"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.len() < 1000, "{} bytes", err.len());
    assert!(err.contains("(100008 characters)"), "{err}");
    // Ignored shapes listed by inspect are cut too.
    edit_design(&dir, "other.json", |v| {
        let mut shape = v["shapes"][0].clone();
        shape["label"] = "x".repeat(100_000).into();
        v["shapes"].as_array_mut().unwrap().push(shape);
    });
    let out = run_in(&dir, &["inspect", "other.json"]);
    assert!(out.status.success());
    assert!(out.stdout.len() < 2000, "{} bytes", out.stdout.len());
}
