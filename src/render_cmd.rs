//! `poxel render` and `poxel merge` (owned by the renderer work).
use std::process::ExitCode;

/// Arguments of `poxel render`.
#[derive(clap::Args)]
pub struct RenderArgs {
    /// The scene file.
    pub scene: std::path::PathBuf,
}

/// Arguments of `poxel merge`.
#[derive(clap::Args)]
pub struct MergeArgs {
    /// The tiles.
    pub tiles: Vec<std::path::PathBuf>,
}

pub fn run(args: RenderArgs) -> ExitCode {
    eprintln!(
        "error: `poxel render {}` is not implemented yet",
        args.scene.display()
    );
    ExitCode::from(2)
}

pub fn merge(_args: MergeArgs) -> ExitCode {
    ExitCode::from(2)
}
