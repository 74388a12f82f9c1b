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
use crate::film::Film;
use crate::material::{compile_material_with, session_for};
use crate::render::{in_pool, RenderOptions, RAYS_PER_BATCH, TILE};
use crate::sampling::{stratified, Rng};
use crate::scene::Scene;
use crate::shade::{Capture, CapturedPacket, Material, RayQuery, Worker};
use crate::{Renderer, SceneError};
use glam::Vec3;
use poxel_compiler::Value;
use poxel_optimizer::{Facts, Level, Options, SplitError};
use poxel_vm::{FieldSlot, Host, Packet, Reg, Services, VerifiedProgram, Vm};
use rayon::prelude::*;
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
        reason: String,
    },
}

/// The result of [`render_varying`].
pub struct Varied {
    /// One frame per value, in the order given.
    pub frames: Vec<Frame>,
    /// How they were made.
    pub method: Method,
}

/// Parses the values of `--vary MATERIAL.PARAM=v1,v2,…`: each is a number (a float, or an
/// integer without a decimal point) or three numbers `r:g:b` (a colour or vector).
pub fn parse_values(text: &str) -> Result<Vec<Value>, String> {
    let number = |s: &str| -> Result<f32, String> {
        s.trim()
            .parse::<f32>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("`{s}` is not a finite number"))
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

/// `scene` with the parameter override `param = value` on material `material` (replacing an
/// override the scene has).
pub fn with_override(scene: &Scene, material: usize, param: &str, value: &Value) -> Scene {
    let mut scene = scene.clone();
    let spec = &mut scene.materials[material];
    spec.overrides.retain(|(n, _)| n != param);
    spec.overrides.push((param.to_string(), value.clone()));
    scene
}

/// Renders `scene` once per value of parameter `param` of the material named `material`,
/// compiling with `options` (the split uses at least `-O2` and the scene's light count), and
/// returns every frame. See the module documentation for when frames are re-shaded and when
/// they are full renders. `opts.tile` is not supported.
pub fn render_varying(
    scene: &Scene,
    options: &Options,
    material: &str,
    param: &str,
    values: &[Value],
    opts: &RenderOptions,
) -> Result<Varied, SceneError> {
    struct Collect(Vec<Frame>);
    impl FrameSink for Collect {
        fn inputs(&mut self, _: &[PathBuf]) -> Result<(), SceneError> {
            Ok(())
        }
        fn method(&mut self, _: &Method) {}
        fn frame(&mut self, _: usize, frame: Frame) -> Result<(), SceneError> {
            self.0.push(frame);
            Ok(())
        }
    }
    let mut frames = Collect(Vec::new());
    let method = render_varying_into(scene, options, material, param, values, opts, &mut frames)?;
    Ok(Varied {
        frames: frames.0,
        method,
    })
}

/// As [`render_varying`], handing each frame to `sink` as soon as it is made (so memory holds
/// one frame, and a failure later loses none already delivered). Returns how the frames were
/// made.
pub fn render_varying_into(
    scene: &Scene,
    options: &Options,
    material: &str,
    param: &str,
    values: &[Value],
    opts: &RenderOptions,
    sink: &mut dyn FrameSink,
) -> Result<Method, SceneError> {
    let bad = |m: String| SceneError::invalid(&scene.path, "--vary", m);
    if opts.tile.is_some() {
        return Err(bad(
            "--vary renders whole frames; it cannot be combined with --tile".into(),
        ));
    }
    let mi = scene
        .materials
        .iter()
        .position(|m| m.name == material)
        .ok_or_else(|| {
            let names: Vec<&str> = scene.materials.iter().map(|m| m.name.as_str()).collect();
            bad(format!(
                "the scene has no material `{material}` (it has: {})",
                names.join(", ")
            ))
        })?;
    let (session, names) = session_for(scene)?;
    let light_count = scene.lights.len() as u32;
    let split_options = Options {
        facts: Facts {
            light_count: Some(light_count),
            services: Some(Services(
                Services::ALL.iter().fold(0, |acc, (s, _)| acc | s.0),
            )),
            outputs: Some(vec!["C".into(), "opacity".into()]),
            // Narrowed shadow rays would depend on the varied parameter (through the value
            // the lit branch stores), moving every ray into the per-frame part.
            costly_visibility: false,
        },
        level: options.level.max(Level::O2),
        ..options.clone()
    };
    let spec = &scene.materials[mi];
    let overrides = &spec.overrides;
    let split_error = |e: SplitError| SceneError::Material {
        material: material.to_string(),
        message: match e {
            SplitError::NoField(_) => format!(
                "cannot vary `{param}`: it is not a parameter of a top-level shader of this \
                 material, or it has no effect on the program"
            ),
            e => format!("cannot vary `{param}`: {e}"),
        },
    };
    // A plain number given for a colour or vector parameter means a grey / uniform vector.
    let mut values = values.to_vec();
    let split = match poxel_optimizer::split_on_param(
        &session,
        &names[mi],
        overrides,
        param,
        &values,
        &split_options,
    ) {
        Err(SplitError::Lower(msg)) if msg.contains("wrong type") => {
            let widened: Option<Vec<Value>> = values
                .iter()
                .map(|v| match v {
                    Value::Float(x) => Some(Value::Vec3([*x; 3])),
                    Value::Int(x) => Some(Value::Vec3([*x as f32; 3])),
                    _ => None,
                })
                .collect();
            match widened {
                Some(w) => {
                    values = w;
                    poxel_optimizer::split_on_param(
                        &session,
                        &names[mi],
                        overrides,
                        param,
                        &values,
                        &split_options,
                    )
                    .map_err(split_error)?
                }
                None => return Err(split_error(SplitError::Lower(msg))),
            }
        }
        r => r.map_err(split_error)?,
    };
    let compile = |s: &Scene| -> Result<Vec<VerifiedProgram>, SceneError> {
        s.materials
            .iter()
            .zip(&names)
            .map(|(spec, name)| {
                compile_material_with(&session, spec, name, options, true, light_count)
            })
            .collect()
    };
    let mut first = with_override(scene, mi, param, &values[0]);
    let mut programs = compile(&first)?;
    crate::material::add_compiled_inputs(&mut first, &session, &programs);
    sink.inputs(&first.inputs)?;
    let verified = |f: &poxel_optimizer::ir::Function, part: &str| {
        poxel_vm::verify(poxel_compiler::codegen(f)).map_err(|e| SceneError::Material {
            material: material.to_string(),
            message: format!("the {part} part of the split does not verify: {e}"),
        })
    };
    let variant = verified(&split.variant, "variant")?;
    let full_frame = |v: &Value| -> Result<Frame, SceneError> {
        let start = Instant::now();
        let s = with_override(scene, mi, param, v);
        let renderer = Renderer::from_programs(s.clone(), compile(&s)?)?;
        let (film, _) = renderer.render(opts)?;
        Ok(Frame {
            value: v.clone(),
            film,
            seconds: start.elapsed().as_secs_f64(),
            kind: FrameKind::Full,
        })
    };
    let full_renders = |reason: String, sink: &mut dyn FrameSink| -> Result<Method, SceneError> {
        let method = Method::FullRenders { reason };
        sink.method(&method);
        for (k, v) in values.iter().enumerate() {
            sink.frame(k, full_frame(v)?)?;
        }
        Ok(method)
    };
    if let Some(reason) = full_render_reason(&first, &programs, &variant) {
        check_vary_memory(scene, opts, None)?;
        return full_renders(reason, sink);
    }
    let start = Instant::now();
    let invariant = verified(&split.invariant, "invariant")?;
    let invariant_ops = invariant.program().code.len();
    let variant_ops = variant.program().code.len();
    let field = |p: &VerifiedProgram, name: &str| p.program().field(name).cloned();
    let mut copies = Vec::new();
    for name in &split.cache_fields {
        if let (Some(from), Some(to)) = (field(&invariant, name), field(&variant, name)) {
            for c in 0..to.ty.components() as u16 {
                copies.push((Reg(from.reg.0 + c), Reg(to.reg.0 + c)));
            }
        }
    }
    let varying = field(&variant, &split.varying_field);
    let inputs: Vec<Reg> = variant
        .program()
        .fields
        .iter()
        .filter(|f| f.read && f.name != split.varying_field)
        .flat_map(|f| (0..f.ty.components() as u16).map(move |c| Reg(f.reg.0 + c)))
        .collect();
    let written = |name: &str| field(&variant, name).filter(|f| f.written).map(|f| f.reg);
    let (c_out, opacity_out) = (written("C"), written("opacity"));
    let variant = Arc::new(Material::new(
        spec.name.clone(),
        variant,
        spec.fields.clone(),
        Vec::new(),
    ));
    programs[mi] = invariant;
    let renderer = Renderer::from_programs(first, programs)?;
    check_vary_memory(&renderer.scene, opts, Some(inputs.len()))?;
    let template = Capture {
        material: mi,
        variant: variant.clone(),
        copies,
        inputs: inputs.clone(),
        packets: Vec::new(),
        transparent: false,
    };
    let cache = renderer.record_frame(&template, opts)?;
    if cache.transparent {
        return full_renders(
            "a camera ray met a partly transparent surface, behind which the varied material \
             may be seen"
                .into(),
            sink,
        );
    }
    let samples = cache
        .tiles
        .iter()
        .flat_map(|t| &t.batches)
        .flat_map(|b| &b.packets)
        .map(|p| p.rays.len() as u64)
        .sum();
    let pass = VariantPass {
        program: &variant.program,
        inputs: &inputs,
        varying: varying.as_ref(),
        c_out,
        opacity_out,
        width: renderer.packet_width,
        dynamic: renderer.dynamic,
    };
    let mut method = Method::Reshaded {
        cache_fields: split.cache_fields.len(),
        invariant_ops,
        variant_ops,
        samples,
        full_frames: Vec::new(),
    };
    sink.method(&method);
    let mut frame_start = start;
    for (k, v) in values.iter().enumerate() {
        let frame = match pass.frame(&cache, v, opts)? {
            Some(film) => Frame {
                value: v.clone(),
                film,
                seconds: frame_start.elapsed().as_secs_f64(),
                kind: FrameKind::Reshaded,
            },
            None => {
                // The varied material itself is partly transparent at this value: what lies
                // behind it was never traced, so this frame is rendered in full.
                if let Method::Reshaded { full_frames, .. } = &mut method {
                    full_frames.push(k);
                }
                full_frame(v)?
            }
        };
        sink.frame(k, frame)?;
        frame_start = Instant::now();
    }
    Ok(method)
}

/// Checks the memory `--vary` holds beyond what one render holds (which the renderer checks):
/// the film of the frame being made (12 bytes per pixel; each frame is handed to the sink as
/// soon as it is made), up to three more copies of
/// the scene's triangles (the frames are rendered from copies with the parameter overridden)
/// and, when re-shading with a variant part reading `inputs` registers, the first frame's
/// cache: per camera sample its radiance (12 bytes) and, for the samples of the varied
/// material (at most all of them), the variant's inputs and the sample's index.
fn check_vary_memory(
    scene: &Scene,
    opts: &RenderOptions,
    inputs: Option<usize>,
) -> Result<(), SceneError> {
    let s = &scene.settings;
    let (w, h) = opts.size.unwrap_or((s.width, s.height));
    let pixels = w as u64 * h as u64;
    let samples = pixels * opts.spp.unwrap_or(s.spp) as u64;
    let film = pixels * 12;
    let copies = 3 * scene.triangles.len() as u64 * crate::scene::TRIANGLE_BYTES;
    let cache = inputs.map_or(0, |n| samples * (12 + 4 + 4 * n as u64));
    scene.limits.memory.check(
        &scene.path,
        &format!("--vary: a frame of {w}x{h} and the cache of {samples} camera samples"),
        film.saturating_add(copies).saturating_add(cache),
    )
}

/// Why the frames must be full renders (`None`: they can be re-shaded).
fn full_render_reason(
    scene: &Scene,
    programs: &[VerifiedProgram],
    variant: &VerifiedProgram,
) -> Option<String> {
    for (spec, p) in scene.materials.iter().zip(programs) {
        if p.program().services().contains(Services::TRACE) {
            return Some(format!(
                "material `{}` traces secondary rays, in which the varied material may be seen",
                spec.name
            ));
        }
    }
    let needs = variant.program().services();
    (needs != Services::NONE).then(|| {
        "the part of the program that depends on the parameter calls host services (lights, \
         shadows, textures or rays)"
            .to_string()
    })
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
    /// the variant part's inputs.
    fn record_frame(
        &self,
        template: &Capture,
        opts: &RenderOptions,
    ) -> Result<FrameCache, SceneError> {
        let (width, height, spp) = self.frame_settings(opts);
        let bad = |m: String| SceneError::invalid(&self.scene.path, "render options", m);
        if width == 0 || height == 0 || width > crate::scene::MAX_IMAGE_SIDE {
            return Err(bad(format!("image size {width}x{height} is out of range")));
        }
        if height > crate::scene::MAX_IMAGE_SIDE || spp == 0 || spp > crate::scene::MAX_SPP {
            return Err(bad(format!(
                "size {width}x{height} / spp {spp} out of range"
            )));
        }
        let camera = self.scene.camera.with_size(width, height);
        let mut rects = Vec::new();
        for ty in (0..height).step_by(TILE as usize) {
            for tx in (0..width).step_by(TILE as usize) {
                rects.push((tx, ty, (tx + TILE).min(width), (ty + TILE).min(height)));
            }
        }
        let work = || {
            rects
                .par_iter()
                .map_init(Worker::default, |worker, &rect| {
                    let (batches, transparent) =
                        self.record_tile(worker, template, &camera, spp, rect);
                    (TileCache { rect, batches }, transparent)
                })
                .collect::<Vec<_>>()
        };
        let results = in_pool(opts.threads, work).map_err(bad)?;
        let transparent = results.iter().any(|(_, t)| *t);
        Ok(FrameCache {
            width,
            height,
            spp,
            tiles: results.into_iter().map(|(t, _)| t).collect(),
            transparent,
        })
    }

    /// As `Renderer::render_tile` (same batches, same sample order), keeping each batch's
    /// radiance and recorded packets instead of summing them.
    fn record_tile(
        &self,
        worker: &mut Worker,
        template: &Capture,
        camera: &Camera,
        spp: u32,
        (x0, y0, x1, y1): (u32, u32, u32, u32),
    ) -> (Vec<BatchCache>, bool) {
        let mut transparent = false;
        let npix = ((x1 - x0) * (y1 - y0)) as usize;
        let batch = (RAYS_PER_BATCH / npix).max(1) as u32;
        let mut batches = Vec::new();
        let mut s0 = 0;
        while s0 < spp {
            let s1 = (s0 + batch).min(spp);
            let mut queries = Vec::with_capacity(npix * (s1 - s0) as usize);
            for s in s0..s1 {
                for y in y0..y1 {
                    for x in x0..x1 {
                        let mut rng = Rng::for_sample(x, y, s);
                        let (jx, jy) = stratified(s, spp, &mut rng);
                        queries.push(RayQuery {
                            ray: camera.ray(x as f32 + jx, y as f32 + jy),
                            rng,
                            layers: 0,
                        });
                    }
                }
            }
            let mut radiance = vec![Vec3::ZERO; queries.len()];
            worker.capture = Some(Capture {
                material: template.material,
                variant: template.variant.clone(),
                copies: template.copies.clone(),
                inputs: template.inputs.clone(),
                packets: Vec::new(),
                transparent: false,
            });
            self.shade_rays(worker, &queries, 0, &mut radiance);
            let capture = worker.capture.take();
            transparent |= capture.as_ref().is_some_and(|c| c.transparent);
            let packets = capture.map(|c| c.packets).unwrap_or_default();
            batches.push(BatchCache { radiance, packets });
            s0 = s1;
        }
        (batches, transparent)
    }
}

/// The variant part needs no host service (checked before re-shading).
struct NoServices;
impl Host for NoServices {}

/// Everything a frame needs to run the variant part over the recorded packets.
struct VariantPass<'a> {
    program: &'a VerifiedProgram,
    inputs: &'a [Reg],
    varying: Option<&'a FieldSlot>,
    c_out: Option<Reg>,
    opacity_out: Option<Reg>,
    width: usize,
    dynamic: bool,
}

impl VariantPass<'_> {
    /// The frame for `value`: the variant part over every recorded packet, then the film
    /// accumulated as `Renderer::render_tile` does. `None` if some sample of the varied
    /// material came out partly transparent (the ordinary path would trace behind it).
    fn frame(
        &self,
        cache: &FrameCache,
        value: &Value,
        opts: &RenderOptions,
    ) -> Result<Option<Film>, SceneError> {
        let components: Vec<f32> = match value {
            Value::Float(x) => vec![*x],
            Value::Int(x) => vec![*x as f32],
            Value::Bool(b) => vec![*b as u8 as f32],
            Value::Vec2(v) => v.to_vec(),
            Value::Vec3(v) => v.to_vec(),
            Value::Str(_) => Vec::new(),
        };
        let work = || {
            cache
                .tiles
                .par_iter()
                .map_init(
                    || {
                        let mut vm = Vm::default();
                        vm.set_dynamic(self.dynamic);
                        let packet =
                            Packet::new(self.program, self.width).expect("packet width is checked");
                        (vm, packet)
                    },
                    |(vm, packet), tile| self.tile(vm, packet, tile, cache.spp, &components),
                )
                .collect::<Vec<_>>()
        };
        let pixels = in_pool(opts.threads, work)
            .map_err(|m| SceneError::invalid("--vary", "render options", m))?;
        let Some(pixels) = pixels.into_iter().collect::<Option<Vec<_>>>() else {
            return Ok(None);
        };
        let mut film = Film::new(cache.width, cache.height, 0, cache.height);
        for (tile, pixels) in cache.tiles.iter().zip(&pixels) {
            let (x0, y0, x1, y1) = tile.rect;
            let mut k = 0;
            for y in y0..y1 {
                for x in x0..x1 {
                    film.set(x, y, pixels[k]);
                    k += 1;
                }
            }
        }
        Ok(Some(film))
    }

    /// The tile's pixels, or `None` if a varied sample came out partly transparent.
    fn tile(
        &self,
        vm: &mut Vm,
        packet: &mut Packet,
        tile: &TileCache,
        spp: u32,
        value: &[f32],
    ) -> Option<Vec<Vec3>> {
        let (x0, y0, x1, y1) = tile.rect;
        let npix = ((x1 - x0) * (y1 - y0)) as usize;
        let mut acc = vec![Vec3::ZERO; npix];
        let mut radiance = Vec::new();
        for batch in &tile.batches {
            radiance.clear();
            radiance.extend_from_slice(&batch.radiance);
            for recorded in &batch.packets {
                let n = recorded.rays.len();
                packet.bind(self.program);
                packet.set_len(n).expect("recorded packets fit the width");
                for (k, &r) in self.inputs.iter().enumerate() {
                    packet.lanes_mut(r)[..n].copy_from_slice(&recorded.values[k * n..(k + 1) * n]);
                }
                if let Some(slot) = self.varying {
                    for lane in 0..n {
                        packet.set(slot, lane, value);
                    }
                }
                vm.run(self.program, packet, &mut NoServices);
                for (lane, &ri) in recorded.rays.iter().enumerate() {
                    let c = match self.c_out {
                        Some(r) => Vec3::new(
                            packet.lanes(r)[lane],
                            packet.lanes(Reg(r.0 + 1))[lane],
                            packet.lanes(Reg(r.0 + 2))[lane],
                        ),
                        None => Vec3::ZERO,
                    };
                    // As the ordinary path: a NaN or infinite result counts as black.
                    radiance[ri as usize] = if c.is_finite() { c } else { Vec3::ZERO };
                    // NaN opacity counts as opaque, as in the ordinary path.
                    if self
                        .opacity_out
                        .is_some_and(|r| packet.lanes(r)[lane] < 1.0)
                    {
                        return None;
                    }
                }
            }
            for chunk in radiance.chunks(npix) {
                for (a, c) in acc.iter_mut().zip(chunk) {
                    *a += *c;
                }
            }
        }
        let inv = 1.0 / spp as f32;
        Some(acc.into_iter().map(|a| a * inv).collect())
    }
}
