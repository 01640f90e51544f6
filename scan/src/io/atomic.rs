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

/// Renames `from` to `to`, replacing an existing folder at `to`.
pub fn replace_dir(from: &Path, to: &Path) -> Result<()> {
    if to.exists() {
        let old = to.with_extension(format!("old-{}", std::process::id()));
        std::fs::rename(to, &old).map_err(|e| Error::io(to, e))?;
        std::fs::rename(from, to).map_err(|e| Error::io(to, e))?;
        std::fs::remove_dir_all(&old).map_err(|e| Error::io(&old, e))?;
    } else {
        std::fs::rename(from, to).map_err(|e| Error::io(to, e))?;
    }
    Ok(())
}
