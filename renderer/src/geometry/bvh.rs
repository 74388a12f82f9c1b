//! [`Geometry`]: the scene's triangles in an obvhs compressed wide BVH (CwBvh), with
//! closest-hit and occlusion queries and the robust ray offset used for every secondary ray.
//! It estimates its own memory ([`Geometry::build_bytes`], [`Geometry::kept_bytes`]) and the
//! time of a query ([`RAY_NANOS`]) for the budgets.

use super::triangle::Triangle;
use crate::budget::MemoryBudget;
use crate::error::SceneError;
use crate::units::Count;
use glam::{Vec3, Vec3A};
use obvhs::cwbvh::CwBvh;
use obvhs::ray::{Ray, RayHit};
use std::path::Path;
use std::time::Duration;

/// A triangle in intersection layout: `v0` and the edges to `v1` and `v2`.
#[derive(Copy, Clone, Debug)]
struct TriEdges {
    v0: Vec3A,
    e1: Vec3A,
    e2: Vec3A,
}

impl TriEdges {
    /// Möller–Trumbore: `(t, b1, b2)` of the intersection within `[tmin, tmax]`.
    #[inline(always)]
    fn intersect(&self, o: Vec3A, d: Vec3A, tmin: f32, tmax: f32) -> Option<(f32, f32, f32)> {
        let pvec = d.cross(self.e2);
        let det = self.e1.dot(pvec);
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let inv = 1.0 / det;
        let tvec = o - self.v0;
        let b1 = tvec.dot(pvec) * inv;
        if !(0.0..=1.0).contains(&b1) {
            return None;
        }
        let qvec = tvec.cross(self.e1);
        let b2 = d.dot(qvec) * inv;
        if b2 < 0.0 || b1 + b2 > 1.0 {
            return None;
        }
        let t = self.e2.dot(qvec) * inv;
        (t >= tmin && t <= tmax).then_some((t, b1, b2))
    }
}

/// A closest hit.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Hit {
    /// Distance along the (unit) ray direction.
    pub t: f32,
    /// Index of the triangle in the scene's triangle list.
    pub triangle: u32,
    /// Barycentric coordinate of vertex 1.
    pub b1: f32,
    /// Barycentric coordinate of vertex 2.
    pub b2: f32,
}

/// Peak bytes per triangle of [`Geometry::build`] beyond the scene's triangles: obvhs'
/// builder's working memory together with what the build keeps. Measured peaks were 282–374
/// bytes per triangle (0.26 M and 2.1 M triangles, `VmHWM`), so this leaves some headroom.
const BUILD_BYTES_PER_TRIANGLE: u64 = 400;
/// Bytes per triangle a built [`Geometry`] keeps (the BVH nodes, both triangle layouts, the
/// primitive order); measured 128.
const BYTES_PER_TRIANGLE: u64 = 144;

/// Nanoseconds one ray through the BVH (closest hit or occlusion) is assumed to take, for the
/// time estimates. Calibrated with the renderer's own work per shaded sample
/// ([`crate::shading::cost`]) on the example scenes (`poxel render … --stats`: 430 ns per ray
/// in the Cornell box on two threads, everything included), so that the estimates stay above
/// the real time.
pub const RAY_NANOS: u64 = 400;

/// The BVH over a scene's triangles.
pub struct Geometry {
    bvh: Option<CwBvh>,
    /// Triangles in BVH primitive order, for barycentrics of the final hit.
    tris: Vec<TriEdges>,
    /// The same in obvhs' intersection layout, for traversal (the test obvhs is tuned for).
    rt: Vec<obvhs::rt_triangle::RtTriangle>,
    /// Scene triangle index of each BVH primitive.
    order: Vec<u32>,
    /// The centre and half diagonal of the scene's bounding box.
    bounds: (Vec3, f32),
    /// A power of two the BVH's coordinates are multiplied by (exact), chosen so the scene's
    /// half diagonal is about [`INTERNAL_SIZE`]: obvhs skips boxes closer than 1e-4 units
    /// along a ray, an absolute distance that would lose contact detail in small scenes.
    scale: f32,
    /// Time the build took.
    pub build_time: Duration,
}

impl Geometry {
    /// Peak bytes of building the BVH of `triangles` triangles, beyond the triangles.
    pub fn build_bytes(triangles: u64) -> u64 {
        triangles.saturating_mul(BUILD_BYTES_PER_TRIANGLE)
    }

    /// Bytes the built BVH of `triangles` triangles keeps.
    pub fn kept_bytes(triangles: u64) -> u64 {
        triangles.saturating_mul(BYTES_PER_TRIANGLE)
    }

    /// [`Geometry::build`] within `memory`: the build's peak checked and what it keeps held
    /// first (the error names `path`).
    pub fn build_within(
        triangles: &[Triangle],
        memory: &mut MemoryBudget,
        path: &Path,
    ) -> Result<Geometry, SceneError> {
        let n = triangles.len() as u64;
        let what = format!("the BVH of {} triangles", Count(n));
        memory.check(path, &what, Geometry::build_bytes(n))?;
        memory.hold(path, &what, Geometry::kept_bytes(n))?;
        Ok(Geometry::build(triangles))
    }

    /// Builds the BVH (obvhs' medium-quality preset).
    pub fn build(triangles: &[Triangle]) -> Geometry {
        let start = std::time::Instant::now();
        let tris: Vec<obvhs::triangle::Triangle> = triangles
            .iter()
            .map(|t| obvhs::triangle::Triangle {
                v0: t.p[0].into(),
                v1: t.p[1].into(),
                v2: t.p[2].into(),
            })
            .collect();
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for t in triangles {
            for p in t.p {
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        let bounds = if triangles.is_empty() {
            (Vec3::ZERO, 1.0)
        } else {
            ((lo + hi) * 0.5, ((hi - lo) * 0.5).length().max(1e-30))
        };
        let scale = (INTERNAL_SIZE / bounds.1)
            .log2()
            .round()
            .clamp(-100.0, 100.0)
            .exp2();
        let tris: Vec<obvhs::triangle::Triangle> = tris
            .into_iter()
            .map(|t| obvhs::triangle::Triangle {
                v0: t.v0 * scale,
                v1: t.v1 * scale,
                v2: t.v2 * scale,
            })
            .collect();
        if tris.is_empty() {
            return Geometry {
                bvh: None,
                tris: Vec::new(),
                rt: Vec::new(),
                order: Vec::new(),
                bounds,
                scale,
                build_time: start.elapsed(),
            };
        }
        let bvh = obvhs::cwbvh::builder::build_cwbvh_from_tris(
            &tris,
            obvhs::BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );
        let order = bvh.primitive_indices.clone();
        let rt = order
            .iter()
            .map(|&i| obvhs::rt_triangle::RtTriangle::from(&tris[i as usize]))
            .collect();
        let tris = order
            .iter()
            .map(|&i| {
                let t = &tris[i as usize];
                TriEdges {
                    v0: t.v0,
                    e1: t.v1 - t.v0,
                    e2: t.v2 - t.v0,
                }
            })
            .collect();
        Geometry {
            bvh: Some(bvh),
            tris,
            rt,
            order,
            bounds,
            scale,
            build_time: start.elapsed(),
        }
    }

    /// The centre and the half diagonal of the bounding box of all triangles.
    pub fn bounds(&self) -> (Vec3, f32) {
        self.bounds
    }

    /// The closest hit along `origin + t·dir` for `t` in `[0, tmax]`.
    #[inline]
    pub fn closest_hit(&self, origin: Vec3, dir: Vec3, tmax: f32) -> Option<Hit> {
        let bvh = self.bvh.as_ref()?;
        let (o, d) = (Vec3A::from(origin) * self.scale, positive_zeros(dir));
        let ray = Ray::new(o, d, 0.0, tmax * self.scale);
        let mut hit = RayHit::none();
        let rt = &self.rt;
        if !bvh.ray_traverse(ray, &mut hit, |r, id| rt[id].intersect(r)) {
            return None;
        }
        let prim = hit.primitive_id as usize;
        let tris = &self.tris;
        // Barycentrics of the winner (traversal only keeps t); tmax is widened by one ulp-ish
        // margin so the recomputation cannot reject the hit it just found.
        let (t, b1, b2) =
            tris[prim]
                .intersect(o, d, 0.0, f32::INFINITY)
                .unwrap_or((hit.t, 1.0 / 3.0, 1.0 / 3.0));
        Some(Hit {
            t: t / self.scale,
            triangle: self.order[prim],
            b1,
            b2,
        })
    }

    /// True if nothing lies on `origin + t·dir` for `t` in `[0, tmax]`.
    #[inline]
    pub fn unoccluded(&self, origin: Vec3, dir: Vec3, tmax: f32) -> bool {
        let Some(bvh) = self.bvh.as_ref() else {
            return true;
        };
        let ray = Ray::new(
            Vec3A::from(origin) * self.scale,
            positive_zeros(dir),
            0.0,
            tmax * self.scale,
        );
        let rt = &self.rt;
        bvh.ray_traverse_miss(ray, |r, id| rt[id].intersect(r))
    }

    /// The factor (a power of two) between scene and BVH coordinates.
    pub fn internal_scale(&self) -> f32 {
        self.scale
    }

    /// Bare obvhs traversal with obvhs' own triangle test, for benchmarking the overhead
    /// (in internal coordinates: multiply ray origins by [`Geometry::internal_scale`]).
    pub fn bare_bvh(&self) -> Option<(&CwBvh, &[obvhs::rt_triangle::RtTriangle])> {
        Some((self.bvh.as_ref()?, &self.rt))
    }
}

/// The half diagonal of the scene in the BVH's internal coordinates (see `Geometry::scale`).
pub const INTERNAL_SIZE: f32 = 1024.0;

/// `dir` with every `-0.0` component made `+0.0`. obvhs derives the traversal octant from the
/// comparison `d < 0` but the slab inverse from the sign bit, so a `-0.0` component (as in
/// `-Vec3::Y`) makes box tests fail and the ray miss everything.
#[inline]
fn positive_zeros(dir: Vec3) -> Vec3A {
    Vec3A::from(dir) + Vec3A::ZERO
}

/// The start of a ray leaving surface point `p` (geometric normal `ng`) in direction `dir`:
/// `p` moved off the surface along `±ng`, to the side `dir` goes, by a distance proportional to
/// the magnitude of `p`'s coordinates. A relative offset is what keeps self-intersection away
/// at every scene scale: rounding error in a hit point grows with its magnitude, not with the
/// scene's nominal units.
#[inline]
pub fn offset_origin(p: Vec3, ng: Vec3, dir: Vec3) -> Vec3 {
    let scale = p.abs().max_element().max(f32::MIN_POSITIVE * 1e10);
    let eps = scale * OFFSET_RELATIVE;
    if ng.dot(dir) >= 0.0 {
        p + ng * eps
    } else {
        p - ng * eps
    }
}

/// The relative ray offset: 2^-15 ≈ 3e-5, about 256 ulps of the hit point's largest
/// coordinate, well above the few ulps of error in a Möller–Trumbore hit point.
pub const OFFSET_RELATIVE: f32 = 1.0 / 32768.0;

#[cfg(test)]
mod tests {
    use super::*;

    fn quad_at(scale: f32) -> Vec<Triangle> {
        let p = |x: f32, y: f32, z: f32| Vec3::new(x, y, z) * scale;
        vec![
            Triangle {
                p: [p(-1.0, 0.0, -1.0), p(1.0, 0.0, -1.0), p(1.0, 0.0, 1.0)],
                n: None,
                uv: None,
                material: 0,
            },
            Triangle {
                p: [p(-1.0, 0.0, -1.0), p(1.0, 0.0, 1.0), p(-1.0, 0.0, 1.0)],
                n: None,
                uv: None,
                material: 0,
            },
        ]
    }

    #[test]
    fn closest_hit_and_occlusion() {
        let g = Geometry::build(&quad_at(1.0));
        let h = g
            .closest_hit(Vec3::new(0.3, 1.0, 0.2), -Vec3::Y, f32::INFINITY)
            .unwrap();
        assert!((h.t - 1.0).abs() < 1e-6);
        assert!(!g.unoccluded(Vec3::new(0.3, 1.0, 0.2), -Vec3::Y, 2.0));
        assert!(g.unoccluded(Vec3::new(0.3, 1.0, 0.2), -Vec3::Y, 0.5));
        assert!(g
            .closest_hit(Vec3::new(3.0, 1.0, 0.0), -Vec3::Y, 9.0)
            .is_none());
        // Axis-aligned rays with negative zeros (obvhs would miss them).
        let down = Vec3::new(-0.0, -1.0, -0.0);
        assert!(g.closest_hit(Vec3::new(0.3, 1.0, 0.2), down, 9.0).is_some());
    }

    #[test]
    fn offset_rays_never_hit_their_own_surface_at_any_scale() {
        // Scene scales from 1e-3 to 1e5, grazing and steep directions, points off the origin.
        for &scale in &[1e-3f32, 1e-1, 1.0, 1e2, 1e5] {
            let g = Geometry::build(&quad_at(scale));
            let mut state = 12345u64;
            for _ in 0..2000 {
                let mut r = || {
                    state = state
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    ((state >> 40) as f32) / (1u64 << 24) as f32
                };
                let origin = Vec3::new(r() * 1.8 - 0.9, 1.0, r() * 1.8 - 0.9) * scale;
                let h = g.closest_hit(origin, -Vec3::Y, f32::INFINITY).unwrap();
                let p = origin - Vec3::Y * h.t;
                let dir = Vec3::new(r() - 0.5, 0.02 + r(), r() - 0.5).normalize();
                let o = offset_origin(p, Vec3::Y, dir);
                assert!(
                    g.unoccluded(o, dir, 10.0 * scale),
                    "self-hit at scale {scale}, p {p}, dir {dir}"
                );
                // A surface just below (1e-4 of the scene size) is still found from above.
                let down = offset_origin(p, Vec3::Y, Vec3::Y) + Vec3::Y * (1e-4 * scale);
                let h = g.closest_hit(down, -Vec3::Y, f32::INFINITY);
                assert!(h.is_some(), "scale {scale} p {p} down {down}");
            }
        }
    }
}
