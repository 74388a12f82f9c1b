//! # poxel-renderer
//!
//! The ray tracer that drives the poxel VM. A render goes:
//!
//! 1. [`scene::load`] reads a TOML scene (camera, lights, materials, OBJ/MTL and built-in
//!    objects) into a [`Scene`] of world-space triangles;
//! 2. [`prepare::Prepared::new`] compiles every material (std library + the scene's shader
//!    files, MTL materials mapped onto std shaders, [`material`]) through
//!    [`prepare::compile_material`], loads the textures the programs name, builds the BVH
//!    ([`geometry`]) and solves radiosity if a program reads it ([`radiosity`]); the lights
//!    ([`lights`]) were built when the scene loaded;
//! 3. [`Renderer::render_rows`] traces camera rays tile by tile (rayon), shades hits in
//!    packets sorted by material ([`shade`]) and hands the rows over band by band
//!    ([`Renderer::render`] collects them into a [`film::Film`]);
//! 4. [`film`] streams them to PNG (clamped, sRGB) or OpenEXR (linear), atomically.
//!
//! Accepted input stays within bounds ([`budget`]): memory is estimated before each stage
//! allocates and held against a limit ([`budget::Limits`], carried by the [`Scene`]); a camera
//! sample's ray tree has a ray budget ([`shade::RayBudget`]: Russian roulette on the branching
//! beyond it, unbiased, and a hard limit); and a frame whose estimated worst-case time is over
//! an hour is refused unless forced.
//!
//! The integrator is what the shaders make of it: the renderer provides direct light samples
//! (`light()`/`visible()`), secondary rays (`trace()`), textures and radiosity; shaders such as
//! std's `mirror`/`glass` call `trace`, so reflections and refractions are as deep as
//! `max_depth` allows. Global illumination is a shader too: std's path-tracing shaders
//! (`compiler/std/pathtrace.pxl`) sample a direction from the BSDF with the sampler
//! (`sample()`) and follow it with `bounce()`, whose hits weigh the light they find on
//! emitters against light sampling (`ray_pdf`, `light_pdf()`); the radiosity solution is
//! the other way, for the shaders that ask for it.
#![deny(missing_docs)]

pub mod budget;
pub mod camera;
pub mod error;
pub mod film;
pub mod geometry;
pub mod light_tree;
pub mod lights;
pub mod material;
pub mod prepare;
pub mod radiosity;
pub mod render;
pub mod reshade;
pub mod sampling;
pub mod scene;
pub mod shade;
pub mod texture;

pub use error::SceneError;
pub use render::{RenderOptions, Stats};
pub use scene::Scene;

use geometry::Geometry;
use prepare::PrepareSeconds;
use shade::Material;
use texture::TextureSet;

/// A scene prepared for rendering ([`prepare`]): compiled materials, textures, BVH, radiosity.
pub struct Renderer {
    /// The scene.
    pub scene: Scene,
    /// Its geometry.
    pub geometry: Geometry,
    /// Materials, indexed like [`Scene::materials`].
    pub materials: Vec<Material>,
    /// Textures, referenced by [`Material::textures`].
    pub textures: TextureSet,
    /// The radiosity solution, when some program reads `radiosity()`.
    pub radiosity: Option<radiosity::Solution>,
    /// The light hierarchy, when some program draws lights with `sample_lights`.
    pub light_tree: Option<light_tree::LightTree>,
    /// Lanes per full packet, one of [`poxel_vm::WIDTHS`]; fewer samples run in the narrowest
    /// width that holds them ([`shade::narrowest_width`]).
    pub packet_width: usize,
    /// Dynamic optimization in the VM (skipping regions no lane enters; see
    /// `poxel_vm::Vm::set_dynamic`). On by default; results are the same either way.
    pub dynamic: bool,
    /// The sampler every camera sample uses (the scene's `[render] sampler` unless changed).
    pub sampler: sampling::SamplerKind,
    /// How area lights are sampled: the scene's `[render] light_sampling` unless changed
    /// (results differ by noise only).
    pub light_sampling: lights::LightSampling,
    /// A distance beyond the whole scene (the distance of directional lights).
    pub far: f32,
    /// The summed radiance of the scene's environment lights (the part of the background
    /// that light sampling also finds).
    pub environment: glam::Vec3,
    /// Seconds spent building the BVH and solving radiosity.
    pub prepare_seconds: PrepareSeconds,
}
