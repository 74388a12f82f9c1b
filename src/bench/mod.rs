//! `poxel bench`: run time against error. Renders a reference (`-O0`, many samples), then every
//! strategy × level × spp, and reports time and error against the reference as CSV, JSON, an
//! SVG plot with the Pareto front, and a table on stdout.

pub mod metrics;
pub mod outputs;
pub mod plot;
pub mod report;
pub mod strategy;

use crate::console::{eprint_line, Console};
use metrics::{compare, pareto_front, ErrorMetrics};
use outputs::BenchOutputs;
use plot::{time_error_svg, PlotPoint};
use poxel_optimizer::Level;
use poxel_renderer::budget::Limits;
use poxel_renderer::prepare::Prepared;
use poxel_renderer::scene::MAX_SPP;
use poxel_renderer::{scene, RenderOptions, SceneError};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use strategy::Strategy;

/// Arguments of `poxel bench`.
#[derive(clap::Args)]
pub struct BenchArgs {
    /// The scene file (TOML).
    pub scene: PathBuf,
    /// Optimization levels, comma-separated.
    #[arg(long, default_value = "0,1,2,3", value_delimiter = ',')]
    pub levels: Vec<String>,
    /// Samples per pixel, comma-separated.
    #[arg(long, default_value = "1,4,16", value_delimiter = ',')]
    pub spp: Vec<u32>,
    /// Image size WxH (default: the scene's).
    #[arg(long, value_parser = crate::render_cmd::parse_size)]
    pub size: Option<(u32, u32)>,
    /// Strategies, comma-separated (see `docs/bench.md`): default, no-fold, no-dce, no-cse,
    /// no-specialize, no-dynamic, width8 … width64, passes:a+b+c,
    /// sampler:independent|stratified|sobol, lights:area|solid-angle.
    #[arg(long, default_value = "default", value_delimiter = ',')]
    pub strategies: Vec<String>,
    /// Samples per pixel of the reference render (rendered at -O0, with another seed).
    #[arg(long, default_value_t = 256)]
    pub reference_spp: u32,
    /// Worker threads (default: one per core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Timed repetitions per run; the fastest counts (1 to 100).
    #[arg(long, default_value_t = 1)]
    pub repeat: u32,
    /// Memory the benchmark may use, e.g. 8G or 512M, as `render --memory-limit` (default:
    /// three quarters of the machine's memory). It counts the three images held at once.
    #[arg(long, value_name = "SIZE", value_parser = crate::render_cmd::parse_memory)]
    pub memory_limit: Option<u64>,
    /// Output directory for runs.csv, runs.json and time_error.svg.
    #[arg(long)]
    pub out: PathBuf,
}

/// The most timed repetitions of a run: enough to take the fastest of a noisy machine's
/// runs, and a bound on the benchmark's time.
pub const MAX_REPEAT: u32 = 100;

/// One measured run.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Run {
    /// Optimization level (0–3).
    pub level: u8,
    /// Strategy name.
    pub strategy: String,
    /// Samples per pixel.
    pub spp: u32,
    /// Wall-clock seconds of the render (fastest repetition).
    pub seconds: f64,
    /// Seconds inside the VM, summed over threads.
    pub shade_seconds: f64,
    /// Seconds compiling the materials.
    pub compile_seconds: f64,
    /// VM instructions over all materials.
    pub instructions: usize,
    /// Errors against the reference.
    #[serde(flatten)]
    pub error: ErrorMetrics,
    /// On the Pareto front of (seconds, rmse).
    pub pareto: bool,
}

/// Runs `poxel bench`.
pub fn run(args: BenchArgs) -> ExitCode {
    let mut console = Console::stdout();
    let code = match bench(&args) {
        Ok(runs) => {
            console.text(table(&runs));
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprint_line(format_args!("error: {e}"));
            ExitCode::from(2)
        }
    };
    console.exit(code)
}

/// What the reference's seed differs from the scene's by.
const REFERENCE_SEED: u64 = 0x7265_6665_7265_6e63;

/// Runs the benchmark of `args` and returns its runs (also written to `args.out`).
pub fn bench(args: &BenchArgs) -> Result<Vec<Run>, String> {
    let levels: Vec<Level> = args
        .levels
        .iter()
        .map(|l| l.parse::<Level>().map_err(|e| e.to_string()))
        .collect::<Result<_, _>>()?;
    let strategies: Vec<Strategy> = args
        .strategies
        .iter()
        .map(|s| Strategy::parse(s))
        .collect::<Result<_, _>>()?;
    // Every input is checked before the reference is rendered: a run that cannot be made
    // fails before the work of the others, not after it.
    for (flag, &spp) in args
        .spp
        .iter()
        .map(|spp| ("--spp", spp))
        .chain([("--reference-spp", &args.reference_spp)])
    {
        if !(1..=MAX_SPP).contains(&spp) {
            return Err(format!(
                "{flag} {spp}: samples per pixel must be between 1 and {MAX_SPP}"
            ));
        }
    }
    if !(1..=MAX_REPEAT).contains(&args.repeat) {
        return Err(format!(
            "--repeat {}: the repetitions must be between 1 and {MAX_REPEAT}",
            args.repeat
        ));
    }
    let outputs = BenchOutputs::prepare(&args.out)?;
    let limits = match args.memory_limit {
        Some(bytes) => Limits::with_memory(bytes),
        None => Limits::default(),
    };
    let scene = scene::load_with(&args.scene, limits).map_err(|e| e.to_string())?;
    let options = |spp| RenderOptions {
        size: args.size,
        spp: Some(spp),
        threads: args.threads,
        ..RenderOptions::default()
    };

    // One renderer for every run: a strategy and level recompile the materials; the
    // triangles, BVH, textures and radiosity are shared.
    let reference_strategy = Strategy::default();
    let mut prepared = Prepared::new(scene, reference_strategy.compile_options(Level::O0))
        .map_err(|e| e.to_string())?;
    reference_strategy.configure(&mut prepared.renderer);
    // Every run renders the reference's frame (the size is checked here, the samples above).
    let plan = (prepared.renderer)
        .plan(&options(args.reference_spp))
        .map_err(|e| e.to_string())?;
    let pixels = plan.width as usize * (plan.y1 - plan.y0) as usize;
    // The reference, the fastest repetition so far and the one being rendered are held at
    // once, besides what the renderer holds: counted against the limit before any render.
    let image_bytes = pixels as u64 * 3 * std::mem::size_of::<f32>() as u64;
    let images = format!(
        "3 images of {pixels} pixels held by the benchmark (the reference, the fastest \
         repetition and the current one)"
    );
    (prepared.renderer.scene.limits.memory)
        .hold(&args.scene, &images, 3 * image_bytes)
        .map_err(|e| e.to_string())?;

    eprint_line(format_args!("reference: -O0, {} spp", args.reference_spp));
    // The reference draws other numbers than the runs (another seed): a run's samples are
    // otherwise the first samples of the reference's, and its error against it is too low.
    let seed = prepared.renderer.scene.settings.seed;
    prepared.renderer.scene.settings.seed = seed ^ REFERENCE_SEED;
    let (reference, _) = render(&mut prepared, &options(args.reference_spp), pixels)?;
    prepared.renderer.scene.settings.seed = seed;

    let mut runs = Vec::new();
    for strategy in &strategies {
        for &level in &levels {
            let compile_seconds = prepared
                .recompile(strategy.compile_options(level))
                .map_err(|e| e.to_string())?;
            strategy.configure(&mut prepared.renderer);
            let instructions = (prepared.renderer)
                .materials
                .iter()
                .map(|m| m.program.program().code.len())
                .sum();
            for &spp in &args.spp {
                let mut best: Option<(Vec<f32>, poxel_renderer::Stats)> = None;
                for _ in 0..args.repeat {
                    let (image, stats) = render(&mut prepared, &options(spp), pixels)?;
                    if best
                        .as_ref()
                        .is_none_or(|(_, b)| stats.seconds.render < b.seconds.render)
                    {
                        best = Some((image, stats));
                    }
                }
                let (image, stats) = best.expect("at least one repetition");
                let error = compare(&image, &reference);
                eprint_line(format_args!(
                    "{:>14} -O{} {:>4} spp: {:.4} s, rmse {:.5}",
                    strategy.name, level as u8, spp, stats.seconds.render, error.rmse
                ));
                runs.push(Run {
                    level: level as u8,
                    strategy: strategy.name.clone(),
                    spp,
                    seconds: stats.seconds.render,
                    shade_seconds: stats.seconds.shade,
                    compile_seconds,
                    instructions,
                    error,
                    pareto: false,
                });
            }
        }
    }
    let points: Vec<(f64, f64)> = runs.iter().map(|r| (r.seconds, r.error.rmse)).collect();
    for i in pareto_front(&points) {
        runs[i].pareto = true;
    }
    write_outputs(&outputs, &args.scene, &runs)?;
    Ok(runs)
}

/// One render of `pixels` pixels from scratch (what `--specialize hot` swapped in before is
/// dropped first).
fn render(
    prepared: &mut Prepared,
    options: &RenderOptions,
    pixels: usize,
) -> Result<(Vec<f32>, poxel_renderer::Stats), String> {
    prepared.reset_specialization();
    let mut image = Vec::new();
    // Counted in the memory estimate; should the allocator refuse even so, that is an
    // error, not an abort.
    image.try_reserve_exact(pixels * 3).map_err(|e| {
        format!(
            "{}: cannot allocate an image of {pixels} pixels: {e}",
            prepared.renderer.scene.path.display()
        )
    })?;
    let stats = prepared
        .render_rows(options, |row| {
            image.extend(row.iter().flatten());
            Ok(())
        })
        .map_err(|e: SceneError| e.to_string())?;
    Ok((image, stats))
}

/// The CSV header and one line per run.
fn csv(runs: &[Run]) -> String {
    let mut s = String::from(
        "level,strategy,spp,seconds,shade_seconds,compile_seconds,instructions,rmse,rel_mse,max_abs,psnr,pareto\n",
    );
    for r in runs {
        let _ = writeln!(
            s,
            "{},{},{},{:.6},{:.6},{:.6},{},{:.8},{:.8},{:.8},{:.4},{}",
            r.level,
            r.strategy,
            r.spp,
            r.seconds,
            r.shade_seconds,
            r.compile_seconds,
            r.instructions,
            r.error.rmse,
            r.error.rel_mse,
            r.error.max_abs,
            r.error.psnr,
            r.pareto
        );
    }
    s
}

/// The table printed on stdout.
fn table(runs: &[Run]) -> String {
    let mut s = format!(
        "{:<16} {:>5} {:>5} {:>10} {:>10} {:>10} {:>9} {:>8} {}\n",
        "strategy", "level", "spp", "seconds", "shade s", "rmse", "max abs", "psnr", "pareto"
    );
    for r in runs {
        let _ = writeln!(
            s,
            "{:<16} {:>5} {:>5} {:>10.4} {:>10.4} {:>10.6} {:>9.4} {:>8.2} {}",
            r.strategy,
            format!("-O{}", r.level),
            r.spp,
            r.seconds,
            r.shade_seconds,
            r.error.rmse,
            r.error.max_abs,
            r.error.psnr,
            if r.pareto { "*" } else { "" }
        );
    }
    s
}

fn write_outputs(outputs: &BenchOutputs, scene: &Path, runs: &[Run]) -> Result<(), String> {
    outputs.write(outputs::CSV, csv(runs).as_bytes())?;
    let json = serde_json::json!({ "scene": scene.display().to_string(), "runs": runs });
    outputs.write(outputs::JSON, json.to_string().as_bytes())?;
    let points: Vec<PlotPoint> = runs
        .iter()
        .map(|r| PlotPoint {
            seconds: r.seconds,
            error: r.error.rmse,
            level: r.level,
            on_front: r.pareto,
        })
        .collect();
    let title = format!(
        "{}: time against error",
        scene
            .file_stem()
            .map_or("scene".into(), |s| s.to_string_lossy())
    );
    outputs.write(outputs::PLOT, time_error_svg(&title, &points)?.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(level: u8, seconds: f64, rmse: f64) -> Run {
        Run {
            level,
            strategy: "default".into(),
            spp: 4,
            seconds,
            shade_seconds: seconds / 2.0,
            compile_seconds: 0.001,
            instructions: 10,
            error: ErrorMetrics {
                rmse,
                rel_mse: rmse,
                max_abs: rmse,
                psnr: 20.0,
            },
            pareto: level == 2,
        }
    }

    #[test]
    fn csv_has_the_required_columns_and_one_row_per_run() {
        let text = csv(&[run(0, 1.0, 0.1), run(2, 0.5, 0.1)]);
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        for column in ["level", "strategy", "spp", "seconds", "rmse"] {
            assert!(header.contains(&column), "{column}");
        }
        let rows: Vec<&str> = lines.collect();
        assert_eq!(rows.len(), 2);
        assert!(rows[1].starts_with("2,default,4,0.500000,"));
        assert!(rows[1].ends_with(",true"));
    }
}
