//! Designs on disk for the server tests: the demo document, with unknown fields that a save
//! must keep, in a fresh folder.

use std::path::{Path, PathBuf};

use embroider_cli::demo_document;
use embroider_cli::embroider_fields::serde_json::json;

/// A new empty folder under the system's temp folder.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("embroider-serve-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// Writes the demo design (image embedded) as `dir/demo.json`, with a top-level field and a
/// shape field no reader knows.
pub fn write_demo(dir: &Path) -> PathBuf {
    let mut doc = demo_document().expect("demo");
    doc.extra
        .insert("x-embroider-test".into(), json!({ "kept": true }));
    doc.shapes[0]
        .extra
        .insert("x-shape-note".into(), json!("kept too"));
    let path = dir.join("demo.json");
    std::fs::write(&path, doc.to_json_string().expect("json")).expect("write demo");
    path
}
