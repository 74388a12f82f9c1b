//! The packet path ([`Renderer::shade_rays`]): closest hits, hits bucketed by material, each
//! bucket shaded in packets of the narrowest width that holds it, and what lies behind partly
//! transparent surfaces blended in.

use super::capture::Capture;
use super::host::{LaneInfo, PacketHost};
use super::surface::{fill, read_colour, surface};
use super::{narrowest_width, RayBatch, RayQuery, Worker, MAX_LAYERS};
use crate::camera::DiffRay;
use crate::geometry::{offset_origin, Hit, Triangle};
use crate::material::{FieldRegs, Material};
use crate::renderer::Renderer;
use crate::sampling::{Child, LightCalls};
use glam::Vec3;
use poxel_vm::Packet;
use std::time::Instant;

impl Renderer {
    /// Radiance along each ray of `rays` at secondary-ray depth `depth`, into `out`. Each ray
    /// starts its own ray tree (a camera sample) with a fresh
    /// [`RayBudget`](crate::budget::RayBudget).
    pub fn shade_rays(&self, worker: &mut Worker, rays: &[RayQuery], depth: u32, out: &mut [Vec3]) {
        worker.tree_rays.clear();
        worker.tree_rays.resize(rays.len(), 0);
        let mut trees = std::mem::take(&mut worker.camera_trees);
        trees.clear();
        trees.extend(0..rays.len() as u32);
        self.shade_tree_rays(worker, rays, &trees, depth, out);
        worker.camera_trees = trees;
    }

    /// [`Renderer::shade_rays`] for rays of the current trees: ray `i` belongs to tree
    /// `trees[i]` (at most one ray per tree).
    fn shade_tree_rays(
        &self,
        worker: &mut Worker,
        rays: &[RayQuery],
        trees: &[u32],
        depth: u32,
        out: &mut [Vec3],
    ) {
        debug_assert_eq!(rays.len(), out.len());
        debug_assert_eq!(rays.len(), trees.len());
        let nmat = self.materials.len();
        if worker.stats.samples.len() < nmat {
            worker.stats.samples.resize(nmat, 0);
            worker.stats.nonfinite.resize(nmat, 0);
        }
        worker.stats.rays += rays.len() as u64;
        // Only camera rays are recorded (not secondary rays, not rays behind transparency).
        let mut capture = if depth == 0 {
            worker.capture.take()
        } else {
            None
        };
        let mut scratch = worker.paths.pop().unwrap_or_default();
        scratch.clear(nmat);
        let PathScratch {
            hits,
            buckets,
            lanes,
            behind,
            radiance,
        } = &mut scratch;
        // Step 1: closest hits; misses see the background. Hits are bucketed by material.
        self.closest_hits(rays, out, hits, buckets);
        // Step 2: shade each material's hits in packets; collect rays that continue behind
        // partly transparent surfaces.
        let batch = RayBatch {
            rays,
            trees,
            hits,
            depth,
        };
        for (m, bucket) in buckets.iter().enumerate() {
            if !bucket.is_empty() {
                let shade = (&mut *worker, &mut capture, &mut *lanes, &mut *behind);
                self.shade_material(shade, &batch, m, bucket, out);
            }
        }
        if capture.is_some() {
            worker.capture = capture;
        }
        // Step 3: what lies behind transparent surfaces, blended by opacity.
        if !behind.rays.is_empty() {
            radiance.resize(behind.rays.len(), Vec3::ZERO);
            self.shade_tree_rays(worker, &behind.rays, &behind.trees, depth, radiance);
            for (&(ri, opacity), &l) in behind.blend.iter().zip(radiance.iter()) {
                let c = out[ri as usize];
                out[ri as usize] = c * opacity + l * (1.0 - opacity);
            }
        }
        worker.paths.push(scratch);
    }

    /// The closest hit of each ray into `hits`, and the indices of the rays that hit each
    /// material into `buckets` (one per material, empty); a ray that hits nothing sees the
    /// background (written to `out`).
    fn closest_hits(
        &self,
        rays: &[RayQuery],
        out: &mut [Vec3],
        hits: &mut Vec<Option<Hit>>,
        buckets: &mut [Vec<u32>],
    ) {
        let nmat = self.materials.len();
        for (i, q) in rays.iter().enumerate() {
            let h = self
                .geometry
                .closest_hit(q.ray.origin, q.ray.dir, f32::INFINITY);
            match h {
                Some(h) => {
                    let m = self.scene.triangles[h.triangle as usize].material as usize;
                    buckets[m.min(nmat.saturating_sub(1))].push(i as u32);
                }
                None => out[i] = self.escaped(q),
            }
            hits.push(h);
        }
    }

    /// The radiance of ray `q` that hits nothing: the background, in which the environment
    /// lights' part is weighted by the ray's [`RayQuery::escape_weight`].
    fn escaped(&self, q: &RayQuery) -> Vec3 {
        let background = self.scene.settings.background;
        if q.escape_weight == 1.0 {
            return background;
        }
        let env = self.environment;
        (background - env).max(Vec3::ZERO) + env * q.escape_weight
    }

    /// Shades the rays of `batch` listed in `bucket`, which hit material `m`, packet by packet
    /// (recording them when `capture` asks for `m`): their radiance into `out`, and the rays
    /// that continue behind a partly transparent surface into `behind`; `lanes` holds each
    /// packet's lane information.
    fn shade_material(
        &self,
        (worker, capture, lanes, behind): Shading,
        batch: &RayBatch,
        m: usize,
        bucket: &[u32],
        out: &mut [Vec3],
    ) {
        let width = self.packet_width;
        // A recorded packet keeps the full width: the re-shader replays it at that width.
        let recording = capture.as_ref().is_some_and(|c| c.plan.material == m);
        let mut packet =
            worker.take_packet(bucket.len(), width, recording, &self.materials[m].program);
        let mut vm = worker.vms.pop().unwrap_or_default();
        vm.set_dynamic(self.dynamic);
        let mut variant_packet = None;
        for chunk in bucket.chunks(width) {
            if !recording && packet.width() != narrowest_width(chunk.len(), width) {
                // The last, partly filled packet of the bucket.
                worker.packets.push(packet);
                packet = worker.take_packet(chunk.len(), width, false, &self.materials[m].program);
            }
            // A specialized program made meanwhile takes over between packets.
            let mat = self.materials[m].current();
            packet.bind(&mat.program);
            packet.set_len(chunk.len()).expect("chunk fits the packet");
            lanes.clear();
            for (lane, &ri) in chunk.iter().enumerate() {
                self.fill_lane(&mut packet, mat, lane, batch, ri as usize, lanes);
            }
            let outermost = !worker.in_vm;
            worker.in_vm = true;
            // The nested packets' time (a `trace`'s) is theirs, not this material's.
            let nested_before = std::mem::take(&mut worker.nested_nanos);
            let start = Instant::now();
            {
                let mut host = PacketHost {
                    renderer: self,
                    worker,
                    material: m,
                    shading: mat,
                    lanes,
                    depth: batch.depth,
                    deeper: Renderer::shade_tree_rays,
                };
                vm.run(&mat.program, &mut packet, &mut host);
            }
            let elapsed = start.elapsed();
            let nanos = u64::try_from(elapsed.as_nanos()).unwrap_or(u64::MAX);
            let own = nanos.saturating_sub(worker.nested_nanos);
            // The enclosing packet (if any) counts this one as nested.
            worker.nested_nanos = if outermost {
                0
            } else {
                nested_before.saturating_add(nanos)
            };
            (self.materials[m].shading_nanos).fetch_add(own, std::sync::atomic::Ordering::Relaxed);
            if outermost {
                worker.stats.shade += elapsed;
                worker.in_vm = false;
            }
            worker.stats.samples[m] += chunk.len() as u64;
            (self.materials[m].shaded)
                .fetch_add(chunk.len() as u64, std::sync::atomic::Ordering::Relaxed);
            if let Some(cap) = capture.as_mut().filter(|c| c.plan.material == m) {
                cap.record(
                    &self.scene.triangles,
                    &mut variant_packet,
                    &packet,
                    chunk,
                    batch,
                );
            }
            for (lane, &ri) in chunk.iter().enumerate() {
                let ri = ri as usize;
                let c = read_colour(&packet, mat.regs.c_out, lane);
                out[ri] = if c.is_finite() {
                    c
                } else {
                    worker.stats.nonfinite[m] += 1;
                    Vec3::ZERO
                };
                let opacity = match mat.regs.opacity_out {
                    Some(r) => packet.lanes(r)[lane],
                    None => mat.fields.opacity,
                };
                // NaN opacity counts as opaque (the comparison fails).
                if opacity < 1.0 && batch.rays[ri].layers < MAX_LAYERS {
                    if let Some(cap) = capture.as_mut() {
                        cap.transparent = true;
                    }
                    behind.push(&self.scene.triangles, batch, ri, opacity.max(0.0));
                }
            }
        }
        worker.packets.push(packet);
        worker.vms.push(vm);
    }

    /// Fills the fields `mat` reads for ray `ri` of `batch` into `lane` of `packet`, and adds
    /// what the host needs to know of the lane to `lanes`.
    fn fill_lane(
        &self,
        packet: &mut Packet,
        mat: &Material,
        lane: usize,
        batch: &RayBatch,
        ri: usize,
        lanes: &mut Vec<LaneInfo>,
    ) {
        let q = &batch.rays[ri];
        let hit = batch.hits[ri].as_ref().expect("bucketed rays hit");
        let tri = &self.scene.triangles[hit.triangle as usize];
        let s = surface(tri, hit, &q.ray, &mat.regs);
        fill(packet, mat, lane, &s, q, hit, batch.depth);
        lanes.push(LaneInfo {
            tree: batch.trees[ri],
            ng: s.ng,
            backface: s.backface,
            triangle: hit.triangle,
            b1: hit.b1,
            b2: hit.b2,
            origin: q.from,
            t: hit.t,
            cos: s.ng.dot(-q.ray.dir),
            ray_pdf: q.pdf,
            sampler: q.sampler,
            children: 0,
            light_calls: LightCalls::default(),
            drawn_calls: LightCalls::default(),
            dpdx: s.dpdx,
            dpdy: s.dpdy,
            dddx: q.ray.dddx,
            dddy: q.ray.dddy,
        });
    }
}

/// What shading one material's bucket works with: the worker, the recording (if any), the
/// lane information of the packet and the rays continuing behind transparent surfaces.
type Shading<'a> = (
    &'a mut Worker,
    &'a mut Option<Capture>,
    &'a mut Vec<LaneInfo>,
    &'a mut Behind,
);

/// The buffers of one level of the packet path (one call of `shade_tree_rays`), kept by the
/// worker for the next call at any level.
#[derive(Default)]
pub(super) struct PathScratch {
    hits: Vec<Option<Hit>>,
    /// The rays that hit each material.
    buckets: Vec<Vec<u32>>,
    lanes: Vec<LaneInfo>,
    behind: Behind,
    /// The radiance of the rays behind transparent surfaces.
    radiance: Vec<Vec3>,
}

impl PathScratch {
    /// Empties every buffer (keeping their capacity), with one bucket per material.
    fn clear(&mut self, materials: usize) {
        self.hits.clear();
        self.buckets.resize_with(materials, Vec::new);
        self.buckets.iter_mut().for_each(Vec::clear);
        self.lanes.clear();
        self.behind.blend.clear();
        self.behind.rays.clear();
        self.behind.trees.clear();
        self.radiance.clear();
    }
}

/// The rays that continue behind partly transparent surfaces, and how to blend them.
#[derive(Default)]
struct Behind {
    /// (index of the ray in front, the surface's opacity) per continuing ray.
    blend: Vec<(u32, f32)>,
    rays: Vec<RayQuery>,
    trees: Vec<u32>,
}

impl Behind {
    /// Ray `ri` of `batch`, whose hit has `opacity` (in `[0, 1)`), continues behind its
    /// surface, its sampler the ray's child behind it.
    fn push(&mut self, triangles: &[Triangle], batch: &RayBatch, ri: usize, opacity: f32) {
        let q = &batch.rays[ri];
        let hit = batch.hits[ri].as_ref().expect("shaded rays hit");
        let tri = &triangles[hit.triangle as usize];
        let s = surface(tri, hit, &q.ray, &FieldRegs::default());
        self.blend.push((ri as u32, opacity));
        self.trees.push(batch.trees[ri]);
        self.rays.push(RayQuery {
            ray: DiffRay {
                origin: offset_origin(s.p, s.ng, q.ray.dir),
                dodx: s.dpdx,
                dody: s.dpdy,
                ..q.ray
            },
            sampler: q.sampler.child(Child::Behind),
            layers: q.layers + 1,
            ..*q
        });
    }
}
