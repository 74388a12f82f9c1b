//! Temporary files that become outputs: created exclusively (`O_EXCL`, an unpredictable name)
//! in the target's directory, renamed over the target when complete, and listed while they
//! live so that a signal handler can remove them ([`remove_temporary_files`]).

use crate::error::SceneError;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};
use tempfile::NamedTempFile;

/// Paths of the temporary files this process has open. Creating, persisting and removing a
/// temporary file all hold the lock, so [`remove_temporary_files`] sees each file either
/// listed or already gone.
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn live() -> MutexGuard<'static, Vec<PathBuf>> {
    // A panic while holding the lock leaves a valid list; keep using it.
    LIVE.lock().unwrap_or_else(|e| e.into_inner())
}

/// Removes every temporary file still open and keeps the list locked, so no new one appears
/// and none is renamed into place afterwards. For a signal handler that then exits the
/// process; calling it otherwise blocks all later output.
pub fn remove_temporary_files() {
    let guard = live();
    for path in guard.iter() {
        let _ = std::fs::remove_file(path);
    }
    // The process is about to exit: never release the lock.
    std::mem::forget(guard);
}

/// A temporary file beside `target`, to be renamed over it by [`TempOutput::persist`];
/// dropped without that, it is removed.
pub struct TempOutput {
    file: Option<NamedTempFile>,
    target: PathBuf,
}

impl TempOutput {
    /// Creates `.NAME.XXXXXX.tmp` in `dir` (which must exist) for the final path `target`.
    pub fn create(dir: &Path, target: &Path) -> Result<TempOutput, SceneError> {
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let prefix = format!(".{name}.");
        let mut builder = tempfile::Builder::new();
        builder.prefix(&prefix).suffix(".tmp");
        #[cfg(unix)]
        {
            // An output is an ordinary file: the umask decides, as for any new file.
            use std::os::unix::fs::PermissionsExt;
            builder.permissions(std::fs::Permissions::from_mode(0o666));
        }
        let mut list = live();
        let file = builder.tempfile_in(dir).map_err(|e| SceneError::Output {
            path: target.to_path_buf(),
            message: format!("cannot create a temporary file in {}: {e}", dir.display()),
        })?;
        list.push(file.path().to_path_buf());
        Ok(TempOutput {
            file: Some(file),
            target: target.to_path_buf(),
        })
    }

    /// The open file.
    pub fn file(&mut self) -> &mut File {
        self.file
            .as_mut()
            .expect("the file lives until persisted")
            .as_file_mut()
    }

    /// Flushes the file to disk and renames it over the target.
    pub fn persist(mut self) -> Result<(), SceneError> {
        let target = self.target.clone();
        let failed = |source: std::io::Error| SceneError::Write {
            path: target.clone(),
            source,
        };
        self.file().sync_all().map_err(failed)?;
        let file = self.file.take().expect("the file lives until persisted");
        let mut list = live();
        let temp = file.path().to_path_buf();
        let result = file.persist(&target);
        list.retain(|p| *p != temp);
        // On failure the error holds the file; dropping it removes it, under the lock.
        result.map(drop).map_err(|e| failed(e.error))
    }
}

impl Drop for TempOutput {
    fn drop(&mut self) {
        if let Some(file) = self.file.take() {
            let mut list = live();
            list.retain(|p| p != file.path());
            drop(file);
        }
    }
}
