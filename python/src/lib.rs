//! `poxel._poxel`: the native half of the Python package `poxel` (the pure-Python
//! `poxel/__init__.py` gives the public API, normalizes its arguments and calls these).
//!
//! Every function goes through the command line's own library code (`poxel::render_cmd`,
//! `poxel::compile_cmd`, `poxel::bench`): the same checks of its options, the same scene
//! loading, compiling and renderer, so the same pixels, bit for bit, and the same errors. The
//! interpreter is detached (the GIL released) while a render, compile, bench or shade runs.

mod convert;
mod errors;
mod program;

use errors::{bench_error, scene_error, value_error};
use numpy::{PyArray1, PyArrayMethods};
use poxel::render_cmd::{self, RenderArgs, StatsLine};
use poxel_optimizer::Level;
use poxel_renderer::frame::{Passes, StopFlag};
use poxel_renderer::prepare::Specialize;
use poxel_renderer::RenderOptions;
use poxel_renderer::SceneError;
use pyo3::prelude::*;
use std::path::PathBuf;
use std::str::FromStr;
use std::time::Instant;

/// The options of `poxel.render()`, as the Python wrapper passes them (every one checked here
/// as the command line checks its flag).
#[derive(FromPyObject)]
#[pyo3(from_item_all)]
struct RenderRequest {
    /// The scene file, or the name of the scene text.
    scene: PathBuf,
    /// The scene's TOML text, if it was not given as a file.
    text: Option<String>,
    size: Option<(u32, u32)>,
    spp: Option<u32>,
    level: String,
    sampler: Option<String>,
    seed: Option<u64>,
    threads: Option<usize>,
    specialize: Option<String>,
    error_budget: Option<f32>,
    light_sampling: Option<String>,
    memory_limit: Option<String>,
    force: bool,
    time_limit: Option<f64>,
    aovs: Vec<String>,
}

impl RenderRequest {
    /// The command line's options for this request: the one place the Python options become
    /// `poxel render`'s.
    fn render_args(&self) -> PyResult<RenderArgs> {
        let aov = (!self.aovs.is_empty())
            .then(|| parsed("aovs", poxel_renderer::film::AovSet::of_names(&self.aovs)))
            .transpose()?;
        let size = self
            .size
            .map(|(w, h)| parsed("size", render_cmd::parse_size(&format!("{w}x{h}"))))
            .transpose()?;
        let opt = parsed(
            "level",
            Level::from_str(&self.level).map_err(|e| e.to_string()),
        )?;
        let sampler = (self.sampler.as_deref())
            .map(|s| {
                parsed(
                    "sampler",
                    s.parse()
                        .map_err(|e: poxel_renderer::sampling::UnknownSampler| e.to_string()),
                )
            })
            .transpose()?;
        let light_sampling = (self.light_sampling.as_deref())
            .map(|s| parsed("light_sampling", s.parse()))
            .transpose()?;
        let specialize = (self.specialize.as_deref())
            .map(|s| {
                parsed(
                    "specialize",
                    Specialize::from_name(s)
                        .ok_or_else(|| format!("`{s}`: expected none, all or hot")),
                )
            })
            .transpose()?;
        let threads = (self.threads)
            .map(|n| parsed("threads", poxel_renderer::budget::check_threads(n)))
            .transpose()?;
        let memory_limit = (self.memory_limit.as_deref())
            .map(|s| parsed("memory_limit", render_cmd::parse_memory(s)))
            .transpose()?;
        let time_limit = (self.time_limit)
            .map(|t| {
                parsed(
                    "time_limit",
                    poxel_renderer::frame::progressive::check_time_limit(t),
                )
            })
            .transpose()?;
        let error_budget = (self.error_budget)
            .map(|b| parsed("error_budget", poxel::compile_cmd::check_error_budget(b)))
            .transpose()?;
        Ok(RenderArgs {
            scene: self.scene.clone(),
            opt,
            spp: self.spp,
            sampler,
            size,
            output: None,
            threads,
            memory_limit,
            force: self.force,
            stats: true,
            tile: None,
            vary: None,
            light_sampling,
            specialize,
            error_budget,
            seed: self.seed,
            time_limit,
            no_partial: false,
            aov,
        })
    }
}

/// `r`, or a `ValueError` naming argument `name`.
fn parsed<T>(name: &str, r: Result<T, String>) -> PyResult<T> {
    r.map_err(|e| value_error(format!("{name}: {e}")))
}

/// A finished render: linear RGB rows from the top, the `--stats` line and the warnings.
struct Rendered {
    image: Vec<f32>,
    /// Each AOV asked for: its name, its components per pixel and its values, pixel by pixel.
    aovs: Vec<(String, usize, Vec<f32>)>,
    width: usize,
    height: usize,
    stats: String,
    warnings: Vec<String>,
}

/// `poxel render` into memory: the command's steps (checks, scene, compile, renderer, render)
/// with the rows kept instead of written to a file.
fn render_image(
    args: &RenderArgs,
    text: Option<&str>,
    stop: &StopFlag,
) -> Result<Rendered, SceneError> {
    let compile_options = render_cmd::check(args)?;
    let start = Instant::now();
    let scene = render_cmd::load_scene(args, text)?;
    // The warnings are the scene's, read once it is ready.
    let mut ready = render_cmd::prepare(scene, compile_options, &[], start, &mut |_| {})?;
    let options = RenderOptions {
        stop: Some(stop.clone()),
        ..render_cmd::render_options(args)
    };
    let plan = ready.prepared.renderer.plan(&options)?;
    let (width, height) = (plan.width as usize, (plan.y1 - plan.y0) as usize);
    let pixels = width * height;
    // The command streams rows to its file; here the whole image is held, so it counts.
    let what = format!("the image of {pixels} pixels returned to Python (RGB floats)");
    let bytes = pixels as u64 * 3 * std::mem::size_of::<f32>() as u64;
    (ready.prepared.renderer.scene.limits.memory).hold(&args.scene, &what, bytes)?;
    let aov_set = ready.prepared.renderer.scene.settings.aovs;
    let aov_bytes = pixels as u64 * aov_set.components() as u64 * 4;
    (ready.prepared.renderer.scene.limits.memory).hold(
        &args.scene,
        "the AOVs returned to Python",
        aov_bytes,
    )?;
    let mut aov_values: Vec<f32> = Vec::new();
    let mut image = Vec::new();
    image
        .try_reserve_exact(pixels * 3)
        .map_err(|_| SceneError::OutOfMemory {
            path: args.scene.clone(),
            bytes,
            what,
        })?;
    let stats = match args.time_limit {
        // Whole passes until the time is spent, the image of the samples reached (its bytes
        // those of `spp` that many).
        Some(limit) => {
            let passes = Passes {
                time_limit: Some(limit),
                max_passes: None,
                on_pass: None,
            };
            let progressed = ready.prepared.render_progressive(&options, &passes)?;
            image.extend(progressed.film.pixels.iter().flatten());
            aov_values.extend_from_slice(&progressed.film.aov_values);
            let mut stats = progressed.stats;
            stats.seconds.load = ready.load_seconds;
            stats
        }
        None => ready.render_rows(&options, |row, aovs| {
            image.extend(row.iter().flatten());
            aov_values.extend_from_slice(aovs);
            Ok(())
        })?,
    };
    // The values come pixel by pixel, every AOV's components in turn: one array each.
    let n = aov_set.components();
    let mut aovs = Vec::new();
    let mut offset = 0;
    for aov in aov_set.iter() {
        let k = aov.channels().len();
        let values = (0..pixels)
            .flat_map(|p| {
                aov_values[p * n + offset..p * n + offset + k]
                    .iter()
                    .copied()
            })
            .collect();
        aovs.push((aov.name().to_string(), k, values));
        offset += k;
    }
    let line = StatsLine::new(&stats, ready.error_budget, args.threads);
    Ok(Rendered {
        image,
        aovs,
        width,
        height,
        stats: serde_json::to_string(&line).expect("statistics serialize"),
        warnings: ready.prepared.renderer.scene.warnings.clone(),
    })
}

/// The AOVs of a render, by name: float32 arrays H×W (one component) or H×W×k.
type AovArrays<'py> = Vec<(String, Bound<'py, PyAny>)>;

/// What `render` returns to the Python side: image, stats, warnings, AOVs.
type RenderTuple<'py> = (
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Vec<String>,
    AovArrays<'py>,
);

/// Renders a scene: `(image H×W×3 float32, stats dict, warnings, AOVs)`.
#[pyfunction]
fn render<'py>(py: Python<'py>, request: RenderRequest) -> PyResult<RenderTuple<'py>> {
    let args = request.render_args()?;
    py.check_signals()?;
    // The render runs on a thread of its own without the GIL; this thread, Python's main
    // one (the only one signals reach), looks for a Ctrl-C every 50 ms and stops the render
    // on one (the render returns at its next tile), then raises it.
    let stop = StopFlag::new();
    let text = request.text.as_deref();
    let (result, interrupted) = py.detach(|| {
        std::thread::scope(|scope| {
            let worker = scope.spawn(|| render_image(&args, text, &stop));
            let mut interrupted = None;
            while !worker.is_finished() {
                std::thread::sleep(std::time::Duration::from_millis(50));
                if interrupted.is_none() {
                    if let Err(e) = Python::attach(|py| py.check_signals()) {
                        stop.stop();
                        interrupted = Some(e);
                    }
                }
            }
            let result = worker
                .join()
                .unwrap_or_else(|p| std::panic::resume_unwind(p));
            (result, interrupted)
        })
    });
    if let Some(e) = interrupted {
        return Err(e);
    }
    py.check_signals()?;
    let rendered = result.map_err(|e| scene_error(py, &e))?;
    let image = PyArray1::from_vec(py, rendered.image)
        .reshape([rendered.height, rendered.width, 3])?
        .into_any();
    let stats = convert::json_loads(py, &rendered.stats)?;
    let mut aovs = Vec::new();
    for (name, k, values) in rendered.aovs {
        let array = PyArray1::from_vec(py, values);
        let array = if k == 1 {
            array.reshape([rendered.height, rendered.width])?.into_any()
        } else {
            array
                .reshape([rendered.height, rendered.width, k])?
                .into_any()
        };
        aovs.push((name, array));
    }
    Ok((image, stats, rendered.warnings, aovs))
}

/// Turns a scene given as a dict into TOML text.
#[pyfunction]
fn scene_toml(scene: &Bound<'_, PyAny>) -> PyResult<String> {
    convert::toml_text(scene)
}

/// The options of `poxel.bench()`.
#[derive(FromPyObject)]
#[pyo3(from_item_all)]
struct BenchRequest {
    scene: PathBuf,
    text: Option<String>,
    levels: Vec<String>,
    spp: Vec<u32>,
    size: Option<(u32, u32)>,
    strategies: Vec<String>,
    reference_spp: u32,
    reference: Option<PathBuf>,
    threads: Option<usize>,
    repeat: u32,
    memory_limit: Option<String>,
    out: Option<PathBuf>,
}

/// Runs `poxel bench`: the rows of `runs.json`, as a list of dicts.
#[pyfunction(name = "bench")]
fn run_bench<'py>(py: Python<'py>, request: BenchRequest) -> PyResult<Bound<'py, PyAny>> {
    let threads = (request.threads)
        .map(|n| parsed("threads", poxel_renderer::budget::check_threads(n)))
        .transpose()?;
    let memory_limit = (request.memory_limit.as_deref())
        .map(|s| parsed("memory_limit", render_cmd::parse_memory(s)))
        .transpose()?;
    let args = poxel::bench::BenchArgs {
        scene: request.scene,
        levels: request.levels,
        spp: request.spp,
        size: request.size,
        strategies: request.strategies,
        reference_spp: request.reference_spp,
        reference: request.reference,
        threads,
        repeat: request.repeat,
        memory_limit,
        out: request.out,
    };
    py.check_signals()?;
    let result = py.detach(|| {
        poxel::bench::bench_with_reference(&args, request.text.as_deref())
            .map(|(runs, _)| serde_json::to_string(&runs).expect("runs serialize"))
    });
    py.check_signals()?;
    let runs = result.map_err(bench_error)?;
    convert::json_loads(py, &runs)
}

/// What the package was built from and runs on: the `run` record of the statistics.
#[pyfunction]
fn run_info<'py>(py: Python<'py>, threads: Option<usize>) -> PyResult<Bound<'py, PyAny>> {
    let info = poxel::run_info::RunInfo::new(threads);
    convert::json_loads(py, &info.json().to_string())
}

/// The native module.
#[pymodule]
fn _poxel(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", poxel::run_info::VERSION)?;
    m.add("COMMIT", poxel::run_info::COMMIT)?;
    m.add_function(wrap_pyfunction!(render, m)?)?;
    m.add_function(wrap_pyfunction!(scene_toml, m)?)?;
    m.add_function(wrap_pyfunction!(run_bench, m)?)?;
    m.add_function(wrap_pyfunction!(run_info, m)?)?;
    m.add_function(wrap_pyfunction!(program::compile, m)?)?;
    m.add_class::<program::Program>()?;
    errors::add(m)?;
    Ok(())
}
