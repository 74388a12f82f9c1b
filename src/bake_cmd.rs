//! `poxel bake`: one output of a MaterialX document evaluated over texture space into an
//! image ([`poxel_renderer::bake`]).

use crate::console::eprint_line;
use poxel_optimizer::{Level, Options};
use poxel_renderer::budget::Limits;
use poxel_renderer::film::{self, ImageLayout, OutputTarget};
use poxel_renderer::SceneError;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `poxel bake`.
#[derive(clap::Args)]
pub struct BakeArgs {
    /// The MaterialX document (.mtlx).
    pub file: PathBuf,
    /// The output to bake: `NODEGRAPH/OUTPUT`, a top-level output or a top-level node.
    #[arg(long)]
    pub node: String,
    /// The image size, `WxH`.
    #[arg(long, value_parser = crate::render_cmd::parse_size, default_value = "512x512")]
    pub size: (u32, u32),
    /// Optimization level 0–2 (the same pixels at each).
    #[arg(short = 'O', default_value_t = 2, value_parser = clap::value_parser!(u8).range(0..=2))]
    pub opt_level: u8,
    /// The image: .exr (float32, linear, no colour transform) or .png (sRGB, 8 bit); a
    /// color4 or vector4 output adds its fourth component as alpha (EXR channel A, RGBA PNG).
    #[arg(short, long)]
    pub output: PathBuf,
}

/// Runs `poxel bake`: exit status 0, 2 for bad input, 1 for a failed write.
pub fn run(args: BakeArgs) -> ExitCode {
    match bake(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprint_line(format_args!("error: {e}"));
            ExitCode::from(if e.is_runtime_failure() { 1 } else { 2 })
        }
    }
}

fn bake(args: &BakeArgs) -> Result<(), SceneError> {
    let target = OutputTarget::prepare(&args.output)?;
    target.refuse_inputs([args.file.as_path()])?;
    let options = Options {
        level: [Level::O0, Level::O1, Level::O2][args.opt_level as usize],
        ..Options::default()
    };
    let baked = poxel_renderer::bake::bake(
        &args.file,
        &args.node,
        args.size,
        &options,
        Limits::default(),
    )?;
    for w in &baked.warnings {
        eprint_line(format_args!("warning: {w}"));
    }
    target.refuse_inputs(baked.inputs.iter().map(PathBuf::as_path))?;
    let layout = ImageLayout {
        width: baked.width,
        rows: baked.height,
        band: None,
        aovs: Default::default(),
        alpha: baked.alpha.is_some(),
    };
    let width = baked.width as usize;
    film::write_image(&target, layout, |rows| {
        for (y, row) in baked.pixels.chunks(width).enumerate() {
            match &baked.alpha {
                Some(alpha) => rows.alpha_row(row, &alpha[y * width..(y + 1) * width])?,
                None => rows.linear_row(row)?,
            }
        }
        Ok(())
    })
}
