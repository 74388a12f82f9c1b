//! [`Triangle`]: one world-space triangle of the scene, with its optional vertex attributes,
//! as the scene loader makes it and everything after it reads it.

use glam::{Vec2, Vec3};

/// One world-space triangle with its optional vertex attributes.
#[derive(Clone, Debug, PartialEq)]
pub struct Triangle {
    /// Vertex positions.
    pub p: [Vec3; 3],
    /// Vertex normals (unit), if the mesh has them.
    pub n: Option<[Vec3; 3]>,
    /// Vertex texture coordinates, if the mesh has them.
    pub uv: Option<[Vec2; 3]>,
    /// Index into the scene's materials ([`crate::scene::Scene::materials`]).
    pub material: u32,
}

/// Bytes one [`Triangle`] takes (what the scene holds per triangle).
pub const TRIANGLE_BYTES: u64 = std::mem::size_of::<Triangle>() as u64;
