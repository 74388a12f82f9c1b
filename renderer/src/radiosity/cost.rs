//! What the radiosity solve costs, estimated before it runs: its memory ([`memory_bytes`]) and
//! its worst-case time ([`check_time`]), from the solver's own limits; [`reserve`] asks the
//! scene's limits for both.

use super::patches::Patch;
use super::solve::{MAX_CACHED_FORM_FACTORS, MAX_PATCHES, MAX_SHOTS};
use crate::budget::time::parallelism;
use crate::error::SceneError;
use crate::geometry::RAY_NANOS;
use crate::scene::Scene;

/// The working memory and the kept memory (bytes) of the radiosity solution of a scene of
/// `triangles` triangles. The solver coarsens its patches to at most
/// [`MAX_PATCHES`] but keeps one per triangle at least, and
/// has up to three grid vertices per patch. Kept: the patches with their radiance, the
/// vertex radiance, two words per triangle. Working: the unshot power and gains, the
/// form-factor cache (or one row), and the vertex interpolation's hash map and keys.
pub fn memory_bytes(triangles: u64) -> (u64, u64) {
    let patches = triangles.max(MAX_PATCHES as u64);
    let vertices = patches.saturating_mul(3);
    let patch = std::mem::size_of::<Patch>() as u64 + 12;
    // Per patch and per vertex, two sides of total and indirect radiance.
    let kept = patches
        .saturating_mul(patch + 36)
        .saturating_add(vertices.saturating_mul(48))
        .saturating_add(triangles.saturating_mul(8));
    // Two receiver sides per form-factor entry.
    let cache = patches
        .saturating_mul(patches)
        .min(MAX_CACHED_FORM_FACTORS as u64)
        .max(patches)
        .saturating_mul(8);
    // A hash map entry of the interpolation (48-byte key, 16-byte value, control byte,
    // load factor 7/8, doubling) and an optional key per vertex.
    let working = cache
        .saturating_add(patches.saturating_mul(48))
        .saturating_add(vertices.saturating_mul(2 * (2 * 80 + 56)));
    (working, kept)
}

/// Checks the radiosity solve's worst-case time against
/// [`Limits::max_frame_seconds`](crate::budget::Limits::max_frame_seconds): its visibility rays are
/// at most `render.radiosity.max_rays`, and at most `rays` per form factor: one row of form factors
/// per patch when the whole matrix fits the cache (each row is computed once), else one row per
/// shot (at most 4 per patch), at [`RAY_NANOS`] each on every core.
pub fn check_time(scene: &Scene) -> Result<(), SceneError> {
    let Some(max) = scene.limits.max_frame_seconds else {
        return Ok(());
    };
    let settings = &scene.settings.radiosity;
    let patches = (scene.triangles.len() as u64).max(MAX_PATCHES as u64);
    let pairs = patches.saturating_mul(patches);
    let rows = if pairs <= MAX_CACHED_FORM_FACTORS as u64 {
        patches
    } else {
        patches.saturating_mul(4).min(MAX_SHOTS as u64)
    };
    let rays = rows
        .saturating_mul(patches)
        .saturating_mul(settings.rays as u64)
        .min(settings.max_rays);
    let seconds = rays as f64 * RAY_NANOS as f64 * 1e-9 / parallelism(usize::MAX);
    if seconds > max {
        return Err(SceneError::FrameCost {
            path: scene.path.clone(),
            seconds,
            limit: max,
            what: format!(
                "the radiosity solve: up to {rays} visibility rays (render.radiosity.rays per \
                 pair of patches, at most render.radiosity.max_rays)"
            ),
        });
    }
    Ok(())
}

/// Checks the solve of `scene` against its limits before it runs: its working memory
/// checked, what the solution keeps held, and its worst-case time ([`check_time`]).
pub fn reserve(scene: &mut Scene) -> Result<(), SceneError> {
    let (working, kept) = memory_bytes(scene.triangles.len() as u64);
    let what = "the radiosity patches";
    scene.limits.memory.check(&scene.path, what, working)?;
    scene.limits.memory.hold(&scene.path, what, kept)?;
    check_time(scene)
}
