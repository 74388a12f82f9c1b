//! Shading: rays → closest hits → hits sorted by material → packets of the VM's width with
//! only the fields each program reads filled in (`surface.rs`) → the VM → radiance
//! ([`Renderer::shade_rays`](crate::renderer::Renderer::shade_rays), in `packet.rs`). Host
//! services (textures, shadow rays, secondary rays, radiosity, the light loop) are answered
//! per packet by the packet host (`host.rs`); the rays of `trace` and `bounce` are gathered
//! from a group of packets that wait at the call, and shaded together one level deeper. [`capture`] records packets for re-shading; [`cost`] is what the estimates need to
//! know of the shading.
//!
//! # The ray budget
//!
//! `max_depth` bounds the depth of a camera sample's ray tree, not its size: two parallel glass
//! panes grow it ×1.5 per level, `mirror(0.5) >> mirror(0.5)` in a box ×2. So every camera sample
//! counts the secondary rays of its tree ([`RayBudget`](crate::budget::RayBudget)): the first
//! [`RayBudget::split`](crate::budget::RayBudget::split) are traced as the shaders ask; beyond
//! them, Russian roulette on the branching — each `trace` of a shading whose program may call
//! `trace` up to `T` times per run (its static bound,
//! [`Material::traces`](crate::material::Material::traces)) is traced with probability `p = 1/T`
//! and its radiance weighted by `1/p`. The estimate stays unbiased, and a shading spawns at most
//! one secondary ray on average, so the rest of the tree grows like a path instead of a tree
//! (`mirror(0.5) >> mirror(0.5)` becomes exactly a path tracer: weight 2 × 0.5 per bounce). Once
//! the tree has traced [`RayBudget::max`](crate::budget::RayBudget::max) secondary rays, `trace`
//! returns black (biased, but far beyond what the roulette leaves: in a depth-first tree it leaves
//! at most the pending siblings along one path, each followed by a chain of expected length at most
//! `max_depth`).
//!
//! The random numbers of the roulette come from the lane's own stream (the camera sample's, forked
//! along its tree), and a sample's tree is traced depth-first in the order its own shaders call
//! `trace`, whatever else shares its packets: a pixel's value still depends only on the pixel (any
//! thread count, any `--tile`, any optimization level). A tree that stays within
//! [`RayBudget::split`](crate::budget::RayBudget::split) draws no extra random number and is traced
//! exactly as without a budget.

pub mod capture;
pub mod cost;
mod host;
mod packet;
mod surface;

pub(crate) use surface::read_colour;

use crate::camera::DiffRay;
use crate::geometry::Hit;
use crate::material::Material;
use crate::sampling::RaySampler;
use capture::Capture;
use glam::Vec3;
use poxel_vm::{Packet, VerifiedProgram, Vm};
use std::collections::BTreeMap;
use std::time::Duration;

/// How many transparent layers (`opacity < 1`) a ray passes through before it stops.
pub const MAX_LAYERS: u8 = 16;

/// A ray to shade.
#[derive(Copy, Clone, Debug)]
pub struct RayQuery {
    /// The ray and its differentials.
    pub ray: DiffRay,
    /// The ray's sampler (its camera sample and its place in the ray tree).
    pub sampler: RaySampler,
    /// Transparent layers passed so far.
    pub layers: u8,
    /// The solid-angle density with which a shader's `bounce` sampled the ray's direction
    /// (the hit's `ray_pdf`): `+∞` for camera rays and `trace`, which no light sampling
    /// competes with, and 0 for a `bounce` that leaves emitters to light sampling.
    pub pdf: f32,
    /// The weight of the environment's light in the radiance of the ray if it escapes (1
    /// but for `bounce`, whose escaping rays compete with the environment light's samples).
    pub escape_weight: f32,
    /// The point whose light samples a `bounce`'s hit is weighed against: the shading point
    /// itself, not the ray's origin, which is moved off its surface (light densities jump
    /// across a lamp's plane, and the light loop sampled from the shading point).
    pub from: Vec3,
}

impl RayQuery {
    /// A ray from a camera or from `trace`, with its sampler.
    pub fn new(ray: DiffRay, sampler: RaySampler) -> RayQuery {
        RayQuery {
            ray,
            sampler,
            layers: 0,
            pdf: f32::INFINITY,
            escape_weight: 1.0,
            from: ray.origin,
        }
    }
}

/// What a camera ray's first hit was, for the AOVs ([`crate::film::aov`]): the front surface
/// the ray met, whatever its opacity.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct FirstHit {
    /// The material's `kd` after its program ran (its initial `kd` if the program does not
    /// write it).
    pub albedo: Vec3,
    /// The shading normal `N` after the program (the interpolated vertex normal if the
    /// program does not write it), facing the camera.
    pub normal: Vec3,
    /// The hit point, world space.
    pub position: Vec3,
    /// The hit's distance along the camera's view axis; `+inf` for a miss.
    pub depth: f32,
    /// The material's index; -1 for a miss.
    pub material: i32,
}

impl FirstHit {
    /// A camera ray that hit nothing.
    pub const MISS: FirstHit = FirstHit {
        albedo: Vec3::ZERO,
        normal: Vec3::ZERO,
        position: Vec3::ZERO,
        depth: f32::INFINITY,
        material: -1,
    };
}

/// Counters and timers of one worker, summed over workers at the end.
#[derive(Clone, Debug, Default)]
pub struct WorkerStats {
    /// Rays traced (camera, shadow, secondary, continuation).
    pub rays: u64,
    /// Samples shaded, per material.
    pub samples: Vec<u64>,
    /// Non-finite results, per material.
    pub nonfinite: Vec<u64>,
    /// Time shading camera rays' hits (their packets, with everything their secondary rays
    /// cost).
    pub shade: Duration,
}

impl WorkerStats {
    /// Adds `other` into `self`.
    pub fn merge(&mut self, other: &WorkerStats) {
        self.rays += other.rays;
        self.shade += other.shade;
        for (dst, src) in [
            (&mut self.samples, &other.samples),
            (&mut self.nonfinite, &other.nonfinite),
        ] {
            if dst.len() < src.len() {
                dst.resize(src.len(), 0);
            }
            for (d, s) in dst.iter_mut().zip(src) {
                *d += s;
            }
        }
    }
}

/// The narrowest packet width of [`poxel_vm::WIDTHS`] that holds `lanes` samples, at most
/// `max` (one of them): the VM's work per op is the packet's width, not its filled lanes, and
/// the rays a `trace` shades arrive in buckets of a few lanes per material.
pub fn narrowest_width(lanes: usize, max: usize) -> usize {
    poxel_vm::WIDTHS
        .iter()
        .copied()
        .find(|&w| w >= lanes.min(max))
        .unwrap_or(max)
}

/// Per-thread scratch: VMs, packets and the buffers of every level of the packet path are
/// reused across packets (one group of packets in flight per level of a ray tree), so once
/// the pools have grown to the deepest tree the steady state allocates nothing
/// (`tests/allocations.rs`).
#[derive(Default)]
pub struct Worker {
    vms: Vec<Vm>,
    packets: Vec<Packet>,
    /// The lane information of packets not in use.
    lane_lists: Vec<Vec<host::LaneInfo>>,
    /// The buffers of the packet path's levels not in use.
    paths: Vec<packet::PathScratch>,
    /// Groups of packets in flight, not in use.
    groups: Vec<Vec<packet::InFlight>>,
    /// The gathered secondary rays of groups, not in use.
    gathered: Vec<host::Gathered>,
    /// The ray budget's counter of each current camera ray's tree: secondary rays traced.
    tree_rays: Vec<u32>,
    /// The tree of each camera ray of the current batch (ray `i` starts tree `i`).
    camera_trees: Vec<u32>,
    /// The counters.
    pub stats: WorkerStats,
    /// Re-shading hook ([`crate::reshade`]): record the inputs of the variant program for the
    /// camera-ray hits of one material. `None` in ordinary renders.
    pub(crate) capture: Option<Capture>,
    /// The AOVs' hook: `Some` when a render computes AOVs, then
    /// [`Renderer::shade_rays`](crate::renderer::Renderer::shade_rays) at depth 0 leaves the
    /// first hit of each of its rays here. `None` otherwise: nothing is recorded.
    pub(crate) first_hits: Option<Vec<FirstHit>>,
}

impl Worker {
    /// A packet for `lanes` samples, of the narrowest width (at most `max`; `max` itself if
    /// `full`), from the pool or made for `program` (it is bound before each run anyway).
    fn take_packet(
        &mut self,
        lanes: usize,
        max: usize,
        full: bool,
        program: &VerifiedProgram,
    ) -> Packet {
        let width = if full {
            max
        } else {
            narrowest_width(lanes, max)
        };
        match self.packets.iter().rposition(|p| p.width() == width) {
            Some(i) => self.packets.swap_remove(i),
            None => Packet::new(program, width).expect("packet width is checked"),
        }
    }
}

/// The rays one call of the packet path shades, with their trees, closest hits and depth.
struct RayBatch<'a> {
    rays: &'a [RayQuery],
    trees: &'a [u32],
    hits: &'a [Option<Hit>],
    depth: u32,
    /// The rays are camera rays whose first hits the AOVs record ([`Worker::first_hits`]).
    record_first_hits: bool,
}

/// The names and counts of materials with non-zero counters.
pub fn per_material(materials: &[Material], counts: &[u64]) -> BTreeMap<String, u64> {
    let mut out = BTreeMap::new();
    for (m, &c) in materials.iter().zip(counts) {
        if c > 0 {
            *out.entry(m.name.clone()).or_insert(0) += c;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::narrowest_width;

    #[test]
    fn the_narrowest_width_holds_the_lanes_up_to_the_full_width() {
        let cases = [
            (1, 64, 8),
            (8, 64, 8),
            (9, 64, 16),
            (12, 64, 16),
            (33, 64, 64),
        ];
        for (lanes, max, width) in cases {
            assert_eq!(narrowest_width(lanes, max), width, "{lanes} of {max}");
        }
        assert_eq!(narrowest_width(64, 64), 64);
        assert_eq!(narrowest_width(100, 32), 32);
        assert_eq!(narrowest_width(5, 16), 8);
        assert_eq!(narrowest_width(0, 64), 8);
    }
}
