//! Radiosity: the scene's triangles subdivided into patches, form factors from the exact
//! point-to-polygon contour integral with visibility estimated by ray casting through the BVH, a
//! progressive-refinement (shooting) solver, and the solution interpolated at patch vertices — what
//! `radiosity()` returns to shaders.
//!
//! Units: the solution is the diffuse *radiance* leaving each surface (radiosity / π),
//! emission included, so `L = Le + ρ Σ F·L` and a closed enclosure of uniform reflectance ρ
//! and emission Le converges to `Le / (1 − ρ)`. Each patch has two sides with their own
//! radiance (light arriving on one side is reflected back into that side's half space), and
//! emitters emit from their front side only, as the renderer's area lights do. Besides the
//! total, the solution keeps the *indirect* part (light reflected at least once before it
//! arrives), which a two-pass method adds to direct light computed by light sampling.
//! Reflectance is the material's `kd` field, emission its `emission` field.
//!
//! Only computed when some program calls `radiosity()`.

mod cost;
mod patches;
mod solve;

pub use cost::{check_time, memory_bytes, reserve};
pub use patches::{Patch, Patches};
pub use solve::{
    point_to_patch_form_factor, point_to_patch_form_factors, Part, Sides, Solution, Stop, BACK,
    FRONT, MAX_CACHED_FORM_FACTORS, MAX_PATCHES, MAX_SHOTS,
};
