//! Form factors by ray casting and the progressive-refinement shooting solver.

use super::patches::{grid_index, Patch, Patches};
use crate::error::SceneError;
use crate::geometry::{offset_origin, Geometry};
use crate::sampling::mix64;
use crate::scene::Scene;
use glam::Vec3;
use rayon::prelude::*;
use std::collections::HashMap;

/// At most this many patches: a finer `patch_size` is coarsened to stay below it, so the
/// form factors of every pair fit the cache ([`MAX_CACHED_FORM_FACTORS`]) and each row is
/// computed once.
pub const MAX_PATCHES: usize = 4096;
/// At most this many shots, whatever the tolerance (and at most 64 per patch while the form
/// factors are cached, 4 per patch when each shot must recompute them).
pub const MAX_SHOTS: usize = 500_000;
/// Form factors are cached (one row per shooter, both receiver sides per entry) while the
/// full matrix has at most this many entries (128 MB of `[f32; 2]`).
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

/// The two sides of a patch: [`FRONT`] faces along its winding normal, [`BACK`] away from it.
pub type Sides<T> = [T; 2];
/// Index of the side a patch's winding normal points out of.
pub const FRONT: usize = 0;
/// Index of the other side.
pub const BACK: usize = 1;

/// The form factors from the differential area at `p` (unit normal `n`) to `shooter`, seen from
/// each side of the receiver: `[front, back]`, where the front looks along `n` and the back
/// along `−n`. Each is exact for the unoccluded part (Lambert's contour integral over the part
/// of the shooter on that side of the receiver's plane), times the fraction of the stratified
/// sample points of that part that rays through `geometry` reach (if given; `samples` points in
/// all).
pub fn point_to_patch_form_factors(
    geometry: Option<&Geometry>,
    p: Vec3,
    n: Vec3,
    shooter: &Patch,
    samples: u32,
    seed: u64,
) -> Sides<f32> {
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
        return [0.0; 2];
    }
    let mut f = [0.0f32; 2];
    for (side, normal) in [(FRONT, n), (BACK, -n)] {
        let part = clip_above(p, normal, &shooter.v);
        if part.len() >= 3 {
            f[side] = contour_form_factor(p, normal, &part);
        }
    }
    let Some(g) = geometry else {
        return f;
    };
    if f == [0.0; 2] {
        return f;
    }
    let side_count = (samples as f32).sqrt().ceil().max(1.0) as u32;
    let [a, b, c] = shooter.v;
    let (mut seen, mut total) = ([0u32; 2], [0u32; 2]);
    let mut state = seed;
    for sy in 0..side_count {
        for sx in 0..side_count {
            state = mix64(state.wrapping_add(0x9e37_79b9_7f4a_7c15));
            let jx = (state >> 40) as f32 / (1u64 << 24) as f32;
            let jy = ((state >> 16) & 0xff_ffff) as f32 / (1u64 << 24) as f32;
            let (u1, u2) = (
                (sx as f32 + jx) / side_count as f32,
                (sy as f32 + jy) / side_count as f32,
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
            let (side, normal) = if n.dot(dir) >= 0.0 {
                (FRONT, n)
            } else {
                (BACK, -n)
            };
            if f[side] <= 0.0 {
                continue;
            }
            total[side] += 1;
            let o = offset_origin(p, normal, dir);
            let end = (q - o).length() * (1.0 - 1e-3);
            if g.unoccluded(o, dir, end) {
                seen[side] += 1;
            }
        }
    }
    for side in [FRONT, BACK] {
        f[side] = if total[side] == 0 {
            // No sample point landed on this side's (thin) part of the shooter: nothing seen.
            0.0
        } else {
            f[side] * seen[side] as f32 / total[side] as f32
        };
    }
    f
}

/// [`point_to_patch_form_factors`] of both sides together (for a receiver that is lit from
/// both sides, such as the analytic test configurations).
pub fn point_to_patch_form_factor(
    geometry: Option<&Geometry>,
    p: Vec3,
    n: Vec3,
    shooter: &Patch,
    samples: u32,
    seed: u64,
) -> f32 {
    let [front, back] = point_to_patch_form_factors(geometry, p, n, shooter, samples, seed);
    front + back
}

/// Which part of the solution a lookup wants.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Part {
    /// All the radiance leaving the surface: its emission, the light sources' light it
    /// reflects (direct) and the rest (indirect).
    All,
    /// Only the light that reached the surface after at least one reflection elsewhere: what
    /// a renderer adds to its own direct lighting in a two-pass method.
    Indirect,
}

/// A converged radiosity solution.
///
/// Every patch has two sides, each with its own radiance: light arriving on a side's half
/// space is reflected back into it, so a wall lit from inside a room is dark outside, and a
/// box lit on its top does not light its inside. Emitters emit from their front side only
/// (the side their winding normal points to, as the renderer's area lights do).
#[derive(Clone, Debug)]
pub struct Solution {
    /// The patches.
    pub patches: Patches,
    /// Outgoing radiance of each side of each patch.
    pub radiance: Vec<Sides<Vec3>>,
    /// The indirect part of `radiance` ([`Part::Indirect`]).
    pub indirect: Vec<Sides<Vec3>>,
    /// Interpolated radiance at each grid vertex, per side.
    pub vertex_radiance: Vec<Sides<Vec3>>,
    /// Interpolated indirect radiance at each grid vertex, per side.
    pub vertex_indirect: Vec<Sides<Vec3>>,
    /// Shots taken.
    pub shots: usize,
    /// Unshot power left, relative to the emitted power.
    pub residual: f32,
    /// The tolerance the solve was asked for.
    pub tolerance: f32,
    /// Why the solve stopped.
    pub stop: Stop,
}

/// Why a radiosity solve stopped shooting.
#[derive(Copy, Clone, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Stop {
    /// The unshot power fell below the tolerance (or nothing emits).
    Converged,
    /// The visibility rays allowed (`max_rays`) were spent.
    MaxRays,
    /// The most shots the solver takes ([`MAX_SHOTS`], fewer for few patches) were taken.
    MaxShots,
}

impl Stop {
    /// Why a solve that emitted `emitted` stopped with `residual` unshot and `rays_left` of
    /// its visibility rays.
    fn after(emitted: f32, residual: f32, tolerance: f32, rays_left: u64) -> Stop {
        if emitted <= 0.0 || residual < tolerance {
            Stop::Converged
        } else if rays_left == 0 {
            Stop::MaxRays
        } else {
            Stop::MaxShots
        }
    }
}

fn luminance(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// The side of `shooter`'s plane the point `p` lies on.
fn side_of(shooter: &Patch, p: Vec3) -> usize {
    if shooter.normal.dot(p - shooter.centre) >= 0.0 {
        FRONT
    } else {
        BACK
    }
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
            size *= 1.25;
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

    /// Progressive refinement: repeatedly shoot the patch side with the most unshot power to
    /// every patch side it can reach, until the total unshot power is below `tolerance` times
    /// the emitted power (or `max_rays` visibility rays are spent, or [`MAX_SHOTS`] shots;
    /// [`Solution::stop`] says which).
    /// What is left unshot is reported as [`Solution::residual`], not spread as an ambient
    /// term: an ambient term lights surfaces no light reaches.
    pub fn shoot(
        patches: Patches,
        geometry: Option<&Geometry>,
        rays: u32,
        tolerance: f32,
        max_rays: u64,
        patch_size: f32,
    ) -> Solution {
        let ps = &patches.patches;
        let n = ps.len();
        let mut radiance: Vec<Sides<Vec3>> = ps.iter().map(|p| [p.emission, Vec3::ZERO]).collect();
        let mut indirect: Vec<Sides<Vec3>> = vec![[Vec3::ZERO; 2]; n];
        // Unshot radiance, split into emitted light not yet shot (what it lights is direct
        // light) and reflected light (what it lights is indirect).
        let mut unshot_emitted: Vec<Sides<Vec3>> = ps
            .iter()
            .map(|p| [if p.shoots { p.emission } else { Vec3::ZERO }, Vec3::ZERO])
            .collect();
        let mut unshot_reflected: Vec<Sides<Vec3>> = vec![[Vec3::ZERO; 2]; n];
        let emitted: f32 = ps
            .iter()
            .filter(|p| p.shoots)
            .map(|p| luminance(p.emission) * p.area)
            .sum();
        let mut shots = 0;
        let mut residual = 0.0;
        let cached = n * n <= MAX_CACHED_FORM_FACTORS;
        let mut rows: Vec<Option<std::sync::Arc<Vec<Sides<f32>>>>> =
            if cached { vec![None; n] } else { Vec::new() };
        let mut ray_budget = max_rays;
        let max_shots = if cached { 64 * n } else { 4 * n }.clamp(16, MAX_SHOTS);
        if emitted > 0.0 {
            loop {
                let (mut best, mut best_power, mut left) = ((0, FRONT), -1.0f32, 0.0f32);
                for (k, p) in ps.iter().enumerate() {
                    for side in [FRONT, BACK] {
                        let w =
                            luminance(unshot_emitted[k][side] + unshot_reflected[k][side]) * p.area;
                        left += w;
                        if w > best_power {
                            (best, best_power) = ((k, side), w);
                        }
                    }
                }
                residual = left / emitted;
                if residual < tolerance || shots >= max_shots || ray_budget == 0 {
                    break;
                }
                shots += 1;
                let (i, side) = best;
                let shooter = ps[i];
                let du_emitted = std::mem::take(&mut unshot_emitted[i][side]);
                let du_reflected = std::mem::take(&mut unshot_reflected[i][side]);
                // The form factors from every patch to the shooter: computed on its first shot,
                // reused on later ones when the whole matrix fits the cache.
                let row = match rows.get(i).and_then(|r| r.as_ref()) {
                    Some(r) => r.clone(),
                    None => {
                        ray_budget = ray_budget.saturating_sub(n as u64 * rays as u64);
                        let r: std::sync::Arc<Vec<Sides<f32>>> = std::sync::Arc::new(
                            ps.par_iter()
                                .enumerate()
                                .map(|(j, r)| {
                                    if j == i || r.rho == Vec3::ZERO {
                                        return [0.0; 2];
                                    }
                                    let seed = mix64((i as u64) << 32 ^ j as u64);
                                    point_to_patch_form_factors(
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
                for (j, (r, f)) in ps.iter().zip(row.iter()).enumerate() {
                    // The shooter's side lights only what lies on that side of its plane.
                    if *f == [0.0; 2] || side_of(&shooter, r.centre) != side {
                        continue;
                    }
                    for t in [FRONT, BACK] {
                        if f[t] == 0.0 {
                            continue;
                        }
                        let direct = r.rho * du_emitted * f[t];
                        let bounced = r.rho * du_reflected * f[t];
                        radiance[j][t] += direct + bounced;
                        indirect[j][t] += bounced;
                        if r.shoots {
                            unshot_reflected[j][t] += direct + bounced;
                        }
                    }
                }
            }
        }
        let vertex_radiance = interpolate(&patches, &radiance, patch_size);
        let vertex_indirect = interpolate(&patches, &indirect, patch_size);
        Solution {
            patches,
            radiance,
            indirect,
            vertex_radiance,
            vertex_indirect,
            shots,
            residual,
            tolerance,
            stop: Stop::after(emitted, residual, tolerance, ray_budget),
        }
    }

    /// The interpolated solution at barycentric `(b1, b2)` of scene triangle `tri`, on its
    /// `side` ([`FRONT`] for the side the winding normal points to).
    pub fn lookup(&self, tri: u32, b1: f32, b2: f32, side: usize, part: Part) -> Vec3 {
        let values = match part {
            Part::All => &self.vertex_radiance,
            Part::Indirect => &self.vertex_indirect,
        };
        let side = side.min(BACK);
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
            values
                .get((first + grid_index(a, b, k)) as usize)
                .map_or(Vec3::ZERO, |v| v[side])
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

/// Vertex values of each side: the area-weighted mean of the patch sides touching each vertex,
/// merged across triangles that share the vertex's position and the side's facing direction
/// (so quads do not show their diagonal, whichever way each triangle is wound).
fn interpolate(patches: &Patches, values: &[Sides<Vec3>], patch_size: f32) -> Vec<Sides<Vec3>> {
    let q = (patch_size * 1e-3).max(f32::MIN_POSITIVE);
    let key = |p: Vec3, n: Vec3| -> [i64; 6] {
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
    let mut vertex_key: Vec<Sides<Option<[i64; 6]>>> =
        vec![[None; 2]; patches.vertex_count as usize];
    for (p, l) in patches.patches.iter().zip(values) {
        for (side, facing) in [(FRONT, p.normal), (BACK, -p.normal)] {
            for (c, &vi) in p.v.iter().zip(&p.vertices) {
                let k = key(*c, facing);
                let e = acc.entry(k).or_insert((Vec3::ZERO, 0.0));
                e.0 += l[side] * p.area;
                e.1 += p.area;
                vertex_key[vi as usize][side] = Some(k);
            }
        }
    }
    vertex_key
        .into_iter()
        .map(|keys| {
            keys.map(|k| {
                k.and_then(|k| acc.get(&k))
                    .map_or(Vec3::ZERO, |(s, a)| *s / *a)
            })
        })
        .collect()
}
