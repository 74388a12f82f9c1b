//! The TOML scene format, as serde types. `scene::load` validates these and turns them into a
//! [`Scene`](super::Scene). See `docs/scenes.md` for the format with examples.

use serde::{Deserialize, Deserializer};
use std::collections::BTreeMap;

/// A fixed-size array that must have exactly `N` elements: serde's own `[T; N]` stops after
/// `N` and silently drops the rest (`size = [32, 32, 99]`).
fn exact<'de, D, T, const N: usize>(d: D) -> Result<[T; N], D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    let items = Vec::<T>::deserialize(d)?;
    let found = items.len();
    items.try_into().map_err(|_| {
        serde::de::Error::invalid_length(found, &format!("an array of {N} elements").as_str())
    })
}

/// [`exact`] for an optional array.
fn exact_opt<'de, D, T, const N: usize>(d: D) -> Result<Option<[T; N]>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    exact(d).map(Some)
}

/// The whole scene file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Shader files (`.pxl`) to load besides the standard library, relative to the scene file.
    #[serde(default)]
    pub shaders: Vec<String>,
    /// Render settings.
    #[serde(default)]
    pub render: RenderSection,
    /// The camera.
    pub camera: CameraSection,
    /// Explicit lights (emissive surfaces are added to these automatically).
    #[serde(default)]
    pub lights: Vec<LightSection>,
    /// Named materials.
    #[serde(default)]
    pub materials: BTreeMap<String, MaterialSection>,
    /// The objects.
    #[serde(default)]
    pub objects: Vec<ObjectSection>,
}

/// `[render]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RenderSection {
    /// `[width, height]` in pixels.
    #[serde(default = "default_size", deserialize_with = "exact")]
    pub size: [u32; 2],
    /// Samples per pixel.
    #[serde(default = "default_spp")]
    pub spp: u32,
    /// The deepest secondary ray (`trace` from a shader at depth `max_depth` returns black).
    #[serde(default = "default_max_depth")]
    pub max_depth: u32,
    /// Radiance of rays that hit nothing.
    #[serde(default, deserialize_with = "exact")]
    pub background: [f32; 3],
    /// The seed of every random stream and of the sampler (another seed, another
    /// independent image of the same expectation).
    #[serde(default)]
    pub seed: u64,
    /// The sampler (`independent`, `stratified` or `sobol`, the default).
    #[serde(default)]
    pub sampler: crate::sampling::SamplerKind,
    /// How area lights are sampled: `"area"` or `"solid-angle"` (the default).
    #[serde(default)]
    pub light_sampling: crate::lights::LightSampling,
    /// Radiosity settings (used only when some material reads `radiosity()`).
    #[serde(default)]
    pub radiosity: RadiositySection,
    /// AOVs written beside the image (`"albedo"`, `"normal"`, `"depth"`, `"position"`,
    /// `"material_id"`).
    #[serde(default)]
    pub aovs: Vec<String>,
}

impl Default for RenderSection {
    fn default() -> Self {
        RenderSection {
            size: default_size(),
            spp: default_spp(),
            max_depth: default_max_depth(),
            background: [0.0; 3],
            seed: 0,
            sampler: Default::default(),
            light_sampling: crate::lights::LightSampling::default(),
            radiosity: RadiositySection::default(),
            aovs: Vec::new(),
        }
    }
}

/// `[render.radiosity]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RadiositySection {
    /// Largest patch edge, in scene units (0: a tenth of the scene's bounding-box diagonal).
    #[serde(default)]
    pub patch_size: f32,
    /// Stop shooting when the total unshot power is below this fraction of the emitted power.
    #[serde(default = "default_tolerance")]
    pub tolerance: f32,
    /// Rays per form factor estimate (from each receiving patch to the shooter; default 4).
    #[serde(default = "default_ff_rays")]
    pub rays: u32,
    /// The most visibility rays the solve may cast (it bounds the solve's time; the light not
    /// yet shot when it is reached stays unshot, and the residual says how much). By default
    /// unbounded: the solve casts at most `rays` per pair of patches, which the frame-time
    /// estimate checks.
    #[serde(default = "default_max_rays")]
    pub max_rays: u64,
}

impl Default for RadiositySection {
    fn default() -> Self {
        RadiositySection {
            patch_size: 0.0,
            tolerance: default_tolerance(),
            rays: default_ff_rays(),
            max_rays: default_max_rays(),
        }
    }
}

fn default_size() -> [u32; 2] {
    [512, 512]
}
fn default_spp() -> u32 {
    16
}
fn default_max_depth() -> u32 {
    5
}
fn default_tolerance() -> f32 {
    0.01
}
fn default_max_rays() -> u64 {
    1 << 40
}
fn default_ff_rays() -> u32 {
    // 2×2 stratified points per form factor: on the McGuire box the solution's wall means
    // are the same as with 16 (within 0.1 %) at a third of the time.
    4
}

/// `[camera]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSection {
    /// `"perspective"` (default) or `"orthographic"`.
    #[serde(default, rename = "type")]
    pub kind: Option<String>,
    /// The eye.
    #[serde(deserialize_with = "exact")]
    pub position: [f32; 3],
    /// The point the camera looks at.
    #[serde(deserialize_with = "exact")]
    pub look_at: [f32; 3],
    /// The up direction.
    #[serde(default = "default_up", deserialize_with = "exact")]
    pub up: [f32; 3],
    /// Vertical field of view in degrees (perspective).
    #[serde(default = "default_fov")]
    pub fov: f32,
    /// Height of the view in scene units (orthographic).
    #[serde(default)]
    pub height: Option<f32>,
}

fn default_up() -> [f32; 3] {
    [0.0, 1.0, 0.0]
}
fn default_fov() -> f32 {
    45.0
}

/// One `[[lights]]` entry.
#[derive(Debug, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum LightSection {
    /// A point light: `intensity` is the radiant intensity (irradiance at distance 1).
    Point {
        /// Where.
        #[serde(deserialize_with = "exact")]
        position: [f32; 3],
        /// Intensity per colour channel.
        #[serde(deserialize_with = "exact")]
        intensity: [f32; 3],
    },
    /// A directional light (sun): `direction` is the way the light travels.
    Directional {
        /// Direction of travel.
        #[serde(deserialize_with = "exact")]
        direction: [f32; 3],
        /// Irradiance on a surface facing the light.
        #[serde(deserialize_with = "exact")]
        irradiance: [f32; 3],
    },
    /// A uniform environment of radiance `radiance` surrounding the scene, sampled
    /// cosine-weighted about the shading normal (set `render.background` to match, so camera
    /// rays that escape see it too).
    Environment {
        /// Radiance arriving from every direction.
        #[serde(deserialize_with = "exact")]
        radiance: [f32; 3],
    },
    /// A one-sided quad area light `corner + s·edge_u + t·edge_v`, emitting towards
    /// `cross(edge_u, edge_v)` (or both ways with `two_sided`).
    Quad {
        /// One corner.
        #[serde(deserialize_with = "exact")]
        corner: [f32; 3],
        /// The first edge.
        #[serde(deserialize_with = "exact")]
        edge_u: [f32; 3],
        /// The second edge.
        #[serde(deserialize_with = "exact")]
        edge_v: [f32; 3],
        /// Emitted radiance.
        #[serde(deserialize_with = "exact")]
        radiance: [f32; 3],
        /// Emit from both faces.
        #[serde(default)]
        two_sided: bool,
        /// Also add the quad as visible geometry with this material (it should emit).
        #[serde(default)]
        material: Option<String>,
    },
}

/// One `[materials.NAME]` entry.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSection {
    /// A poxel shader expression (`shadowed(lambert())`, `mtl_illum(2)`) or the name of a
    /// `material` from a shader file, with its place in the scene file (for diagnostics).
    /// Exactly one of `shader` and `materialx` is given.
    #[serde(default)]
    pub shader: Option<toml::Spanned<String>>,
    /// A MaterialX document (relative to the scene file) whose material this is.
    #[serde(default)]
    pub materialx: Option<String>,
    /// The material of the `materialx` document (optional when it has one).
    #[serde(default)]
    pub name: Option<String>,
    /// Overrides of the top-level shader's parameters.
    #[serde(default)]
    pub params: BTreeMap<String, toml::Value>,
    /// Initial diffuse colour.
    #[serde(default, deserialize_with = "exact_opt")]
    pub kd: Option<[f32; 3]>,
    /// Initial specular colour.
    #[serde(default, deserialize_with = "exact_opt")]
    pub ks: Option<[f32; 3]>,
    /// Initial roughness.
    #[serde(default)]
    pub roughness: Option<f32>,
    /// Initial index of refraction.
    #[serde(default)]
    pub ior: Option<f32>,
    /// Initial opacity.
    #[serde(default)]
    pub opacity: Option<f32>,
    /// Emitted radiance; a material with non-zero emission turns its surfaces into area lights.
    #[serde(default, deserialize_with = "exact_opt")]
    pub emission: Option<[f32; 3]>,
}

/// A transform applied to an object: scale, then rotate about x, y, z (degrees), then translate.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransformSection {
    /// Translation.
    #[serde(default, deserialize_with = "exact_opt")]
    pub translate: Option<[f32; 3]>,
    /// Uniform or per-axis scale.
    #[serde(default)]
    pub scale: Option<toml::Value>,
    /// Rotation in degrees about x, y and z, applied in that order.
    #[serde(default, deserialize_with = "exact_opt")]
    pub rotate: Option<[f32; 3]>,
}

/// One `[[objects]]` entry.
#[derive(Debug, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum ObjectSection {
    /// An OBJ file with its MTL materials.
    Obj {
        /// The OBJ file, relative to the scene.
        file: String,
        /// A scene material for every face (overrides the MTL).
        #[serde(default)]
        material: Option<String>,
        /// MTL material name (or OBJ object name) → scene material.
        #[serde(default)]
        materials: BTreeMap<String, String>,
        /// A MaterialX document whose look assigns its materials to the OBJ's objects.
        #[serde(default)]
        materialx: Option<String>,
        /// The look of `materialx` (optional when the document has one).
        #[serde(default)]
        look: Option<String>,
        /// Placement.
        #[serde(default)]
        transform: TransformSection,
    },
    /// A sphere (tessellated).
    Sphere {
        /// Centre.
        #[serde(deserialize_with = "exact")]
        center: [f32; 3],
        /// Radius.
        radius: f32,
        /// Scene material.
        material: String,
        /// Latitude rings (default 64).
        #[serde(default)]
        rings: Option<u32>,
    },
    /// A square piece of plane through `point` with normal `normal`, `size` on a side.
    Plane {
        /// A point on the plane (the centre of the square).
        #[serde(deserialize_with = "exact")]
        point: [f32; 3],
        /// The normal (the side that faces the viewer does not matter).
        #[serde(deserialize_with = "exact")]
        normal: [f32; 3],
        /// Edge length.
        size: f32,
        /// Scene material.
        material: String,
    },
    /// A parallelogram `corner + s·edge_u + t·edge_v`, uv = (s, t).
    Quad {
        /// One corner.
        #[serde(deserialize_with = "exact")]
        corner: [f32; 3],
        /// The first edge.
        #[serde(deserialize_with = "exact")]
        edge_u: [f32; 3],
        /// The second edge.
        #[serde(deserialize_with = "exact")]
        edge_v: [f32; 3],
        /// Scene material.
        material: String,
    },
    /// An axis-aligned box (before `transform`).
    Box {
        /// The smallest corner.
        #[serde(deserialize_with = "exact")]
        min: [f32; 3],
        /// The largest corner.
        #[serde(deserialize_with = "exact")]
        max: [f32; 3],
        /// Scene material.
        material: String,
        /// Placement.
        #[serde(default)]
        transform: TransformSection,
    },
}
