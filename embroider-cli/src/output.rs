//! Atomic output: every file is written to a temporary file in its own folder, and all of
//! them are renamed into place only once every one has been written, so a failed run leaves
//! no partial (or partial set of) output files.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;

/// One output staged in a temporary file; removed again unless committed.
struct Staged {
    tmp: PathBuf,
    dest: PathBuf,
    committed: bool,
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.committed {
            // Best effort: the file may not exist if its creation failed.
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Outputs to be written together.
#[derive(Default)]
pub struct Outputs {
    staged: Vec<Staged>,
}

/// Fails when the folder that would hold `dest` does not exist (checked before any work).
pub fn check_folder(dest: &Path) -> anyhow::Result<()> {
    let dir = folder(dest);
    if !dir.is_dir() {
        anyhow::bail!(
            "{}: cannot write: folder {} does not exist",
            dest.display(),
            dir.display()
        );
    }
    if dest.is_dir() {
        anyhow::bail!("{}: cannot write: it is a folder", dest.display());
    }
    Ok(())
}

fn folder(dest: &Path) -> &Path {
    match dest.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

impl Outputs {
    /// Writes `bytes` to a temporary file beside `dest`.
    pub fn stage(&mut self, dest: &Path, bytes: &[u8]) -> anyhow::Result<()> {
        let name = dest
            .file_name()
            .map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
        let tmp = folder(dest).join(format!(
            ".{name}.tmp-{}-{}",
            std::process::id(),
            self.staged.len()
        ));
        self.staged.push(Staged {
            tmp: tmp.clone(),
            dest: dest.to_path_buf(),
            committed: false,
        });
        let mut f = std::fs::File::create(&tmp)
            .with_context(|| format!("{}: cannot write", dest.display()))?;
        f.write_all(bytes)
            .and_then(|()| f.sync_all())
            .with_context(|| format!("{}: cannot write", dest.display()))?;
        Ok(())
    }

    /// Renames every staged file into place.
    pub fn commit(mut self) -> anyhow::Result<()> {
        for s in &mut self.staged {
            std::fs::rename(&s.tmp, &s.dest)
                .with_context(|| format!("{}: cannot write", s.dest.display()))?;
            s.committed = true;
        }
        Ok(())
    }
}
