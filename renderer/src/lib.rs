//! # poxel-renderer
//!
//! The ray tracer that drives the poxel VM. A render goes:
//!
//! 1. [`scene::load`] reads a TOML scene (camera, lights, materials, OBJ/MTL and built-in
//!    objects) into a [`Scene`] of world-space triangles, with its lights built
//!    ([`lights`]);
//! 2. [`prepare::Prepared::new`] compiles every material (std library + the scene's shader
//!    files, MTL materials mapped onto std shaders, [`scene::source`]) through
//!    [`prepare::compile_material`] into [`material::Material`]s, loads the textures the
//!    programs name ([`texture`]), builds the BVH ([`geometry`]), the light hierarchy and the
//!    radiosity solution ([`radiosity`]) if a program needs them, into a [`Renderer`];
//! 3. [`Renderer::render_rows`] traces camera rays tile by tile ([`frame`]), shades hits in
//!    packets sorted by material ([`shading`]) and hands the rows over band by band
//!    ([`Renderer::render`] collects them into a [`film::Film`]); or
//!    [`Renderer::render_progressive`] renders whole passes of samples until a time limit or a
//!    [`StopFlag`] ends it ([`frame::progressive`]);
//! 4. [`film`] streams them to PNG (clamped, sRGB) or OpenEXR (linear), atomically.
//!
//! Accepted input stays within bounds ([`budget`]): memory is estimated before each stage
//! allocates and held against a limit ([`budget::Limits`], carried by the [`Scene`]); a camera
//! sample's ray tree has a ray budget ([`budget::RayBudget`]: Russian roulette on the
//! branching beyond it, unbiased, and a hard limit); and a frame whose estimated worst-case
//! time is over an hour is refused unless forced ([`frame::cost`]).
//!
//! The integrator is what the shaders make of it: the renderer provides direct light samples
//! (`light()`/`visible()`), secondary rays (`trace()`), textures and radiosity; shaders such as
//! std's `mirror`/`glass` call `trace`, so reflections and refractions are as deep as
//! `max_depth` allows. Global illumination is a shader too: std's path-tracing shaders
//! (`compiler/std/pathtrace.pxl`) sample a direction from the BSDF with the sampler
//! (`sample()`) and follow it with `bounce()`, whose hits weigh the light they find on
//! emitters against light sampling (`ray_pdf`, `light_pdf()`); the radiosity solution is
//! the other way, for the shaders that ask for it.
//!
//! # Layers
//!
//! Every module imports only modules below it (`renderer/tests/layers.rs` checks that no
//! import circle joins its files), bottom to top:
//!
//! ```text
//! units, colour, camera, sampling          leaves
//! error                                    → units
//! budget (memory, rays, time)              the limiter: checks, knows no other module
//! geometry (triangle, bvh), texture, film  each with its own size estimate
//! lights (mesh, tree, spherical)
//! scene (descriptions; load, build, mesh, schema, source)
//! radiosity                                its own memory and time estimates
//! material, renderer                       the compiled material; the prepared renderer
//! shading (surface, host, capture, packet, cost)
//! frame (tiles, pool, samples, cost, stats, stop, render, progressive)
//! prepare (compile, session, assemble, hot)
//! reshade
//! lib                                      the module list and re-exports only
//! ```
#![deny(missing_docs)]

pub mod bake;
pub mod budget;
pub mod camera;
pub mod colour;
pub mod error;
pub mod film;
pub mod frame;
pub mod geometry;
pub mod lights;
pub mod material;
pub mod prepare;
pub mod radiosity;
pub mod renderer;
pub mod reshade;
pub mod sampling;
pub mod scene;
pub mod shading;
pub mod texture;
pub mod units;

pub use error::SceneError;
pub use frame::{RenderOptions, Stats, StopFlag};
pub use renderer::Renderer;
pub use scene::Scene;
