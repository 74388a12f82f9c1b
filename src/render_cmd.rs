//! `poxel render` and `poxel merge`.
use crate::console::{eprint_line, Console};
use crate::run_info::RunInfo;
use poxel_optimizer::Level;
use poxel_renderer::budget::Limits;
use poxel_renderer::film::{self, Aov, AovSet, Film, OutputTarget};
use poxel_renderer::lights::LightSampling;
use poxel_renderer::prepare::{CompileOptions, Compiled, Prepared, Specialize};
use poxel_renderer::reshade::{self, Frame, FrameKind, FrameSink, Method};
use poxel_renderer::{scene, RenderOptions, SceneError};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::str::FromStr;
use std::time::Instant;

/// Arguments of `poxel render`.
#[derive(clap::Args)]
pub struct RenderArgs {
    /// The scene file (TOML).
    pub scene: PathBuf,
    /// Optimization level of the shader compiler: -O0, -O1, -O2 or -O3. -O1 and -O2 give the
    /// same image as -O0, bit for bit; -O3 approximates within the error budget.
    #[arg(short = 'O', value_name = "LEVEL", default_value = "2", value_parser = parse_level)]
    pub opt: Level,
    /// Samples per pixel (overrides the scene).
    #[arg(long)]
    pub spp: Option<u32>,
    /// The sampler: independent, stratified or sobol (overrides the scene's `[render]
    /// sampler`; default sobol).
    #[arg(long, value_name = "NAME")]
    pub sampler: Option<poxel_renderer::sampling::SamplerKind>,
    /// Image size WxH (overrides the scene), e.g. 640x480.
    #[arg(long, value_parser = parse_size)]
    pub size: Option<(u32, u32)>,
    /// Output image: .png (sRGB, clamped) or .exr (linear float). Default: SCENE-NAME.png in
    /// the current directory (its name is printed on stderr). Missing directories are created; the output must not be one of the render's inputs.
    #[arg(short = 'o', long = "output")]
    pub output: Option<PathBuf>,
    /// Worker threads (default: one per core; at most 4 per core).
    #[arg(long, value_parser = parse_threads)]
    pub threads: Option<usize>,
    /// Memory the render may use, e.g. 8G or 512M (K, M, G, T are binary units). A scene whose
    /// estimated memory is larger is refused before it is allocated. Default: three quarters
    /// of the machine's memory, at most what is available now.
    #[arg(long, value_name = "SIZE", value_parser = parse_memory)]
    pub memory_limit: Option<u64>,
    /// Render even if the frame's estimated worst-case time is above an hour.
    #[arg(long)]
    pub force: bool,
    /// Print one JSON line of statistics on stdout.
    #[arg(long)]
    pub stats: bool,
    /// Render only horizontal band I (0-based) of N, e.g. --tile 3/8; merge the bands with
    /// `poxel merge`.
    #[arg(long, value_parser = parse_tile)]
    pub tile: Option<(u32, u32)>,
    /// Re-shade: one frame per value of a material parameter, e.g. `--vary glossy.ns=5,20,80`
    /// (a value is a number or `r:g:b`). The part of the program that does not depend on the
    /// parameter runs once per sample; each further frame runs only the dependent part.
    /// Writes OUT_0.png, OUT_1.png, … and prints the seconds per frame.
    #[arg(long, value_name = "MATERIAL.PARAM=V1,V2,…", value_parser = parse_vary)]
    pub vary: Option<Vary>,
    /// How area lights are sampled: `area` (points uniform by area) or `solid-angle`
    /// (directions uniform over the light's solid angle; the default). Overrides the scene's
    /// `[render] light_sampling`.
    #[arg(long, value_name = "NAME")]
    pub light_sampling: Option<LightSampling>,
    /// What becomes of the materials' parameter values: `none` (one generic program per
    /// shader graph, the values in per-material parameter blocks), `all` (every material
    /// specialized on its values before rendering; the default from -O2 on) or `hot` (generic
    /// first, the materials that shade most of the first tiles specialized meanwhile and
    /// swapped in). Below -O3 the image is the same, bit for bit, whatever the choice; at -O3 a
    /// specialized program approximates differently (within the error budget), so `none` and
    /// `all` differ slightly and `hot` depends on timing (two runs may differ). `all` and
    /// `hot` need -O2 or -O3.
    #[arg(long, value_name = "HOW", value_parser = parse_specialize)]
    pub specialize: Option<Specialize>,
    /// The -O3 error budget: the largest error, relative to its result, one approximated
    /// operation may add, from 0 (approximate nothing) to 1; default 1e-5 (as `poxel compile
    /// --error-budget`). Only -O3 approximates, so with another level it is an error (exit
    /// status 2) rather than silently unused. `--stats` reports the budget used.
    #[arg(long, value_name = "RELATIVE", value_parser = crate::compile_cmd::parse_error_budget)]
    pub error_budget: Option<f32>,
    /// The seed of the sampler, every random number of the render (overrides the scene's
    /// `[render] seed`): another seed gives another independent image of the same
    /// expectation.
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
    /// Render progressively for about this many seconds (more than 0, at most 30 days): whole
    /// passes of samples (1, 1, 2, 4, … per pixel, at most 64 a pass), the next one only if it
    /// fits in the time left, up to --spp (or the scene's spp); the image has the samples
    /// reached, reported on stderr and in --stats, and the bytes of `--spp` that many. Needs
    /// the sobol or independent sampler, holds the frame in memory (24 bytes a pixel) and
    /// does not take --tile or --vary. SIGINT/SIGTERM then write the passes finished (and
    /// exit 130/143) unless --no-partial.
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true, value_parser = parse_time_limit)]
    pub time_limit: Option<std::time::Duration>,
    /// AOVs beside the image, e.g. --aov albedo,normal: albedo, normal, depth, position,
    /// material_id (overrides the scene's `[render] aovs`). First-hit values of the camera
    /// rays, averaged per pixel: channels of an EXR (albedo.R/G/B, N.X/Y/Z, Z, P.X/Y/Z,
    /// material_id beside R/G/B), or one 8-bit preview PNG each beside a PNG image
    /// (OUT.albedo.png, …). Bands (--tile) need .exr (merge stacks their AOV channels);
    /// --vary then renders every frame in full.
    #[arg(long, value_name = "LIST", value_parser = parse_aovs)]
    pub aov: Option<AovSet>,
    /// With --time-limit: on SIGINT/SIGTERM write nothing (keep an older output as it is)
    /// instead of the passes finished.
    #[arg(long)]
    pub no_partial: bool,
}

fn parse_aovs(s: &str) -> Result<AovSet, String> {
    AovSet::parse_list(s)
}

fn parse_time_limit(s: &str) -> Result<std::time::Duration, String> {
    let seconds: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a number of seconds"))?;
    poxel_renderer::frame::progressive::check_time_limit(seconds)
}

fn parse_specialize(s: &str) -> Result<Specialize, String> {
    Specialize::from_name(s).ok_or_else(|| format!("`{s}`: expected none, all or hot"))
}

/// The compile options of `args`: its level, its `--specialize` (refused with a level whose
/// pipeline has no `specialize_params`, and `hot` with `--vary`) and its `--error-budget`
/// (refused below -O3). An error names the flag.
fn compile_options(args: &RenderArgs) -> Result<CompileOptions, (&'static str, String)> {
    let mut options = CompileOptions::level(args.opt);
    if let Some(budget) = args.error_budget {
        if args.opt != Level::O3 {
            return Err((
                "--error-budget",
                format!(
                    "applies only to -O3 (-O{} approximates nothing; -O0 to -O2 are exact)",
                    args.opt as u8
                ),
            ));
        }
        options.optimizer.error_budget = budget;
    }
    let specialize = |m: String| ("--specialize", m);
    if let (Some(Specialize::Hot), Some(_)) = (args.specialize, &args.vary) {
        return Err(specialize(
            "--specialize hot specializes during one render; --vary renders its frames \
                    from one recording: use none or all"
                .into(),
        ));
    }
    if let Some(s) = args.specialize {
        if s != Specialize::None && args.opt < Level::O2 {
            return Err(specialize(format!(
                "--specialize {} needs -O2 or -O3 (specialize_params is an -O2 pass)",
                s.name()
            )));
        }
        options.specialize = s;
    }
    Ok(options)
}

/// The parsed `--vary MATERIAL.PARAM=v1,v2,…`.
#[derive(Clone, Debug)]
pub struct Vary {
    /// The scene material.
    pub material: String,
    /// Its parameter.
    pub param: String,
    /// The values, one frame each.
    pub values: Vec<poxel_compiler::Value>,
}

fn parse_vary(s: &str) -> Result<Vary, String> {
    let (target, values) = s
        .split_once('=')
        .ok_or_else(|| format!("`{s}`: expected MATERIAL.PARAM=V1,V2,…"))?;
    // Material names may contain dots (`file.obj:name`): the parameter is after the last one.
    let (material, param) = target
        .rsplit_once('.')
        .filter(|(m, p)| !m.is_empty() && !p.is_empty())
        .ok_or_else(|| format!("`{target}`: expected MATERIAL.PARAM"))?;
    Ok(Vary {
        material: material.to_string(),
        param: param.to_string(),
        values: poxel_renderer::reshade::parse_values(values)?,
    })
}

/// `out.png` → `out_K.png`. Built from the name's own bytes, which need not be UTF-8.
fn frame_path(output: &Path, k: usize) -> PathBuf {
    let mut name = output.file_stem().unwrap_or_default().to_os_string();
    name.push(format!("_{k}"));
    if let Some(ext) = output.extension() {
        name.push(".");
        name.push(ext);
    }
    output.with_file_name(name)
}

/// The checked files of the 8-bit previews of `aovs` beside the PNG image `image`.
fn aov_layer_targets(image: &Path, aovs: AovSet) -> Result<Vec<(Aov, OutputTarget)>, SceneError> {
    (aovs.iter())
        .map(|aov| {
            Ok((
                aov,
                OutputTarget::prepare(&film::aov::layer_path(image, aov))?,
            ))
        })
        .collect()
}

/// Writes the previews of `film`'s AOVs to `layers` (none for an EXR, whose channels hold
/// them) and says where they went.
fn write_aov_previews(film: &Film, layers: &[(Aov, OutputTarget)]) -> Result<(), SceneError> {
    if layers.is_empty() {
        return Ok(());
    }
    for (aov, target) in layers {
        film.write_aov_preview(*aov, target)?;
    }
    let names: Vec<String> = (layers.iter())
        .map(|(_, t)| t.path.display().to_string())
        .collect();
    eprint_line(format_args!("wrote the AOVs: {}", names.join(", ")));
    Ok(())
}

/// The output of a render without `-o`: `SCENE-NAME.png` in the working directory, named by
/// the scene file's own bytes (a lossy UTF-8 name would differ from the scene's, and two
/// scenes whose names differ in bytes that are not UTF-8 would share it).
fn default_output(scene: &Path) -> PathBuf {
    let mut name = scene.file_stem().unwrap_or_default().to_os_string();
    name.push(".png");
    PathBuf::from(name)
}

fn value_text(v: &poxel_compiler::Value) -> String {
    use poxel_compiler::Value;
    match v {
        Value::Float(x) => format!("{x}"),
        Value::Int(x) => format!("{x}"),
        Value::Bool(x) => format!("{x}"),
        Value::Vec2([a, b]) => format!("{a}:{b}"),
        Value::Vec3([a, b, c]) => format!("{a}:{b}:{c}"),
        Value::Str(s) => s.clone(),
    }
}

/// `poxel render --vary`: one image per value, each written as soon as it is made.
fn render_varying(
    args: &RenderArgs,
    vary: &Vary,
    scene: scene::Scene,
    compile_options: &CompileOptions,
    targets: &[OutputTarget],
    layers: &[Vec<(Aov, OutputTarget)>],
    console: &mut Console,
) -> Result<(), SceneError> {
    let options = render_options(args);
    let mut frames = FrameWriter {
        targets,
        layers,
        vary,
        stats: args.stats,
        console,
        first_seconds: 0.0,
        run: RunInfo::new(args.threads),
        error_budget: o3_budget(compile_options),
        reshaded: false,
    };
    reshade::render_varying_into(
        scene,
        compile_options,
        &vary.material,
        &vary.param,
        &vary.values,
        &options,
        &mut frames,
    )?;
    Ok(())
}

/// Writes the frames of `--vary` to OUT_0, OUT_1, … as they come, with a line on stderr (and
/// one JSON record with `--stats`) per frame.
struct FrameWriter<'a> {
    /// One checked output per value (and then the AOV previews' files: `layers`).
    targets: &'a [OutputTarget],
    /// Per value, the checked files of its AOVs' previews (a PNG's; none for an EXR).
    layers: &'a [Vec<(Aov, OutputTarget)>],
    vary: &'a Vary,
    stats: bool,
    console: &'a mut Console,
    first_seconds: f64,
    /// What the frames ran on, for `--stats`.
    run: RunInfo,
    /// The -O3 error budget, for `--stats`.
    error_budget: Option<f32>,
    /// The method is re-shading (a full frame then needs a note).
    reshaded: bool,
}

impl FrameSink for FrameWriter<'_> {
    fn inputs(&mut self, inputs: &[PathBuf]) -> Result<(), SceneError> {
        refuse_inputs(self.targets, inputs)
    }

    fn warnings(&mut self, warnings: &[String]) {
        print_warnings(warnings);
    }

    fn method(&mut self, method: &Method) {
        let vary = self.vary;
        match method {
            Method::Reshaded {
                cache_fields,
                invariant_ops,
                variant_ops,
                samples,
                ..
            } => {
                self.reshaded = true;
                eprint_line(format_args!(
                    "re-shading `{}.{}`: {samples} samples cached ({cache_fields} cache fields); \
                     invariant part {invariant_ops} ops, variant part {variant_ops} ops",
                    vary.material, vary.param
                ));
            }
            Method::FullRenders { reason } => {
                eprint_line(format_args!(
                    "note: rendering every frame in full: {reason}"
                ));
            }
        }
    }

    fn frame(&mut self, k: usize, frame: Frame) -> Result<(), SceneError> {
        let target = &self.targets[k];
        frame.film.write_to(target)?;
        write_aov_previews(&frame.film, &self.layers[k])?;
        let vary = self.vary;
        if k == 0 {
            self.first_seconds = frame.seconds;
        }
        if self.reshaded && frame.kind == FrameKind::Full {
            eprint_line(format_args!(
                "note: frame {k} was rendered in full: the material is partly transparent at \
                 that value"
            ));
        }
        let value = value_text(&frame.value);
        warn_nonfinite(&frame.nonfinite);
        eprint_line(format_args!(
            "frame {k} ({}.{} = {value}): {:.3} s{} -> {}",
            vary.material,
            vary.param,
            frame.seconds,
            if k > 0 && frame.seconds > 0.0 {
                format!(
                    " ({:.1}x faster than frame 0)",
                    self.first_seconds / frame.seconds
                )
            } else {
                String::new()
            },
            target.path.display()
        ));
        if self.stats {
            let method = match frame.kind {
                FrameKind::Reshaded if k == 0 => "invariant+variant",
                FrameKind::Reshaded => "reshaded",
                FrameKind::Full => "full",
            };
            self.console.line(serde_json::json!({
                "frame": k,
                "material": vary.material,
                "param": vary.param,
                "value": value,
                "seconds": frame.seconds,
                "method": method,
                "output": target.path.display().to_string(),
                "nonfinite": frame.nonfinite.values().sum::<u64>(),
                "nonfinite_materials": frame.nonfinite,
                // As its shortest decimal (an f32 widened to f64 shows more digits).
                "error_budget": self.error_budget.and_then(|b| b.to_string().parse::<f64>().ok()),
                "run": self.run.json(),
            }));
        }
        Ok(())
    }
}

/// An error if one of `targets` is one of `inputs`.
fn refuse_inputs(targets: &[OutputTarget], inputs: &[PathBuf]) -> Result<(), SceneError> {
    targets
        .iter()
        .try_for_each(|t| t.refuse_inputs(inputs.iter().map(PathBuf::as_path)))
}

/// Arguments of `poxel merge`.
#[derive(clap::Args)]
pub struct MergeArgs {
    /// The merged image (.png or .exr, the tiles' format; not one of the tiles).
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// The band files written by `poxel render --tile I/N`, in any order: each names its
    /// band, and every band 0..N must be given exactly once.
    #[arg(required = true)]
    pub tiles: Vec<PathBuf>,
}

/// A `--threads` value: 1 to 4 per core (the renderer's bound), for `render` and `bench`.
pub fn parse_threads(s: &str) -> Result<usize, String> {
    let n: usize = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a thread count"))?;
    poxel_renderer::budget::check_threads(n)
}

/// A `--memory-limit` value: a size such as `8G` or `512M` (binary units).
pub fn parse_memory(s: &str) -> Result<u64, String> {
    poxel_renderer::budget::parse_size(s)
}

fn parse_level(s: &str) -> Result<Level, String> {
    Level::from_str(s).map_err(|e| e.to_string())
}

/// A `--size` value: `WIDTHxHEIGHT`, both positive.
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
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

/// Prints a scene's warnings (those of loading, then those compiling and preparing the
/// renderer add).
fn print_warnings(warnings: &[String]) {
    for w in warnings {
        eprint_line(format_args!("warning: {w}"));
    }
}

/// Warns of the samples each material left out of the image for being NaN or infinite.
fn warn_nonfinite(counts: &std::collections::BTreeMap<String, u64>) {
    for (m, n) in counts {
        eprint_line(format_args!(
            "warning: material `{m}` produced {n} NaN or infinite sample(s); they were left out \
             of the image (counted as black)"
        ));
    }
}

/// Prints `e`; exit status 1 for a runtime failure (a write that failed), 2 for bad input.
fn fail(e: &SceneError) -> ExitCode {
    eprint_line(format_args!("error: {e}"));
    ExitCode::from(if e.is_runtime_failure() { 1 } else { 2 })
}

/// `poxel render`.
pub fn run(args: RenderArgs) -> ExitCode {
    let mut console = Console::stdout();
    let code = match render(&args, &mut console) {
        Ok(None) => ExitCode::SUCCESS,
        Ok(Some(signal)) => ExitCode::from(128 + signal as u8),
        Err(SceneError::Stopped { .. }) => {
            // Only a signal sets the flag of a progressive render.
            let signal = crate::signals::received().unwrap_or(signal_hook::consts::SIGINT);
            eprint_line(format_args!(
                "{}: no pass had finished; no image written",
                crate::signals::name(signal)
            ));
            ExitCode::from(128 + signal as u8)
        }
        Err(e) => fail(&e),
    };
    console.exit(code)
}

/// Renders as `args` say; `Some(signal)` when a signal stopped a progressive render (its
/// finished passes written, unless none had finished).
fn render(args: &RenderArgs, console: &mut Console) -> Result<Option<i32>, SceneError> {
    let output = args
        .output
        .clone()
        .unwrap_or_else(|| default_output(&args.scene));
    let compile_options = check(args)?;
    // The output paths are checked before any work (extension, directory, the kind of file
    // there, not the scene file), against the scene's other files once it is loaded, and
    // against the shader files and textures once the materials are compiled.
    let images = match &args.vary {
        Some(vary) => (0..vary.values.len())
            .map(|k| frame_path(&output, k))
            .collect(),
        None => vec![output.clone()],
    };
    let targets = (images.iter())
        .map(|path| OutputTarget::prepare(path))
        .collect::<Result<Vec<_>, _>>()?;
    refuse_inputs(&targets, std::slice::from_ref(&args.scene))?;
    let start = Instant::now();
    let scene = load_scene(args, None)?;
    // A PNG image's AOVs are files beside it (per image), checked as the image is.
    let layers = match targets[0].format {
        film::Format::Png => (images.iter())
            .map(|image| aov_layer_targets(image, scene.settings.aovs))
            .collect::<Result<Vec<_>, SceneError>>()?,
        film::Format::Exr => vec![Vec::new(); images.len()],
    };
    let layer_files = layers.iter().flatten().map(|(_, t)| t.clone());
    let targets: Vec<OutputTarget> = targets.iter().cloned().chain(layer_files).collect();
    print_warnings(&scene.warnings);
    refuse_inputs(&targets, &scene.inputs)?;
    if let Some(vary) = &args.vary {
        // The compiler's warnings come with the others preparing adds (`FrameSink::warnings`).
        render_varying(
            args,
            vary,
            scene,
            &compile_options,
            &targets,
            &layers,
            console,
        )?;
        return Ok(None);
    }
    let layer_targets = &layers[0];
    let ready = prepare(scene, compile_options, &targets, start, &mut print_warnings)?;
    let (stats, interrupted) = match args.time_limit {
        Some(limit) => {
            let (mut stats, signal) =
                render_progressive(args, &ready.prepared, limit, &targets[0], layer_targets)?;
            stats.seconds.load = ready.load_seconds;
            (stats, signal)
        }
        None => {
            let options = RenderOptions {
                progress: crate::console::terminal_progress(),
                ..render_options(args)
            };
            let plan = ready.prepared.renderer.plan(&options)?;
            if layer_targets.is_empty() {
                // Rows (and the AOV channels of an EXR) go to the file as each band of tiles
                // finishes.
                let mut stats = None;
                film::write_image(&targets[0], plan.layout(), |rows| {
                    let sink = |row: &[[f32; 3]], aovs: &[f32]| rows.layered_row(row, aovs);
                    stats = Some(ready.render_rows(&options, sink)?);
                    Ok(())
                })?;
                (stats.expect("the render ran"), None)
            } else {
                // The previews of a PNG's AOVs are scaled to the frame's range: in memory.
                let mut frame = ready.prepared.renderer.film_for(&plan)?;
                let stats = ready.render_rows(&options, frame.row_sink())?;
                frame.write_to(&targets[0])?;
                write_aov_previews(&frame, layer_targets)?;
                (stats, None)
            }
        }
    };
    warn_nonfinite(&stats.nonfinite_materials);
    if args.output.is_none() {
        // The name was not given, so say it (`--vary` names each frame's file already).
        eprint_line(format_args!("wrote {}", output.display()));
    }
    if args.stats {
        let line = StatsLine::new(&stats, ready.error_budget, args.threads);
        console.line(serde_json::to_string(&line).expect("statistics serialize"));
    }
    Ok(interrupted)
}

/// The checks of `args` made before any work: `--spp`, the compile options (the level's
/// `--specialize` and `--error-budget`), which it returns, and the progressive flags.
pub fn check(args: &RenderArgs) -> Result<CompileOptions, SceneError> {
    if let Some(0) = args.spp {
        return Err(SceneError::invalid(
            &args.scene,
            "--spp",
            "must be at least 1",
        ));
    }
    let options =
        compile_options(args).map_err(|(flag, m)| SceneError::invalid(&args.scene, flag, m))?;
    check_progressive_flags(args).map_err(|(flag, m)| SceneError::invalid(&args.scene, flag, m))?;
    Ok(options)
}

/// Loads the scene of `args` within its limits (`--memory-limit`, `--force`), with its
/// overrides (`--sampler`, `--light-sampling`, `--seed`). `text`, if given, is the scene's
/// text instead of the file's (the Python package's TOML string or dict): `args.scene` then
/// only names it, and relative paths are relative to its directory.
pub fn load_scene(args: &RenderArgs, text: Option<&str>) -> Result<scene::Scene, SceneError> {
    let mut limits = match args.memory_limit {
        Some(bytes) => Limits::with_memory(bytes),
        None => Limits::default(),
    };
    if args.force {
        limits.max_frame_seconds = None;
    }
    let mut scene = match text {
        Some(text) => scene::load_str_with(&args.scene, text, limits)?,
        None => scene::load_with(&args.scene, limits)?,
    };
    if let Some(sampler) = args.sampler {
        scene.settings.sampler = sampler;
    }
    if let Some(method) = args.light_sampling {
        scene.settings.light_sampling = method;
    }
    if let Some(seed) = args.seed {
        scene.settings.seed = seed;
    }
    if args.time_limit.is_some() {
        poxel_renderer::frame::progressive::check_sampler(scene.settings.sampler)
            .map_err(|m| SceneError::invalid(&args.scene, "--time-limit", m))?;
    }
    if let Some(aovs) = args.aov {
        scene.settings.aovs = aovs;
    }
    check_aov_flags(args, scene.settings.aovs)
        .map_err(|(flag, m)| SceneError::invalid(&args.scene, flag, m))?;
    Ok(scene)
}

/// Refuses AOVs (`aovs`, from `--aov` or the scene) where they cannot be written, naming
/// where they came from: bands (`--tile`) of a PNG image, whose AOV previews are scaled to
/// the range of the whole frame (EXR bands hold them as channels, and `merge` stacks those).
fn check_aov_flags(args: &RenderArgs, aovs: AovSet) -> Result<(), (&'static str, String)> {
    if aovs.is_empty() || args.tile.is_none() {
        return Ok(());
    }
    let from = if args.aov.is_some() {
        "--aov"
    } else {
        "render.aovs"
    };
    let png = args
        .output
        .as_deref()
        .is_none_or(|o| film::Format::of(o).is_ok_and(|f| f == film::Format::Png));
    if !png {
        return Ok(());
    }
    Err((
        from,
        "AOVs of bands (--tile) need an EXR output: a PNG's AOV previews are scaled to the \
         whole frame's range, which a band does not know; render the bands to .exr"
            .into(),
    ))
}

/// Refuses the progressive flags where they cannot apply (naming the flag): `--time-limit`
/// with `--tile` (bands could reach different samples per pixel, which `merge` cannot tell)
/// or `--vary`, and `--no-partial` without `--time-limit` (a render of all samples at once
/// never writes a partial image).
fn check_progressive_flags(args: &RenderArgs) -> Result<(), (&'static str, String)> {
    if args.time_limit.is_some() {
        if args.tile.is_some() {
            return Err((
                "--time-limit",
                "does not take --tile: bands could reach different samples per pixel, and \
                 merge cannot tell; give the bands --spp instead"
                    .into(),
            ));
        }
        if args.vary.is_some() {
            return Err((
                "--time-limit",
                "does not take --vary: its frames are re-shaded from one recording of all \
                 their samples"
                    .into(),
            ));
        }
    } else if args.no_partial {
        return Err((
            "--no-partial",
            "applies to a progressive render (--time-limit) only: a render of all samples \
             at once never writes a partial image"
                .into(),
        ));
    }
    Ok(())
}

/// `poxel render --time-limit`: passes until the time is spent, the image of the samples
/// reached written to `target`. Unless `--no-partial`, the first signal stops the render
/// instead of the process: the passes finished are written and the signal is returned.
fn render_progressive(
    args: &RenderArgs,
    prepared: &poxel_renderer::prepare::Prepared,
    limit: std::time::Duration,
    target: &OutputTarget,
    layers: &[(Aov, OutputTarget)],
) -> Result<(poxel_renderer::Stats, Option<i32>), SceneError> {
    use crate::signals;
    use poxel_renderer::frame::{Ended, Passes, StopFlag};
    let stop = StopFlag::new();
    let options = RenderOptions {
        size: args.size,
        spp: args.spp,
        threads: args.threads,
        tile: None,
        progress: None,
        stop: Some(stop.clone()),
    };
    let passes = Passes {
        time_limit: Some(limit),
        max_passes: None,
        on_pass: Some(Box::new(|p| {
            eprint_line(format_args!(
                "pass {}: {} samples per pixel, {:.2} s",
                p.passes, p.samples, p.seconds
            ))
        })),
    };
    let deferred = (!args.no_partial).then(|| signals::stop_renders_on_signal(&stop));
    // Stopped before the first pass finished: `SceneError::Stopped`, for `run`.
    let progressed = prepared.render_progressive(&options, &passes)?;
    // A signal while writing is taken as one during the render: the image is written first.
    progressed.film.write_to(target)?;
    write_aov_previews(&progressed.film, layers)?;
    drop(deferred);
    let reached = &progressed.reached;
    let seconds = progressed.stats.seconds.render;
    let signal = signals::received();
    let why = match reached.ended {
        Ended::AllSamples => "all samples",
        Ended::TimeLimit => "time limit",
        Ended::PassLimit => "pass limit",
        Ended::Stopped => "stopped",
    };
    let why = match (signal, reached.ended) {
        (Some(s), Ended::Stopped) => format!("stopped by {}", signals::name(s)),
        (Some(s), _) => format!("{why}; {} received", signals::name(s)),
        (None, _) => why.to_string(),
    };
    eprint_line(format_args!(
        "reached {} samples per pixel in {seconds:.1} s ({} passes; {why}) -> {}",
        reached.samples,
        reached.passes,
        target.path.display()
    ));
    Ok((progressed.stats, signal))
}

/// A render ready for its first pixel ([`prepare`]).
pub struct Ready {
    /// The compiled materials and the renderer.
    pub prepared: Prepared,
    /// Seconds from the start of loading to the renderer, less the BVH and radiosity
    /// (reported apart).
    pub load_seconds: f64,
    /// The -O3 error budget (`None` at another level).
    pub error_budget: Option<f32>,
}

/// Compiles the materials of `scene` (loaded since `start`) and prepares the renderer,
/// checking the files each stage adds against `targets` and handing `warn` the warnings each
/// stage adds (those of loading are the scene's already).
pub fn prepare(
    scene: scene::Scene,
    compile_options: CompileOptions,
    targets: &[OutputTarget],
    start: Instant,
    warn: &mut dyn FnMut(&[String]),
) -> Result<Ready, SceneError> {
    let loaded_warnings = scene.warnings.len();
    let error_budget = o3_budget(&compile_options);
    let compiled = Compiled::new(scene, compile_options)?;
    // The compiler's warnings (a shader file shadowing a std shader) now, the others
    // preparing adds (radiosity) once they are known.
    warn(&compiled.scene.warnings[loaded_warnings..]);
    let compiled_warnings = compiled.scene.warnings.len();
    refuse_inputs(targets, &compiled.scene.inputs)?;
    let prepared = compiled.assemble()?;
    warn(&prepared.renderer.scene.warnings[compiled_warnings..]);
    let prepare = prepared.renderer.prepare_seconds;
    let load = start.elapsed().as_secs_f64() - prepare.bvh - prepare.radiosity;
    Ok(Ready {
        prepared,
        load_seconds: load.max(0.0),
        error_budget,
    })
}

impl Ready {
    /// Renders the frame of `options`, handing `sink` its rows from the top (linear RGB, and
    /// the row's AOV values, empty without AOVs).
    pub fn render_rows(
        &self,
        options: &RenderOptions,
        sink: impl FnMut(&[[f32; 3]], &[f32]) -> Result<(), SceneError> + Send,
    ) -> Result<poxel_renderer::Stats, SceneError> {
        let mut stats = self.prepared.render_rows(options, sink)?;
        stats.seconds.load = self.load_seconds;
        Ok(stats)
    }
}

/// The render options of `args` (size, samples, threads, band), without a progress bar.
pub fn render_options(args: &RenderArgs) -> RenderOptions {
    RenderOptions {
        size: args.size,
        spp: args.spp,
        threads: args.threads,
        tile: args.tile,
        progress: None,
        stop: None,
    }
}

/// The `--stats` line: the render's statistics and what it ran on (`run`). Serialized as
/// it is (a `serde_json::Value` would widen the `f32`s to `f64` digits).
#[derive(serde::Serialize)]
pub struct StatsLine<'a> {
    /// The render's statistics.
    #[serde(flatten)]
    pub stats: &'a poxel_renderer::Stats,
    /// The -O3 error budget (`None`, `null`: another level, nothing approximated).
    pub error_budget: Option<f32>,
    /// What the render ran on.
    pub run: RunInfo,
}

impl StatsLine<'_> {
    /// The line of `stats`, of a render within `error_budget` on `threads` (`--threads`).
    pub fn new(
        stats: &poxel_renderer::Stats,
        error_budget: Option<f32>,
        threads: Option<usize>,
    ) -> StatsLine<'_> {
        StatsLine {
            stats,
            error_budget,
            run: RunInfo::new(threads),
        }
    }
}

/// The error budget `options` approximate within: at -O3 only.
fn o3_budget(options: &CompileOptions) -> Option<f32> {
    (options.optimizer.level == Level::O3).then_some(options.optimizer.error_budget)
}

/// `poxel merge`.
pub fn merge(args: MergeArgs) -> ExitCode {
    match film::merge(&args.tiles, &args.output) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => fail(&e),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use poxel_compiler::Value;

    #[test]
    fn vary_parses_material_param_and_values() {
        let v = parse_vary("file.obj:leftWall.kd=0.1:0.2:0.3,0.5").unwrap();
        assert_eq!(v.material, "file.obj:leftWall");
        assert_eq!(v.param, "kd");
        assert_eq!(
            v.values,
            vec![Value::Vec3([0.1, 0.2, 0.3]), Value::Float(0.5)]
        );
        assert!(parse_vary("glossy.ns").is_err());
        assert!(parse_vary("glossy=1,2").is_err());
        assert!(parse_vary(".ns=1,2").is_err());
        assert!(parse_vary("glossy.ns=1,abc").is_err());
        assert_eq!(
            frame_path(Path::new("out/a.png"), 3),
            PathBuf::from("out/a_3.png")
        );
        assert_eq!(frame_path(Path::new("a"), 0), PathBuf::from("a_0"));
    }

    #[test]
    fn thread_counts_and_memory_sizes_are_checked() {
        assert!(parse_threads("0").is_err());
        assert!(parse_threads("100000").is_err());
        assert!(parse_threads("x").is_err());
        assert_eq!(parse_threads("1"), Ok(1));
        assert_eq!(parse_memory("512M"), Ok(512 << 20));
        assert!(parse_memory("512Q").is_err());
    }
}
