//! Scene → [`Renderer`](crate::renderer::Renderer): the one preparation path.
//!
//! 1. [`SceneSession::new`]: one compiler session for the scene — std, the scene's shader
//!    files and one material per scene material ([`crate::scene::source`] gives its source) — with
//!    every light loop bounded by the scene's light count (the lights are built once, when
//!    the scene loads: [`Scene::lights`](crate::scene::Scene::lights));
//! 2. [`Compiled::new`]: every material through [`compile_material`] with the scene's facts
//!    ([`SceneSession::facts`]); the files compiling reads join
//!    [`Scene::inputs`](crate::scene::Scene::inputs), so a caller can check its outputs against
//!    them before anything is loaded;
//! 3. [`Compiled::assemble`] ([`Renderer::from_programs`](crate::renderer::Renderer::from_programs)
//!    for programs from elsewhere): the textures the programs name (each file once), the BVH, and
//!    the radiosity solution if a program reads it, each checked against the scene's memory budget
//!    before it is made.
//!
//! [`compile_material`] is the pipeline `lower → optimize → codegen → verify`, the only one:
//! `poxel compile`, the renderer, `poxel bench`'s strategies and the re-shading split
//! ([`SceneSession::split`]) all compile through it or, for the split's two halves, through
//! its last steps ([`generate`]).
//!
//! A [`Prepared`] scene keeps its session: [`Prepared::set_param`] recompiles one material
//! with another parameter value, [`Prepared::recompile`] every material with other options;
//! the triangles, BVH, lights and textures already loaded stay and are shared.

pub mod assemble;
pub mod compile;
pub mod hot;
pub mod session;

pub use assemble::{Compiled, Prepared};
pub use compile::{
    compile_lowered, compile_material, generate, CompileError, CompileOptions, CompiledMaterial,
    Specialize,
};
pub use hot::{HOT_BUDGET, HOT_SHARE};
pub use session::{SceneSession, SplitMaterial, LOWER_CHUNK};
