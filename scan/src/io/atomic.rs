//! Output folders that appear complete or not at all: written under a hidden
//! temporary sibling, renamed into place when done.

use std::path::{Path, PathBuf};

use crate::{Error, Result};

/// A temporary folder that becomes `target` on [`AtomicDir::commit`]; dropped
/// without commit, it is removed.
pub struct AtomicDir {
    tmp: PathBuf,
    target: PathBuf,
    done: bool,
}

impl AtomicDir {
    /// Prepares a temporary sibling of `target`. Fails if `target` exists and
    /// `overwrite` is false.
    pub fn new(target: &Path, overwrite: bool) -> Result<AtomicDir> {
        if target.exists() && !overwrite {
            return Err(Error::invalid(
                "output folder",
                format!(
                    "{} already exists (pass --force to replace it)",
                    target.display()
                ),
            ));
        }
        let parent = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent).map_err(|e| Error::io(&parent, e))?;
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "out".into());
        let tmp = parent.join(format!(".{name}.partial-{}", std::process::id()));
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
        }
        std::fs::create_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
        Ok(AtomicDir {
            tmp,
            target: target.to_path_buf(),
            done: false,
        })
    }

    /// The folder to write into.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// Moves the finished folder into place (replacing an old one).
    pub fn commit(mut self) -> Result<PathBuf> {
        replace_dir(&self.tmp, &self.target)?;
        self.done = true;
        Ok(self.target.clone())
    }
}

impl Drop for AtomicDir {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_dir_all(&self.tmp);
        }
    }
}

/// Renames `from` to `to`, replacing an existing folder at `to`. The old folder is
/// first moved to a hidden sibling; if the new one cannot take its place, the old
/// one is put back. Failing to delete the old copy afterwards is not an error (the
/// new output is in place); it stays as the hidden sibling.
pub fn replace_dir(from: &Path, to: &Path) -> Result<()> {
    if !to.exists() {
        return std::fs::rename(from, to).map_err(|e| Error::io(to, e));
    }
    let name = to
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let old = to.with_file_name(format!(".{name}.replaced-{}", std::process::id()));
    std::fs::rename(to, &old).map_err(|e| Error::io(to, e))?;
    if let Err(e) = std::fs::rename(from, to) {
        let _ = std::fs::rename(&old, to);
        return Err(Error::io(to, e));
    }
    let _ = std::fs::remove_dir_all(&old);
    Ok(())
}

/// Writes a file atomically: to a hidden temporary sibling, then renamed.
pub fn write_file_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = path.with_file_name(format!(".{name}.partial-{}", std::process::id()));
    std::fs::write(&tmp, bytes).map_err(|e| Error::io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, e)
    })
}
