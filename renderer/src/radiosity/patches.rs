//! Subdividing triangles into patches: triangle `t` with longest edge `e` becomes `k²`
//! sub-triangles on a regular barycentric grid, `k = ⌈e / patch_size⌉`.

use crate::geometry::Triangle;
use glam::Vec3;

/// One patch: a sub-triangle.
#[derive(Copy, Clone, Debug)]
pub struct Patch {
    /// Corners.
    pub v: [Vec3; 3],
    /// Centroid.
    pub centre: Vec3,
    /// Unit normal (winding).
    pub normal: Vec3,
    /// Area.
    pub area: f32,
    /// Reflectance.
    pub rho: Vec3,
    /// Emitted radiance.
    pub emission: Vec3,
    /// Grid vertex indices (into the solution's vertex values) of the corners.
    pub vertices: [u32; 3],
    /// False for the patches of a triangle with the same three corners as an earlier one
    /// (OBJ files duplicate faces, e.g. the McGuire Cornell box's blocks): they receive light
    /// as the original does, for lookups, but do not emit or reflect it again, which would
    /// light the scene twice from the same surface.
    pub shoots: bool,
}

/// The subdivision of all triangles.
#[derive(Clone, Debug)]
pub struct Patches {
    /// The patches.
    pub patches: Vec<Patch>,
    /// Subdivision level `k` of each scene triangle.
    pub level: Vec<u32>,
    /// First grid vertex of each scene triangle.
    pub first_vertex: Vec<u32>,
    /// Number of grid vertices.
    pub vertex_count: u32,
}

/// The index of grid vertex `(i, j)` (`i + j ≤ k`) within a triangle of level `k`: row `j`
/// holds `k + 1 − j` vertices, so it starts at `Σ_{r<j} (k + 1 − r) = j(k+1) − j(j−1)/2`.
#[inline]
pub fn grid_index(i: u32, j: u32, k: u32) -> u32 {
    j * (k + 1) - (j * j.saturating_sub(1)) / 2 + i
}

impl Patches {
    /// Subdivides `tris`; `material_rho` and `material_emission` give each material's values.
    pub fn build(
        tris: &[Triangle],
        patch_size: f32,
        material_rho: &[Vec3],
        material_emission: &[Vec3],
    ) -> Patches {
        let mut patches = Vec::new();
        let mut level = Vec::with_capacity(tris.len());
        let mut first_vertex = Vec::with_capacity(tris.len());
        let mut next = 0u32;
        let mut seen = std::collections::HashSet::new();
        for t in tris {
            let mut corners = t.p.map(|v| v.to_array().map(f32::to_bits));
            corners.sort_unstable();
            let shoots = seen.insert(corners);
            let [p0, p1, p2] = t.p;
            let longest = (p1 - p0)
                .length()
                .max((p2 - p1).length())
                .max((p0 - p2).length());
            let k = ((longest / patch_size).ceil() as u32).clamp(1, 64);
            level.push(k);
            first_vertex.push(next);
            let at = |i: u32, j: u32| -> Vec3 {
                p0 + (p1 - p0) * (i as f32 / k as f32) + (p2 - p0) * (j as f32 / k as f32)
            };
            let m = t.material as usize;
            let rho = material_rho.get(m).copied().unwrap_or(Vec3::ZERO);
            let emission = material_emission.get(m).copied().unwrap_or(Vec3::ZERO);
            let mut push = |a: (u32, u32), b: (u32, u32), c: (u32, u32)| {
                let v = [at(a.0, a.1), at(b.0, b.1), at(c.0, c.1)];
                let n = (v[1] - v[0]).cross(v[2] - v[0]);
                let area = 0.5 * n.length();
                if area > 0.0 {
                    patches.push(Patch {
                        v,
                        centre: (v[0] + v[1] + v[2]) / 3.0,
                        normal: n.normalize(),
                        area,
                        rho,
                        emission,
                        vertices: [a, b, c].map(|(i, j)| next + grid_index(i, j, k)),
                        shoots,
                    });
                }
            };
            for j in 0..k {
                for i in 0..(k - j) {
                    push((i, j), (i + 1, j), (i, j + 1));
                    if i + j + 2 <= k {
                        push((i + 1, j), (i + 1, j + 1), (i, j + 1));
                    }
                }
            }
            next += (k + 1) * (k + 2) / 2;
        }
        Patches {
            patches,
            level,
            first_vertex,
            vertex_count: next,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_indices_are_dense_and_unique() {
        for k in 1..6 {
            let mut seen = vec![false; ((k + 1) * (k + 2) / 2) as usize];
            for j in 0..=k {
                for i in 0..=(k - j) {
                    let g = grid_index(i, j, k) as usize;
                    assert!(!seen[g]);
                    seen[g] = true;
                }
            }
            assert!(seen.iter().all(|&s| s));
        }
    }

    #[test]
    fn subdivision_preserves_area() {
        let t = Triangle {
            p: [
                Vec3::ZERO,
                Vec3::new(3.0, 0.0, 0.0),
                Vec3::new(0.0, 2.0, 0.0),
            ],
            n: None,
            uv: None,
            material: 0,
        };
        let p = Patches::build(&[t], 0.5, &[Vec3::ONE], &[Vec3::ZERO]);
        assert_eq!(p.level[0], 8);
        assert_eq!(p.patches.len(), 64);
        let area: f32 = p.patches.iter().map(|p| p.area).sum();
        assert!((area - 3.0).abs() < 1e-4);
    }
}
