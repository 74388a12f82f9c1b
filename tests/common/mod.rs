//! What the command-line tests share: the `poxel` binary, its output as text, scratch
//! directories and FIFOs.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

/// The `poxel` binary, run in `dir` with no standard input.
pub fn poxel(dir: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_poxel"));
    c.current_dir(dir).stdin(Stdio::null());
    c
}

/// Runs `c` to completion.
pub fn run(c: &mut Command) -> Output {
    c.output().expect("the command runs")
}

/// Output bytes as text.
pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// What `o` wrote to standard error.
pub fn stderr(o: &Output) -> String {
    text(&o.stderr)
}

/// A fresh scratch directory, removed when dropped.
pub fn scratch() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

/// Makes a FIFO at `path`.
pub fn mkfifo(path: &Path) {
    let ok = Command::new("mkfifo")
        .arg(path)
        .status()
        .is_ok_and(|s| s.success());
    assert!(ok, "mkfifo {} failed", path.display());
}

/// The workspace's example scenes.
pub fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/scenes")
}
