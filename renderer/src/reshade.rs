//! Re-shading by data specialization (Guenter, Knoblock & Ruf): `poxel render SCENE --vary
//! MATERIAL.PARAM=v1,v2,…` renders one frame per value of one material parameter.
//!
//! The optimizer splits the material's program on the parameter
//! ([`poxel_optimizer::split_on_param`]): the *invariant* part (light samples, shadow rays,
//! textures — everything that does not depend on the parameter) runs once per camera sample
//! during the first frame, inside an ordinary render (so with the real host), and the renderer
//! records, per sample, the cache fields it computed plus the other fields the *variant* part
//! reads. Samples of other materials keep their final radiance. Each frame then runs only the
//! variant part over the recorded packets — no ray is traced, no host service is called — and
//! accumulates the film exactly as [`Renderer::render`] does (same samples, same order, same
//! weights), so frame `v` is bit-identical to a full render with the override `PARAM = v`
//! (tested in `tests/reshade.rs`).
//!
//! Scope: only camera-ray hits are re-shaded. When the varied material could also be seen
//! through secondary rays (some material calls `trace()`), when a camera ray of the first frame
//! meets a partly transparent surface, or when the variant part still needs host services,
//! the frames are instead rendered in full, one per value, and [`Method::FullRenders`] says
//! why. A frame whose value makes the varied material itself partly transparent is rendered
//! in full (listed in `full_frames` of [`Method::Reshaded`]).

use crate::camera::Camera;
use crate::error::SceneError;
use crate::film::Film;
use crate::frame::pool::in_pool;
use crate::frame::samples::{accumulate, mean};
use crate::frame::tiles::tile_rects;
use crate::frame::RenderOptions;
use crate::material::Material;
use crate::prepare::{CompileOptions, Compiled, Prepared, SceneSession};
use crate::renderer::Renderer;
use crate::scene::{check_number, Scene};
use crate::shading::capture::{Capture, CapturePlan, CapturedPacket};
use crate::shading::{per_material, read_colour, Worker};
use glam::Vec3;
use poxel_compiler::Value;
use poxel_vm::{FieldSlot, Host, Packet, Reg, Services, VerifiedProgram, Vm};
use rayon::prelude::*;
use std::cell::Cell;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

/// One rendered frame of a varied parameter.
pub struct Frame {
    /// The parameter's value.
    pub value: Value,
    /// The image.
    pub film: Film,
    /// Wall-clock seconds for this frame (the first one includes the shared work: tracing
    /// every camera ray and running the invariant part).
    pub seconds: f64,
    /// How it was made.
    pub kind: FrameKind,
    /// The samples whose result was NaN or infinite (counted as black), per material, as a
    /// plain render counts them
    /// ([`Stats::nonfinite_materials`](crate::frame::Stats::nonfinite_materials)): for a re-shaded frame,
    /// those of the other materials in the first frame (whose results every frame reuses)
    /// and those of the varied material at this value.
    pub nonfinite: BTreeMap<String, u64>,
}

/// How one frame was made.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum FrameKind {
    /// Re-shaded: the variant part over the recorded samples (for the first frame, after the
    /// invariant part ran in an ordinary render).
    Reshaded,
    /// An ordinary full render with the value as an override.
    Full,
}

/// Receives what [`render_varying_into`] makes, as it makes it.
pub trait FrameSink {
    /// Every input file of the render ([`Scene::inputs`] with what compiling read), once
    /// known: after compiling, before anything is rendered. An error stops the render.
    fn inputs(&mut self, inputs: &[PathBuf]) -> Result<(), SceneError>;
    /// Warnings compiling and preparing the renderer added to the scene's (those of loading
    /// are in [`Scene::warnings`] already), as they arise: the compiler's (a shader file
    /// shadowing a std shader, [`SceneSession::warnings`]), a radiosity solution that did not
    /// converge.
    fn warnings(&mut self, warnings: &[String]);
    /// How the frames will be made, before the first one (`full_frames` still empty).
    fn method(&mut self, method: &Method);
    /// Frame `index`, as soon as it is made. An error stops the frames after it.
    fn frame(&mut self, index: usize, frame: Frame) -> Result<(), SceneError>;
}

/// How the frames were made.
#[derive(Clone, Debug, PartialEq)]
pub enum Method {
    /// Data specialization: the invariant part ran once, each frame ran the variant part.
    Reshaded {
        /// Cache fields per sample of the varied material.
        cache_fields: usize,
        /// VM instructions of the invariant part.
        invariant_ops: usize,
        /// VM instructions of the variant part.
        variant_ops: usize,
        /// Camera samples of the varied material (re-shaded per frame).
        samples: u64,
        /// Frames (indices) rendered in full instead, because the varied material came out
        /// partly transparent at their value.
        full_frames: Vec<usize>,
    },
    /// One full render per value, for the reason given.
    FullRenders {
        /// Why the scene could not be re-shaded.
        reason: FullRenderReason,
    },
}

/// Why the frames of a `--vary` are rendered in full instead of re-shaded.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FullRenderReason {
    /// This material traces secondary rays, in which the varied material may be seen.
    Traces(String),
    /// The part of the program that depends on the parameter calls host services.
    VariantCallsServices,
    /// A camera ray met a partly transparent surface, behind which the varied material may
    /// be seen.
    Transparency,
    /// AOVs are asked for: the first frame records the image's samples only, not the first
    /// hits a frame's AOVs need (the albedo and normal may depend on the parameter).
    Aovs,
}

impl std::fmt::Display for FullRenderReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FullRenderReason::Traces(material) => write!(
                f,
                "material `{material}` traces secondary rays, in which the varied material may \
                 be seen"
            ),
            FullRenderReason::VariantCallsServices => f.write_str(
                "the part of the program that depends on the parameter calls host services \
                 (lights, shadows, textures or rays)",
            ),
            FullRenderReason::Transparency => f.write_str(
                "a camera ray met a partly transparent surface, behind which the varied \
                 material may be seen",
            ),
            FullRenderReason::Aovs => {
                f.write_str("AOVs are asked for, and re-shading records the image's samples only")
            }
        }
    }
}

/// The result of [`render_varying`].
pub struct Varied {
    /// One frame per value, in the order given.
    pub frames: Vec<Frame>,
    /// How they were made.
    pub method: Method,
    /// Warnings preparing the renderer added to the scene's ([`FrameSink::warnings`]).
    pub warnings: Vec<String>,
}

/// Parses the values of `--vary MATERIAL.PARAM=v1,v2,…`: each is a number (a float, or an
/// integer without a decimal point) or three numbers `r:g:b` (a colour or vector), within the
/// range a scene's `params` take ([`check_number`]).
pub fn parse_values(text: &str) -> Result<Vec<Value>, String> {
    let number = |s: &str| -> Result<f32, String> {
        let x = (s.trim().parse::<f32>()).map_err(|_| format!("`{s}` is not a number"))?;
        check_number(x).map_err(|m| format!("`{s}`: {m}"))
    };
    let mut out = Vec::new();
    for item in text.split(',') {
        let item = item.trim();
        let parts: Vec<&str> = item.split(':').collect();
        out.push(match parts.as_slice() {
            [one] if !one.contains(['.', 'e', 'E']) && one.parse::<i32>().is_ok() => {
                Value::Int(one.parse().expect("checked"))
            }
            [one] => Value::Float(number(one)?),
            [r, g, b] => Value::Vec3([number(r)?, number(g)?, number(b)?]),
            _ => return Err(format!("`{item}`: expected a number or r:g:b")),
        });
    }
    if out.is_empty() {
        return Err("no values".into());
    }
    Ok(out)
}

/// Renders `scene` once per value of parameter `param` of the material named `material`,
/// compiling with `options` (the split uses at least `-O2` and the scene's light count), and
/// returns every frame. See the module documentation for when frames are re-shaded and when
/// they are full renders. `opts.tile` is not supported.
pub fn render_varying(
    scene: Scene,
    options: &CompileOptions,
    material: &str,
    param: &str,
    values: &[Value],
    opts: &RenderOptions,
) -> Result<Varied, SceneError> {
    #[derive(Default)]
    struct Collect {
        frames: Vec<Frame>,
        warnings: Vec<String>,
    }
    impl FrameSink for Collect {
        fn inputs(&mut self, _: &[PathBuf]) -> Result<(), SceneError> {
            Ok(())
        }
        fn warnings(&mut self, warnings: &[String]) {
            self.warnings.extend_from_slice(warnings);
        }
        fn method(&mut self, _: &Method) {}
        fn frame(&mut self, _: usize, frame: Frame) -> Result<(), SceneError> {
            self.frames.push(frame);
            Ok(())
        }
    }
    let mut collect = Collect::default();
    let method = render_varying_into(scene, options, material, param, values, opts, &mut collect)?;
    Ok(Varied {
        frames: collect.frames,
        method,
        warnings: collect.warnings,
    })
}

/// As [`render_varying`], handing each frame to `sink` as soon as it is made (so memory holds
/// one frame, and a failure later loses none already delivered). Returns how the frames were
/// made. One renderer serves every frame: a frame rendered in full recompiles only the varied
/// material.
pub fn render_varying_into(
    mut scene: Scene,
    options: &CompileOptions,
    material: &str,
    param: &str,
    values: &[Value],
    opts: &RenderOptions,
    sink: &mut dyn FrameSink,
) -> Result<Method, SceneError> {
    if opts.tile.is_some() {
        return Err(SceneError::invalid(
            &scene.path,
            "--vary",
            "--vary renders whole frames; it cannot be combined with --tile",
        ));
    }
    let mi = material_index(&scene, material)?;
    let loaded_warnings = scene.warnings.len();
    let session = SceneSession::new(&scene)?;
    let split = session.split(mi, &scene.materials[mi], param, values, options)?;
    // The first frame's programs: the material at the first value.
    scene.materials[mi].set_override(param, split.values[0].clone());
    let mut compiled = Compiled::with_session(scene, session, options.clone())?;
    sink.inputs(&compiled.scene.inputs)?;
    let frames = Frames {
        material: mi,
        param,
        values: &split.values,
        opts,
        warnings_reported: Cell::new(loaded_warnings),
    };
    if let Some(reason) = full_render_reason(&compiled.scene, &compiled.programs, &split.variant) {
        let mut prepared = compiled.assemble()?;
        frames.report_warnings(&prepared, sink);
        check_vary_memory(&prepared.renderer, opts, None)?;
        return frames.render_in_full(&mut prepared, reason, sink);
    }
    let start = Instant::now();
    compiled.programs[mi] = split.invariant;
    let mut prepared = compiled.assemble()?;
    frames.report_warnings(&prepared, sink);
    let reshading = Reshading::new(
        &prepared.renderer,
        mi,
        split.variant,
        &split.cache_fields,
        &split.varying_field,
    );
    check_vary_memory(&prepared.renderer, opts, Some(reshading.plan.inputs.len()))?;
    let cache = prepared.renderer.record_frame(&reshading.plan, opts)?;
    if cache.transparent {
        return frames.render_in_full(&mut prepared, FullRenderReason::Transparency, sink);
    }
    frames.reshade(&mut prepared, &reshading, &cache, start, sink)
}

/// The index of the material named `name`, or an error listing the scene's materials.
fn material_index(scene: &Scene, name: &str) -> Result<usize, SceneError> {
    scene
        .materials
        .iter()
        .position(|m| m.name == name)
        .ok_or_else(|| {
            let names: Vec<&str> = scene.materials.iter().map(|m| m.name.as_str()).collect();
            SceneError::invalid(
                &scene.path,
                "--vary",
                format!(
                    "the scene has no material `{name}` (it has: {})",
                    names.join(", ")
                ),
            )
        })
}

/// Why the frames must be full renders (`None`: they can be re-shaded).
fn full_render_reason(
    scene: &Scene,
    programs: &[VerifiedProgram],
    variant: &VerifiedProgram,
) -> Option<FullRenderReason> {
    if !scene.settings.aovs.is_empty() {
        return Some(FullRenderReason::Aovs);
    }
    for (spec, p) in scene.materials.iter().zip(programs) {
        if p.program().services().contains(Services::TRACE) {
            return Some(FullRenderReason::Traces(spec.name.clone()));
        }
    }
    (variant.program().services() != Services::NONE)
        .then_some(FullRenderReason::VariantCallsServices)
}

/// Checks the memory `--vary` holds beyond what one render holds (which the renderer checks):
/// the film of the frame being made (12 bytes per pixel and 4 per AOV value; each frame is
/// handed to the sink as soon as it is made) and, when re-shading with a variant part
/// reading `inputs` registers, the first frame's cache: per camera sample its radiance (12
/// bytes) and, for the samples of the varied material (at most all of them), the variant's
/// inputs and the sample's index. Every frame shares the renderer's triangles, BVH and
/// textures.
fn check_vary_memory(
    renderer: &Renderer,
    opts: &RenderOptions,
    inputs: Option<usize>,
) -> Result<(), SceneError> {
    let (w, h, spp) = renderer.frame_settings(opts);
    let pixels = w as u64 * h as u64;
    let samples = pixels * spp as u64;
    let film = pixels * (12 + 4 * renderer.aovs.components() as u64);
    let cache = inputs.map_or(0, |n| samples * (12 + 4 + 4 * n as u64));
    let scene = &renderer.scene;
    scene.limits.memory.check(
        &scene.path,
        &format!("--vary: a frame of {w}x{h} and the cache of {samples} camera samples"),
        film.saturating_add(cache),
    )
}

/// The frames of one `--vary`: parameter `param` of material `material` at each of `values`.
struct Frames<'a> {
    material: usize,
    param: &'a str,
    values: &'a [Value],
    opts: &'a RenderOptions,
    /// How many of the scene's warnings the sink has.
    warnings_reported: Cell<usize>,
}

impl Frames<'_> {
    /// Hands `sink` the scene's warnings it does not have yet.
    fn report_warnings(&self, prepared: &Prepared, sink: &mut dyn FrameSink) {
        let warnings = &prepared.renderer.scene.warnings;
        let new = warnings
            .get(self.warnings_reported.get()..)
            .unwrap_or_default();
        if !new.is_empty() {
            sink.warnings(new);
        }
        self.warnings_reported.set(warnings.len());
    }

    /// Every frame rendered in full, for `reason`.
    fn render_in_full(
        &self,
        prepared: &mut Prepared,
        reason: FullRenderReason,
        sink: &mut dyn FrameSink,
    ) -> Result<Method, SceneError> {
        let method = Method::FullRenders { reason };
        sink.method(&method);
        for (k, v) in self.values.iter().enumerate() {
            let frame = self.full_frame(prepared, v)?;
            self.report_warnings(prepared, sink);
            sink.frame(k, frame)?;
        }
        Ok(method)
    }

    /// The frame for `value`, rendered in full: the material recompiled with the value, the
    /// rest of the renderer as it is.
    fn full_frame(&self, prepared: &mut Prepared, value: &Value) -> Result<Frame, SceneError> {
        let start = Instant::now();
        prepared.set_param(self.material, self.param, value.clone())?;
        let (film, stats) = prepared.renderer.render(self.opts)?;
        Ok(Frame {
            value: value.clone(),
            film,
            seconds: start.elapsed().as_secs_f64(),
            kind: FrameKind::Full,
            nonfinite: stats.nonfinite_materials,
        })
    }

    /// Every frame re-shaded from `cache` (the first frame's work began at `start`), but
    /// those at which the material comes out partly transparent, which are rendered in full.
    fn reshade(
        &self,
        prepared: &mut Prepared,
        reshading: &Reshading,
        cache: &FrameCache,
        start: Instant,
        sink: &mut dyn FrameSink,
    ) -> Result<Method, SceneError> {
        let samples = cache
            .tiles
            .iter()
            .flat_map(|t| &t.batches)
            .flat_map(|b| &b.packets)
            .map(|p| p.rays.len() as u64)
            .sum();
        let mut method = Method::Reshaded {
            cache_fields: reshading.cache_fields,
            invariant_ops: reshading.invariant_ops,
            variant_ops: reshading.plan.variant.program.program().code.len(),
            samples,
            full_frames: Vec::new(),
        };
        sink.method(&method);
        let mut frame_start = start;
        for (k, v) in self.values.iter().enumerate() {
            let frame = match reshading.frame(cache, v, self.opts)? {
                Some((film, varied_nonfinite)) => {
                    let mut counts = cache.nonfinite.clone();
                    counts[self.material] = varied_nonfinite;
                    Frame {
                        value: v.clone(),
                        film,
                        seconds: frame_start.elapsed().as_secs_f64(),
                        kind: FrameKind::Reshaded,
                        nonfinite: per_material(&prepared.renderer.materials, &counts),
                    }
                }
                None => {
                    // The varied material itself is partly transparent at this value: what
                    // lies behind it was never traced, so this frame is rendered in full.
                    if let Method::Reshaded { full_frames, .. } = &mut method {
                        full_frames.push(k);
                    }
                    let frame = self.full_frame(prepared, v)?;
                    self.report_warnings(prepared, sink);
                    frame
                }
            };
            sink.frame(k, frame)?;
            frame_start = Instant::now();
        }
        Ok(method)
    }
}

/// What the first frame recorded: per tile, per batch of samples, the radiance of every
/// sample (final for other materials) and the recorded packets of the varied material.
struct FrameCache {
    width: u32,
    height: u32,
    spp: u32,
    tiles: Vec<TileCache>,
    /// Some camera ray met a partly transparent surface.
    transparent: bool,
    /// Non-finite results per material in the first frame.
    nonfinite: Vec<u64>,
}

struct TileCache {
    rect: (u32, u32, u32, u32),
    batches: Vec<BatchCache>,
}

struct BatchCache {
    radiance: Vec<Vec3>,
    packets: Vec<CapturedPacket>,
}

impl Renderer {
    /// The first frame's shared work: every camera ray traced and shaded as
    /// [`Renderer::render`] does (the varied material running its invariant part), recording
    /// what `plan` asks for.
    fn record_frame(
        &self,
        plan: &Arc<CapturePlan>,
        opts: &RenderOptions,
    ) -> Result<FrameCache, SceneError> {
        let frame = self.plan(opts)?;
        let (width, height, spp) = (frame.width, frame.height, frame.spp);
        let camera = self.scene.camera.with_size(width, height);
        let rects = tile_rects(width, (0, height));
        let work = || {
            rects
                .par_iter()
                .map_init(Worker::default, |worker, &rect| {
                    let before = worker.stats.nonfinite.clone();
                    let (batches, transparent) = self.record_tile(worker, plan, &camera, spp, rect);
                    let mut nonfinite = worker.stats.nonfinite.clone();
                    for (n, b) in nonfinite.iter_mut().zip(&before) {
                        *n -= b;
                    }
                    (TileCache { rect, batches }, transparent, nonfinite)
                })
                .collect::<Vec<_>>()
        };
        let bad = |m: String| SceneError::invalid(&self.scene.path, "render options", m);
        let results = in_pool(opts.threads, work).map_err(bad)?;
        let mut nonfinite = vec![0; self.materials.len()];
        for (_, _, counts) in &results {
            for (n, c) in nonfinite.iter_mut().zip(counts) {
                *n += c;
            }
        }
        let transparent = results.iter().any(|(_, t, _)| *t);
        Ok(FrameCache {
            width,
            height,
            spp,
            tiles: results.into_iter().map(|(t, ..)| t).collect(),
            transparent,
            nonfinite,
        })
    }

    /// As `Renderer::render_tile` (the same batches, the same sample order), keeping each
    /// batch's radiance and recorded packets instead of summing them; and whether a camera ray
    /// met a partly transparent surface.
    fn record_tile(
        &self,
        worker: &mut Worker,
        plan: &Arc<CapturePlan>,
        camera: &Camera,
        spp: u32,
        rect: (u32, u32, u32, u32),
    ) -> (Vec<BatchCache>, bool) {
        let mut transparent = false;
        let mut batches = Vec::new();
        worker.capture = Some(Capture::new(plan.clone()));
        self.shade_tile(worker, camera, spp, rect, |worker, radiance| {
            let capture = worker.capture.replace(Capture::new(plan.clone()));
            let capture = capture.expect("shade_rays keeps the capture");
            transparent |= capture.transparent;
            batches.push(BatchCache {
                radiance: radiance.to_vec(),
                packets: capture.packets,
            });
        });
        worker.capture = None;
        (batches, transparent)
    }
}

/// The variant part needs no host service (checked before re-shading).
struct NoServices;
impl Host for NoServices {}

/// What re-shading a split material needs: what to record in the first frame, and where the
/// variant part reads the parameter and writes its results.
struct Reshading {
    /// What the first frame records.
    plan: Arc<CapturePlan>,
    /// The variant part's field holding the parameter.
    varying: Option<FieldSlot>,
    /// The variant part's `C` and `opacity`, where it writes them.
    c_out: Option<Reg>,
    opacity_out: Option<Reg>,
    /// Cache fields per sample.
    cache_fields: usize,
    /// VM instructions of the invariant part.
    invariant_ops: usize,
    /// The renderer's packet width and dynamic optimization.
    width: usize,
    dynamic: bool,
}

impl Reshading {
    /// Re-shading material `material` of `renderer`, which runs the invariant part of its
    /// split, with the split's `variant` part, its `cache_fields` and its `varying_field`.
    fn new(
        renderer: &Renderer,
        material: usize,
        variant: VerifiedProgram,
        cache_fields: &[String],
        varying_field: &str,
    ) -> Reshading {
        let invariant = &renderer.materials[material].program;
        let field = |p: &VerifiedProgram, name: &str| p.program().field(name).cloned();
        let mut copies = Vec::new();
        for name in cache_fields {
            if let (Some(from), Some(to)) = (field(invariant, name), field(&variant, name)) {
                for c in 0..to.ty.components() as u16 {
                    copies.push((Reg(from.reg.0 + c), Reg(to.reg.0 + c)));
                }
            }
        }
        let inputs: Vec<Reg> = variant
            .program()
            .fields
            .iter()
            .filter(|f| f.read && f.name != varying_field)
            .flat_map(|f| (0..f.ty.components() as u16).map(move |c| Reg(f.reg.0 + c)))
            .collect();
        let written = |name: &str| field(&variant, name).filter(|f| f.written).map(|f| f.reg);
        let spec = &renderer.scene.materials[material];
        Reshading {
            varying: field(&variant, varying_field),
            c_out: written("C"),
            opacity_out: written("opacity"),
            cache_fields: cache_fields.len(),
            invariant_ops: invariant.program().code.len(),
            width: renderer.packet_width,
            dynamic: renderer.dynamic,
            plan: Arc::new(CapturePlan {
                material,
                variant: Material::new(spec.name.clone(), variant, spec.fields.clone(), Vec::new()),
                copies,
                inputs,
            }),
        }
    }

    /// The variant program.
    fn program(&self) -> &VerifiedProgram {
        &self.plan.variant.program
    }

    /// The frame for `value`: the variant part over every recorded packet, then the film
    /// accumulated as `Renderer::render_tile` does, with the varied material's non-finite
    /// results. `None` if some sample of the varied material came out partly transparent (the
    /// ordinary path would trace behind it).
    fn frame(
        &self,
        cache: &FrameCache,
        value: &Value,
        opts: &RenderOptions,
    ) -> Result<Option<(Film, u64)>, SceneError> {
        let components = value.components();
        let work = || {
            cache
                .tiles
                .par_iter()
                .map_init(
                    || {
                        let mut vm = Vm::default();
                        vm.set_dynamic(self.dynamic);
                        let packet = Packet::new(self.program(), self.width)
                            .expect("packet width is checked");
                        (vm, packet)
                    },
                    |(vm, packet), tile| self.tile(vm, packet, tile, cache.spp, &components),
                )
                .collect::<Vec<_>>()
        };
        let pixels = in_pool(opts.threads, work)
            .map_err(|m| SceneError::invalid("--vary", "render options", m))?;
        let Some(tiles) = pixels.into_iter().collect::<Option<Vec<_>>>() else {
            return Ok(None);
        };
        let nonfinite = tiles.iter().map(|(_, n)| n).sum();
        let mut film = Film::new(cache.width, cache.height, 0, cache.height);
        for (tile, (pixels, _)) in cache.tiles.iter().zip(&tiles) {
            let (x0, y0, x1, y1) = tile.rect;
            let mut k = 0;
            for y in y0..y1 {
                for x in x0..x1 {
                    film.set(x, y, pixels[k]);
                    k += 1;
                }
            }
        }
        Ok(Some((film, nonfinite)))
    }

    /// The tile's pixels and the non-finite results of its varied samples, or `None` if a
    /// varied sample came out partly transparent.
    fn tile(
        &self,
        vm: &mut Vm,
        packet: &mut Packet,
        tile: &TileCache,
        spp: u32,
        value: &[f32],
    ) -> Option<(Vec<Vec3>, u64)> {
        let (x0, y0, x1, y1) = tile.rect;
        let npix = ((x1 - x0) * (y1 - y0)) as usize;
        let mut acc = vec![Vec3::ZERO; npix];
        let mut radiance = Vec::new();
        let mut nonfinite = 0;
        for batch in &tile.batches {
            radiance.clear();
            radiance.extend_from_slice(&batch.radiance);
            for recorded in &batch.packets {
                nonfinite += self.run(vm, packet, recorded, value, &mut radiance)?;
            }
            accumulate(&mut acc, &radiance);
        }
        Some((mean(&acc, spp), nonfinite))
    }

    /// Runs the variant part over one recorded packet at the parameter `value`, writing each
    /// lane's radiance into `radiance`: how many lanes' results were not finite (black), or
    /// `None` if a lane came out partly transparent.
    fn run(
        &self,
        vm: &mut Vm,
        packet: &mut Packet,
        recorded: &CapturedPacket,
        value: &[f32],
        radiance: &mut [Vec3],
    ) -> Option<u64> {
        let program = self.program();
        let n = recorded.rays.len();
        packet.bind(program);
        packet.set_len(n).expect("recorded packets fit the width");
        for (k, &r) in self.plan.inputs.iter().enumerate() {
            packet.lanes_mut(r)[..n].copy_from_slice(&recorded.values[k * n..(k + 1) * n]);
        }
        if let Some(slot) = &self.varying {
            for lane in 0..n {
                packet.set(slot, lane, value);
            }
        }
        vm.run(program, packet, &mut NoServices);
        let mut nonfinite = 0;
        for (lane, &ri) in recorded.rays.iter().enumerate() {
            let c = read_colour(packet, self.c_out, lane);
            // As the ordinary path: a NaN or infinite result counts as black.
            radiance[ri as usize] = if c.is_finite() {
                c
            } else {
                nonfinite += 1;
                Vec3::ZERO
            };
            // NaN opacity counts as opaque, as in the ordinary path.
            if self
                .opacity_out
                .is_some_and(|r| packet.lanes(r)[lane] < 1.0)
            {
                return None;
            }
        }
        Some(nonfinite)
    }
}
