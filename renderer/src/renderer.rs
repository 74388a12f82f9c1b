//! [`Renderer`]: everything a render reads, once prepared. No module below this one knows it.

use crate::geometry::Geometry;
use crate::lights::tree::LightTree;
use crate::lights::LightSampling;
use crate::material::Material;
use crate::radiosity::Solution;
use crate::sampling::SamplerKind;
use crate::scene::Scene;
use crate::texture::TextureSet;

/// A scene prepared for rendering ([`crate::prepare`] makes it): compiled materials, textures,
/// BVH, radiosity, the light hierarchy, and how it renders. Its methods live with the layer
/// they belong to: shading ([`crate::shading`]), frames ([`crate::frame`]), preparing
/// ([`crate::prepare`]) and re-shading ([`crate::reshade`]).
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
    pub radiosity: Option<Solution>,
    /// The light hierarchy, when some program draws lights with `sample_lights`.
    pub light_tree: Option<LightTree>,
    /// Lanes per full packet, one of [`poxel_vm::WIDTHS`]; fewer samples run in the narrowest
    /// width that holds them ([`crate::shading::narrowest_width`]).
    pub packet_width: usize,
    /// Dynamic optimization in the VM (skipping regions no lane enters; see
    /// `poxel_vm::Vm::set_dynamic`). On by default; results are the same either way.
    pub dynamic: bool,
    /// The sampler every camera sample uses (the scene's `[render] sampler` unless changed).
    pub sampler: SamplerKind,
    /// How area lights are sampled: the scene's `[render] light_sampling` unless changed
    /// (results differ by noise only).
    pub light_sampling: LightSampling,
    /// Some material reads texture-coordinate differentials (`duvdx`/`duvdy`), so rays carry
    /// their differentials from hit to hit; otherwise nothing computes them. Kept by
    /// [`Renderer::set_program`](crate::renderer::Renderer::set_program) as programs change.
    pub carry_differentials: bool,
    /// The AOVs renders compute beside the image ([`crate::film::aov`]): the scene's
    /// `[render] aovs`. Set them in the scene's settings before compiling: from `-O2` on the
    /// programs keep their final `kd` and `N` (which the albedo and normal AOVs read) only
    /// when the scene asks for them. Empty: nothing beyond the image is computed.
    pub aovs: crate::film::AovSet,
    /// A distance beyond the whole scene (the distance of directional lights).
    pub far: f32,
    /// The summed radiance of the scene's environment lights (the part of the background
    /// that light sampling also finds).
    pub environment: glam::Vec3,
    /// Seconds spent building the BVH and solving radiosity.
    pub prepare_seconds: PrepareSeconds,
}

/// Seconds spent preparing a renderer beyond compiling.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct PrepareSeconds {
    /// Building the BVH.
    pub bvh: f64,
    /// Solving radiosity.
    pub radiosity: f64,
}
