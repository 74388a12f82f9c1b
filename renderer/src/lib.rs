//! # poxel-renderer
//!
//! The ray tracer that drives the poxel VM. A render goes:
//!
//! 1. [`scene::load`] reads a TOML scene (camera, lights, materials, OBJ/MTL and built-in
//!    objects) into a [`Scene`] of world-space triangles;
//! 2. [`material::prepare`] compiles every material (std library + the scene's shader files,
//!    MTL materials mapped onto std shaders) through [`material::compile_material`], loads the
//!    textures the programs name, builds the BVH ([`geometry`]), collects the lights
//!    ([`lights`]) and solves radiosity if a program reads it ([`radiosity`]);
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
//! `max_depth` allows. There is no implicit path tracing of diffuse interreflection; the
//! radiosity solution provides it for the shaders that ask for it.
#![deny(missing_docs)]

pub mod budget;
pub mod camera;
pub mod error;
pub mod film;
pub mod geometry;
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
use shade::Material;
use texture::Texture;

/// A scene prepared for rendering: compiled materials, textures, BVH, lights, radiosity.
pub struct Renderer {
    /// The scene.
    pub scene: Scene,
    /// Its geometry.
    pub geometry: Geometry,
    /// Materials, indexed like [`Scene::materials`].
    pub materials: Vec<Material>,
    /// Textures, referenced by [`Material::textures`].
    pub textures: Vec<Texture>,
    /// The radiosity solution, when some program reads `radiosity()`.
    pub radiosity: Option<radiosity::Solution>,
    /// Lanes per packet.
    pub packet_width: usize,
    /// Dynamic optimization in the VM (skipping regions no lane enters; see
    /// `poxel_vm::Vm::set_dynamic`). On by default; results are the same either way.
    pub dynamic: bool,
    /// A distance beyond the whole scene (the distance of directional lights).
    pub far: f32,
    /// Seconds spent building the BVH and solving radiosity.
    pub prepare_seconds: (f64, f64),
}

impl Renderer {
    /// Assembles a renderer from a scene and its prepared materials (one per
    /// [`Scene::materials`] entry) and textures. Builds the BVH and the light list, and solves
    /// radiosity if any material reads it.
    pub fn new(
        scene: Scene,
        materials: Vec<Material>,
        textures: Vec<Texture>,
    ) -> Result<Renderer, SceneError> {
        if materials.len() != scene.materials.len() {
            return Err(SceneError::Material {
                material: "<all>".into(),
                message: format!(
                    "{} programs for {} materials",
                    materials.len(),
                    scene.materials.len()
                ),
            });
        }
        let mut scene = scene;
        let triangles = scene.triangles.len() as u64;
        let bvh = format!("the BVH of {} triangles", scene::Count(triangles));
        let memory = &mut scene.limits.memory;
        memory.check(
            &scene.path,
            &bvh,
            triangles.saturating_mul(geometry::BUILD_BYTES_PER_TRIANGLE),
        )?;
        memory.hold(
            &scene.path,
            &bvh,
            triangles.saturating_mul(geometry::BYTES_PER_TRIANGLE),
        )?;
        let geometry = Geometry::build(&scene.triangles);
        let bvh_seconds = geometry.build_time.as_secs_f64();
        let (centre, radius) = geometry.bounds();
        let far = 4.0 * (radius + centre.abs().max_element()) + 1.0;
        let wants_radiosity = materials
            .iter()
            .any(|m| m.services.contains(poxel_vm::Services::RADIOSITY));
        let start = std::time::Instant::now();
        let radiosity = if wants_radiosity {
            let (working, kept) = budget::radiosity_bytes(triangles);
            let what = "the radiosity patches";
            scene.limits.memory.check(&scene.path, what, working)?;
            scene.limits.memory.hold(&scene.path, what, kept)?;
            budget::check_radiosity_time(&scene)?;
            Some(radiosity::Solution::solve(&scene, &geometry)?)
        } else {
            None
        };
        let radiosity_seconds = start.elapsed().as_secs_f64();
        Ok(Renderer {
            scene,
            geometry,
            materials,
            textures,
            radiosity,
            packet_width: poxel_vm::DEFAULT_WIDTH,
            dynamic: true,
            far,
            prepare_seconds: (bvh_seconds, radiosity_seconds),
        })
    }
}
