//! `poxel bench`: run time against error. Renders a reference (`-O0`, many samples) or reads
//! one (`--reference IMAGE.exr`), then every strategy × level × spp, and reports time and
//! error against the reference as CSV, JSON, an SVG plot with the Pareto front, and a table on
//! stdout, each naming the reference.

pub mod metrics;
pub mod outputs;
pub mod plot;
pub mod reference;
pub mod report;
pub mod strategy;

use crate::console::{eprint_line, Console};
use crate::run_info::RunInfo;
use metrics::{compare, pareto_front, ErrorMetrics};
use outputs::BenchOutputs;
use plot::{time_error_svg, PlotPoint};
use poxel_optimizer::Level;
use poxel_renderer::budget::Limits;
use poxel_renderer::prepare::Prepared;
use poxel_renderer::scene::MAX_SPP;
use poxel_renderer::{scene, RenderOptions, SceneError};
use reference::ReferenceFile;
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
    /// no-specialize, no-dynamic, width8 … width64, passes:a+b+c, budget:E (the -O3 error
    /// budget, e.g. budget:1e-3),
    /// sampler:independent|stratified|sobol, lights:area|solid-angle.
    #[arg(long, default_value = "default", value_delimiter = ',')]
    pub strategies: Vec<String>,
    /// Samples per pixel of the reference render (rendered at -O0, with another seed).
    #[arg(long, default_value_t = 256)]
    pub reference_spp: u32,
    /// The reference image instead of a render: an OpenEXR file of linear RGB (e.g. another
    /// renderer's converged render) of the benchmark's frame size, every pixel finite.
    #[arg(long, value_name = "IMAGE.exr", conflicts_with = "reference_spp")]
    pub reference: Option<PathBuf>,
    /// Worker threads (default: one per core; at most 4 per core), checked before any work.
    #[arg(long, value_parser = crate::render_cmd::parse_threads)]
    pub threads: Option<usize>,
    /// Timed repetitions per run; the fastest counts (1 to 100).
    #[arg(long, default_value_t = 1)]
    pub repeat: u32,
    /// Memory the benchmark may use, e.g. 8G or 512M, as `render --memory-limit` (default:
    /// three quarters of the machine's memory). It counts the three images held at once.
    #[arg(long, value_name = "SIZE", value_parser = crate::render_cmd::parse_memory)]
    pub memory_limit: Option<u64>,
    /// Output directory for runs.csv, runs.json and time_error.svg (required by the command;
    /// `None`, from the library, writes nothing).
    #[arg(long, required = true)]
    pub out: Option<PathBuf>,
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
    /// The -O3 error budget of the run (`None`: another level, nothing approximated). As
    /// the shortest decimal of the `f32` the optimizer was given.
    pub error_budget: Option<f64>,
    /// Errors against the reference.
    #[serde(flatten)]
    pub error: ErrorMetrics,
    /// On the Pareto front of (seconds, rmse).
    pub pareto: bool,
}

/// Runs `poxel bench`.
pub fn run(args: BenchArgs) -> ExitCode {
    let mut console = Console::stdout();
    let code = match bench_with_reference(&args, None) {
        Ok((runs, reference)) => {
            console.text(table(&runs, &reference));
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprint_line(format_args!("error: {e}"));
            ExitCode::from(2)
        }
    };
    console.exit(code)
}

/// What the errors are measured against.
#[derive(Clone, Debug, PartialEq)]
pub enum Reference {
    /// A render of the scene at `-O0` with `spp` samples per pixel (and another seed).
    Rendered {
        /// Its samples per pixel.
        spp: u32,
    },
    /// The image of a file (`--reference`).
    File(PathBuf),
}

impl Reference {
    /// How the report names it: the file, or `-O0, N spp`.
    pub fn describe(&self) -> String {
        match self {
            Reference::Rendered { spp } => format!("-O0, {spp} spp"),
            Reference::File(path) => path.display().to_string(),
        }
    }

    /// The reference as JSON: `{"file": PATH}` or `{"level": 0, "spp": N}`.
    fn json(&self) -> serde_json::Value {
        match self {
            Reference::Rendered { spp } => serde_json::json!({ "level": 0, "spp": spp }),
            Reference::File(path) => serde_json::json!({ "file": path.display().to_string() }),
        }
    }
}

/// What the reference's seed differs from the scene's by.
const REFERENCE_SEED: u64 = 0x7265_6665_7265_6e63;

/// Runs the benchmark of `args` and returns its runs (also written to `args.out`).
pub fn bench(args: &BenchArgs) -> Result<Vec<Run>, String> {
    bench_with_reference(args, None).map(|(runs, _)| runs)
}

/// [`bench()`], also returning what the errors are against. `text`, if given, is the scene's
/// text instead of the file's (the Python package's TOML string or dict; `args.scene` names
/// it and anchors its relative paths).
pub fn bench_with_reference(
    args: &BenchArgs,
    text: Option<&str>,
) -> Result<(Vec<Run>, Reference), String> {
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
    let outputs = args.out.as_deref().map(BenchOutputs::prepare).transpose()?;
    // A reference file is read up to its header now (its size is checked once the frame's is
    // known, its pixels before any render).
    let reference_file = args
        .reference
        .as_deref()
        .map(ReferenceFile::open)
        .transpose()?;
    let limits = match args.memory_limit {
        Some(bytes) => Limits::with_memory(bytes),
        None => Limits::default(),
    };
    let scene = match text {
        Some(text) => scene::load_str_with(&args.scene, text, limits),
        None => scene::load_with(&args.scene, limits),
    }
    .map_err(|e| e.to_string())?;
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
    if let Some(file) = &reference_file {
        file.check_size(plan.width, plan.y1 - plan.y0)?;
    }
    // The reference, the fastest repetition so far and the one being rendered are held at
    // once, besides what the renderer holds: counted against the limit before any render. A
    // reference read from a file counts as the rendered one, and reading it needs its
    // decoder's copy too for a while (working memory, checked first).
    if let Some(file) = &reference_file {
        let what = format!(
            "reading the reference {} ({pixels} pixels, RGBA and RGB floats)",
            file.path.display()
        );
        let bytes = pixels as u64 * reference::DECODE_BYTES_PER_PIXEL;
        (prepared.renderer.scene.limits.memory)
            .check(&args.scene, &what, bytes)
            .map_err(|e| e.to_string())?;
    }
    let image_bytes = pixels as u64 * 3 * std::mem::size_of::<f32>() as u64;
    let images = format!(
        "3 images of {pixels} pixels held by the benchmark (the reference, the fastest \
         repetition and the current one)"
    );
    (prepared.renderer.scene.limits.memory)
        .hold(&args.scene, &images, 3 * image_bytes)
        .map_err(|e| e.to_string())?;

    let (reference, described) = match &reference_file {
        Some(file) => {
            let image = file.pixels()?;
            let described = Reference::File(file.path.clone());
            eprint_line(format_args!(
                "reference: {} ({}x{})",
                described.describe(),
                file.width,
                file.height
            ));
            (image, described)
        }
        None => {
            eprint_line(format_args!("reference: -O0, {} spp", args.reference_spp));
            // The reference draws other numbers than the runs (another seed): a run's
            // samples are otherwise the first samples of the reference's, and its error
            // against it is too low.
            let seed = prepared.renderer.scene.settings.seed;
            prepared.renderer.scene.settings.seed = seed ^ REFERENCE_SEED;
            let (image, _) = render(&mut prepared, &options(args.reference_spp), pixels)?;
            prepared.renderer.scene.settings.seed = seed;
            let spp = args.reference_spp;
            (image, Reference::Rendered { spp })
        }
    };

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
                    error_budget: strategy
                        .budget_at(level)
                        .and_then(|b| b.to_string().parse().ok()),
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
    if let Some(outputs) = &outputs {
        let run_info = RunInfo::new(args.threads);
        write_outputs(outputs, &args.scene, &described, &runs, &run_info)?;
    }
    Ok((runs, described))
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
        .render_rows(options, |row, _| {
            image.extend(row.iter().flatten());
            Ok(())
        })
        .map_err(|e: SceneError| e.to_string())?;
    Ok((image, stats))
}

/// `field` as one CSV field: quoted if it has a comma, quote or line break.
fn csv_field(field: &str) -> String {
    if field.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", field.replace('"', "\"\""))
    } else {
        field.to_string()
    }
}

/// The CSV header and one line per run, the last column naming the reference.
fn csv(runs: &[Run], reference: &Reference) -> String {
    let mut s = String::from(
        "level,strategy,spp,seconds,shade_seconds,compile_seconds,instructions,error_budget,rmse,rel_mse,max_abs,psnr,pareto,reference\n",
    );
    let reference = csv_field(&reference.describe());
    for r in runs {
        let _ = writeln!(
            s,
            "{},{},{},{:.6},{:.6},{:.6},{},{},{:.8},{:.8},{:.8},{:.4},{},{reference}",
            r.level,
            r.strategy,
            r.spp,
            r.seconds,
            r.shade_seconds,
            r.compile_seconds,
            r.instructions,
            // Empty below -O3 (nothing approximated), as runs.json's null.
            r.error_budget.map_or(String::new(), |b| b.to_string()),
            r.error.rmse,
            r.error.rel_mse,
            r.error.max_abs,
            r.error.psnr,
            r.pareto
        );
    }
    s
}

/// The table printed on stdout, after a line naming the reference.
fn table(runs: &[Run], reference: &Reference) -> String {
    let mut s = format!(
        "reference: {}\n{:<16} {:>5} {:>5} {:>10} {:>10} {:>10} {:>9} {:>8} {}\n",
        reference.describe(),
        "strategy",
        "level",
        "spp",
        "seconds",
        "shade s",
        "rmse",
        "max abs",
        "psnr",
        "pareto"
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

fn write_outputs(
    outputs: &BenchOutputs,
    scene: &Path,
    reference: &Reference,
    runs: &[Run],
    run_info: &RunInfo,
) -> Result<(), String> {
    outputs.write(outputs::CSV, csv(runs, reference).as_bytes())?;
    let json = serde_json::json!({
        "scene": scene.display().to_string(),
        "reference": reference.json(),
        "run": run_info.json(),
        "runs": runs,
    });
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
            error_budget: None,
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
        let text = csv(
            &[run(0, 1.0, 0.1), run(2, 0.5, 0.1)],
            &Reference::Rendered { spp: 64 },
        );
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        for column in [
            "level",
            "strategy",
            "spp",
            "seconds",
            "error_budget",
            "rmse",
        ] {
            assert!(header.contains(&column), "{column}");
        }
        let rows: Vec<&str> = lines.collect();
        assert_eq!(rows.len(), 2);
        assert!(rows[1].starts_with("2,default,4,0.500000,"));
        let budget = header.iter().position(|&c| c == "error_budget").unwrap();
        assert_eq!(rows[1].split(',').nth(budget), Some(""), "{}", rows[1]);
        let mut approximated = run(3, 0.4, 0.1);
        approximated.error_budget = Some(0.001);
        let text = csv(&[approximated], &Reference::Rendered { spp: 64 });
        let row = text.lines().nth(1).unwrap();
        assert_eq!(row.split(',').nth(budget), Some("0.001"), "{row}");
        assert!(rows[1].ends_with(",true,\"-O0, 64 spp\""), "{}", rows[1]);
    }

    #[test]
    fn the_csv_and_the_table_name_the_reference() {
        let file = Reference::File(PathBuf::from("refs/cycles, 4096 spp.exr"));
        let text = csv(&[run(2, 0.5, 0.1)], &file);
        assert!(
            text.lines()
                .nth(1)
                .unwrap()
                .ends_with(",true,\"refs/cycles, 4096 spp.exr\""),
            "{text}"
        );
        let rendered = csv(&[run(2, 0.5, 0.1)], &Reference::Rendered { spp: 64 });
        assert!(rendered.ends_with(",true,\"-O0, 64 spp\"\n"), "{rendered}");
        assert!(table(&[], &file).starts_with("reference: refs/cycles, 4096 spp.exr\n"));
        assert_eq!(
            file.json(),
            serde_json::json!({ "file": "refs/cycles, 4096 spp.exr" })
        );
    }
}
