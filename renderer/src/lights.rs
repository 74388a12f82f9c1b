//! Lights as the shaders' light loop sees them: point, directional, quad area lights and
//! emissive meshes (MTL `Ke` or a scene material's `emission`), each sampled per shading point.
//!
//! A sample returns `Cl`, the irradiance it delivers at normal incidence (the light loop's
//! `Cl` field; a shader multiplies it by the cosine at the receiver): for a point light
//! `I / d²`; for an area light sampled uniformly over its area `A`, `Le · cos θ_light · A / d²`
//! (the Monte Carlo estimate of its irradiance), zero from behind a one-sided emitter.
//!
//! Each sample also carries the solid-angle density of its direction (the light loop's
//! `Lpdf`), which a path tracer needs to weigh light samples against the directions its BSDF
//! sampling finds the same light by (multiple importance sampling): `d² / (cos θ_light · A)`
//! for area lights, `cos θ / π` for the environment, `+∞` for point and directional lights
//! (no sampled direction ever finds them). [`Light::pdf_of_point`] gives the same density for
//! a point a ray found on an emitter.

use crate::budget::MemoryBudget;
use crate::error::SceneError;
use crate::scene::{MaterialSpec, Triangle};
use glam::Vec3;
use std::path::Path;

/// An emissive triangle of a mesh light.
#[derive(Copy, Clone, Debug)]
pub struct EmitterTri {
    /// First vertex.
    pub v0: Vec3,
    /// Edge to the second vertex.
    pub e1: Vec3,
    /// Edge to the third vertex.
    pub e2: Vec3,
    /// Unit winding normal (the emitting side).
    pub normal: Vec3,
}

/// A light.
#[derive(Clone, Debug)]
pub enum Light {
    /// A point light.
    Point {
        /// Position.
        position: Vec3,
        /// Intensity.
        intensity: Vec3,
    },
    /// A directional light.
    Directional {
        /// Unit direction towards the light (opposite to the travel direction).
        to_light: Vec3,
        /// Irradiance.
        irradiance: Vec3,
    },
    /// A uniform environment, sampled cosine-weighted about the shading normal; `Cl` is
    /// `π · Le / cos θ` so that `Cl · cos θ` is the irradiance estimate `π · Le`.
    Environment {
        /// Radiance.
        radiance: Vec3,
    },
    /// A parallelogram area light.
    Quad {
        /// Corner.
        corner: Vec3,
        /// First edge.
        edge_u: Vec3,
        /// Second edge.
        edge_v: Vec3,
        /// Unit normal (the emitting side).
        normal: Vec3,
        /// Area.
        area: f32,
        /// Radiance.
        radiance: Vec3,
        /// Emits on both sides.
        two_sided: bool,
    },
    /// The emissive triangles of one material, sampled by area.
    Mesh {
        /// The material they belong to.
        material: u32,
        /// The triangles (emitting towards their winding normal).
        tris: Vec<EmitterTri>,
        /// Cumulative areas.
        cdf: Vec<f32>,
        /// Total area.
        area: f32,
        /// Radiance.
        radiance: Vec3,
    },
}

/// One light sample as seen from a shading point.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct LightSample {
    /// Unit direction to the sampled point.
    pub l: Vec3,
    /// Irradiance at normal incidence (zero if the point sees the emitter's back).
    pub cl: Vec3,
    /// Distance to the sampled point.
    pub dist: f32,
    /// Solid-angle density of `l` (0 where `cl` is zero for want of a direction, `+∞` for
    /// lights no sampled direction can find).
    pub pdf: f32,
}

impl LightSample {
    /// No light: a light at the point itself or seen from behind.
    pub const NONE: LightSample = LightSample {
        l: Vec3::ZERO,
        cl: Vec3::ZERO,
        dist: 0.0,
        pdf: 0.0,
    };
}

impl Light {
    /// The solid-angle density with which [`Light::sample`] picks, from a point at distance
    /// `dist`, a point of this light whose emitting side is seen under the cosine `cos` (the
    /// density a ray that found the point by other means is weighed against). `+∞` for lights
    /// no ray can hit; for the environment, see [`Light::environment_pdf`].
    pub fn pdf_of_point(&self, dist: f32, cos: f32) -> f32 {
        match self {
            Light::Point { .. } | Light::Directional { .. } => f32::INFINITY,
            Light::Environment { .. } => 0.0,
            Light::Quad {
                area, two_sided, ..
            } => area_pdf(dist, if *two_sided { cos.abs() } else { cos }, *area),
            Light::Mesh { area, .. } => area_pdf(dist, cos, *area),
        }
    }

    /// The density with which the environment light samples direction `dir` from a point
    /// with normal `n`: `cos θ / π` (0 below the horizon).
    pub fn environment_pdf(n: Vec3, dir: Vec3) -> f32 {
        let n = n.normalize_or_zero();
        let cos = n.dot(dir);
        if cos > 1e-6 {
            cos / std::f32::consts::PI
        } else {
            0.0
        }
    }

    /// A directional light whose light travels along the unit vector `direction`.
    pub fn directional(direction: Vec3, irradiance: Vec3) -> Light {
        Light::Directional {
            to_light: -direction,
            irradiance,
        }
    }

    /// The parallelogram `corner + s·edge_u + t·edge_v` (of non-zero area), emitting
    /// `radiance` towards `cross(edge_u, edge_v)`, or both ways if `two_sided`.
    pub fn quad(
        corner: Vec3,
        edge_u: Vec3,
        edge_v: Vec3,
        radiance: Vec3,
        two_sided: bool,
    ) -> Light {
        let n = edge_u.cross(edge_v);
        Light::Quad {
            corner,
            edge_u,
            edge_v,
            normal: n.normalize(),
            area: n.length(),
            radiance,
            two_sided,
        }
    }

    /// Samples the light from `p` (shading normal `n`) with three uniform numbers. `far` is a
    /// distance beyond the whole scene (for directional and environment lights).
    pub fn sample(&self, p: Vec3, n: Vec3, u: [f32; 3], far: f32) -> LightSample {
        let towards = |q: Vec3| -> (Vec3, f32) {
            let d = q - p;
            let dist = d.length();
            if dist > 0.0 {
                (d / dist, dist)
            } else {
                (Vec3::ZERO, 0.0)
            }
        };
        match self {
            Light::Point {
                position,
                intensity,
            } => {
                let (l, dist) = towards(*position);
                let cl = if dist > 0.0 {
                    *intensity / (dist * dist)
                } else {
                    Vec3::ZERO
                };
                LightSample {
                    l,
                    cl,
                    dist,
                    pdf: f32::INFINITY,
                }
            }
            Light::Directional {
                to_light,
                irradiance,
            } => LightSample {
                l: *to_light,
                cl: *irradiance,
                dist: far,
                pdf: f32::INFINITY,
            },
            Light::Environment { radiance } => {
                let n = n.normalize_or_zero();
                if n == Vec3::ZERO || !n.is_finite() {
                    return LightSample {
                        dist: far,
                        ..LightSample::NONE
                    };
                }
                // Cosine-weighted direction (Malley's method) in the frame of n.
                let (t, b) = n.any_orthonormal_pair();
                let r = u[0].sqrt();
                let phi = 2.0 * std::f32::consts::PI * u[1];
                let (x, y) = (r * phi.cos(), r * phi.sin());
                let z = (1.0 - u[0]).max(0.0).sqrt();
                let l = (t * x + b * y + n * z).normalize();
                let cos = n.dot(l);
                let (cl, pdf) = if cos > 1e-6 {
                    (
                        *radiance * (std::f32::consts::PI / cos),
                        cos / std::f32::consts::PI,
                    )
                } else {
                    (Vec3::ZERO, 0.0)
                };
                LightSample {
                    l,
                    cl,
                    dist: far,
                    pdf,
                }
            }
            Light::Quad {
                corner,
                edge_u,
                edge_v,
                normal,
                area,
                radiance,
                two_sided,
            } => {
                let q = *corner + *edge_u * u[0] + *edge_v * u[1];
                let (l, dist) = towards(q);
                let mut cos = -normal.dot(l);
                if *two_sided {
                    cos = cos.abs();
                }
                area_sample(l, dist, cos, *area, *radiance)
            }
            Light::Mesh {
                tris,
                cdf,
                area,
                radiance,
                ..
            } => {
                let target = u[2] * area;
                let i = cdf.partition_point(|&c| c <= target).min(tris.len() - 1);
                let t = tris[i];
                // Uniform point in the triangle (square-root parameterization).
                let su = u[0].sqrt();
                let (b1, b2) = (su * (1.0 - u[1]), su * u[1]);
                let q = t.v0 + t.e1 * b1 + t.e2 * b2;
                let (l, dist) = towards(q);
                area_sample(l, dist, -t.normal.dot(l), *area, *radiance)
            }
        }
    }
}

fn area_sample(l: Vec3, dist: f32, cos: f32, area: f32, radiance: Vec3) -> LightSample {
    if cos > 0.0 && dist > 0.0 {
        LightSample {
            l,
            cl: radiance * (cos * area / (dist * dist)),
            dist,
            pdf: area_pdf(dist, cos, area),
        }
    } else {
        LightSample {
            l,
            dist,
            ..LightSample::NONE
        }
    }
}

/// The solid-angle density of a point chosen uniformly on an area `area`, seen at distance
/// `dist` under the cosine `cos` at the emitter: `d² / (cos · A)` (0 from behind).
fn area_pdf(dist: f32, cos: f32, area: f32) -> f32 {
    if cos > 0.0 && area > 0.0 {
        dist * dist / (cos * area)
    } else {
        0.0
    }
}

/// The index in `lights` (as [`mesh_lights`] appends them, after the scene's own lights and
/// in material order) of the mesh light of `material`'s surfaces, if it emits.
pub fn mesh_light_of(lights: &[Light], material: u32) -> Option<usize> {
    let first = lights.partition_point(|l| !matches!(l, Light::Mesh { .. }));
    let mesh = &lights[first..];
    let found = mesh.binary_search_by_key(&material, |l| match l {
        Light::Mesh { material, .. } => *material,
        _ => u32::MAX,
    });
    found.ok().map(|i| first + i)
}

/// The summed radiance of the environment lights among `lights`.
pub fn environment_radiance(lights: &[Light]) -> Vec3 {
    lights
        .iter()
        .map(|l| match l {
            Light::Environment { radiance } => *radiance,
            _ => Vec3::ZERO,
        })
        .sum()
}

/// Bytes a mesh light keeps per emissive triangle: the triangle and its cumulative area.
pub const EMITTER_BYTES: u64 = (std::mem::size_of::<EmitterTri>() + 4) as u64;

/// One mesh light per emissive material (non-zero `emission`) with triangles of positive
/// area, in material order. Their memory is held in `memory` first (the error names `path`).
pub fn mesh_lights(
    materials: &[MaterialSpec],
    triangles: &[Triangle],
    memory: &mut MemoryBudget,
    path: &Path,
) -> Result<Vec<Light>, SceneError> {
    let emits = |t: &&Triangle| {
        materials
            .get(t.material as usize)
            .is_some_and(|m| m.fields.emits())
    };
    let emitters = triangles.iter().filter(emits).count() as u64;
    if emitters > 0 {
        memory.hold(
            path,
            &format!("the mesh lights' {emitters} emissive triangles"),
            emitters.saturating_mul(EMITTER_BYTES),
        )?;
    }
    let mut out = Vec::new();
    for (m, spec) in materials.iter().enumerate() {
        if !spec.fields.emits() {
            continue;
        }
        let mut tris = Vec::new();
        let mut cdf = Vec::new();
        let mut area = 0.0f32;
        for t in triangles.iter().filter(|t| t.material == m as u32) {
            let (e1, e2) = (t.p[1] - t.p[0], t.p[2] - t.p[0]);
            let n = e1.cross(e2);
            let a = 0.5 * n.length();
            if a.is_nan() || a <= 0.0 {
                continue;
            }
            area += a;
            cdf.push(area);
            tris.push(EmitterTri {
                v0: t.p[0],
                e1,
                e2,
                normal: n.normalize(),
            });
        }
        if !tris.is_empty() {
            out.push(Light::Mesh {
                material: m as u32,
                tris,
                cdf,
                area,
                radiance: Vec3::from(spec.fields.emission),
            });
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_light_falls_off_with_distance_squared() {
        let l = Light::Point {
            position: Vec3::new(0.0, 2.0, 0.0),
            intensity: Vec3::splat(8.0),
        };
        let s = l.sample(Vec3::ZERO, Vec3::Y, [0.5; 3], 100.0);
        assert_eq!(s.l, Vec3::Y);
        assert_eq!(s.cl, Vec3::splat(2.0));
        assert_eq!(s.dist, 2.0);
    }

    #[test]
    fn small_quad_light_matches_the_disk_form_factor() {
        // Irradiance from a Lambertian emitter of radiance Le seen as a small square straight
        // above at height h: E ≈ Le · π · F with F = R²/(1+R²) → Le · A / h² for small A.
        let l = Light::Quad {
            corner: Vec3::new(-0.005, 1.0, -0.005),
            edge_u: Vec3::new(0.0, 0.0, 0.01),
            edge_v: Vec3::new(0.01, 0.0, 0.0),
            normal: -Vec3::Y,
            area: 1e-4,
            radiance: Vec3::ONE,
            two_sided: false,
        };
        let s = l.sample(Vec3::ZERO, Vec3::Y, [0.5, 0.5, 0.0], 10.0);
        assert!((s.cl.x - 1e-4).abs() < 1e-8, "{}", s.cl);
        // Area sampling's density in solid angle, d² / (cos · A), and Cl = Le / pdf.
        assert!((s.pdf - 1e4).abs() < 1e-2, "{}", s.pdf);
        assert_eq!(l.pdf_of_point(1.0, 1.0), s.pdf);
        // From above the quad sees its back: nothing.
        assert_eq!(
            l.sample(Vec3::new(0.0, 2.0, 0.0), Vec3::Y, [0.5; 3], 10.0)
                .cl,
            Vec3::ZERO
        );
    }

    #[test]
    fn mesh_lights_hold_their_triangles_and_skip_other_materials() {
        use crate::scene::{MaterialFields, MaterialSource};
        let material = |name: &str, emission: [f32; 3]| MaterialSpec {
            name: name.into(),
            source: MaterialSource::Expr("emission()".into()),
            overrides: Vec::new(),
            shader_span: None,
            fields: MaterialFields {
                emission,
                ..MaterialFields::default()
            },
        };
        let materials = [material("dark", [0.0; 3]), material("lamp", [2.0; 3])];
        let triangle = |material: u32, x: f32| Triangle {
            p: [
                Vec3::new(x, 0.0, 0.0),
                Vec3::new(x + 1.0, 0.0, 0.0),
                Vec3::Y,
            ],
            n: None,
            uv: None,
            material,
        };
        let triangles = [triangle(0, 0.0), triangle(1, 0.0), triangle(1, 2.0)];
        let path = Path::new("s.toml");
        let mut memory = MemoryBudget::new(1 << 20);
        let lights = mesh_lights(&materials, &triangles, &mut memory, path).unwrap();
        assert_eq!(memory.held(), 2 * EMITTER_BYTES);
        let [Light::Mesh {
            material,
            tris,
            area,
            ..
        }] = lights.as_slice()
        else {
            panic!("{lights:?}")
        };
        assert_eq!((*material, tris.len(), *area), (1, 2, 1.0));
        assert_eq!(mesh_light_of(&lights, 1), Some(0));
        assert_eq!(mesh_light_of(&lights, 0), None);
        let mut small = MemoryBudget::new(EMITTER_BYTES);
        let e = mesh_lights(&materials, &triangles, &mut small, path).unwrap_err();
        assert!(matches!(e, SceneError::MemoryLimit { .. }), "{e}");
    }
}
