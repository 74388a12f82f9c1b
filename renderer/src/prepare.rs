//! Scene → [`Renderer`]: the one preparation path.
//!
//! 1. [`SceneSession::new`]: one compiler session for the scene — std, the scene's shader
//!    files and one material per scene material ([`crate::material`] gives its source) — with
//!    every light loop bounded by the scene's light count (the lights are built once, when
//!    the scene loads: [`Scene::lights`]);
//! 2. [`Compiled::new`]: every material through [`compile_material`] with the scene's facts
//!    ([`SceneSession::facts`]); the files compiling reads join [`Scene::inputs`], so a caller
//!    can check its outputs against them before anything is loaded;
//! 3. [`Compiled::assemble`] ([`Renderer::from_programs`] for programs from elsewhere): the
//!    textures the programs name (each file once), the BVH, and the radiosity solution if a
//!    program reads it, each checked against the scene's memory budget before it is made.
//!
//! [`compile_material`] is the pipeline `lower → optimize → codegen → verify`, the only one:
//! `poxel compile`, the renderer, `poxel bench`'s strategies and the re-shading split
//! ([`SceneSession::split`]) all compile through it or, for the split's two halves, through
//! its last steps ([`generate`]).
//!
//! A [`Prepared`] scene keeps its session: [`Prepared::set_param`] recompiles one material
//! with another parameter value, [`Prepared::recompile`] every material with other options;
//! the triangles, BVH, lights and textures already loaded stay and are shared.

use crate::budget::MemoryBudget;
use crate::error::SceneError;
use crate::geometry::{self, Geometry};
use crate::scene::{MaterialSource, MaterialSpec, Scene};
use crate::shade::Material;
use crate::texture::{self, TextureSet};
use crate::{budget, radiosity, scene, Renderer};
use poxel_compiler::ir::Function;
use poxel_compiler::{Diagnostics, Session, Value};
use poxel_optimizer::{Facts, Level, Options, PassStats, SplitError};
use poxel_vm::{Services, VerifiedProgram, VerifyError};
use std::path::{Path, PathBuf};
use std::time::Instant;
use thiserror::Error;

/// How a scene's materials are compiled.
#[derive(Clone, Debug, PartialEq)]
pub struct CompileOptions {
    /// The optimizer's options (level, pass selection, error budget). Their `facts` are not
    /// used: the scene's are given instead, or none.
    pub optimizer: Options,
    /// Give the optimizer the scene's facts ([`SceneSession::facts`]); off only to measure
    /// what they are worth (`poxel bench --strategies no-specialize`).
    pub scene_facts: bool,
    /// What becomes of the materials' parameter values (`--specialize`).
    pub specialize: Specialize,
}

impl CompileOptions {
    /// The pipeline of `level` with the scene's facts; materials specialized from `-O2` on
    /// (where `specialize_params` is in the pipeline), generic below.
    pub fn level(level: Level) -> CompileOptions {
        CompileOptions {
            optimizer: Options::level(level),
            scene_facts: true,
            specialize: Specialize::default_for(level),
        }
    }
}

/// What becomes of the materials' parameter values (`poxel render --specialize`). The image
/// is the same, bit for bit, whatever the choice: every pass is exact below `-O3`.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Specialize {
    /// Generic programs: one per shader graph, compiled once and shared by every material
    /// with that graph, each material with its own parameter block (the level's pipeline
    /// without `specialize_params`).
    None,
    /// Every material specialized on its parameter values before rendering (the level's
    /// pipeline, `specialize_params` first).
    All,
    /// Generic programs first; the materials whose packets take most of the time of the
    /// render so far are specialized meanwhile, within a share of the frame's time, each
    /// swapped in between packets once compiled ([`Prepared::render_rows`]).
    Hot,
}

impl Specialize {
    /// The names `--specialize` takes.
    pub const NAMES: [(&'static str, Specialize); 3] = [
        ("none", Specialize::None),
        ("all", Specialize::All),
        ("hot", Specialize::Hot),
    ];
    /// The choice named `name`.
    pub fn from_name(name: &str) -> Option<Specialize> {
        Specialize::NAMES
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, s)| *s)
    }
    /// Its name.
    pub fn name(self) -> &'static str {
        Specialize::NAMES
            .iter()
            .find(|(_, s)| *s == self)
            .map_or("none", |(n, _)| n)
    }
    /// `all` from `-O2` on (`specialize_params` is an `-O2` pass), `none` below.
    pub fn default_for(level: Level) -> Specialize {
        if level >= Level::O2 {
            Specialize::All
        } else {
            Specialize::None
        }
    }
}

/// A material through the whole pipeline.
#[derive(Clone, Debug)]
pub struct CompiledMaterial {
    /// The verified bytecode.
    pub program: VerifiedProgram,
    /// The optimized IR it was generated from.
    pub function: Function,
    /// What each optimizer pass did.
    pub passes: Vec<PassStats>,
    /// Shader calls the front end inlined.
    pub shaders_inlined: usize,
    /// Shaders removed by the front end and the passes (`poxel_optimizer::Compiled`).
    pub shaders_removed: usize,
}

/// Why [`compile_material`] failed.
#[derive(Debug, Error)]
pub enum CompileError {
    /// The source has errors: bad input.
    #[error("{0}")]
    Source(Diagnostics),
    /// The generated program does not verify: a bug in the compiler, not in the input.
    #[error("the compiled program does not verify (a compiler bug): {0}")]
    Unverified(VerifyError),
}

/// Compiles material (or shader) `name` of `session` with its top-level parameters bound to
/// `overrides`: `lower → optimize → codegen → verify`, the one pipeline.
pub fn compile_material(
    session: &Session,
    name: &str,
    overrides: &[(String, Value)],
    options: &Options,
) -> Result<CompiledMaterial, CompileError> {
    let (f, lowered) = session
        .lower_with_stats(name, overrides)
        .map_err(CompileError::Source)?;
    compile_lowered(f, &lowered, options)
}

/// [`compile_material`] after lowering: `optimize → codegen → verify` of `f`.
pub fn compile_lowered(
    f: Function,
    lowered: &poxel_compiler::LowerStats,
    options: &Options,
) -> Result<CompiledMaterial, CompileError> {
    let compiled = poxel_optimizer::compile_lowered(f, lowered, options);
    let program = poxel_vm::verify(compiled.program).map_err(CompileError::Unverified)?;
    Ok(CompiledMaterial {
        program,
        function: compiled.function,
        passes: compiled.passes,
        shaders_inlined: compiled.shaders_inlined,
        shaders_removed: compiled.shaders_removed,
    })
}

/// The last steps of the pipeline for an optimized function from elsewhere (a half of a
/// split): `codegen → verify`.
pub fn generate(function: &Function) -> Result<VerifiedProgram, VerifyError> {
    poxel_vm::verify(poxel_compiler::codegen(function))
}

/// The compiler session of a scene: std, the scene's shader files, and one material per scene
/// material that is not simply the name of a material of those files (its `shader` string
/// parsed as exactly one shader expression, diagnostics pointing into the scene file; an MTL
/// material as std-shader source). Every light loop visits every light of the scene.
pub struct SceneSession {
    session: Session,
    /// The name to compile for each scene material.
    names: Vec<String>,
    /// The scene's light count.
    light_count: u32,
}

impl SceneSession {
    /// The session for `scene`; a shader file or shader string with errors is an error naming
    /// it.
    pub fn new(scene: &Scene) -> Result<SceneSession, SceneError> {
        let mut session = Session::new();
        // `scene::load` refuses more lights than a loop may run.
        let light_count = u32::try_from(scene.lights.len()).unwrap_or(u32::MAX);
        session.set_light_loop_bound(light_count);
        for f in &scene.shader_files {
            session.add_file(f).map_err(|d| SceneError::Material {
                material: format!("(shader file {})", f.display()),
                message: d.to_string(),
            })?;
        }
        let scene_file = session.add_context_file(&scene.path.display().to_string(), &scene.text);
        let mut names = Vec::with_capacity(scene.materials.len());
        for spec in &scene.materials {
            if let MaterialSource::Expr(e) = &spec.source {
                if session.has_material(e.trim()) {
                    names.push(e.trim().to_string());
                    continue;
                }
            }
            let (text, origin) = crate::material::shader_source(scene, scene_file, spec);
            // A name no source can define (not an identifier), so it never clashes.
            let name = format!("scene:{}", spec.name);
            session
                .add_material_expr(&name, &text, origin)
                .map_err(|d| SceneError::Material {
                    material: spec.name.clone(),
                    message: d.to_string(),
                })?;
            names.push(name);
        }
        Ok(SceneSession {
            session,
            names,
            light_count,
        })
    }

    /// The compiler session.
    pub fn session(&self) -> &Session {
        &self.session
    }

    /// The name in [`SceneSession::session`] of scene material `material`.
    pub fn material_name(&self, material: usize) -> &str {
        &self.names[material]
    }

    /// What the optimizer may assume of every program of the scene: the light count, every
    /// service, that only `C` and `opacity` are read back, and whether `visible` is worth a
    /// test before asking (`costly_visibility`; `PacketHost::visible` traces a ray per lane).
    pub fn facts(&self, costly_visibility: bool) -> Facts {
        Facts {
            light_count: Some(self.light_count),
            services: Some(Services(
                Services::ALL.iter().fold(0, |acc, (s, _)| acc | s.0),
            )),
            outputs: Some(vec!["C".into(), "opacity".into()]),
            costly_visibility,
        }
    }

    /// The optimizer's options for `options`: the scene's facts if asked for, and
    /// `specialize_params` in the pipeline only if `specialized`.
    fn optimizer_options(&self, options: &CompileOptions, specialized: bool) -> Options {
        let facts = if options.scene_facts {
            self.facts(true)
        } else {
            Facts::default()
        };
        let mut optimizer = Options {
            facts,
            ..options.optimizer.clone()
        };
        if !specialized {
            optimizer.disable.push("specialize_params".into());
        }
        optimizer
    }

    /// Compiles scene material `material`, specified by `spec` (the scene's, or a changed
    /// copy of it), with `options`: specialized on its parameter values with
    /// [`Specialize::All`], else its generic program with its values as the program's own.
    pub fn compile(
        &self,
        material: usize,
        spec: &MaterialSpec,
        options: &CompileOptions,
    ) -> Result<VerifiedProgram, SceneError> {
        self.compile_with(
            material,
            spec,
            options,
            options.specialize == Specialize::All,
        )
    }

    /// Compiles scene material `material` specialized on its parameter values, whatever
    /// `options.specialize` says (what [`Specialize::Hot`] does for a hot material).
    pub fn specialize(
        &self,
        material: usize,
        spec: &MaterialSpec,
        options: &CompileOptions,
    ) -> Result<VerifiedProgram, SceneError> {
        self.compile_with(material, spec, options, true)
    }

    fn compile_with(
        &self,
        material: usize,
        spec: &MaterialSpec,
        options: &CompileOptions,
        specialized: bool,
    ) -> Result<VerifiedProgram, SceneError> {
        compile_material(
            &self.session,
            self.material_name(material),
            &spec.overrides,
            &self.optimizer_options(options, specialized),
        )
        .map(|c| c.program)
        .map_err(|e| material_error(&spec.name, e))
    }

    /// Compiles every material of `scene`, in order, on rayon's threads (the programs, and
    /// the error reported — the first material's that fails — do not depend on them). With
    /// [`Specialize::All`] each on its own; else the materials are lowered ([`LOWER_CHUNK`] at
    /// a time side by side), grouped by shader graph (equal generic IR but for the parameter
    /// values), and each graph is optimized and generated once, its program given to each of
    /// its materials with that material's parameter values.
    pub fn compile_all(
        &self,
        scene: &Scene,
        options: &CompileOptions,
    ) -> Result<Vec<VerifiedProgram>, SceneError> {
        use rayon::prelude::*;
        if options.specialize == Specialize::All {
            let programs: Vec<_> = (scene.materials.par_iter().enumerate())
                .map(|(i, spec)| self.compile(i, spec, options))
                .collect();
            return programs.into_iter().collect();
        }
        let optimizer = self.optimizer_options(options, false);
        let mut graphs: std::collections::HashMap<String, VerifiedProgram> = Default::default();
        let mut programs = Vec::with_capacity(scene.materials.len());
        // Lowered a chunk at a time, side by side: the lowered IR of a chunk is all that is
        // held beside the programs, however many materials the scene has.
        for (c, chunk) in scene.materials.chunks(LOWER_CHUNK).enumerate() {
            let lowered: Vec<_> = (chunk.par_iter().enumerate())
                .map(|(j, spec)| {
                    let name = self.material_name(c * LOWER_CHUNK + j);
                    let (f, stats) = (self.session)
                        .lower_with_stats(name, &spec.overrides)
                        .map_err(|d| material_error(&spec.name, CompileError::Source(d)))?;
                    let key = graph_key(&f);
                    Ok::<_, SceneError>((f, stats, key))
                })
                .collect();
            for (spec, lowered) in chunk.iter().zip(lowered) {
                let failed = |e| material_error(&spec.name, e);
                let (f, stats, key) = lowered?;
                let generic = match graphs.get(&key) {
                    Some(p) => p,
                    None => {
                        let c = compile_lowered(f.clone(), &stats, &optimizer).map_err(failed)?;
                        graphs.entry(key).or_insert(c.program)
                    }
                };
                let values = f.params.iter().map(|p| (p.name.as_str(), &p.value[..]));
                let program =
                    generic
                        .with_param_values(values)
                        .map_err(|e| SceneError::Material {
                            material: spec.name.clone(),
                            message: format!("parameter block (a compiler bug): {e}"),
                        })?;
                programs.push(program);
            }
        }
        Ok(programs)
    }

    /// Splits scene material `material` (`spec`) on its parameter `param` for the `values`
    /// given (the re-shading of `--vary`): optimized at `-O2` at least, with the scene's facts
    /// but for narrowed shadow rays, which would depend on the parameter (through the value
    /// the lit branch stores) and move every ray into the per-frame part. A plain number
    /// given for a colour or vector parameter means a grey or uniform vector: when the values
    /// as given do not lower, they are tried as such.
    pub fn split(
        &self,
        material: usize,
        spec: &MaterialSpec,
        param: &str,
        values: &[Value],
        options: &CompileOptions,
    ) -> Result<SplitMaterial, SceneError> {
        let optimizer = Options {
            facts: self.facts(false),
            level: options.optimizer.level.max(Level::O2),
            ..options.optimizer.clone()
        };
        let split = |values: &[Value]| {
            poxel_optimizer::split_on_param(
                &self.session,
                self.material_name(material),
                &spec.overrides,
                param,
                values,
                &optimizer,
            )
        };
        let split = match split(values) {
            Err(SplitError::Lower(as_given)) => match uniform_vectors(values) {
                Some(wide) => match split(&wide) {
                    Err(SplitError::Lower(_)) => Err(SplitError::Lower(as_given)),
                    r => r.map(|s| (s, wide)),
                },
                None => Err(SplitError::Lower(as_given)),
            },
            r => r.map(|s| (s, values.to_vec())),
        };
        let (split, values) = split.map_err(|e| SceneError::Material {
            material: spec.name.clone(),
            message: match e {
                SplitError::NoField(_) => format!(
                    "cannot vary `{param}`: it is not a parameter of a top-level shader of \
                     this material, or it has no effect on the program"
                ),
                e => format!("cannot vary `{param}`: {e}"),
            },
        })?;
        let part = |f: &Function, part: &str| {
            generate(f).map_err(|source| SceneError::Unverified {
                material: format!("{} (the {part} part of its split)", spec.name),
                source,
            })
        };
        Ok(SplitMaterial {
            invariant: part(&split.invariant, "invariant")?,
            variant: part(&split.variant, "variant")?,
            cache_fields: split.cache_fields,
            varying_field: split.varying_field,
            values,
        })
    }

    /// What compiling `programs` read: the shader files with their imports, and the textures
    /// the programs name ([`texture::resolve`]).
    fn files_read(&self, scene: &Scene, programs: &[VerifiedProgram]) -> Vec<PathBuf> {
        let textures = programs
            .iter()
            .flat_map(|p| p.program().textures.iter())
            .map(|name| texture::resolve(&scene.dir, name).0);
        self.session
            .files_read()
            .into_iter()
            .chain(textures)
            .collect()
    }
}

/// What makes two lowered materials one shader graph: their IR with the parameter values and
/// the function's name left out, and without the unused definitions (lowering leaves the
/// constant each parameter's value came from), as text.
fn graph_key(f: &Function) -> String {
    let dead_code = Options {
        passes: Some(vec!["eliminate_dead_code".into()]),
        ..Options::default()
    };
    let (mut g, _) = poxel_optimizer::optimize(f.clone(), &dead_code);
    g.name.clear();
    for p in &mut g.params {
        p.value.iter_mut().for_each(|x| *x = 0.0);
    }
    g.to_string()
}

/// `values` as three-component vectors, if every one is a plain number.
fn uniform_vectors(values: &[Value]) -> Option<Vec<Value>> {
    values
        .iter()
        .map(|v| match v {
            Value::Float(x) => Some(Value::Vec3([*x; 3])),
            Value::Int(x) => Some(Value::Vec3([*x as f32; 3])),
            _ => None,
        })
        .collect()
}

/// A [`CompileError`] of scene material `material` as a [`SceneError`].
fn material_error(material: &str, e: CompileError) -> SceneError {
    match e {
        CompileError::Source(d) => SceneError::Material {
            material: material.to_string(),
            message: d.to_string(),
        },
        CompileError::Unverified(source) => SceneError::Unverified {
            material: material.to_string(),
            source,
        },
    }
}

/// A material split on one parameter for re-shading ([`SceneSession::split`]).
pub struct SplitMaterial {
    /// Run once per sample: everything that does not depend on the parameter, written to the
    /// cache fields.
    pub invariant: VerifiedProgram,
    /// Run per value: reads the parameter, the cache fields and the ordinary inputs, and
    /// writes the material's outputs.
    pub variant: VerifiedProgram,
    /// The fields the invariant part writes and the variant part reads.
    pub cache_fields: Vec<String>,
    /// The variant part's field holding the parameter.
    pub varying_field: String,
    /// The values the split was made for (plain numbers made vectors where the parameter is
    /// one).
    pub values: Vec<Value>,
}

/// A scene with every material compiled, nothing loaded yet for rendering.
pub struct Compiled {
    /// The scene; its [`Scene::inputs`] include what compiling read.
    pub scene: Scene,
    /// Its session.
    pub session: SceneSession,
    /// One program per material.
    pub programs: Vec<VerifiedProgram>,
    /// The options they were compiled with.
    pub options: CompileOptions,
    /// Seconds spent making the session and compiling.
    pub seconds: f64,
}

impl Compiled {
    /// Compiles every material of `scene` with `options`.
    pub fn new(scene: Scene, options: CompileOptions) -> Result<Compiled, SceneError> {
        let start = Instant::now();
        let session = SceneSession::new(&scene)?;
        let mut compiled = Compiled::with_session(scene, session, options)?;
        compiled.seconds = start.elapsed().as_secs_f64();
        Ok(compiled)
    }

    /// [`Compiled::new`] in a session already made for `scene`.
    pub fn with_session(
        mut scene: Scene,
        session: SceneSession,
        options: CompileOptions,
    ) -> Result<Compiled, SceneError> {
        let start = Instant::now();
        let programs = session.compile_all(&scene, &options)?;
        for f in session.files_read(&scene, &programs) {
            if !scene.inputs.contains(&f) {
                scene.inputs.push(f);
            }
        }
        Ok(Compiled {
            scene,
            session,
            programs,
            options,
            seconds: start.elapsed().as_secs_f64(),
        })
    }

    /// Loads what the programs need and builds the renderer ([`Renderer::from_programs`]).
    pub fn assemble(self) -> Result<Prepared, SceneError> {
        Ok(Prepared {
            renderer: Renderer::from_programs(self.scene, self.programs)?,
            session: self.session,
            options: self.options,
            compile_seconds: self.seconds,
        })
    }
}

/// A renderer with the session its materials were compiled in.
pub struct Prepared {
    /// The renderer.
    pub renderer: Renderer,
    /// The scene's session.
    pub session: SceneSession,
    /// The options the materials were compiled with.
    pub options: CompileOptions,
    /// Seconds spent compiling.
    pub compile_seconds: f64,
}

impl Prepared {
    /// Compiles every material of `scene` with `options`, then loads and builds what they
    /// need: [`Compiled::new`], then [`Compiled::assemble`].
    pub fn new(scene: Scene, options: CompileOptions) -> Result<Prepared, SceneError> {
        Compiled::new(scene, options)?.assemble()
    }

    /// Sets parameter `param` of material `material` to `value` (replacing the scene's
    /// override) and recompiles that material alone; the rest of the renderer stays.
    pub fn set_param(
        &mut self,
        material: usize,
        param: &str,
        value: Value,
    ) -> Result<(), SceneError> {
        let mut spec = self.renderer.scene.materials[material].clone();
        spec.set_override(param, value);
        let program = self.session.compile(material, &spec, &self.options)?;
        self.renderer.scene.materials[material] = spec;
        self.renderer.set_program(material, program)
    }

    /// Renders as [`Renderer::render_rows`], reporting what `--specialize` did. With
    /// [`Specialize::Hot`] a second thread specializes meanwhile: once the render has shaded
    /// [`HOT_SHARE`] of the frame's camera samples (the first tiles), it takes the material
    /// whose packets took the most time so far and is not specialized yet, compiles it
    /// specialized and swaps it in (packets started after that run it), and again, until the
    /// render ends, every material seen is specialized, or the compiles would take more than
    /// [`HOT_BUDGET`] of the frame's estimated time. The pixels are the same, bit for
    /// bit, whatever program shades them.
    pub fn render_rows(
        &self,
        opts: &crate::RenderOptions,
        sink: impl FnMut(&[[f32; 3]]) -> Result<(), SceneError> + Send,
    ) -> Result<crate::render::Stats, SceneError> {
        let mut programs: Vec<&poxel_vm::Program> = Vec::new();
        for m in &self.renderer.materials {
            let code = m.program.program();
            if !programs
                .iter()
                .any(|p| p.code == code.code && p.consts == code.consts)
            {
                programs.push(code);
            }
        }
        let mut report = crate::render::SpecializationStats {
            strategy: self.options.specialize.name().into(),
            programs: programs.len(),
            compile_seconds: self.compile_seconds,
            ..Default::default()
        };
        let mut stats = if self.options.specialize == Specialize::Hot {
            let plan = self.renderer.plan(opts)?;
            let rows = (plan.y1 - plan.y0) as u64;
            let frame = Frame {
                samples: plan.width as u64 * rows * plan.spp as u64,
                rows,
                rows_done: std::sync::atomic::AtomicU64::new(0),
                done: std::sync::atomic::AtomicBool::new(false),
                start: Instant::now(),
            };
            let mut sink = sink;
            let counting_sink = |row: &[[f32; 3]]| {
                (frame.rows_done).fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                sink(row)
            };
            let (stats, hot) = std::thread::scope(|s| {
                let specializer = s.spawn(|| self.specialize_hot(&frame));
                let stats = self.renderer.render_rows(opts, counting_sink);
                frame.done.store(true, std::sync::atomic::Ordering::Relaxed);
                (stats, specializer.join())
            });
            let hot = hot.map_err(|_| SceneError::Material {
                material: "(specialization)".into(),
                message: "the specializing thread panicked (a compiler bug)".into(),
            })??;
            (
                report.specialized,
                report.background_seconds,
                report.first_swap,
            ) = hot;
            stats?
        } else {
            self.renderer.render_rows(opts, sink)?
        };
        stats.specialization = Some(report);
        Ok(stats)
    }

    /// The specializing thread of [`Prepared::render_rows`]: (materials specialized, seconds
    /// compiling them, seconds from the frame's start to the first swap).
    fn specialize_hot(&self, frame: &Frame) -> Result<(usize, f64, f64), SceneError> {
        use std::sync::atomic::Ordering::Relaxed;
        let Frame {
            samples,
            rows,
            ref rows_done,
            ref done,
            start,
        } = *frame;
        let materials = &self.renderer.materials;
        let shaded = || {
            materials
                .iter()
                .map(|m| m.shaded.load(Relaxed))
                .sum::<u64>()
        };
        let wanted = ((samples as f64 * HOT_SHARE) as u64).max(1);
        let (mut count, mut compiled, mut compiling, mut first_swap) = (0, 0, 0.0, 0.0);
        let mut tried = vec![false; materials.len()];
        while !done.load(Relaxed) {
            // The hottest material not yet specialized: the one whose packets took the most
            // time so far.
            let hottest = (materials.iter().enumerate())
                .filter(|&(i, m)| !tried[i] && m.shaded.load(Relaxed) > 0)
                .map(|(i, m)| (m.shading_nanos.load(Relaxed), i))
                .max();
            let finished = rows_done.load(Relaxed);
            let Some((_, m)) = hottest.filter(|_| shaded() >= wanted && finished > 0) else {
                std::thread::sleep(std::time::Duration::from_millis(1));
                continue;
            };
            let elapsed = start.elapsed().as_secs_f64();
            if !hot_budget_allows(compiling, compiled, elapsed, (finished, rows)) {
                std::thread::sleep(std::time::Duration::from_millis(5));
                continue;
            }
            tried[m] = true;
            compiled += 1;
            let generic = &materials[m];
            let spec = &self.renderer.scene.materials[m];
            let t = Instant::now();
            let program = self.session.specialize(m, spec, &self.options)?;
            compiling += t.elapsed().as_secs_f64();
            // Specialization only removes code: the textures are the generic program's.
            if program.program().textures != generic.program.program().textures {
                continue;
            }
            let fast = Material::new(
                spec.name.clone(),
                program,
                spec.fields.clone(),
                generic.textures.clone(),
            );
            if generic.specialized.set(Box::new(fast)).is_ok() {
                count += 1;
                if count == 1 {
                    first_swap = start.elapsed().as_secs_f64();
                }
            }
        }
        Ok((count, compiling, first_swap))
    }

    /// Drops the programs `--specialize hot` swapped in and the counts it chose them by
    /// (samples and time), so the next render starts generic again (benchmarks repeat
    /// renders).
    pub fn reset_specialization(&mut self) {
        for m in &mut self.renderer.materials {
            m.specialized.take();
            *m.shaded.get_mut() = 0;
            *m.shading_nanos.get_mut() = 0;
        }
    }

    /// Recompiles every material with `options`; returns the seconds spent compiling.
    pub fn recompile(&mut self, options: CompileOptions) -> Result<f64, SceneError> {
        let start = Instant::now();
        let programs = self.session.compile_all(&self.renderer.scene, &options)?;
        let seconds = start.elapsed().as_secs_f64();
        for (i, program) in programs.into_iter().enumerate() {
            self.renderer.set_program(i, program)?;
        }
        self.options = options;
        self.compile_seconds = seconds;
        Ok(seconds)
    }
}

/// How many materials [`SceneSession::compile_all`] lowers side by side before grouping them.
pub const LOWER_CHUNK: usize = 64;

/// The share of a frame's camera samples `--specialize hot` lets the generic programs shade
/// before it chooses what to specialize (the first tiles).
pub const HOT_SHARE: f64 = 1.0 / 32.0;

/// The share of a frame's estimated render time `--specialize hot` may spend compiling:
/// its compiles take a core from the render threads, and a short render does not shade
/// enough samples per material to pay for them.
pub const HOT_BUDGET: f64 = 1.0 / 16.0;

/// Whether `--specialize hot` may compile one more material, having spent `compiling`
/// seconds on `compiled` so far, `elapsed` seconds into a frame of which `rows.0` pixel rows
/// of `rows.1` are finished: if the compiles, with one more of their mean cost, stay within
/// [`HOT_BUDGET`] of the frame's time extrapolated from the rows (they lag the tiles in
/// progress a little, so the estimate errs long). The first compile is always allowed.
fn hot_budget_allows(compiling: f64, compiled: usize, elapsed: f64, rows: (u64, u64)) -> bool {
    if compiled == 0 {
        return true;
    }
    let frame = elapsed * rows.1 as f64 / rows.0.max(1) as f64;
    compiling * (1.0 + 1.0 / compiled as f64) <= HOT_BUDGET * frame
}

/// A frame in progress, as [`Prepared::specialize_hot`] sees it.
struct Frame {
    /// Camera samples in the frame.
    samples: u64,
    /// Pixel rows in the frame.
    rows: u64,
    /// Pixel rows finished.
    rows_done: std::sync::atomic::AtomicU64,
    /// Set when the render has ended.
    done: std::sync::atomic::AtomicBool,
    /// When the render started.
    start: Instant,
}

/// Seconds spent preparing a renderer beyond compiling.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct PrepareSeconds {
    /// Building the BVH.
    pub bvh: f64,
    /// Solving radiosity.
    pub radiosity: f64,
}

impl Renderer {
    /// A renderer for `scene` whose material `i` runs `programs[i]`: the textures the
    /// programs name are loaded (a missing or undecodable one is an error naming the file),
    /// the BVH is built, and radiosity is solved if a program reads it, each checked against
    /// the scene's memory budget first.
    ///
    /// # Panics
    ///
    /// If there is not one program per material of the scene.
    pub fn from_programs(
        mut scene: Scene,
        programs: Vec<VerifiedProgram>,
    ) -> Result<Renderer, SceneError> {
        assert_eq!(
            programs.len(),
            scene.materials.len(),
            "one program per scene material"
        );
        let mut textures = TextureSet::default();
        let mut materials = Vec::with_capacity(programs.len());
        for (spec, program) in scene.materials.iter().zip(programs) {
            let memory = &mut scene.limits.memory;
            materials.push(material(spec, program, &mut textures, &scene.dir, memory)?);
        }
        let geometry = build_bvh(&mut scene)?;
        let (centre, radius) = geometry.bounds();
        let mut renderer = Renderer {
            prepare_seconds: PrepareSeconds {
                bvh: geometry.build_time.as_secs_f64(),
                radiosity: 0.0,
            },
            far: 4.0 * (radius + centre.abs().max_element()) + 1.0,
            environment: crate::lights::environment_radiance(&scene.lights),
            sampler: scene.settings.sampler,
            light_sampling: scene.settings.light_sampling,
            scene,
            geometry,
            materials,
            textures,
            radiosity: None,
            light_tree: None,
            packet_width: poxel_vm::DEFAULT_WIDTH,
            dynamic: true,
        };
        renderer.solve_radiosity_if_read()?;
        renderer.build_light_tree_if_used()?;
        Ok(renderer)
    }

    /// Replaces the program of material `material` (loading the textures it names that are
    /// not loaded yet, and solving radiosity if it reads it and nothing did before).
    pub fn set_program(
        &mut self,
        material: usize,
        program: VerifiedProgram,
    ) -> Result<(), SceneError> {
        let spec = &self.scene.materials[material];
        let memory = &mut self.scene.limits.memory;
        self.materials[material] =
            self::material(spec, program, &mut self.textures, &self.scene.dir, memory)?;
        self.solve_radiosity_if_read()?;
        self.build_light_tree_if_used()
    }

    /// Builds the light hierarchy if some program draws lights from it and it is not built
    /// yet, its memory held first.
    fn build_light_tree_if_used(&mut self) -> Result<(), SceneError> {
        let used = self
            .materials
            .iter()
            .any(|m| m.services.contains(Services::LIGHT_SELECTION));
        if !used || self.light_tree.is_some() {
            return Ok(());
        }
        let scene = &mut self.scene;
        let tree = crate::light_tree::LightTree::build(
            &scene.lights,
            &mut scene.limits.memory,
            &scene.path,
        )?;
        self.light_tree = Some(tree);
        Ok(())
    }

    /// Solves radiosity if some program reads it and it is not solved yet, its memory and
    /// worst-case time checked first. A solution that did not converge adds a warning to
    /// [`Scene::warnings`].
    fn solve_radiosity_if_read(&mut self) -> Result<(), SceneError> {
        let read = self
            .materials
            .iter()
            .any(|m| m.services.contains(Services::RADIOSITY));
        if !read || self.radiosity.is_some() {
            return Ok(());
        }
        let start = Instant::now();
        let scene = &mut self.scene;
        let (working, kept) = budget::radiosity_bytes(scene.triangles.len() as u64);
        let what = "the radiosity patches";
        scene.limits.memory.check(&scene.path, what, working)?;
        scene.limits.memory.hold(&scene.path, what, kept)?;
        budget::check_radiosity_time(scene)?;
        let solution = radiosity::Solution::solve(scene, &self.geometry)?;
        if let Some(w) =
            unconverged_warning(&scene.path, &solution, scene.settings.radiosity.max_rays)
        {
            scene.warnings.push(w);
        }
        self.radiosity = Some(solution);
        self.prepare_seconds.radiosity += start.elapsed().as_secs_f64();
        Ok(())
    }
}

/// The warning for a radiosity solution that stopped before its tolerance (`max_rays` as the
/// scene set it), if it did.
fn unconverged_warning(path: &Path, s: &radiosity::Solution, max_rays: u64) -> Option<String> {
    let limit = match s.stop {
        radiosity::Stop::Converged => return None,
        radiosity::Stop::MaxRays => {
            format!("`render.radiosity.max_rays` ({max_rays}) was spent; raise it or the tolerance")
        }
        radiosity::Stop::MaxShots => {
            "the solver takes no more shots for this many patches; raise the tolerance".into()
        }
    };
    Some(format!(
        "{}: radiosity did not converge: {:.4} of the emitted power is still unshot (missing \
         from the image), above `render.radiosity.tolerance` = {}, after {} shot(s): {limit}",
        path.display(),
        s.residual,
        s.tolerance,
        s.shots,
    ))
}

/// Material `spec` running `program`, with the textures it names in `textures` (loaded the
/// first time, relative to `scene_dir`, within `memory`).
fn material(
    spec: &MaterialSpec,
    program: VerifiedProgram,
    textures: &mut TextureSet,
    scene_dir: &Path,
    memory: &mut MemoryBudget,
) -> Result<Material, SceneError> {
    let slots = (program.program().textures.iter())
        .map(|name| textures.slot(scene_dir, name, memory))
        .collect::<Result<_, _>>()?;
    Ok(Material::new(
        spec.name.clone(),
        program,
        spec.fields.clone(),
        slots,
    ))
}

/// The BVH of the scene's triangles, its memory checked (while it is built) and held (what it
/// keeps) first.
fn build_bvh(scene: &mut Scene) -> Result<Geometry, SceneError> {
    let triangles = scene.triangles.len() as u64;
    let what = format!("the BVH of {} triangles", scene::Count(triangles));
    let memory = &mut scene.limits.memory;
    memory.check(
        &scene.path,
        &what,
        triangles.saturating_mul(geometry::BUILD_BYTES_PER_TRIANGLE),
    )?;
    memory.hold(
        &scene.path,
        &what,
        triangles.saturating_mul(geometry::BYTES_PER_TRIANGLE),
    )?;
    Ok(Geometry::build(&scene.triangles))
}

#[cfg(test)]
mod tests {
    use super::{hot_budget_allows, HOT_BUDGET};

    #[test]
    fn hot_compiles_stay_within_their_share_of_the_frame() {
        // The first compile, whatever the frame.
        assert!(hot_budget_allows(0.0, 0, 0.001, (1, 1000)));
        // A frame extrapolated to 10 s allows 10·HOT_BUDGET s of compiles, one more of their
        // mean (2 ms) at a time.
        let budget = 10.0 * HOT_BUDGET;
        let n = (budget / 0.002) as usize;
        assert!(hot_budget_allows(
            0.002 * (n - 1) as f64,
            n - 1,
            1.0,
            (10, 100)
        ));
        assert!(!hot_budget_allows(
            0.002 * (n + 1) as f64,
            n + 1,
            1.0,
            (10, 100)
        ));
        // A short frame: 0.1 s allows 0.1·HOT_BUDGET s, about three compiles of 2 ms.
        assert!(!hot_budget_allows(0.01, 5, 0.05, (50, 100)));
    }
}
