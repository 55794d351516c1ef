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

/// Fails when `dest` cannot be written: its folder is missing or not writable, or `dest` is
/// a folder or another file that is not a regular file (checked before any work). The folder
/// is probed the way [`Outputs::stage`] writes: by creating (and removing) a file in it.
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
    if let Ok(meta) = std::fs::metadata(dest)
        && !meta.is_file()
    {
        anyhow::bail!(
            "{}: cannot write: it is not a regular file ({})",
            dest.display(),
            kind(&meta)
        );
    }
    let probe = dir.join(format!(
        ".embroider-probe-{}-{}",
        std::process::id(),
        PROBES.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
    ));
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(f) => {
            drop(f);
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => anyhow::bail!(
            "{}: cannot write: folder {} is not writable ({e})",
            dest.display(),
            dir.display()
        ),
    }
}

static PROBES: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// Largest design (Labelme JSON, image embedded) read: 256 MiB.
pub const MAX_DESIGN_BYTES: u64 = 256 << 20;
/// Largest palette file read: 16 MiB (the largest chart is a few hundred lines).
pub const MAX_PALETTE_BYTES: u64 = 16 << 20;
/// Largest machine file read by `inspect`: 64 MiB (millions of stitches).
pub const MAX_MACHINE_BYTES: u64 = embroider_stitch::MAX_FILE_BYTES;

/// Checks, before opening it, that `path` is a regular file (after following symlinks) of
/// at most `cap` bytes: a FIFO would block the open, a device would never end. `what` names
/// the kind of file in the message. Returns the size.
pub fn check_input(path: &Path, cap: u64, what: &str) -> anyhow::Result<u64> {
    let meta =
        std::fs::metadata(path).with_context(|| format!("{}: cannot read", path.display()))?;
    if !meta.is_file() {
        anyhow::bail!(
            "{}: cannot read: not a regular file ({})",
            path.display(),
            kind(&meta)
        );
    }
    if meta.len() > cap {
        anyhow::bail!(
            "{}: cannot read: {} bytes is more than the {} MiB limit for {what}",
            path.display(),
            meta.len(),
            cap >> 20
        );
    }
    Ok(meta.len())
}

/// What kind of file `meta` describes, for messages.
fn kind(meta: &std::fs::Metadata) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        let t = meta.file_type();
        if t.is_fifo() {
            return "a named pipe";
        }
        if t.is_char_device() || t.is_block_device() {
            return "a device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if meta.is_dir() {
        "a folder"
    } else {
        "not a file"
    }
}

/// Stdout could not be written. A closed pipe ends the run quietly (exit 0); anything else
/// is reported.
#[derive(Debug)]
pub struct StdoutError(pub std::io::Error);

impl std::fmt::Display for StdoutError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "cannot write to stdout: {}", self.0)
    }
}

impl std::error::Error for StdoutError {}

/// Writes to stdout; the one place data is printed ([`outln!`]).
pub fn out(args: std::fmt::Arguments<'_>) -> Result<(), StdoutError> {
    std::io::stdout()
        .lock()
        .write_fmt(args)
        .map_err(StdoutError)
}

/// Flushes stdout (a full disk may only show here).
pub fn flush_stdout() -> Result<(), StdoutError> {
    std::io::stdout().lock().flush().map_err(StdoutError)
}

/// `println!` that returns `Result<(), StdoutError>` instead of panicking.
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::output::out(format_args!("{}\n", format_args!($($arg)*)))
    };
}
pub(crate) use outln;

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
