//! Form factors by ray casting and the progressive-refinement shooting solver.

use super::patches::{grid_index, Patch, Patches};
use crate::error::SceneError;
use crate::geometry::{offset_origin, Geometry};
use crate::sampling::mix64;
use crate::scene::Scene;
use glam::Vec3;
use rayon::prelude::*;
use std::collections::HashMap;

/// At most this many patches: a finer `patch_size` is coarsened to stay below it.
pub const MAX_PATCHES: usize = 20_000;
/// At most this many shots, whatever the tolerance (and at most 64 per patch while the form
/// factors are cached, 4 per patch when each shot must recompute them).
pub const MAX_SHOTS: usize = 500_000;
/// Form factors are cached (one row per shooter) while the full matrix has at most this many
/// entries (64 MB of `f32`).
pub const MAX_CACHED_FORM_FACTORS: usize = 16 << 20;

/// The unoccluded form factor from the differential area at `p` with unit normal `n` to the
/// polygon `poly` that lies on the positive side of the plane (Lambert's contour formula):
/// `F = 1/(2π) · Σ_edges γ_e · n·ĝ_e`, with `γ_e` the angle the edge subtends and `ĝ_e` the
/// unit normal of the plane through `p` and the edge.
fn contour_form_factor(p: Vec3, n: Vec3, poly: &[Vec3]) -> f32 {
    let mut sum = 0.0f32;
    for k in 0..poly.len() {
        let a = (poly[k] - p).normalize_or_zero();
        let b = (poly[(k + 1) % poly.len()] - p).normalize_or_zero();
        let c = a.cross(b);
        let len = c.length();
        if len <= 0.0 || !len.is_finite() {
            continue;
        }
        let gamma = len.atan2(a.dot(b));
        sum += gamma * n.dot(c / len);
    }
    (sum / (2.0 * std::f32::consts::PI)).abs()
}

/// The part of triangle `v` with `n·(x − p) ≥ 0` (Sutherland–Hodgman against one plane).
fn clip_above(p: Vec3, n: Vec3, v: &[Vec3; 3]) -> Vec<Vec3> {
    let mut out = Vec::with_capacity(4);
    for k in 0..3 {
        let (a, b) = (v[k], v[(k + 1) % 3]);
        let (da, db) = (n.dot(a - p), n.dot(b - p));
        if da >= 0.0 {
            out.push(a);
        }
        if (da >= 0.0) != (db >= 0.0) {
            let t = da / (da - db);
            out.push(a + (b - a) * t);
        }
    }
    out
}

/// The form factor from the differential area at `p` (normal `n`) to `shooter`: exact for the
/// unoccluded part (Lambert's contour integral over the shooter clipped to each side of the
/// receiver's plane; both sides count, since patches are two-sided), times the fraction of
/// `samples` stratified points on the shooter that rays through `geometry` reach (if given).
pub fn point_to_patch_form_factor(
    geometry: Option<&Geometry>,
    p: Vec3,
    n: Vec3,
    shooter: &Patch,
    samples: u32,
    seed: u64,
) -> f32 {
    // A shooter in the receiver's own plane (coplanar, possibly overlapping geometry such as
    // the Cornell floor's block footprints) exchanges nothing; without this test the contour
    // integral of a polygon around `p` at a rounding-error height would be 1.
    let size = (shooter.v[1] - shooter.v[0])
        .length()
        .max((shooter.v[2] - shooter.v[0]).length());
    let height = shooter
        .v
        .iter()
        .map(|v| n.dot(*v - p).abs())
        .fold(0.0f32, f32::max);
    if height <= size * 1e-4 {
        return 0.0;
    }
    let above = clip_above(p, n, &shooter.v);
    let below = clip_above(p, -n, &shooter.v);
    let mut f = 0.0;
    if above.len() >= 3 {
        f += contour_form_factor(p, n, &above);
    }
    if below.len() >= 3 {
        f += contour_form_factor(p, -n, &below);
    }
    let Some(g) = geometry else {
        return f;
    };
    if f <= 0.0 {
        return 0.0;
    }
    let side = (samples as f32).sqrt().ceil().max(1.0) as u32;
    let [a, b, c] = shooter.v;
    let (mut seen, mut total) = (0u32, 0u32);
    let mut state = seed;
    for sy in 0..side {
        for sx in 0..side {
            state = mix64(state.wrapping_add(0x9e37_79b9_7f4a_7c15));
            let jx = (state >> 40) as f32 / (1u64 << 24) as f32;
            let jy = ((state >> 16) & 0xff_ffff) as f32 / (1u64 << 24) as f32;
            let (u1, u2) = (
                (sx as f32 + jx) / side as f32,
                (sy as f32 + jy) / side as f32,
            );
            // Uniform on the triangle (square-root parameterization).
            let su = u1.sqrt();
            let q = a * (1.0 - su) + b * (su * (1.0 - u2)) + c * (su * u2);
            let d = q - p;
            let dist = d.length();
            if dist.is_nan() || dist <= 0.0 {
                continue;
            }
            let dir = d / dist;
            total += 1;
            let o = offset_origin(p, n, dir);
            let end = (q - o).length() * (1.0 - 1e-3);
            if g.unoccluded(o, dir, end) {
                seen += 1;
            }
        }
    }
    if total == 0 {
        return 0.0;
    }
    f * seen as f32 / total as f32
}

/// A converged radiosity solution.
#[derive(Clone, Debug)]
pub struct Solution {
    /// The patches with their final radiance.
    pub patches: Patches,
    /// Outgoing radiance of each patch.
    pub radiance: Vec<Vec3>,
    /// Interpolated radiance at each grid vertex.
    pub vertex_radiance: Vec<Vec3>,
    /// Shots taken.
    pub shots: usize,
    /// Unshot power left, relative to the emitted power.
    pub residual: f32,
}

fn luminance(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

impl Solution {
    /// Solves the scene's radiosity (settings from `[render.radiosity]`).
    pub fn solve(scene: &Scene, geometry: &Geometry) -> Result<Solution, SceneError> {
        let rho: Vec<Vec3> = scene
            .materials
            .iter()
            .map(|m| Vec3::from(m.fields.kd).clamp(Vec3::ZERO, Vec3::splat(0.999)))
            .collect();
        let emission: Vec<Vec3> = scene
            .materials
            .iter()
            .map(|m| Vec3::from(m.fields.emission))
            .collect();
        let settings = &scene.settings.radiosity;
        let (_, half_diagonal) = geometry.bounds();
        let mut size = if settings.patch_size > 0.0 {
            settings.patch_size
        } else {
            half_diagonal / 5.0
        };
        // Coarsen until the patch count is bounded (estimated from the longest edges).
        loop {
            let estimate: f64 = scene
                .triangles
                .iter()
                .map(|t| {
                    let e = (t.p[1] - t.p[0])
                        .length()
                        .max((t.p[2] - t.p[1]).length())
                        .max((t.p[0] - t.p[2]).length());
                    let k = (e / size).ceil().clamp(1.0, 64.0) as f64;
                    k * k
                })
                .sum();
            if estimate <= MAX_PATCHES as f64 || !size.is_finite() {
                break;
            }
            size *= 1.5;
        }
        let patches = Patches::build(&scene.triangles, size, &rho, &emission);
        Ok(Solution::shoot(
            patches,
            Some(geometry),
            settings.rays,
            settings.tolerance,
            settings.max_rays,
            size,
        ))
    }

    /// Progressive refinement: repeatedly shoot the patch with the most unshot power to all
    /// others, until the total unshot power is below `tolerance` times the emitted power (or
    /// `max_rays` visibility rays are spent; the rest becomes an ambient term).
    pub fn shoot(
        patches: Patches,
        geometry: Option<&Geometry>,
        rays: u32,
        tolerance: f32,
        max_rays: u64,
        patch_size: f32,
    ) -> Solution {
        let ps = &patches.patches;
        let mut radiance: Vec<Vec3> = ps.iter().map(|p| p.emission).collect();
        let mut unshot = radiance.clone();
        let emitted: f32 = ps.iter().map(|p| luminance(p.emission) * p.area).sum();
        let mut shots = 0;
        let mut residual = 0.0;
        let cached = ps.len() * ps.len() <= MAX_CACHED_FORM_FACTORS;
        let mut rows: Vec<Option<std::sync::Arc<Vec<f32>>>> = if cached {
            vec![None; ps.len()]
        } else {
            Vec::new()
        };
        let mut ray_budget = max_rays;
        let max_shots = if cached { 64 * ps.len() } else { 4 * ps.len() }.clamp(16, MAX_SHOTS);
        if emitted > 0.0 {
            loop {
                let powers = unshot.iter().zip(ps).map(|(u, p)| luminance(*u) * p.area);
                let (mut i, mut best, mut left) = (0, -1.0f32, 0.0f32);
                for (k, w) in powers.enumerate() {
                    left += w;
                    if w > best {
                        (i, best) = (k, w);
                    }
                }
                residual = left / emitted;
                if residual < tolerance || shots >= max_shots || ray_budget == 0 {
                    break;
                }
                shots += 1;
                let shooter = ps[i];
                let du = unshot[i];
                unshot[i] = Vec3::ZERO;
                // The form factors from every patch to the shooter: computed on its first shot,
                // reused on later ones when the whole matrix fits the cache.
                let row = match rows.get(i).and_then(|r| r.as_ref()) {
                    Some(r) => r.clone(),
                    None => {
                        ray_budget = ray_budget.saturating_sub(ps.len() as u64 * rays as u64);
                        let r: std::sync::Arc<Vec<f32>> = std::sync::Arc::new(
                            ps.par_iter()
                                .enumerate()
                                .map(|(j, r)| {
                                    if j == i || r.rho == Vec3::ZERO {
                                        return 0.0;
                                    }
                                    let seed = mix64((i as u64) << 32 ^ j as u64);
                                    point_to_patch_form_factor(
                                        geometry, r.centre, r.normal, &shooter, rays, seed,
                                    )
                                })
                                .collect(),
                        );
                        if let Some(slot) = rows.get_mut(i) {
                            *slot = Some(r.clone());
                        }
                        r
                    }
                };
                let gains: Vec<Vec3> = ps
                    .iter()
                    .zip(row.iter())
                    .map(|(r, &f)| r.rho * du * f)
                    .collect();
                for (j, g) in gains.into_iter().enumerate() {
                    radiance[j] += g;
                    unshot[j] += g;
                }
            }
        }
        // Cohen et al.'s ambient term: the power still unshot, spread uniformly and
        // interreflected with the mean reflectance, so stopping early darkens nothing.
        let total_area: f32 = ps.iter().map(|p| p.area).sum();
        if total_area > 0.0 {
            let mean_rho = ps.iter().map(|p| p.rho * p.area).sum::<Vec3>() / total_area;
            let unshot_mean = ps
                .iter()
                .zip(&unshot)
                .map(|(p, u)| *u * p.area)
                .sum::<Vec3>()
                / total_area;
            let ambient = unshot_mean / (Vec3::ONE - mean_rho).max(Vec3::splat(1e-3));
            for (l, p) in radiance.iter_mut().zip(ps) {
                *l += p.rho * ambient;
            }
        }
        let vertex_radiance = interpolate(&patches, &radiance, patch_size);
        Solution {
            patches,
            radiance,
            vertex_radiance,
            shots,
            residual,
        }
    }

    /// The interpolated solution at barycentric `(b1, b2)` of scene triangle `tri`.
    pub fn lookup(&self, tri: u32, b1: f32, b2: f32) -> Vec3 {
        let t = tri as usize;
        let (Some(&k), Some(&first)) =
            (self.patches.level.get(t), self.patches.first_vertex.get(t))
        else {
            return Vec3::ZERO;
        };
        let (x, y) = (b1.clamp(0.0, 1.0) * k as f32, b2.clamp(0.0, 1.0) * k as f32);
        let i = (x.floor() as u32).min(k - 1);
        let j = (y.floor() as u32).min(k - 1 - i);
        let (fx, fy) = (
            (x - i as f32).clamp(0.0, 1.0),
            (y - j as f32).clamp(0.0, 1.0),
        );
        let v = |a: u32, b: u32| {
            self.vertex_radiance
                .get((first + grid_index(a, b, k)) as usize)
                .copied()
                .unwrap_or(Vec3::ZERO)
        };
        if fx + fy <= 1.0 {
            v(i, j) * (1.0 - fx - fy) + v(i + 1, j) * fx + v(i, j + 1) * fy
        } else if i + j + 2 <= k {
            // The upper cell (i+1, j), (i+1, j+1), (i, j+1).
            v(i + 1, j + 1) * (fx + fy - 1.0) + v(i, j + 1) * (1.0 - fx) + v(i + 1, j) * (1.0 - fy)
        } else {
            // Past the hypotenuse by rounding: project back onto it.
            let s = fx + fy;
            v(i + 1, j) * (fx / s) + v(i, j + 1) * (fy / s)
        }
    }
}

/// Vertex values: the area-weighted mean of the patches touching each vertex, merged across
/// triangles that share the vertex's position and plane (so quads do not show their diagonal).
fn interpolate(patches: &Patches, radiance: &[Vec3], patch_size: f32) -> Vec<Vec3> {
    let q = (patch_size * 1e-3).max(f32::MIN_POSITIVE);
    let key = |p: Vec3, n: Vec3| -> [i64; 6] {
        let n = if n.x < 0.0 || (n.x == 0.0 && (n.y < 0.0 || (n.y == 0.0 && n.z < 0.0))) {
            -n
        } else {
            n
        };
        [
            (p.x / q).round() as i64,
            (p.y / q).round() as i64,
            (p.z / q).round() as i64,
            (n.x * 16.0).round() as i64,
            (n.y * 16.0).round() as i64,
            (n.z * 16.0).round() as i64,
        ]
    };
    let mut acc: HashMap<[i64; 6], (Vec3, f32)> = HashMap::new();
    let mut vertex_key: Vec<Option<[i64; 6]>> = vec![None; patches.vertex_count as usize];
    for (p, l) in patches.patches.iter().zip(radiance) {
        for (c, &vi) in p.v.iter().zip(&p.vertices) {
            let k = key(*c, p.normal);
            let e = acc.entry(k).or_insert((Vec3::ZERO, 0.0));
            e.0 += *l * p.area;
            e.1 += p.area;
            vertex_key[vi as usize] = Some(k);
        }
    }
    vertex_key
        .into_iter()
        .map(|k| {
            k.and_then(|k| acc.get(&k))
                .map_or(Vec3::ZERO, |(s, a)| *s / *a)
        })
        .collect()
}
