//! `poxel report`: the performance report in `docs/` — `poxel bench` on every example scene,
//! and one Markdown page with time per level, speed-up over `-O0`, error and the plots.

use super::{bench, BenchArgs, Run};
use crate::console::eprint_line;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `poxel report`.
#[derive(clap::Args)]
pub struct ReportArgs {
    /// The scenes (default: every `examples/scenes/*.toml`).
    pub scenes: Vec<PathBuf>,
    /// Image size WxH for every run.
    #[arg(long, default_value = "128x128", value_parser = crate::render_cmd::parse_size)]
    pub size: (u32, u32),
    /// Samples per pixel, comma-separated.
    #[arg(long, default_value = "1,4,16", value_delimiter = ',')]
    pub spp: Vec<u32>,
    /// Samples per pixel of the references.
    #[arg(long, default_value_t = 64)]
    pub reference_spp: u32,
    /// Timed repetitions per run (the fastest counts).
    #[arg(long, default_value_t = 3)]
    pub repeat: u32,
    /// Output directory (the page is `README.md` there).
    #[arg(long, default_value = "docs/report")]
    pub out: PathBuf,
}

/// Runs `poxel report`.
pub fn run(args: ReportArgs) -> ExitCode {
    match report(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprint_line(format_args!("error: {e}"));
            ExitCode::from(2)
        }
    }
}

fn report(args: &ReportArgs) -> Result<(), String> {
    let mut scenes = args.scenes.clone();
    if scenes.is_empty() {
        let dir =
            std::fs::read_dir("examples/scenes").map_err(|e| format!("examples/scenes: {e}"))?;
        scenes = dir
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        scenes.sort();
    }
    let spp: Vec<String> = args.spp.iter().map(u32::to_string).collect();
    let mut page = format!(
        "# Performance report: run time against error\n\n\
         Regenerate with `cargo run --release -- report` (this page and every plot).\n\
         Each scene: {}×{} pixels, {} spp, levels -O0…-O3, reference -O0 at {} spp, fastest of {} \
         runs; seconds are the render's wall clock on this machine ({}), `shade` the time inside \
         the VM summed over threads. Errors are against the reference, in linear radiance.\n",
        args.size.0,
        args.size.1,
        spp.join(", "),
        args.reference_spp,
        args.repeat,
        crate::run_info::RunInfo::new(None).describe()
    );
    for scene in &scenes {
        // The directory is named by the file's own bytes (two names that differ only in
        // bytes that are not UTF-8 get two directories); the page shows the name lossily.
        let file_stem = scene.file_stem().unwrap_or("scene".as_ref());
        let stem = file_stem.to_string_lossy().into_owned();
        let out = args.out.join(file_stem);
        let bench_args = BenchArgs {
            scene: scene.clone(),
            levels: ["0", "1", "2", "3"].map(String::from).to_vec(),
            spp: args.spp.clone(),
            size: Some(args.size),
            strategies: vec!["default".into()],
            reference_spp: args.reference_spp,
            reference: None,
            threads: None,
            repeat: args.repeat,
            memory_limit: None,
            out: Some(out.clone()),
        };
        eprint_line(format_args!("== {}", scene.display()));
        let runs = bench(&bench_args)?;
        let _ = write!(
            page,
            "\n## {stem}\n\n`cargo run --release -- bench {} --size {}x{} --spp {} --reference-spp {} --repeat {} --out {}`\n\n",
            scene.display(),
            args.size.0,
            args.size.1,
            spp.join(","),
            args.reference_spp,
            args.repeat,
            out.display()
        );
        page.push_str(&scene_table(&runs));
        let _ = writeln!(page, "\n![time against error]({stem}/time_error.svg)");
    }
    std::fs::create_dir_all(&args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    let path = args.out.join("README.md");
    poxel_renderer::film::write_atomically(&path, page.as_bytes()).map_err(|e| e.to_string())?;
    eprint_line(format_args!("wrote {}", path.display()));
    Ok(())
}

/// Time per level, speed-up over -O0 at the same spp, and error.
fn scene_table(runs: &[Run]) -> String {
    let mut s = String::from(
        "| spp | level | seconds | shade s | speed-up vs -O0 | shade speed-up | VM ops | RMSE | PSNR |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in runs {
        let base = runs
            .iter()
            .find(|b| b.level == 0 && b.spp == r.spp && b.strategy == r.strategy);
        let (speed, shade) = base.map_or((1.0, 1.0), |b| {
            (
                b.seconds / r.seconds.max(1e-12),
                b.shade_seconds / r.shade_seconds.max(1e-12),
            )
        });
        let _ = writeln!(
            s,
            "| {} | -O{} | {:.4} | {:.4} | {:.2}× | {:.2}× | {} | {:.5} | {:.2} |",
            r.spp,
            r.level,
            r.seconds,
            r.shade_seconds,
            speed,
            shade,
            r.instructions,
            r.error.rmse,
            r.error.psnr
        );
    }
    s
}
