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
/// At most this many shots, whatever the tolerance.
pub const MAX_SHOTS: usize = 20_000;

/// The form factor from the differential area at `p` (normal `n`) to `shooter`, estimated
/// with `samples` stratified points on the shooter, each weighted by Wallace et al.'s
/// disk approximation `cos θ_p cos θ_s dA / (π r² + dA)` and tested for visibility through
/// `geometry` (if given). Both sides of both surfaces count (patches are two-sided).
pub fn point_to_patch_form_factor(
    geometry: Option<&Geometry>,
    p: Vec3,
    n: Vec3,
    shooter: &Patch,
    samples: u32,
    seed: u64,
) -> f32 {
    let side = (samples as f32).sqrt().ceil().max(1.0) as u32;
    let count = side * side;
    let da = shooter.area / count as f32;
    let [a, b, c] = shooter.v;
    let mut sum = 0.0f32;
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
            let r2 = d.length_squared();
            if r2.is_nan() || r2 <= 0.0 {
                continue;
            }
            let dir = d / r2.sqrt();
            let cos_p = n.dot(dir).abs();
            let cos_s = shooter.normal.dot(dir).abs();
            if cos_p == 0.0 || cos_s == 0.0 {
                continue;
            }
            if let Some(g) = geometry {
                let o = offset_origin(p, n, dir);
                let end = (q - o).length() * (1.0 - 1e-3);
                if !g.unoccluded(o, dir, end) {
                    continue;
                }
            }
            sum += cos_p * cos_s * da / (std::f32::consts::PI * r2 + da);
        }
    }
    sum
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
            size,
        ))
    }

    /// Progressive refinement: repeatedly shoot the patch with the most unshot power to all
    /// others, until the largest unshot power is below `tolerance` times the emitted power.
    pub fn shoot(
        patches: Patches,
        geometry: Option<&Geometry>,
        rays: u32,
        tolerance: f32,
        patch_size: f32,
    ) -> Solution {
        let ps = &patches.patches;
        let mut radiance: Vec<Vec3> = ps.iter().map(|p| p.emission).collect();
        let mut unshot = radiance.clone();
        let emitted: f32 = ps.iter().map(|p| luminance(p.emission) * p.area).sum();
        let mut shots = 0;
        let mut residual = 0.0;
        if emitted > 0.0 {
            loop {
                let (i, power) = unshot
                    .iter()
                    .zip(ps)
                    .map(|(u, p)| luminance(*u) * p.area)
                    .enumerate()
                    .fold(
                        (0, -1.0f32),
                        |best, (i, w)| if w > best.1 { (i, w) } else { best },
                    );
                residual = power / emitted;
                if residual < tolerance || shots >= MAX_SHOTS {
                    break;
                }
                shots += 1;
                let shooter = ps[i];
                let du = unshot[i];
                unshot[i] = Vec3::ZERO;
                let gains: Vec<Vec3> = ps
                    .par_iter()
                    .enumerate()
                    .map(|(j, r)| {
                        if j == i || r.rho == Vec3::ZERO {
                            return Vec3::ZERO;
                        }
                        let seed = mix64((shots as u64) << 32 ^ j as u64);
                        let f = point_to_patch_form_factor(
                            geometry, r.centre, r.normal, &shooter, rays, seed,
                        );
                        r.rho * du * f
                    })
                    .collect();
                for (j, g) in gains.into_iter().enumerate() {
                    radiance[j] += g;
                    unshot[j] += g;
                }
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
