//! Scenes: the TOML file ([`schema`]), validated and loaded into a [`Scene`] — camera, lights,
//! material specifications and a flat list of world-space triangles.
//!
//! Paths in a scene are relative to the scene file. Bad input gives a
//! [`SceneError`](crate::error::SceneError) naming the file (and, for TOML syntax and schema
//! errors, the line and column); problems with a documented fallback become warnings in
//! [`Scene::warnings`]:
//!
//! - a zero-area (or non-finite) triangle is dropped;
//! - a zero or non-finite vertex normal is replaced by the face's geometric normal;
//! - an MTL texture that does not exist or does not decode is ignored (the material keeps its
//!   constant `Kd`); textures named by shader source are errors instead.

mod build;
mod load;
mod mesh;
pub mod schema;
pub mod source;

pub use load::{load, load_str, load_str_with, load_with};
pub use mesh::{parse_texture_option_string, scan_obj, ObjCounts, MAX_MTL_BYTES, MAX_OBJ_BYTES};

use crate::budget::Limits;
use crate::camera::Camera;
use crate::geometry::Triangle;
use crate::lights::{self, Light};
use glam::Vec3;
use poxel_compiler::Value;
use std::path::PathBuf;

/// Largest accepted samples per pixel and ray depth (and image side,
/// [`crate::film::MAX_IMAGE_SIDE`]): beyond these a scene is more likely a typo than a
/// request.
pub const MAX_SPP: u32 = 1 << 16;
/// See [`MAX_SPP`].
pub const MAX_DEPTH: u32 = 64;
/// Coordinates beyond this magnitude are rejected (the ray offsets assume `f32` headroom), and
/// so is every other number of a scene (parameter values too).
pub const MAX_COORDINATE: f32 = 1e7;

/// `x` if a scene accepts it as a number: finite, of magnitude at most [`MAX_COORDINATE`];
/// else why not.
pub fn check_number(x: f32) -> Result<f32, String> {
    if !x.is_finite() {
        return Err(format!("{x} is not a finite number"));
    }
    if x.abs() > MAX_COORDINATE {
        return Err(format!(
            "{x} is out of range (magnitude above {MAX_COORDINATE:e})"
        ));
    }
    Ok(x)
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

impl Scene {
    /// The radiance each material emits, `None` for those that emit nothing (what
    /// [`lights::mesh_lights`] takes).
    pub fn emission(materials: &[MaterialSpec]) -> Vec<Option<Vec3>> {
        (materials.iter())
            .map(|m| m.fields.emits().then(|| Vec3::from(m.fields.emission)))
            .collect()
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
    /// Material `material` (its poxel name) of [`Scene::materialx`] document `document`.
    MaterialX {
        /// The index of the document.
        document: usize,
        /// The poxel material the document's material became.
        material: String,
    },
}

/// A MaterialX document a scene's materials come from, imported.
#[derive(Clone, Debug)]
pub struct MaterialxDocument {
    /// The document's file.
    pub path: PathBuf,
    /// Its materials as poxel shaders.
    pub imported: poxel_materialx::Imported,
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
    /// The AOVs written beside the image ([`crate::film::aov`]).
    pub aovs: crate::film::AovSet,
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
    /// The MaterialX documents of `materialx =` materials.
    pub materialx: Vec<MaterialxDocument>,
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

/// The largest scene file read: 64 MiB.
pub const MAX_SCENE_BYTES: u64 = 64 << 20;

/// The most lights a scene may have: every `each_light` loop visits every light, and a loop
/// may run at most [`poxel_vm::verify::MAX_LOOP_ITERATIONS`] times.
pub const MAX_LIGHTS: usize = poxel_vm::verify::MAX_LOOP_ITERATIONS as usize;
