//! The files `poxel bench` writes into its `--out` directory: `runs.csv`, `runs.json` and
//! `time_error.svg`.
//!
//! They are checked before any work, with the checks `render` makes of its output
//! (`poxel_renderer::film::check_replaceable`, the check `OutputTarget` makes of an image): the directory is created
//! if missing and must take a new file (tried with a temporary file, removed at once), and in
//! the place of each file there may be nothing, a regular writable file or a symbolic link,
//! but not a directory, device, FIFO or socket. At the end each file is written at once with
//! `film::write_atomically`: a temporary file beside it renamed into place, which replaces a
//! symbolic link there rather than writing through it.

use poxel_renderer::film;
use std::path::{Path, PathBuf};

/// The run table as CSV.
pub const CSV: &str = "runs.csv";
/// The run table as JSON.
pub const JSON: &str = "runs.json";
/// The time-against-error plot.
pub const PLOT: &str = "time_error.svg";

/// A checked output directory.
#[derive(Clone, Debug)]
pub struct BenchOutputs {
    dir: PathBuf,
}

impl BenchOutputs {
    /// Creates `dir` if missing and checks that the three files can be written there.
    pub fn prepare(dir: &Path) -> Result<BenchOutputs, String> {
        let fail = |what: String| format!("{}: {what}", dir.display());
        std::fs::create_dir_all(dir)
            .map_err(|e| fail(format!("cannot create the output directory: {e}")))?;
        // The one reliable test of "can a file be made here" (permissions, read-only file
        // systems, ACLs): make one. It is removed when dropped.
        tempfile::Builder::new()
            .prefix(".poxel-bench.")
            .suffix(".tmp")
            .tempfile_in(dir)
            .map_err(|e| fail(format!("cannot create a file in the output directory: {e}")))?;
        for name in [CSV, JSON, PLOT] {
            let path = dir.join(name);
            film::check_replaceable(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        }
        Ok(BenchOutputs {
            dir: dir.to_path_buf(),
        })
    }

    /// Writes `bytes` as the file `name` of the directory, atomically.
    pub fn write(&self, name: &str, bytes: &[u8]) -> Result<(), String> {
        // The error names the file.
        film::write_atomically(&self.dir.join(name), bytes).map_err(|e| e.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_directories_are_made_and_what_cannot_be_replaced_is_refused() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("a/b");
        BenchOutputs::prepare(&out).unwrap();
        assert!(out.is_dir());
        std::fs::create_dir(out.join(CSV)).unwrap();
        let e = BenchOutputs::prepare(&out).unwrap_err();
        assert!(e.contains("runs.csv: is a directory"), "{e}");
        std::fs::remove_dir(out.join(CSV)).unwrap();
        std::fs::write(out.join(JSON), "old").unwrap();
        let mut read_only = std::fs::metadata(out.join(JSON)).unwrap().permissions();
        read_only.set_readonly(true);
        std::fs::set_permissions(out.join(JSON), read_only).unwrap();
        let e = BenchOutputs::prepare(&out).unwrap_err();
        assert!(e.contains("runs.json: the file is read-only"), "{e}");
        // A file where the directory should be.
        let e = BenchOutputs::prepare(&out.join(JSON)).unwrap_err();
        assert!(e.contains("cannot create the output directory"), "{e}");
        // No probe is left behind.
        let left: Vec<_> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(left, vec![std::ffi::OsString::from(JSON)]);
    }
}
