//! Records the commit the `poxel` binary is built from (`POXEL_COMMIT`, for the run metadata of
//! `--stats`, `runs.json` and `poxel report`): `git rev-parse --short HEAD`, or `unknown`
//! without git or outside a repository (a source tarball). Never fails the build.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The trimmed standard output of `git ARGS` run in `dir`, if git ran and succeeded.
fn git(dir: &Path, args: &[&str]) -> Option<String> {
    let out = Command::new("git")
        .args(args)
        .current_dir(dir)
        .output()
        .ok()?;
    let text = String::from_utf8(out.stdout).ok()?;
    let text = text.trim();
    (out.status.success() && !text.is_empty()).then(|| text.to_string())
}

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    let dir = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default());
    let repo = dir.join(".git").exists();
    let commit = repo
        .then(|| git(&dir, &["rev-parse", "--short", "HEAD"]))
        .flatten()
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=POXEL_COMMIT={commit}");
    if !repo {
        return;
    }
    // HEAD moves on a checkout, the branch's ref on a commit (a worktree keeps its HEAD in the
    // main repository's `worktrees/NAME`, its refs in the common directory).
    let mut watched = vec!["HEAD".to_string(), "packed-refs".to_string()];
    if let Some(branch) = git(&dir, &["rev-parse", "--symbolic-full-name", "HEAD"]) {
        watched.push(branch);
    }
    for name in watched {
        if let Some(path) = git(&dir, &["rev-parse", "--git-path", &name]) {
            let path = dir.join(path);
            if path.exists() {
                println!("cargo:rerun-if-changed={}", path.display());
            }
        }
    }
}
