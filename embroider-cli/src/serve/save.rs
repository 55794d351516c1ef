//! Writing the design back: atomically, the previous version kept as `<file>.bak`.

use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use crate::Error;

/// An I/O error naming `path` and what was being done.
fn io(path: &Path, action: &'static str) -> impl FnOnce(std::io::Error) -> Error {
    let path = path.to_path_buf();
    move |source| Error::Io {
        path,
        action,
        source,
    }
}

/// `design.json` -> `design.json.bak`.
pub(super) fn backup_path(file: &Path) -> PathBuf {
    let mut name = file.as_os_str().to_owned();
    name.push(".bak");
    PathBuf::from(name)
}

/// Writes `bytes` over `file` so that a crash at any point leaves either the old or the new
/// file, never half of one: a temporary file in the same folder (a rename is atomic only
/// within one file system), flushed to disk, the old file copied to `<file>.bak`, then the
/// rename, then the folder flushed. On an error the temporary file is removed.
pub(super) fn write_atomically(file: &Path, bytes: &[u8]) -> Result<(), Error> {
    let dir = match file.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = file
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = fs::File::create(&tmp).map_err(io(&tmp, "create"))?;
        f.write_all(bytes).map_err(io(&tmp, "write"))?;
        f.sync_all().map_err(io(&tmp, "flush"))?;
        drop(f);
        if file.exists() {
            let bak = backup_path(file);
            fs::copy(file, &bak).map_err(io(&bak, "write the backup"))?;
        }
        fs::rename(&tmp, file).map_err(io(file, "replace"))
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result?;
    // The rename is durable once the folder's entry is; not every system can open a folder
    // for that, and the data itself is already on disk.
    if let Ok(d) = fs::File::open(&dir) {
        let _ = d.sync_all();
    }
    Ok(())
}
