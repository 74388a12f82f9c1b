//! [`Geometry`]: the scene's triangles in a 4-wide BVH of our own ([`Wide`], collapsed from
//! obvhs' binary BVH), with closest-hit and occlusion queries and the robust ray offset used
//! for every secondary ray. [`CwBvhReference`] is obvhs' compressed wide BVH (CwBvh) over the
//! same triangles, what the renderer traversed before, kept for tests and benchmarks.
//! It estimates its own memory ([`Geometry::build_bytes`], [`Geometry::kept_bytes`]) and the
//! time of a query ([`RAY_NANOS`]) for the budgets.

use super::triangle::Triangle;
use super::wide::Wide;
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
/// obvhs' parallel build (rayon: per-thread search caches, its radix sort's buffers, every
/// reinsertion candidate kept) measured 289 against 264 sequentially on 1 M triangles, two
/// threads (`cargo run --release -p poxel-renderer --example geometry_scale`).
const BUILD_BYTES_PER_TRIANGLE: u64 = 400;
/// Bytes per triangle a built [`Geometry`] keeps (the 4-wide nodes, the four-triangle leaves,
/// the triangles for barycentrics, the primitive order); measured 124–142 on 19 to 45 k
/// triangles (`the_kept_bytes_estimate_holds`; obvhs' CwBvh kept 128).
const BYTES_PER_TRIANGLE: u64 = 144;

/// Nanoseconds one ray through the BVH (closest hit or occlusion) is assumed to take, for the
/// time estimates. Calibrated with the renderer's own work per shaded sample
/// ([`crate::shading::cost`]) on the example scenes (`poxel render … --stats`: 430 ns per ray
/// in the Cornell box on two threads, everything included), so that the estimates stay above
/// the real time.
pub const RAY_NANOS: u64 = 400;

/// The BVH over a scene's triangles.
pub struct Geometry {
    /// The 4-wide BVH (it holds the triangles in obvhs' intersection layout too).
    wide: Wide,
    /// Triangles in BVH primitive order, for barycentrics of the final hit.
    tris: Vec<TriEdges>,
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

    /// Builds the BVH (obvhs' medium-quality preset) on rayon's current pool: the global one,
    /// all threads, when the scene is prepared. The tree is the same on any number of threads.
    pub fn build(triangles: &[Triangle]) -> Geometry {
        let start = std::time::Instant::now();
        let (tris, bounds, scale) = internal_triangles(triangles);
        if tris.is_empty() {
            return Geometry {
                wide: Wide::default(),
                tris: Vec::new(),
                order: Vec::new(),
                bounds,
                scale,
                build_time: start.elapsed(),
            };
        }
        // What obvhs' `build_cwbvh_from_tris` does before its conversion to a CwBvh: PLOC,
        // then reinsertion (the same tree the renderer traversed before, leaves of one
        // triangle), collapsed here to four wide.
        let params = obvhs::BvhBuildParams::medium_build();
        let mut bvh2 = obvhs::ploc::PlocBuilder::with_capacity(tris.len()).build(
            params.ploc_search_distance,
            &tris,
            (0..tris.len() as u32).collect::<Vec<_>>(),
            params.sort_precision,
            params.search_depth_threshold,
        );
        obvhs::bvh2::reinsertion::ReinsertionOptimizer::default().run(
            &mut bvh2,
            params.reinsertion_batch_ratio,
            None,
        );
        let wide = Wide::from_bvh2(&bvh2, &tris);
        let order = std::mem::take(&mut bvh2.primitive_indices);
        drop(bvh2);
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
            wide,
            tris,
            order,
            bounds,
            scale,
            build_time: start.elapsed(),
        }
    }

    /// obvhs' CwBvh over `triangles` as the renderer built it before [`Wide`] (same internal
    /// coordinates), to test and measure against.
    pub fn cwbvh_reference(triangles: &[Triangle]) -> Option<CwBvhReference> {
        let (tris, _, scale) = internal_triangles(triangles);
        if tris.is_empty() {
            return None;
        }
        let bvh = obvhs::cwbvh::builder::build_cwbvh_from_tris(
            &tris,
            obvhs::BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );
        let rt = bvh
            .primitive_indices
            .iter()
            .map(|&i| obvhs::rt_triangle::RtTriangle::from(&tris[i as usize]))
            .collect();
        Some(CwBvhReference { bvh, rt, scale })
    }

    /// Bytes this BVH holds on the heap (nodes, leaves, primitive order, the triangles for
    /// barycentrics), to check [`Geometry::kept_bytes`] against.
    pub fn bytes(&self) -> usize {
        use std::mem::size_of_val;
        self.wide.bytes() + size_of_val(&self.tris[..]) + size_of_val(&self.order[..])
    }

    /// The centre and the half diagonal of the bounding box of all triangles.
    pub fn bounds(&self) -> (Vec3, f32) {
        self.bounds
    }

    /// The closest hit along `origin + t·dir` for `t` in `[0, tmax]`.
    #[inline]
    pub fn closest_hit(&self, origin: Vec3, dir: Vec3, tmax: f32) -> Option<Hit> {
        let (o, d) = (Vec3A::from(origin) * self.scale, positive_zeros(dir));
        let ray = Ray::new(o, d, 0.0, tmax * self.scale);
        let (prim, t) = self.wide.closest_hit(&ray)?;
        let prim = prim as usize;
        // Barycentrics of the winner (traversal only keeps t), with the range open so the
        // recomputation cannot reject the hit it just found.
        let (t, b1, b2) = self.tris[prim]
            .intersect(o, d, 0.0, f32::INFINITY)
            .unwrap_or((t, 1.0 / 3.0, 1.0 / 3.0));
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
        let ray = Ray::new(
            Vec3A::from(origin) * self.scale,
            positive_zeros(dir),
            0.0,
            tmax * self.scale,
        );
        self.wide.unoccluded(&ray)
    }

    /// The factor (a power of two) between scene and BVH coordinates.
    pub fn internal_scale(&self) -> f32 {
        self.scale
    }

    /// The bare 4-wide BVH, for benchmarking the overhead (in internal coordinates: multiply
    /// ray origins by [`Geometry::internal_scale`]; hits are BVH primitive positions).
    pub fn bare_bvh(&self) -> &Wide {
        &self.wide
    }
}

/// Scene triangles in BVH coordinates, their bounds (centre, half diagonal, in scene units)
/// and the scale between the two (see `Geometry::scale`).
fn internal_triangles(
    triangles: &[Triangle],
) -> (Vec<obvhs::triangle::Triangle>, (Vec3, f32), f32) {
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
    let tris = triangles
        .iter()
        .map(|t| obvhs::triangle::Triangle {
            v0: Vec3A::from(t.p[0]) * scale,
            v1: Vec3A::from(t.p[1]) * scale,
            v2: Vec3A::from(t.p[2]) * scale,
        })
        .collect();
    (tris, bounds, scale)
}

/// obvhs' CwBvh with its triangles in intersection layout, in [`Geometry`]'s internal
/// coordinates: the traversal [`Wide`] is tested and measured against.
pub struct CwBvhReference {
    /// The BVH.
    pub bvh: CwBvh,
    /// Triangles in the BVH's primitive order, for `RtTriangle::intersect`.
    pub rt: Vec<obvhs::rt_triangle::RtTriangle>,
    /// Scene to internal coordinates (the same as [`Geometry::internal_scale`]).
    pub scale: f32,
}

impl CwBvhReference {
    /// The closest hit as [`Geometry::closest_hit`] found it before: scene triangle index
    /// and distance in internal units.
    pub fn closest_hit(&self, origin: Vec3, dir: Vec3, tmax: f32) -> Option<(u32, f32)> {
        let o = Vec3A::from(origin) * self.scale;
        let ray = Ray::new(o, positive_zeros(dir), 0.0, tmax * self.scale);
        let mut hit = RayHit::none();
        let rt = &self.rt;
        self.bvh
            .ray_traverse(ray, &mut hit, |r, id| rt[id].intersect(r))
            .then(|| (self.bvh.primitive_indices[hit.primitive_id as usize], hit.t))
    }

    /// Occlusion as [`Geometry::unoccluded`] found it before.
    pub fn unoccluded(&self, origin: Vec3, dir: Vec3, tmax: f32) -> bool {
        let o = Vec3A::from(origin) * self.scale;
        let ray = Ray::new(o, positive_zeros(dir), 0.0, tmax * self.scale);
        let rt = &self.rt;
        self.bvh.ray_traverse_miss(ray, |r, id| rt[id].intersect(r))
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

    /// A rippled grid of `2·k²` triangles with every 97th triangle repeated (equal Morton
    /// codes, as duplicated faces in real meshes give).
    fn rippled_grid(k: u32) -> Vec<Triangle> {
        let p = |i: u32, j: u32| {
            let (x, z) = (i as f32 / k as f32, j as f32 / k as f32);
            Vec3::new(x, 0.05 * (40.0 * x).sin() * (33.0 * z).cos(), z)
        };
        let mut tris = Vec::new();
        for i in 0..k {
            for j in 0..k {
                for q in [
                    [p(i, j), p(i + 1, j), p(i + 1, j + 1)],
                    [p(i, j), p(i + 1, j + 1), p(i, j + 1)],
                ] {
                    let t = Triangle {
                        p: q,
                        n: None,
                        uv: None,
                        material: 0,
                    };
                    if tris.len() % 97 == 0 {
                        tris.push(t.clone());
                    }
                    tris.push(t);
                }
            }
        }
        tris
    }

    #[test]
    fn the_parallel_build_does_not_depend_on_the_thread_count() {
        // Large enough for obvhs' parallel Morton codes and sort (> 100 k) and its chunked
        // PLOC search; what the image depends on (ties in hit order) must not change with
        // the machine or `RAYON_NUM_THREADS`.
        let tris = rippled_grid(250);
        assert!(tris.len() > 100_000);
        let build = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let g = pool.install(|| Geometry::build(&tris));
            (g.wide, g.order)
        };
        let one = build(1);
        for threads in [2, 3, 8] {
            let other = build(threads);
            assert!(one.0 == other.0, "nodes differ on {threads} threads");
            assert!(
                one.1 == other.1,
                "primitive order differs on {threads} threads"
            );
        }
    }

    #[test]
    fn the_kept_bytes_estimate_holds() {
        for k in [3, 40, 150] {
            let tris = rippled_grid(k);
            let g = Geometry::build(&tris);
            let n = tris.len() as u64;
            eprintln!(
                "{n} triangles: {} bytes a triangle kept",
                g.bytes() as f64 / n as f64
            );
            assert!(g.bytes() as u64 <= Geometry::kept_bytes(n));
        }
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

    /// A small deterministic generator (PCG-ish LCG), values in `[0, 1)`.
    struct Rng(u64);

    impl Rng {
        fn f(&mut self) -> f32 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((self.0 >> 40) as f32) / (1u64 << 24) as f32
        }
        fn v(&mut self) -> Vec3 {
            Vec3::new(self.f(), self.f(), self.f())
        }
        fn dir(&mut self) -> Vec3 {
            loop {
                let v = self.v() * 2.0 - Vec3::ONE;
                if v.length_squared() > 1e-4 && v.length_squared() <= 1.0 {
                    return v.normalize();
                }
            }
        }
    }

    fn tri(a: Vec3, b: Vec3, c: Vec3) -> Triangle {
        Triangle {
            p: [a, b, c],
            n: None,
            uv: None,
            material: 0,
        }
    }

    /// The meshes the traversal is compared on.
    fn meshes() -> Vec<(String, Vec<Triangle>)> {
        let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/scenes");
        let mut out = Vec::new();
        for s in [
            "cornell_box.toml",
            "bench/mcguire_gi.toml",
            "radiosity_room.toml",
            "spheres.toml",
        ] {
            let scene = crate::scene::load(&scenes.join(s)).unwrap();
            out.push((s.to_string(), scene.triangles));
        }
        let mut rng = Rng(7);
        let soup = (0..3000)
            .map(|_| {
                let c = rng.v() * 10.0;
                tri(c, c + rng.v() - 0.5, c + rng.v() - 0.5)
            })
            .collect();
        out.push(("soup".into(), soup));
        // A UV sphere (shared edges and poles where many triangles meet in one vertex).
        let (nu, nv) = (48, 24);
        let at = |i: u32, j: u32| {
            let (u, v) = (
                i as f32 / nu as f32 * std::f32::consts::TAU,
                j as f32 / nv as f32 * std::f32::consts::PI,
            );
            Vec3::new(v.sin() * u.cos(), v.cos(), v.sin() * u.sin()) * 3.0 + Vec3::X
        };
        let mut sphere = Vec::new();
        for i in 0..nu {
            for j in 0..nv {
                sphere.push(tri(at(i, j), at(i + 1, j), at(i + 1, j + 1)));
                sphere.push(tri(at(i, j), at(i + 1, j + 1), at(i, j + 1)));
            }
        }
        out.push(("sphere".into(), sphere));
        // Duplicates, degenerate (zero area: a point, collinear) and axis-aligned triangles.
        let mut odd = rippled_grid(12);
        let p = Vec3::new(0.5, 0.2, 0.5);
        odd.push(tri(p, p, p));
        odd.push(tri(p, p + Vec3::X, p + 2.0 * Vec3::X));
        odd.push(tri(p, p + Vec3::Z, p + Vec3::Z));
        for _ in 0..3 {
            odd.push(tri(Vec3::ZERO, Vec3::X, Vec3::Z));
        }
        odd.push(tri(Vec3::ZERO, Vec3::Y, Vec3::Z));
        out.push(("odd".into(), odd));
        out
    }

    /// The rays compared: origins inside and outside the scene, random and axis-aligned
    /// directions (zero components of either sign), rays aimed at edges and vertices.
    fn rays(tris: &[Triangle], rng: &mut Rng) -> Vec<(Vec3, Vec3)> {
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for t in tris {
            for p in t.p {
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        let (c, e) = ((lo + hi) * 0.5, (hi - lo).max(Vec3::splat(1e-3)));
        let axes = [Vec3::X, Vec3::Y, Vec3::Z, -Vec3::X, -Vec3::Y, -Vec3::Z];
        let mut out = Vec::new();
        for i in 0..6000 {
            let inside = lo + rng.v() * (hi - lo);
            let outside = c + (rng.v() - 0.5) * e * 4.0;
            let o = if i % 2 == 0 { inside } else { outside };
            let d = match i % 5 {
                0 => axes[(i / 5) % 6],
                1 => {
                    // An axis with negative zeros in the other components.
                    let a = axes[(i / 5) % 6];
                    Vec3::new(-0.0, -0.0, -0.0) + a * 1.0
                }
                2 | 3 => {
                    // At an edge point or a vertex of some triangle.
                    let t = &tris[(rng.f() * tris.len() as f32) as usize % tris.len()];
                    let k = (rng.f() * 3.0) as usize % 3;
                    let s = if i % 5 == 2 { rng.f() } else { 0.0 };
                    let target = t.p[k].lerp(t.p[(k + 1) % 3], s);
                    let d = target - o;
                    if d.length_squared() > 0.0 {
                        d.normalize()
                    } else {
                        rng.dir()
                    }
                }
                _ => rng.dir(),
            };
            out.push((o, d));
        }
        out
    }

    /// Within a few ulps (ties).
    fn close(a: f32, b: f32) -> bool {
        a == b || (a.to_bits() as i64 - b.to_bits() as i64).abs() <= 4
    }

    /// The closest hit by testing every triangle (obvhs' `RtTriangle::intersect`, hits at
    /// `t < tmax`): scene triangle and internal distance.
    fn brute_force(reference: &CwBvhReference, o: Vec3, d: Vec3, tmax: f32) -> Option<(u32, f32)> {
        let s = reference.scale;
        let ray = Ray::new(Vec3A::from(o) * s, positive_zeros(d), 0.0, tmax * s);
        let mut best: Option<(u32, f32)> = None;
        for (i, t) in reference.rt.iter().enumerate() {
            let t = t.intersect(&ray);
            if t < best.map_or(ray.tmax, |b| b.1) {
                best = Some((reference.bvh.primitive_indices[i], t));
            }
        }
        best
    }

    /// Whether hit `h` (scene triangle, internal distance) lies within its triangle's box
    /// (grown by a thousandth of a unit): Möller–Trumbore reports some hits on slivers far off
    /// the triangle, which no BVH is expected to find.
    fn on_triangle(
        tris: &[Triangle],
        reference: &CwBvhReference,
        o: Vec3,
        d: Vec3,
        h: (u32, f32),
    ) -> bool {
        let s = reference.scale;
        let p = Vec3A::from(o) * s + positive_zeros(d) * h.1;
        let t = &tris[h.0 as usize];
        let lo = (t.p[0].min(t.p[1]).min(t.p[2]) * s) - Vec3::splat(1e-3);
        let hi = (t.p[0].max(t.p[1]).max(t.p[2]) * s) + Vec3::splat(1e-3);
        let p = Vec3::from(p);
        p.cmpge(lo).all() && p.cmple(hi).all()
    }

    /// [`brute_force`] among hits on their triangle ([`on_triangle`]).
    fn brute_force_on_triangle(
        reference: &CwBvhReference,
        tris: &[Triangle],
        o: Vec3,
        d: Vec3,
        tmax: f32,
    ) -> Option<(u32, f32)> {
        let s = reference.scale;
        let ray = Ray::new(Vec3A::from(o) * s, positive_zeros(d), 0.0, tmax * s);
        let mut best: Option<(u32, f32)> = None;
        for (i, t) in reference.rt.iter().enumerate() {
            let h = (reference.bvh.primitive_indices[i], t.intersect(&ray));
            if h.1 < best.map_or(ray.tmax, |b| b.1) && on_triangle(tris, reference, o, d, h) {
                best = Some(h);
            }
        }
        best
    }

    #[test]
    fn the_wide_traversal_finds_what_testing_every_triangle_finds() {
        let mut rng = Rng(99);
        for (name, tris) in meshes() {
            let g = Geometry::build(&tris);
            let reference = Geometry::cwbvh_reference(&tris).unwrap();
            assert_eq!(g.scale, reference.scale);
            let wide = |o: Vec3, d: Vec3, tmax: f32| {
                let ray = Ray::new(
                    Vec3A::from(o) * g.scale,
                    positive_zeros(d),
                    0.0,
                    tmax * g.scale,
                );
                g.wide
                    .closest_hit(&ray)
                    .map(|(p, t)| (g.order[p as usize], t))
            };
            let (mut queries, mut hits, mut ties, mut obvhs_misses, mut near) = (0, 0, 0, 0, 0);
            let mut off_triangle = 0;
            for (o, d) in rays(&tris, &mut rng) {
                let first = brute_force(&reference, o, d, f32::INFINITY);
                // tmax cut-offs: before, at and beyond the hit, and at random.
                let t_hit = first.map_or(1.0, |w| w.1 / g.scale);
                for tmax in [
                    f32::INFINITY,
                    t_hit * 0.5,
                    t_hit,
                    t_hit * 1.01,
                    rng.f() * 2.0 * t_hit,
                ] {
                    queries += 1;
                    let truth = brute_force(&reference, o, d, tmax);
                    let want = reference.closest_hit(o, d, tmax);
                    let got = wide(o, d, tmax);
                    if truth.is_some_and(|t| t.1 < 2.0 * obvhs_box_tmin()) {
                        // Both BVHs skip boxes that end before obvhs' epsilon.
                        near += 1;
                        continue;
                    }
                    // Equal distances bit for bit (the same triangle test); on a different
                    // triangle only an exact tie.
                    if truth.map(|t| t.1.to_bits()) != got.map(|h| h.1.to_bits()) {
                        // Only a hit Möller–Trumbore reports off its triangle (a sliver's
                        // rounding) may be skipped, for one no farther than any real hit.
                        let real = brute_force_on_triangle(&reference, &tris, o, d, tmax);
                        assert!(
                            truth.is_some_and(|t| !on_triangle(&tris, &reference, o, d, t))
                                && got.map_or(f32::INFINITY, |h| h.1)
                                    <= real.map_or(f32::INFINITY, |h| h.1),
                            "{name}: {o} {d} tmax {tmax}: wide {got:?}, all triangles {truth:?}"
                        );
                        off_triangle += 1;
                        continue;
                    }
                    if let (Some(t), Some(h)) = (truth, got) {
                        hits += 1;
                        ties += (t.0 != h.0) as u32;
                    }
                    if want.map(|w| w.1.to_bits()) != truth.map(|t| t.1.to_bits()) {
                        // obvhs' CwBvh misses some nearer hits (see the report on `bvh`).
                        obvhs_misses += 1;
                    } else if let (Some(w), Some(h)) = (want, got) {
                        assert!(close(w.1, h.1));
                    }
                    assert_eq!(got.is_some(), g.closest_hit(o, d, tmax).is_some());
                    let unoccluded = g.unoccluded(o, d, tmax);
                    if unoccluded != truth.is_none() {
                        // Only a hit within ulps of tmax may go either way.
                        let t = truth.or(got).map_or(f32::INFINITY, |h| h.1);
                        assert!(close(t, tmax * g.scale), "{name}: {o} {d} tmax {tmax}");
                    }
                }
            }
            eprintln!(
                "{name}: {queries} queries, {hits} hits, {ties} exact ties on another \
                 triangle, {near} within obvhs' box epsilon, {off_triangle} off-triangle hits skipped, \
                 {obvhs_misses} where obvhs' \
                 CwBvh differs from testing every triangle"
            );
            assert!(hits > 1000, "{name}: only {hits} hits");
            // Rays aimed at shared edges and vertices tie often; most hits must not.
            assert!(ties * 10 < hits, "{name}: {ties} ties of {hits}");
        }
    }

    /// obvhs' `cwbvh::node::EPSILON` (private there).
    fn obvhs_box_tmin() -> f32 {
        1e-4
    }
}
