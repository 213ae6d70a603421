//! Atomic file replacement: write a temporary file beside the target, then rename it.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use super::IoError;

/// A temporary path `<dir>/<name>.tmp-<pid>` beside `target`. Invariant: until
/// [`TempTarget::commit`] succeeds the target is untouched, and dropping an uncommitted
/// `TempTarget` removes the temporary file, so an error leaves nothing behind.
pub(crate) struct TempTarget {
    temp: PathBuf,
    target: PathBuf,
    committed: bool,
}

impl TempTarget {
    /// Checks that `target` names a file in an existing directory and picks the temporary
    /// name; creates nothing yet.
    pub(crate) fn new(target: &Path) -> Result<Self, IoError> {
        let fail = |message: String| IoError::Write {
            path: target.to_path_buf(),
            message,
        };
        let name = target
            .file_name()
            .ok_or_else(|| fail("the path does not name a file".into()))?;
        let dir = match target.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if !dir.is_dir() {
            return Err(fail(format!("directory {} does not exist", dir.display())));
        }
        let mut temp_name = name.to_os_string();
        temp_name.push(format!(".tmp-{}", std::process::id()));
        Ok(TempTarget {
            temp: dir.join(temp_name),
            target: target.to_path_buf(),
            committed: false,
        })
    }

    /// The temporary path to write to.
    pub(crate) fn temp_path(&self) -> &Path {
        &self.temp
    }

    /// Creates the temporary file (truncating a stale one of this process).
    pub(crate) fn create(&self) -> Result<fs::File, IoError> {
        fs::File::create(&self.temp).map_err(|e| IoError::Write {
            path: self.target.clone(),
            message: format!("cannot create {}: {e}", self.temp.display()),
        })
    }

    /// Renames the finished temporary file over the target.
    pub(crate) fn commit(mut self) -> Result<(), IoError> {
        fs::rename(&self.temp, &self.target).map_err(|e| IoError::Write {
            path: self.target.clone(),
            message: format!("cannot rename {} into place: {e}", self.temp.display()),
        })?;
        self.committed = true;
        Ok(())
    }
}

impl Drop for TempTarget {
    fn drop(&mut self) {
        if !self.committed {
            // The file may never have been created; nothing to report either way.
            let _ = fs::remove_file(&self.temp);
        }
    }
}

/// Writes `text` to `path` atomically (see [`TempTarget`]); the directory must exist.
pub(crate) fn write_text(path: &Path, text: &str) -> Result<(), IoError> {
    let target = TempTarget::new(path)?;
    let mut file = target.create()?;
    file.write_all(text.as_bytes())
        .and_then(|()| file.sync_all())
        .map_err(|e| IoError::Write {
            path: path.to_path_buf(),
            message: format!("cannot write {}: {e}", target.temp_path().display()),
        })?;
    drop(file);
    target.commit()
}
