//! Mesh lights: the emissive triangles of each emitting material gathered into one
//! [`Light::Mesh`], split into the parts solid-angle sampling treats as one shape (spheres,
//! parallelograms, loose triangles).

use super::{EmitterPart, EmitterTri, Light, PartShape, QuadShape};
use crate::budget::MemoryBudget;
use crate::error::SceneError;
use crate::geometry::Triangle;
use glam::Vec3;
use std::ops::Range;
use std::path::Path;

/// An emissive `sphere` object as the scene loader made it: its tessellation is the scene's
/// triangles `triangles`.
#[derive(Clone, Debug, PartialEq)]
pub struct SphereObject {
    /// Centre.
    pub center: Vec3,
    /// Radius (the tessellation's vertices lie on the sphere).
    pub radius: f32,
    /// Its triangles among the scene's.
    pub triangles: Range<usize>,
}

/// Bytes a mesh light keeps per emissive triangle: the triangle, its cumulative area, (at
/// most) one part and half a parallelogram's shape (a parallelogram takes two triangles).
pub const EMITTER_BYTES: u64 = (std::mem::size_of::<EmitterTri>()
    + 4
    + std::mem::size_of::<EmitterPart>()
    + std::mem::size_of::<QuadShape>().div_ceil(2)) as u64;

/// One mesh light per emissive material with triangles of positive area, in material order:
/// `emission[m]` is the radiance of material `m`, `None` where it emits nothing. The triangles
/// of the `spheres` (in scene order) are sampled as spheres. Their memory is held in `memory`
/// first (the error names `path`).
pub fn mesh_lights(
    emission: &[Option<Vec3>],
    triangles: &[Triangle],
    spheres: &[SphereObject],
    memory: &mut MemoryBudget,
    path: &Path,
) -> Result<Vec<Light>, SceneError> {
    let emits = |t: &&Triangle| {
        emission
            .get(t.material as usize)
            .is_some_and(Option::is_some)
    };
    let emitters = triangles.iter().filter(emits).count() as u64;
    if emitters > 0 {
        memory.hold(
            path,
            &format!("the mesh lights' {emitters} emissive triangles"),
            emitters.saturating_mul(EMITTER_BYTES),
        )?;
    }
    // The sphere (index into `spheres`) a scene triangle belongs to.
    let sphere_of = |i: usize| {
        let k = spheres.partition_point(|s| s.triangles.end <= i);
        spheres
            .get(k)
            .filter(|s| s.triangles.contains(&i))
            .map(|_| k)
    };
    let mut out = Vec::new();
    for (m, radiance) in emission.iter().enumerate() {
        let Some(radiance) = *radiance else {
            continue;
        };
        let mut tris = Vec::new();
        let mut cdf = Vec::new();
        let mut parts: Vec<EmitterPart> = Vec::new();
        let mut part_sphere = Vec::new();
        let mut area = 0.0f32;
        for (i, t) in triangles.iter().enumerate() {
            if t.material != m as u32 {
                continue;
            }
            let (e1, e2) = (t.p[1] - t.p[0], t.p[2] - t.p[0]);
            let n = e1.cross(e2);
            let a = 0.5 * n.length();
            if a.is_nan() || a <= 0.0 {
                continue;
            }
            let j = tris.len() as u32;
            let sphere = sphere_of(i);
            match (sphere, parts.last_mut(), part_sphere.last()) {
                (Some(s), Some(last), Some(&Some(prev))) if s == prev && last.end == j => {
                    last.end = j + 1;
                }
                _ => {
                    parts.push(EmitterPart {
                        shape: match sphere {
                            Some(s) => PartShape::Sphere {
                                center: spheres[s].center,
                                radius: spheres[s].radius,
                            },
                            None => PartShape::Triangle,
                        },
                        first: j,
                        end: j + 1,
                    });
                    part_sphere.push(sphere);
                }
            }
            area += a;
            cdf.push(area);
            tris.push(EmitterTri {
                v0: t.p[0],
                e1,
                e2,
                normal: n.normalize(),
                triangle: i as u32,
            });
        }
        let (parts, quads) = merge_parallelograms(&tris, parts);
        if !tris.is_empty() {
            out.push(Light::Mesh {
                material: m as u32,
                tris,
                cdf,
                area,
                radiance,
                parts,
                quads,
            });
        }
    }
    Ok(out)
}

/// `parts` with each pair of consecutive loose triangles `(a, b, c)`, `(a, c, d)` that make
/// a parallelogram (to a millionth of its edges) merged into one part, and the parallelograms'
/// shapes.
fn merge_parallelograms(
    tris: &[EmitterTri],
    parts: Vec<EmitterPart>,
) -> (Vec<EmitterPart>, Vec<QuadShape>) {
    let mut out: Vec<EmitterPart> = Vec::with_capacity(parts.len());
    let mut quads = Vec::new();
    let mut i = 0;
    while i < parts.len() {
        let part = parts[i];
        if let (PartShape::Triangle, Some(next)) = (part.shape, parts.get(i + 1)) {
            let (t, n) = (&tris[part.first as usize], &tris[next.first as usize]);
            // t = (a, b, c), n = (a, c, d): same corner, n's first edge t's second.
            let (edge_u, edge_v) = (t.e1, n.e2);
            let miss = (edge_u + edge_v - t.e2).length();
            if next.shape == PartShape::Triangle
                && n.v0 == t.v0
                && n.e1 == t.e2
                && miss <= 1e-6 * (edge_u.length() + edge_v.length())
            {
                out.push(EmitterPart {
                    shape: PartShape::Parallelogram {
                        corner: t.v0,
                        edge_u,
                        edge_v,
                        quad: quads.len() as u32,
                    },
                    first: part.first,
                    end: next.end,
                });
                quads.push(QuadShape {
                    area: t.area() + n.area(),
                    ..QuadShape::new(t.v0, edge_u, edge_v)
                });
                i += 2;
                continue;
            }
        }
        out.push(part);
        i += 1;
    }
    (out, quads)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lights::mesh_light_of;

    #[test]
    fn mesh_lights_hold_their_triangles_and_skip_other_materials() {
        // Material 0 is dark, material 1 a lamp.
        let materials = [None, Some(Vec3::splat(2.0))];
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
        let lights = mesh_lights(&materials, &triangles, &[], &mut memory, path).unwrap();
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
        let e = mesh_lights(&materials, &triangles, &[], &mut small, path).unwrap_err();
        assert!(matches!(e, SceneError::MemoryLimit { .. }), "{e}");
    }
}
