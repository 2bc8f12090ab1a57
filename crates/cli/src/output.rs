//! Output directories that are never merged into, and never left
//! half-written.
//!
//! - `--out` is checked before anything runs: a path that exists and is
//!   not an empty directory is refused unless `--force` (which replaces
//!   it whole: old plots never stay beside new metrics), and a place that
//!   cannot be written is refused — both with exit status 2.
//! - Everything is written into a staging directory beside the
//!   destination (`.NAME.partial-PID`) and moved into place only when all
//!   of it succeeded. A failure, Ctrl-C or SIGTERM removes the staging
//!   directory; one left by a killed process (its PID gone) is removed by
//!   the next command that writes beside it.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use crate::exit::Error;
use crate::interrupt::Partial;

/// A staging directory for `dest`.
pub(crate) struct Staging {
    tmp: PathBuf,
    dest: PathBuf,
    committed: bool,
    _partial: Partial,
}

fn name_of(dest: &Path) -> String {
    dest.file_name()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned())
}

fn parent_of(dest: &Path) -> &Path {
    dest.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// Removes `.NAME.partial-PID` and `.NAME.old-PID` directories whose
/// process no longer exists.
fn remove_stale(parent: &Path, name: &str) {
    let Ok(entries) = fs::read_dir(parent) else {
        return;
    };
    for entry in entries.flatten() {
        let file = entry.file_name().to_string_lossy().into_owned();
        let pid = [".partial-", ".old-"].iter().find_map(|tag| {
            file.strip_prefix(&format!(".{name}{tag}"))
                .and_then(|pid| pid.parse::<u32>().ok())
        });
        if let Some(pid) = pid
            && pid != std::process::id()
            && !Path::new("/proc").join(pid.to_string()).exists()
        {
            log::info!("removing {} left by a killed run", entry.path().display());
            let _ = fs::remove_dir_all(entry.path());
        }
    }
}

impl Staging {
    /// Checks `dest` and creates the staging directory beside it: call it
    /// before the job runs.
    ///
    /// # Errors
    /// Status 2: `dest` exists and is not an empty directory (without
    /// `force`), or it cannot be written.
    pub(crate) fn new(dest: &Path, force: bool) -> Result<Self, Error> {
        let shown = dest.display();
        match fs::symlink_metadata(dest) {
            Ok(m) if !m.is_dir() => {
                return Err(Error::input(format!(
                    "--out {shown}: exists and is not a directory"
                )));
            }
            Ok(_) if !force && fs::read_dir(dest).is_ok_and(|mut d| d.next().is_some()) => {
                return Err(Error::input(format!(
                    "--out {shown}: exists and is not empty; pass --force to replace it, or choose a fresh directory"
                )));
            }
            _ => {}
        }
        let name = name_of(dest);
        let parent = parent_of(dest);
        let cannot = |e: io::Error| Error::input(format!("--out {shown}: cannot be written: {e}"));
        fs::create_dir_all(parent).map_err(cannot)?;
        remove_stale(parent, &name);
        let tmp = parent.join(format!(".{name}.partial-{}", std::process::id()));
        if tmp.exists() {
            fs::remove_dir_all(&tmp).map_err(cannot)?;
        }
        fs::create_dir(&tmp).map_err(cannot)?;
        let partial = Partial::new(&tmp);
        // A directory can be created but not written into (a read-only
        // bind mount, a full disk): find out now, not after the job.
        let probe = tmp.join(".probe");
        fs::write(&probe, b"")
            .and_then(|()| fs::remove_file(&probe))
            .map_err(|e| {
                let _ = fs::remove_dir_all(&tmp);
                cannot(e)
            })?;
        Ok(Self {
            tmp,
            dest: dest.to_path_buf(),
            committed: false,
            _partial: partial,
        })
    }

    /// Where to write.
    pub(crate) fn path(&self) -> &Path {
        &self.tmp
    }

    /// Moves everything into `dest`, replacing what was there (checked by
    /// [`Staging::new`]: nothing, an empty directory, or `--force`).
    ///
    /// # Errors
    /// Status 1: the file system's; the staging directory is removed.
    pub(crate) fn commit(mut self) -> Result<(), Error> {
        let failed = |e: io::Error| Error::failed(format!("{}: {e}", self.dest.display()));
        if self.dest.exists() {
            let old = parent_of(&self.dest).join(format!(
                ".{}.old-{}",
                name_of(&self.dest),
                std::process::id()
            ));
            fs::rename(&self.dest, &old).map_err(failed)?;
            if let Err(e) = fs::rename(&self.tmp, &self.dest) {
                let _ = fs::rename(&old, &self.dest);
                return Err(failed(e));
            }
            let _ = fs::remove_dir_all(&old);
        } else {
            fs::rename(&self.tmp, &self.dest).map_err(failed)?;
        }
        self.committed = true;
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.committed {
            let _ = fs::remove_dir_all(&self.tmp);
        }
    }
}
