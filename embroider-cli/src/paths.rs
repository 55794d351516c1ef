//! Which paths name the same file: no output of a run may be one of its inputs or another
//! of its outputs (docs/cli.md, "Paths and outputs").

use std::fmt;
use std::path::{Component, Path, PathBuf};

/// A path with the role it plays in a run: an option (`-o`, `--preview`, ...) for an output,
/// a description (`the input design`, `the design's image`, ...) for an input.
#[derive(Debug, Clone)]
pub struct Role {
    /// The role, as printed in the message.
    pub role: String,
    /// The path as given.
    pub path: PathBuf,
}

impl Role {
    /// A path playing `role`.
    pub fn new(role: impl Into<String>, path: impl Into<PathBuf>) -> Role {
        Role {
            role: role.into(),
            path: path.into(),
        }
    }
}

/// Two roles that name the same file.
#[derive(Debug, Clone)]
pub struct Conflict {
    /// The output.
    pub output: Role,
    /// The input, or the earlier output, it collides with.
    pub other: Role,
    /// Whether `other` is an input.
    pub other_is_input: bool,
}

impl fmt::Display for Conflict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (o, p) = (&self.output, &self.other);
        if !self.other_is_input {
            return write!(
                f,
                "{} {} is the same file as {} {}",
                o.role,
                o.path.display(),
                p.role,
                p.path.display()
            );
        }
        write!(f, "{} {} is {}", o.role, o.path.display(), p.role)?;
        // Name the input's own spelling when it differs, so the user sees which file is meant.
        if o.path != p.path {
            write!(f, " ({})", p.path.display())?;
        }
        Ok(())
    }
}

impl std::error::Error for Conflict {}

/// What identifies a file: its canonical path and, when it exists, its device and inode (so
/// hard links and symlinks to it count as the same file).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileKey {
    /// The canonical path (for a file that does not exist yet: its canonical folder joined
    /// with its name).
    pub path: PathBuf,
    /// Device and inode, when the file exists (unix only).
    pub inode: Option<(u64, u64)>,
}

impl FileKey {
    /// The key of `path`. Never fails: a path that cannot be resolved is compared by its
    /// absolute, lexically normalised spelling.
    pub fn of(path: &Path) -> FileKey {
        if let Ok(meta) = std::fs::metadata(path) {
            let canonical = std::fs::canonicalize(path).unwrap_or_else(|_| lexical(path));
            return FileKey {
                path: canonical,
                inode: inode(&meta),
            };
        }
        // Not there yet (or a dangling link, which writing replaces): the folder decides.
        let key = match path.file_name() {
            Some(name) => {
                let dir = match path.parent() {
                    Some(p) if !p.as_os_str().is_empty() => p,
                    _ => Path::new("."),
                };
                // `x/` or `x/.` for an existing file `x`: writing would go to `x`'s name.
                let base = dir.join(name);
                if base.as_os_str() != path.as_os_str()
                    && let Ok(meta) = std::fs::metadata(&base)
                {
                    return FileKey {
                        path: std::fs::canonicalize(&base).unwrap_or_else(|_| lexical(&base)),
                        inode: inode(&meta),
                    };
                }
                std::fs::canonicalize(dir)
                    .map(|d| d.join(name))
                    .unwrap_or_else(|_| lexical(path))
            }
            None => lexical(path),
        };
        FileKey {
            path: key,
            inode: None,
        }
    }

    /// Whether both keys name the same file.
    pub fn same_file(&self, other: &FileKey) -> bool {
        match (self.inode, other.inode) {
            (Some(a), Some(b)) => a == b,
            _ => self.path == other.path,
        }
    }
}

#[cfg(unix)]
fn inode(meta: &std::fs::Metadata) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    Some((meta.dev(), meta.ino()))
}

#[cfg(not(unix))]
fn inode(_meta: &std::fs::Metadata) -> Option<(u64, u64)> {
    None
}

/// `path` made absolute against the current folder, with `.` and `..` removed lexically.
fn lexical(path: &Path) -> PathBuf {
    let abs = if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir()
            .unwrap_or_else(|_| PathBuf::from("/"))
            .join(path)
    };
    let mut out = PathBuf::new();
    for c in abs.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                out.pop();
            }
            other => out.push(other),
        }
    }
    out
}

/// The first output that is an input or an earlier output, or `None` when every output is a
/// file of its own. Inputs are checked first, so `--report design.json` names the design.
pub fn find_conflict(inputs: &[Role], outputs: &[Role]) -> Option<Conflict> {
    let input_keys: Vec<FileKey> = inputs.iter().map(|r| FileKey::of(&r.path)).collect();
    let mut seen: Vec<(FileKey, &Role)> = Vec::new();
    for out in outputs {
        let key = FileKey::of(&out.path);
        if let Some(i) = input_keys.iter().position(|k| k.same_file(&key)) {
            return Some(Conflict {
                output: out.clone(),
                other: inputs[i].clone(),
                other_is_input: true,
            });
        }
        if let Some((_, first)) = seen.iter().find(|(k, _)| k.same_file(&key)) {
            return Some(Conflict {
                output: out.clone(),
                other: (*first).clone(),
                other_is_input: false,
            });
        }
        seen.push((key, out));
    }
    None
}
