//! Ctrl-C (SIGINT) and SIGTERM: whatever a command was writing — a staging
//! directory, the emulator's link — is removed before the process exits
//! with status 130, so an interrupted job leaves nothing behind.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Paths to remove on an interrupt.
static PARTIAL: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// The exit status of an interrupted command (128 + SIGINT).
const INTERRUPTED: i32 = 130;

/// Installs the handler (once, at start-up).
///
/// # Errors
/// When the process already has a handler or signals cannot be caught.
pub(crate) fn install() -> Result<(), String> {
    ctrlc::set_handler(|| {
        let paths = PARTIAL
            .lock()
            .map(|mut p| std::mem::take(&mut *p))
            .unwrap_or_default();
        for p in &paths {
            remove(p);
            log::info!("interrupted: removed {}", p.display());
        }
        std::process::exit(INTERRUPTED);
    })
    .map_err(|e| format!("cannot catch Ctrl-C: {e}"))
}

/// Removes `path`: a directory with its contents, or a file or symlink.
pub(crate) fn remove(path: &Path) {
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.is_dir() => {
            let _ = std::fs::remove_dir_all(path);
        }
        Ok(_) => {
            let _ = std::fs::remove_file(path);
        }
        Err(_) => {}
    }
}

/// `path` is removed if the process is interrupted while this lives.
#[derive(Debug)]
pub(crate) struct Partial(PathBuf);

impl Partial {
    /// Registers `path`.
    pub(crate) fn new(path: &Path) -> Self {
        if let Ok(mut p) = PARTIAL.lock() {
            p.push(path.to_path_buf());
        }
        Self(path.to_path_buf())
    }
}

impl Drop for Partial {
    fn drop(&mut self) {
        if let Ok(mut p) = PARTIAL.lock() {
            p.retain(|q| q != &self.0);
        }
    }
}
