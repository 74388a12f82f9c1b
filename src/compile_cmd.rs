//! `poxel compile` (owned by the compiler work).
use std::process::ExitCode;

/// Arguments of `poxel compile`.
#[derive(clap::Args)]
pub struct CompileArgs {
    /// The .pxl file.
    pub file: std::path::PathBuf,
}

pub fn run(args: CompileArgs) -> ExitCode {
    eprintln!(
        "error: `poxel compile {}` is not implemented yet",
        args.file.display()
    );
    ExitCode::from(2)
}
