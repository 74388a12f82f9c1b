//! `poxel render` and `poxel merge`.
use poxel_optimizer::Level;
use poxel_renderer::{film, material, scene, RenderOptions, SceneError};
use std::path::PathBuf;
use std::process::ExitCode;
use std::str::FromStr;
use std::time::Instant;

/// Arguments of `poxel render`.
#[derive(clap::Args)]
pub struct RenderArgs {
    /// The scene file (TOML).
    pub scene: PathBuf,
    /// Optimization level of the shader compiler: -O0, -O1, -O2 or -O3.
    #[arg(short = 'O', value_name = "LEVEL", default_value = "0", value_parser = parse_level)]
    pub opt: Level,
    /// Samples per pixel (overrides the scene).
    #[arg(long)]
    pub spp: Option<u32>,
    /// Image size WxH (overrides the scene), e.g. 640x480.
    #[arg(long, value_parser = parse_size)]
    pub size: Option<(u32, u32)>,
    /// Output image: .png (sRGB, clamped) or .exr (linear float). Default: SCENE-NAME.png.
    #[arg(short = 'o', long = "output")]
    pub output: Option<PathBuf>,
    /// Worker threads (default: one per core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Print one JSON line of statistics on stdout.
    #[arg(long)]
    pub stats: bool,
    /// Render only horizontal band I (0-based) of N, e.g. --tile 3/8; merge the bands with
    /// `poxel merge`.
    #[arg(long, value_parser = parse_tile)]
    pub tile: Option<(u32, u32)>,
}

/// Arguments of `poxel merge`.
#[derive(clap::Args)]
pub struct MergeArgs {
    /// The merged image (.png or .exr, the tiles' format).
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// The tiles, top to bottom (band 0 first).
    #[arg(required = true)]
    pub tiles: Vec<PathBuf>,
}

fn parse_level(s: &str) -> Result<Level, String> {
    Level::from_str(s).map_err(|e| e.to_string())
}

pub(crate) fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("`{s}`: expected WIDTHxHEIGHT, e.g. 640x480"))?;
    let w: u32 = w
        .trim()
        .parse()
        .map_err(|_| format!("`{w}` is not a width"))?;
    let h: u32 = h
        .trim()
        .parse()
        .map_err(|_| format!("`{h}` is not a height"))?;
    if w == 0 || h == 0 {
        return Err("width and height must be positive".into());
    }
    Ok((w, h))
}

fn parse_tile(s: &str) -> Result<(u32, u32), String> {
    let (i, n) = s
        .split_once('/')
        .ok_or_else(|| format!("`{s}`: expected I/N, e.g. 0/4"))?;
    let i: u32 = i
        .trim()
        .parse()
        .map_err(|_| format!("`{i}` is not a tile index"))?;
    let n: u32 = n
        .trim()
        .parse()
        .map_err(|_| format!("`{n}` is not a tile count"))?;
    if n == 0 || i >= n {
        return Err(format!("tile {i}/{n}: need 0 <= I < N"));
    }
    Ok((i, n))
}

fn fail(e: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {e}");
    ExitCode::from(2)
}

/// `poxel render`.
pub fn run(args: RenderArgs) -> ExitCode {
    match render(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => fail(e),
    }
}

fn render(args: &RenderArgs) -> Result<(), SceneError> {
    let output = args.output.clone().unwrap_or_else(|| {
        let stem = args.scene.file_stem().unwrap_or_default().to_string_lossy();
        PathBuf::from(format!("{stem}.png"))
    });
    // Reject a bad output name before spending time on the render.
    film::Format::of(&output)?;
    if let Some(0) = args.spp {
        return Err(SceneError::invalid(
            &args.scene,
            "--spp",
            "must be at least 1",
        ));
    }
    let start = Instant::now();
    let scene = scene::load(&args.scene)?;
    for w in &scene.warnings {
        eprintln!("warning: {w}");
    }
    let (renderer, _compile_seconds) = material::prepare(scene, args.opt)?;
    let load =
        start.elapsed().as_secs_f64() - renderer.prepare_seconds.0 - renderer.prepare_seconds.1;
    let options = RenderOptions {
        size: args.size,
        spp: args.spp,
        threads: args.threads,
        tile: args.tile,
        progress: poxel_renderer::render::terminal_progress(),
    };
    let (film, mut stats) = renderer.render(&options)?;
    stats.seconds.load = load.max(0.0);
    for (m, n) in &stats.nonfinite_materials {
        eprintln!(
            "warning: material `{m}` produced {n} NaN or infinite sample(s); they were left out \
             of the image (counted as black)"
        );
    }
    film.write(&output)?;
    if args.stats {
        println!(
            "{}",
            serde_json::to_string(&stats).expect("statistics serialize")
        );
    }
    Ok(())
}

/// `poxel merge`.
pub fn merge(args: MergeArgs) -> ExitCode {
    match film::merge(&args.tiles, &args.output) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => fail(e),
    }
}
