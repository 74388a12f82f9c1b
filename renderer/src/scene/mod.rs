//! Scenes: the TOML file ([`schema`]), validated and loaded into a [`Scene`] — camera, lights,
//! material specifications and a flat list of world-space triangles.
//!
//! Paths in a scene are relative to the scene file. Bad input gives a [`SceneError`] naming
//! the file (and, for TOML syntax and schema errors, the line and column); problems with a
//! documented fallback become warnings in [`Scene::warnings`]:
//!
//! - a zero-area (or non-finite) triangle is dropped;
//! - a zero or non-finite vertex normal is replaced by the face's geometric normal;
//! - an MTL texture that does not exist or does not decode is ignored (the material keeps its
//!   constant `Kd`); textures named by shader source are errors instead.

mod mesh;
pub use mesh::{MAX_MTL_BYTES, MAX_OBJ_BYTES};
pub mod schema;

use crate::budget::{Limits, Size};
use crate::camera::Camera;
use crate::error::SceneError;
use crate::lights::{self, Light};
use glam::{Vec2, Vec3};
use poxel_compiler::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

pub use mesh::{parse_texture_option_string, scan_obj, ObjCounts};

/// Largest accepted image side, samples per pixel and ray depth: beyond these a scene is more
/// likely a typo than a request.
pub const MAX_IMAGE_SIDE: u32 = 16384;
/// See [`MAX_IMAGE_SIDE`].
pub const MAX_SPP: u32 = 1 << 16;
/// See [`MAX_IMAGE_SIDE`].
pub const MAX_DEPTH: u32 = 64;
/// Coordinates beyond this magnitude are rejected (the ray offsets assume `f32` headroom).
pub const MAX_COORDINATE: f32 = 1e7;

/// One world-space triangle with its optional vertex attributes.
#[derive(Clone, Debug, PartialEq)]
pub struct Triangle {
    /// Vertex positions.
    pub p: [Vec3; 3],
    /// Vertex normals (unit), if the mesh has them.
    pub n: Option<[Vec3; 3]>,
    /// Vertex texture coordinates, if the mesh has them.
    pub uv: Option<[Vec2; 3]>,
    /// Index into [`Scene::materials`].
    pub material: u32,
}

/// The material fields (group M) the renderer fills before a material's program runs.
#[derive(Clone, Debug, PartialEq)]
pub struct MaterialFields {
    /// Diffuse colour.
    pub kd: [f32; 3],
    /// Specular colour.
    pub ks: [f32; 3],
    /// Roughness.
    pub roughness: f32,
    /// Index of refraction.
    pub ior: f32,
    /// Opacity.
    pub opacity: f32,
    /// Emitted radiance; non-zero makes the material's surfaces area lights.
    pub emission: [f32; 3],
}

impl Default for MaterialFields {
    fn default() -> Self {
        MaterialFields {
            kd: [0.8; 3],
            ks: [0.0; 3],
            roughness: 0.5,
            ior: 1.5,
            opacity: 1.0,
            emission: [0.0; 3],
        }
    }
}

impl MaterialFields {
    /// True if the material emits light.
    pub fn emits(&self) -> bool {
        self.emission.iter().any(|&e| e > 0.0)
    }
}

/// An MTL material, to be mapped onto std shaders (`docs/scenes.md`).
#[derive(Clone, Debug, PartialEq)]
pub struct MtlMaterial {
    /// `Kd`.
    pub kd: [f32; 3],
    /// `Ks`.
    pub ks: [f32; 3],
    /// `Ns`.
    pub ns: f32,
    /// `Ni`.
    pub ni: f32,
    /// `d`.
    pub d: f32,
    /// `Ke`.
    pub ke: [f32; 3],
    /// `illum`.
    pub illum: u8,
    /// `map_Kd`, resolved and checked to decode.
    pub diffuse_texture: Option<PathBuf>,
    /// `map_Bump` / `bump` (a tangent-space normal map), resolved and checked.
    pub normal_texture: Option<PathBuf>,
}

impl Default for MtlMaterial {
    /// What an MTL statement left out means: `Kd 0.8`, black `Ks` and `Ke`, `Ns 10`,
    /// `Ni 1.5`, `d 1`, `illum 2`, no textures.
    fn default() -> MtlMaterial {
        MtlMaterial {
            kd: [0.8; 3],
            ks: [0.0; 3],
            ns: 10.0,
            ni: 1.5,
            d: 1.0,
            ke: [0.0; 3],
            illum: 2,
            diffuse_texture: None,
            normal_texture: None,
        }
    }
}

/// Where a material's shader comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum MaterialSource {
    /// A poxel shader expression or material name from the scene.
    Expr(String),
    /// An MTL material.
    Mtl(MtlMaterial),
}

/// A material as the scene specifies it; [`crate::prepare`] compiles it into a program.
#[derive(Clone, Debug, PartialEq)]
pub struct MaterialSpec {
    /// Its name (scene name, or `file.obj:mtlname` for MTL materials).
    pub name: String,
    /// The shader.
    pub source: MaterialSource,
    /// Overrides of the top-level shaders' parameters (`params`); a string names a file
    /// relative to the scene's directory.
    pub overrides: Vec<(String, Value)>,
    /// The bytes of the `shader` string (with its quotes) in the scene file, for a material
    /// the scene file defines.
    pub shader_span: Option<std::ops::Range<usize>>,
    /// Initial material fields.
    pub fields: MaterialFields,
}

impl MaterialSpec {
    /// Binds parameter `param` to `value`, replacing an override of it.
    pub fn set_override(&mut self, param: &str, value: Value) {
        self.overrides.retain(|(name, _)| name != param);
        self.overrides.push((param.to_string(), value));
    }
}

/// Radiosity settings.
#[derive(Clone, Debug, PartialEq)]
pub struct RadiositySettings {
    /// Largest patch edge (0: automatic).
    pub patch_size: f32,
    /// Convergence: unshot power relative to emitted power.
    pub tolerance: f32,
    /// Rays per form factor.
    pub rays: u32,
    /// Visibility rays the whole solve may cast.
    pub max_rays: u64,
}

/// Render settings.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Samples per pixel.
    pub spp: u32,
    /// Deepest secondary ray.
    pub max_depth: u32,
    /// Radiance of rays that escape.
    pub background: Vec3,
    /// The seed of the random streams and the sampler.
    pub seed: u64,
    /// The sampler.
    pub sampler: crate::sampling::SamplerKind,
    /// How area lights are sampled.
    pub light_sampling: lights::LightSampling,
    /// Radiosity settings.
    pub radiosity: RadiositySettings,
}

/// A loaded, validated scene.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The scene file.
    pub path: PathBuf,
    /// Its directory (what relative paths are relative to).
    pub dir: PathBuf,
    /// Render settings.
    pub settings: Settings,
    /// The camera.
    pub camera: Camera,
    /// Every light, as the renderer samples it: the explicit lights in file order, then one
    /// mesh light per emissive material (the material's surfaces). Every light loop visits
    /// all of them.
    pub lights: Vec<Light>,
    /// Materials, indexed by [`Triangle::material`].
    pub materials: Vec<MaterialSpec>,
    /// Shader files to compile with the std library.
    pub shader_files: Vec<PathBuf>,
    /// All geometry, in world space.
    pub triangles: Vec<Triangle>,
    /// Problems that had a fallback: those of loading, then those preparing the renderer adds
    /// (a radiosity solve that stopped before its tolerance).
    pub warnings: Vec<String>,
    /// The text of the scene file (diagnostics about its shader strings quote it).
    pub text: std::sync::Arc<str>,
    /// Every file read to make the scene: the scene file, OBJ and MTL files, the textures
    /// MTL files name; [`crate::prepare::Compiled::new`] adds the shader files with what they
    /// import and the textures the programs name. An output must be none of them.
    pub inputs: Vec<PathBuf>,
    /// What preparing and rendering the scene may use; its memory budget holds the
    /// triangles (and later the textures, BVH and radiosity of the renderer).
    pub limits: Limits,
}

/// Bytes one scene [`Triangle`] takes.
pub const TRIANGLE_BYTES: u64 = std::mem::size_of::<Triangle>() as u64;

/// The largest scene file read: 64 MiB.
pub const MAX_SCENE_BYTES: u64 = 64 << 20;

/// The most lights a scene may have: every `each_light` loop visits every light, and a loop
/// may run at most [`poxel_vm::verify::MAX_LOOP_ITERATIONS`] times.
pub const MAX_LIGHTS: usize = poxel_vm::verify::MAX_LOOP_ITERATIONS as usize;

/// Reads and validates the scene at `path`, loading every OBJ/MTL it references, within the
/// machine's default [`Limits`]. The scene file must be a regular file of at most
/// [`MAX_SCENE_BYTES`].
pub fn load(path: &Path) -> Result<Scene, SceneError> {
    load_with(path, Limits::default())
}

/// Like [`load`], within `limits`: an object whose triangles (with the BVH they need) do not
/// fit the memory budget is an error before it is built.
pub fn load_with(path: &Path, limits: Limits) -> Result<Scene, SceneError> {
    let bytes = poxel_compiler::input::read_regular_file(path, MAX_SCENE_BYTES)?;
    let text = String::from_utf8(bytes).map_err(|e| {
        let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let text = String::from_utf8_lossy(valid);
        let (line, column) = line_column(&text, text.len());
        SceneError::Syntax {
            path: path.to_path_buf(),
            line,
            column,
            message: "the file is not valid UTF-8".into(),
        }
    })?;
    load_str_with(path, &text, limits)
}

/// Like [`load`], with the scene text given (`path` names it and anchors relative paths).
pub fn load_str(path: &Path, text: &str) -> Result<Scene, SceneError> {
    load_str_with(path, text, Limits::default())
}

/// Like [`load_with`], with the scene text given.
pub fn load_str_with(path: &Path, text: &str, limits: Limits) -> Result<Scene, SceneError> {
    let file: schema::SceneFile = toml::from_str(text).map_err(|e| {
        let (line, column) = e
            .span()
            .map(|s| line_column(text, s.start))
            .unwrap_or((1, 1));
        SceneError::Syntax {
            path: path.to_path_buf(),
            line,
            column,
            message: e.message().to_string(),
        }
    })?;
    let dir = path
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."));
    let mut b = Builder {
        path: path.to_path_buf(),
        dir: dir.clone(),
        materials: Vec::new(),
        by_name: BTreeMap::new(),
        triangles: Vec::new(),
        spheres: Vec::new(),
        warnings: Vec::new(),
        inputs: vec![path.to_path_buf()],
        limits,
    };
    let settings = b.settings(&file.render)?;
    let camera = b.camera(&file.camera, settings.width, settings.height)?;
    for (name, m) in &file.materials {
        b.add_scene_material(name, m)?;
    }
    let mut lights = Vec::new();
    for (i, l) in file.lights.iter().enumerate() {
        lights.push(b.light(i, l)?);
    }
    for (i, o) in file.objects.iter().enumerate() {
        b.object(i, o)?;
    }
    let shader_files = file.shaders.iter().map(|s| dir.join(s)).collect();
    lights.extend(lights::mesh_lights(
        &b.materials,
        &b.triangles,
        &b.spheres,
        &mut b.limits.memory,
        path,
    )?);
    // Every light loop visits every light: more than a loop may run cannot be rendered.
    if lights.len() > MAX_LIGHTS {
        return Err(SceneError::invalid(
            path,
            "lights",
            format!(
                "the scene has {} lights (explicit ones and one per emissive material); at most {MAX_LIGHTS} are supported",
                lights.len()
            ),
        ));
    }
    // Vec growth may have left up to twice the room; the budget holds what is kept.
    b.triangles.shrink_to_fit();
    let scene = Scene {
        path: path.to_path_buf(),
        dir,
        settings,
        camera,
        lights,
        materials: b.materials,
        shader_files,
        triangles: b.triangles,
        warnings: b.warnings,
        text: std::sync::Arc::from(text),
        inputs: b.inputs,
        limits: b.limits,
    };
    Ok(scene)
}

/// A count shown as `512`, `33.5 k`, `67.1 M`.
#[derive(Copy, Clone, Debug)]
pub(crate) struct Count(pub u64);

impl std::fmt::Display for Count {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0 {
            n if n < 10_000 => write!(f, "{n}"),
            n if n < 1_000_000 => write!(f, "{:.1} k", n as f64 / 1e3),
            n if n < 1_000_000_000 => write!(f, "{:.1} M", n as f64 / 1e6),
            n => write!(f, "{:.1} G", n as f64 / 1e9),
        }
    }
}

/// 1-based line and column of byte offset `at` in `text`.
fn line_column(text: &str, at: usize) -> (usize, usize) {
    let before = &text[..at.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// State while a scene is being assembled.
struct Builder {
    path: PathBuf,
    dir: PathBuf,
    materials: Vec<MaterialSpec>,
    by_name: BTreeMap<String, u32>,
    triangles: Vec<Triangle>,
    /// The sphere objects, whose triangles mesh lights sample as spheres.
    spheres: Vec<lights::SphereObject>,
    warnings: Vec<String>,
    inputs: Vec<PathBuf>,
    limits: Limits,
}

impl Builder {
    /// Holds the memory of `count` more triangles for `what`, after checking that they fit
    /// with the working memory of the BVH all the scene's triangles will need (so a scene
    /// too large to render is refused before its triangles are made).
    fn reserve_triangles(&mut self, what: &str, count: u64) -> Result<(), SceneError> {
        let path = self.path.clone();
        self.reserve_triangles_of(&path, what, count)
    }

    /// [`Builder::reserve_triangles`] for triangles from the file `path`.
    fn reserve_triangles_of(
        &mut self,
        path: &Path,
        what: &str,
        count: u64,
    ) -> Result<(), SceneError> {
        let total = self.triangles.len() as u64 + count;
        let bytes = count.saturating_mul(TRIANGLE_BYTES);
        let bvh = total.saturating_mul(crate::geometry::BUILD_BYTES_PER_TRIANGLE);
        let description = format!("{what}: {} triangles", Count(count));
        self.limits.memory.check(
            path,
            &format!(
                "{description} ({}), then the BVH of all {} triangles ({})",
                Size(bytes),
                Count(total),
                Size(bvh)
            ),
            bytes.saturating_add(bvh),
        )?;
        self.limits.memory.hold(path, &description, bytes)?;
        self.triangles
            .reserve(usize::try_from(count).unwrap_or(usize::MAX));
        Ok(())
    }

    fn invalid(&self, field: impl Into<String>, message: impl Into<String>) -> SceneError {
        SceneError::invalid(&self.path, field, message)
    }

    fn finite<const N: usize>(&self, field: &str, v: [f32; N]) -> Result<[f32; N], SceneError> {
        for x in v {
            if !x.is_finite() {
                return Err(self.invalid(field, format!("{x} is not a finite number")));
            }
            if x.abs() > MAX_COORDINATE {
                return Err(self.invalid(
                    field,
                    format!("{x} is out of range (magnitude above {MAX_COORDINATE:e})"),
                ));
            }
        }
        Ok(v)
    }

    fn vec3(&self, field: &str, v: [f32; 3]) -> Result<Vec3, SceneError> {
        self.finite(field, v).map(Vec3::from)
    }

    fn colour(&self, field: &str, v: [f32; 3]) -> Result<Vec3, SceneError> {
        let c = self.vec3(field, v)?;
        if c.min_element() < 0.0 {
            return Err(self.invalid(field, "colours and intensities must not be negative"));
        }
        Ok(c)
    }

    fn direction(&self, field: &str, v: [f32; 3]) -> Result<Vec3, SceneError> {
        let d = self.vec3(field, v)?;
        let n = d.normalize_or_zero();
        if n == Vec3::ZERO || !n.is_finite() {
            return Err(self.invalid(field, "a direction must not be the zero vector"));
        }
        Ok(n)
    }

    fn settings(&self, r: &schema::RenderSection) -> Result<Settings, SceneError> {
        let [w, h] = r.size;
        if w == 0 || h == 0 || w > MAX_IMAGE_SIDE || h > MAX_IMAGE_SIDE {
            return Err(self.invalid(
                "render.size",
                format!("{w}x{h}: each side must be between 1 and {MAX_IMAGE_SIDE}"),
            ));
        }
        if r.spp == 0 || r.spp > MAX_SPP {
            return Err(self.invalid(
                "render.spp",
                format!("{}: must be between 1 and {MAX_SPP}", r.spp),
            ));
        }
        if r.max_depth > MAX_DEPTH {
            return Err(self.invalid(
                "render.max_depth",
                format!("{}: at most {MAX_DEPTH}", r.max_depth),
            ));
        }
        let rad = &r.radiosity;
        if !(rad.patch_size.is_finite() && rad.patch_size >= 0.0) {
            return Err(self.invalid("render.radiosity.patch_size", "must be ≥ 0"));
        }
        if !(rad.tolerance.is_finite() && rad.tolerance > 0.0 && rad.tolerance < 1.0) {
            return Err(self.invalid("render.radiosity.tolerance", "must be in (0, 1)"));
        }
        if rad.rays == 0 || rad.rays > 4096 {
            return Err(self.invalid("render.radiosity.rays", "must be in 1..=4096"));
        }
        if rad.max_rays == 0 || rad.max_rays > 1 << 40 {
            return Err(self.invalid("render.radiosity.max_rays", "must be in 1..=2^40"));
        }
        Ok(Settings {
            width: w,
            height: h,
            spp: r.spp,
            max_depth: r.max_depth,
            background: self.colour("render.background", r.background)?,
            seed: r.seed,
            sampler: r.sampler,
            light_sampling: r.light_sampling,
            radiosity: RadiositySettings {
                patch_size: rad.patch_size,
                tolerance: rad.tolerance,
                rays: rad.rays,
                max_rays: rad.max_rays,
            },
        })
    }

    fn camera(&self, c: &schema::CameraSection, w: u32, h: u32) -> Result<Camera, SceneError> {
        let position = self.vec3("camera.position", c.position)?;
        let look_at = self.vec3("camera.look_at", c.look_at)?;
        let up = self.direction("camera.up", c.up)?;
        let forward = (look_at - position).normalize_or_zero();
        if forward == Vec3::ZERO {
            return Err(self.invalid("camera.look_at", "must differ from camera.position"));
        }
        if forward.cross(up).length() < 1e-6 {
            return Err(self.invalid("camera.up", "must not be parallel to the view direction"));
        }
        match c.kind.as_deref().unwrap_or("perspective") {
            "perspective" => {
                if !(c.fov.is_finite() && c.fov > 0.0 && c.fov < 179.0) {
                    return Err(self.invalid(
                        "camera.fov",
                        format!("{}: must be between 0 and 179 degrees", c.fov),
                    ));
                }
                Ok(Camera::perspective(position, look_at, up, c.fov, w, h))
            }
            "orthographic" => {
                let height = c.height.ok_or_else(|| {
                    self.invalid("camera.height", "an orthographic camera needs `height`")
                })?;
                if !(height.is_finite() && height > 0.0 && height < MAX_COORDINATE) {
                    return Err(self.invalid("camera.height", "must be a positive number"));
                }
                Ok(Camera::orthographic(position, look_at, up, height, w, h))
            }
            other => Err(self.invalid(
                "camera.type",
                format!("unknown camera type `{other}` (perspective or orthographic)"),
            )),
        }
    }

    fn add_scene_material(
        &mut self,
        name: &str,
        m: &schema::MaterialSection,
    ) -> Result<u32, SceneError> {
        let field = |f: &str| format!("materials.{name}.{f}");
        let mut fields = MaterialFields::default();
        if let Some(kd) = m.kd {
            fields.kd = self.colour(&field("kd"), kd)?.into();
        }
        if let Some(ks) = m.ks {
            fields.ks = self.colour(&field("ks"), ks)?.into();
        }
        if let Some(e) = m.emission {
            fields.emission = self.colour(&field("emission"), e)?.into();
        }
        for (f, v, lo, hi) in [
            ("roughness", m.roughness, 0.0, 1.0),
            ("ior", m.ior, 1e-3, 100.0),
            ("opacity", m.opacity, 0.0, 1.0),
        ] {
            if let Some(v) = v {
                if !(v.is_finite() && (lo..=hi).contains(&v)) {
                    return Err(self.invalid(field(f), format!("{v}: must be in [{lo}, {hi}]")));
                }
            }
        }
        fields.roughness = m.roughness.unwrap_or(fields.roughness);
        fields.ior = m.ior.unwrap_or(fields.ior);
        fields.opacity = m.opacity.unwrap_or(fields.opacity);
        let mut overrides = Vec::new();
        for (k, v) in &m.params {
            overrides.push((k.clone(), self.param(&field(&format!("params.{k}")), v)?));
        }
        if m.shader.get_ref().trim().is_empty() {
            return Err(self.invalid(field("shader"), "must not be empty"));
        }
        Ok(self.push_material(MaterialSpec {
            name: name.to_string(),
            source: MaterialSource::Expr(m.shader.get_ref().clone()),
            overrides,
            shader_span: Some(m.shader.span()),
            fields,
        }))
    }

    fn param(&self, field: &str, v: &toml::Value) -> Result<Value, SceneError> {
        let num = |x: &toml::Value| -> Option<f32> {
            match x {
                toml::Value::Float(f) => Some(*f as f32),
                toml::Value::Integer(i) => Some(*i as f32),
                _ => None,
            }
        };
        let value = match v {
            toml::Value::Float(f) => Value::Float(self.finite(field, [*f as f32])?[0]),
            toml::Value::Integer(i) => {
                Value::Int(i32::try_from(*i).map_err(|_| {
                    self.invalid(field, format!("{i} does not fit a 32-bit integer"))
                })?)
            }
            toml::Value::Boolean(b) => Value::Bool(*b),
            toml::Value::String(s) => Value::Str(s.clone()),
            toml::Value::Array(a) if a.len() == 2 || a.len() == 3 => {
                let xs: Option<Vec<f32>> = a.iter().map(num).collect();
                let xs = xs.ok_or_else(|| self.invalid(field, "array elements must be numbers"))?;
                if xs.len() == 2 {
                    Value::Vec2(self.finite(field, [xs[0], xs[1]])?)
                } else {
                    Value::Vec3(self.finite(field, [xs[0], xs[1], xs[2]])?)
                }
            }
            _ => {
                return Err(self.invalid(
                    field,
                    "expected a number, boolean, string or an array of 2 or 3 numbers",
                ))
            }
        };
        Ok(value)
    }

    fn push_material(&mut self, spec: MaterialSpec) -> u32 {
        let id = self.materials.len() as u32;
        self.by_name.insert(spec.name.clone(), id);
        self.materials.push(spec);
        id
    }

    fn material_id(&self, field: &str, name: &str) -> Result<u32, SceneError> {
        self.by_name.get(name).copied().ok_or_else(|| {
            let known: Vec<&str> = self
                .by_name
                .keys()
                .filter(|k| !k.contains(':'))
                .map(String::as_str)
                .collect();
            self.invalid(
                field,
                format!(
                    "no material named `{name}` (the scene defines: {})",
                    if known.is_empty() {
                        "none".to_string()
                    } else {
                        known.join(", ")
                    }
                ),
            )
        })
    }

    fn light(&mut self, i: usize, l: &schema::LightSection) -> Result<Light, SceneError> {
        let f = |n: &str| format!("lights[{i}].{n}");
        Ok(match l {
            schema::LightSection::Point {
                position,
                intensity,
            } => Light::Point {
                position: self.vec3(&f("position"), *position)?,
                intensity: self.colour(&f("intensity"), *intensity)?,
            },
            schema::LightSection::Directional {
                direction,
                irradiance,
            } => Light::directional(
                self.direction(&f("direction"), *direction)?,
                self.colour(&f("irradiance"), *irradiance)?,
            ),
            schema::LightSection::Environment { radiance } => Light::Environment {
                radiance: self.colour(&f("radiance"), *radiance)?,
            },
            schema::LightSection::Quad {
                corner,
                edge_u,
                edge_v,
                radiance,
                two_sided,
                material,
            } => {
                let corner = self.vec3(&f("corner"), *corner)?;
                let edge_u = self.vec3(&f("edge_u"), *edge_u)?;
                let edge_v = self.vec3(&f("edge_v"), *edge_v)?;
                if edge_u.cross(edge_v).length() <= 0.0 {
                    return Err(self.invalid(f("edge_v"), "the quad has zero area"));
                }
                if let Some(m) = material {
                    let id = self.material_id(&f("material"), m)?;
                    self.reserve_triangles(&format!("lights[{i}] (quad)"), 2)?;
                    let first = self.triangles.len();
                    self.triangles
                        .extend(mesh::quad(corner, edge_u, edge_v, id));
                    self.check_reach(&format!("lights[{i}]"), first)?;
                }
                Light::quad(
                    corner,
                    edge_u,
                    edge_v,
                    self.colour(&f("radiance"), *radiance)?,
                    *two_sided,
                )
            }
        })
    }

    fn object(&mut self, i: usize, o: &schema::ObjectSection) -> Result<(), SceneError> {
        let first = self.triangles.len();
        self.add_object(i, o)?;
        self.check_reach(&format!("objects[{i}]"), first)
    }

    /// Checks the triangles from `first` on, which `field` made, whole: a centre and a radius,
    /// a corner and its edges, or a box and its transform may each be in range while the
    /// surface is not.
    fn check_reach(&self, field: &str, first: usize) -> Result<(), SceneError> {
        match self.triangles[first..]
            .iter()
            .flat_map(|t| t.p)
            .find(|&p| !mesh::within_limit(p))
        {
            Some(p) => Err(self.invalid(
                field,
                format!("reaches {p}, beyond the coordinate limit (magnitude {MAX_COORDINATE:e})"),
            )),
            None => Ok(()),
        }
    }

    fn add_object(&mut self, i: usize, o: &schema::ObjectSection) -> Result<(), SceneError> {
        let f = |n: &str| format!("objects[{i}].{n}");
        match o {
            schema::ObjectSection::Obj {
                file,
                material,
                materials,
                transform,
            } => {
                let xf = self.transform(&f("transform"), transform)?;
                let forced = match material {
                    Some(m) => Some(self.material_id(&f("material"), m)?),
                    None => None,
                };
                let mut mapped = BTreeMap::new();
                for (k, v) in materials {
                    mapped.insert(
                        k.clone(),
                        self.material_id(&f(&format!("materials.{k}")), v)?,
                    );
                }
                let path = self.dir.join(file);
                mesh::load_obj(self, &format!("objects[{i}]"), &path, &xf, forced, &mapped)?;
            }
            schema::ObjectSection::Sphere {
                center,
                radius,
                material,
                rings,
            } => {
                let c = self.vec3(&f("center"), *center)?;
                let r = self.finite(&f("radius"), [*radius])?[0];
                if r <= 0.0 {
                    return Err(self.invalid(f("radius"), format!("{r}: must be positive")));
                }
                let rings = rings.unwrap_or(64);
                if !(3..=4096).contains(&rings) {
                    return Err(self.invalid(f("rings"), "must be in 3..=4096"));
                }
                let id = self.material_id(&f("material"), material)?;
                self.reserve_triangles(
                    &format!("sphere objects[{i}] rings = {rings}"),
                    mesh::sphere_triangles(rings),
                )?;
                let first = self.triangles.len();
                mesh::sphere(&mut self.triangles, c, r, rings, id);
                self.spheres.push(lights::SphereObject {
                    center: c,
                    radius: r,
                    triangles: first..self.triangles.len(),
                });
            }
            schema::ObjectSection::Plane {
                point,
                normal,
                size,
                material,
            } => {
                let p = self.vec3(&f("point"), *point)?;
                let n = self.direction(&f("normal"), *normal)?;
                let s = self.finite(&f("size"), [*size])?[0];
                if s <= 0.0 {
                    return Err(self.invalid(f("size"), "must be positive"));
                }
                let id = self.material_id(&f("material"), material)?;
                self.reserve_triangles(&format!("plane objects[{i}]"), 2)?;
                let (t, b) = n.any_orthonormal_pair();
                let corner = p - (t + b) * (s * 0.5);
                self.triangles.extend(mesh::quad(corner, t * s, b * s, id));
            }
            schema::ObjectSection::Quad {
                corner,
                edge_u,
                edge_v,
                material,
            } => {
                let c = self.vec3(&f("corner"), *corner)?;
                let u = self.vec3(&f("edge_u"), *edge_u)?;
                let v = self.vec3(&f("edge_v"), *edge_v)?;
                if u.cross(v).length() <= 0.0 {
                    return Err(self.invalid(f("edge_v"), "the quad has zero area"));
                }
                let id = self.material_id(&f("material"), material)?;
                self.reserve_triangles(&format!("quad objects[{i}]"), 2)?;
                self.triangles.extend(mesh::quad(c, u, v, id));
            }
            schema::ObjectSection::Box {
                min,
                max,
                material,
                transform,
            } => {
                let lo = self.vec3(&f("min"), *min)?;
                let hi = self.vec3(&f("max"), *max)?;
                if !(hi.cmpgt(lo).all()) {
                    return Err(self.invalid(f("max"), "every component must exceed `min`'s"));
                }
                let xf = self.transform(&f("transform"), transform)?;
                let id = self.material_id(&f("material"), material)?;
                self.reserve_triangles(&format!("box objects[{i}]"), 12)?;
                let tris = mesh::cuboid(lo, hi, id);
                self.triangles
                    .extend(tris.into_iter().map(|t| mesh::transformed(t, &xf)));
            }
        }
        Ok(())
    }

    fn transform(
        &self,
        field: &str,
        t: &schema::TransformSection,
    ) -> Result<glam::Affine3A, SceneError> {
        let translate = self.vec3(
            &format!("{field}.translate"),
            t.translate.unwrap_or([0.0; 3]),
        )?;
        let rotate = self.vec3(&format!("{field}.rotate"), t.rotate.unwrap_or([0.0; 3]))?;
        let scale = match &t.scale {
            None => Vec3::ONE,
            Some(v) => match self.param(&format!("{field}.scale"), v)? {
                Value::Float(s) => Vec3::splat(s),
                Value::Int(s) => Vec3::splat(s as f32),
                Value::Vec3(s) => Vec3::from(s),
                _ => {
                    return Err(
                        self.invalid(format!("{field}.scale"), "expected a number or [x, y, z]")
                    )
                }
            },
        };
        if scale.cmpeq(Vec3::ZERO).any() {
            return Err(self.invalid(format!("{field}.scale"), "a scale must not be zero"));
        }
        let r = rotate * (std::f32::consts::PI / 180.0);
        let rotation = glam::Quat::from_euler(glam::EulerRot::ZYX, r.z, r.y, r.x);
        Ok(glam::Affine3A::from_scale_rotation_translation(
            scale, rotation, translate,
        ))
    }
}
