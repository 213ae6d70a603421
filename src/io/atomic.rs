//! Atomic file replacement: write a temporary file beside the target, then rename it.
//!
//! Temporaries are removed on error (by [`TempTarget`]'s `Drop`) and, once the program
//! calls [`remove_temporaries_on_signal`], on SIGINT, SIGTERM and SIGHUP too: the handler
//! unlinks every registered temporary, then the signal kills the process as it would have.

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
    /// The signal registry's slot holding `temp`, while it holds it.
    slot: Option<usize>,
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
        // Renaming over a device, FIFO or directory would replace it with a regular file
        // (and we may run as root): only regular files, or nothing, are replaced.
        if let Ok(m) = fs::metadata(target) {
            if !m.is_file() {
                return Err(fail(
                    "it exists and is not a regular file; refusing to replace it".into(),
                ));
            }
        }
        let mut temp_name = name.to_os_string();
        temp_name.push(format!(".tmp-{}", std::process::id()));
        Ok(TempTarget {
            temp: dir.join(temp_name),
            target: target.to_path_buf(),
            committed: false,
            slot: None,
        })
    }

    /// The temporary path to write to.
    pub(crate) fn temp_path(&self) -> &Path {
        &self.temp
    }

    /// Registers the temporary for removal on a signal (for writers that create it
    /// themselves); [`TempTarget::create`] does this.
    pub(crate) fn track(&mut self) {
        if self.slot.is_none() {
            self.slot = signal::register(&self.temp);
        }
    }

    /// Creates the temporary file (truncating a stale one of this process), registered for
    /// removal on a signal.
    pub(crate) fn create(&mut self) -> Result<fs::File, IoError> {
        self.track();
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
        if let Some(slot) = self.slot {
            signal::unregister(slot);
        }
    }
}

/// Checks that `target` can be written atomically now: its directory exists and takes a
/// new file, and the target is absent or a regular file. Leaves nothing behind.
pub fn check_writable(target: &Path) -> Result<(), IoError> {
    let mut probe = TempTarget::new(target)?;
    probe.create().map(drop)
}

/// Whether `a` and `b` name one file: the same existing file (also through links), or the
/// same name in the same directory once the directory is resolved (`./n.exr` and `n.exr`).
pub fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    if let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) {
        return (ma.dev(), ma.ino()) == (mb.dev(), mb.ino());
    }
    let resolved = |p: &Path| {
        let dir = match p.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let dir = std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
        p.file_name().map(|n| dir.join(n))
    };
    match (resolved(a), resolved(b)) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}

/// Installs handlers for SIGINT, SIGTERM and SIGHUP that remove every temporary file being
/// written, then let the signal end the process (default action). For programs (the CLI);
/// a library caller keeps its own handlers. Until it is called nothing is registered.
pub fn remove_temporaries_on_signal() {
    signal::install();
}

/// The registry of temporaries a signal handler removes. Lock-free: the handler may only
/// read atomics and call `unlink`. A registered path string is never freed (the handler may
/// be reading it on another thread); registration happens only once handlers are installed.
mod signal {
    use std::ffi::{c_char, CString};
    use std::os::unix::ffi::OsStrExt;
    use std::path::Path;
    use std::sync::atomic::{AtomicBool, AtomicPtr, Ordering};

    /// Temporaries tracked at once (the CLI writes at most two together).
    const SLOTS: usize = 32;
    static TEMPS: [AtomicPtr<c_char>; SLOTS] =
        [const { AtomicPtr::new(std::ptr::null_mut()) }; SLOTS];
    static INSTALLED: AtomicBool = AtomicBool::new(false);

    pub(super) fn install() {
        if INSTALLED.swap(true, Ordering::SeqCst) {
            return;
        }
        for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
            // SAFETY: a zeroed sigaction is valid; the handler only calls async-signal-safe
            // functions (unlink, raise) and reads atomics.
            unsafe {
                let mut action: libc::sigaction = std::mem::zeroed();
                action.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as usize;
                action.sa_flags = libc::SA_RESETHAND;
                libc::sigemptyset(&mut action.sa_mask);
                libc::sigaction(sig, &action, std::ptr::null_mut());
            }
        }
    }

    /// Records `path` for removal on a signal; `None` when no handler is installed, the path
    /// holds a NUL or every slot is taken.
    pub(super) fn register(path: &Path) -> Option<usize> {
        if !INSTALLED.load(Ordering::SeqCst) {
            return None;
        }
        let raw = CString::new(path.as_os_str().as_bytes()).ok()?.into_raw();
        let slot = TEMPS.iter().position(|t| {
            t.compare_exchange(
                std::ptr::null_mut(),
                raw,
                Ordering::SeqCst,
                Ordering::SeqCst,
            )
            .is_ok()
        });
        if slot.is_none() {
            // SAFETY: `raw` came from `into_raw` above and was never shared.
            drop(unsafe { CString::from_raw(raw) });
        }
        slot
    }

    /// Forgets `slot` (its string is leaked, see the module comment).
    pub(super) fn unregister(slot: usize) {
        TEMPS[slot].store(std::ptr::null_mut(), Ordering::SeqCst);
    }

    extern "C" fn on_signal(sig: libc::c_int) {
        for t in &TEMPS {
            let p = t.load(Ordering::SeqCst);
            if !p.is_null() {
                // SAFETY: registered strings are NUL-terminated and never freed.
                unsafe { libc::unlink(p) };
            }
        }
        // SA_RESETHAND restored the default action: re-raise to end as the signal would.
        // SAFETY: raise is async-signal-safe.
        unsafe { libc::raise(sig) };
    }
}

/// Writes `text` to `path` atomically, as the image writers do: a temporary file next to
/// `path`, synced, then renamed over it (removed on error). The directory must exist.
pub fn write_text(path: &Path, text: &str) -> Result<(), IoError> {
    let mut target = TempTarget::new(path)?;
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
