//! The packet path ([`Renderer::shade_rays`]): closest hits, hits bucketed by material, each
//! bucket shaded in packets of the narrowest width that holds it, and what lies behind partly
//! transparent surfaces blended in.

use super::capture::Capture;
use super::host::{Gathered, LaneInfo, PacketHost};
use super::surface::{fill, point_and_normal, put, read_colour, surface, vertex_normal};
use super::{FirstHit, RayBatch, RayQuery, Worker, MAX_LAYERS};
use crate::camera::DiffRay;
use crate::geometry::{offset_origin, Hit, Triangle};
use crate::material::{FieldRegs, Material};
use crate::renderer::Renderer;
use crate::sampling::{Child, LightCalls};
use glam::Vec3;
use poxel_vm::{Packet, Suspension, Vm};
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
        let record = depth == 0 && worker.first_hits.is_some();
        if let Some(first) = worker.first_hits.as_mut().filter(|_| record) {
            first.clear();
            first.resize(rays.len(), FirstHit::MISS);
        }
        self.shade_level(worker, rays, &trees, depth, out, record);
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
        self.shade_level(worker, rays, trees, depth, out, false)
    }

    /// [`Renderer::shade_tree_rays`], recording each ray's first hit in
    /// [`Worker::first_hits`] if `record_first_hits` (camera rays of a render with AOVs).
    fn shade_level(
        &self,
        worker: &mut Worker,
        rays: &[RayQuery],
        trees: &[u32],
        depth: u32,
        out: &mut [Vec3],
        record_first_hits: bool,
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
            record_first_hits,
        };
        for (m, bucket) in buckets.iter().enumerate() {
            if !bucket.is_empty() {
                let shade = (&mut *worker, &mut capture, &mut *behind);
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

    /// Shades the rays of `batch` listed in `bucket`, which hit material `m`, in groups of
    /// up to [`PACKETS_IN_FLIGHT`] packets side by side (recording them when `capture` asks
    /// for `m`): their radiance into `out`, and the rays that continue behind a partly
    /// transparent surface into `behind`.
    ///
    /// The packets of a group run until their first `trace` or `bounce`; the secondary rays
    /// all of them asked for are shaded together one level deeper (so deep levels still fill
    /// packets, instead of shading the few rays of one packet at a time), their radiance is
    /// written into each packet's call, and the packets continue, round after round, until
    /// every one has finished. Each lane's tree still grows in the order its own shaders ask:
    /// a pixel's value does not depend on what shares its packets.
    fn shade_material(
        &self,
        (worker, capture, behind): Shading,
        batch: &RayBatch,
        m: usize,
        bucket: &[u32],
        out: &mut [Vec3],
    ) {
        let width = self.packet_width;
        // A recorded packet keeps the full width: the re-shader replays it at that width.
        let recording = capture.as_ref().is_some_and(|c| c.plan.material == m);
        let mut group = worker.groups.pop().unwrap_or_default();
        let mut gathered = worker.gathered.pop().unwrap_or_default();
        let mut variant_packet = None;
        let start = Instant::now();
        for group_rays in bucket.chunks(width * PACKETS_IN_FLIGHT) {
            // What each packet runs: a specialized program made meanwhile takes over between
            // packets, never within one.
            let mut programs = [None; PACKETS_IN_FLIGHT];
            gathered.clear();
            for (k, chunk) in group_rays.chunks(width).enumerate() {
                let mat = self.materials[m].current();
                programs[k] = Some(mat);
                let mut packet = worker.take_packet(chunk.len(), width, recording, &mat.program);
                packet.bind(&mat.program);
                packet.set_len(chunk.len()).expect("chunk fits the packet");
                let mut lanes = worker.lane_lists.pop().unwrap_or_default();
                lanes.clear();
                for (lane, &ri) in chunk.iter().enumerate() {
                    self.fill_lane(&mut packet, mat, lane, batch, ri as usize, &mut lanes);
                }
                let mut vm = worker.vms.pop().unwrap_or_default();
                vm.set_dynamic(self.dynamic);
                group.push(InFlight {
                    packet,
                    vm,
                    lanes,
                    stop: None,
                });
                let flight = group.last_mut().expect("just pushed");
                let run = (&mut *worker, &mut gathered, k as u32);
                self.run_in_flight(run, flight, mat, m, batch.depth);
            }
            // Round after round: the gathered rays shaded one level deeper, their radiance
            // answered, the packets resumed, until none waits at a call.
            while group.iter().any(|f| f.stop.is_some()) {
                if !gathered.queries.is_empty() {
                    let Gathered {
                        which,
                        weights,
                        trees,
                        queries,
                        radiance,
                    } = &mut gathered;
                    radiance.clear();
                    radiance.resize(queries.len(), Vec3::ZERO);
                    self.shade_tree_rays(worker, queries, trees, batch.depth + 1, radiance);
                    for ((&(k, lane), &c), &p) in
                        which.iter().zip(radiance.iter()).zip(weights.iter())
                    {
                        // Within the budget p is 1 and the radiance is kept as it is.
                        let c = if p < 1.0 { c / p } else { c };
                        let flight = &mut group[k as usize];
                        let d = flight
                            .stop
                            .as_ref()
                            .expect("a packet that asked waits")
                            .output();
                        put(&mut flight.packet, Some(d), lane as usize, &c.to_array());
                    }
                }
                gathered.clear();
                for (k, flight) in group.iter_mut().enumerate() {
                    if flight.stop.is_some() {
                        let mat = programs[k].expect("every packet of the group has its program");
                        let run = (&mut *worker, &mut gathered, k as u32);
                        self.run_in_flight(run, flight, mat, m, batch.depth);
                    }
                }
            }
            // The results, packet by packet in bucket order.
            for ((flight, chunk), mat) in group.iter().zip(group_rays.chunks(width)).zip(programs) {
                let mat = mat.expect("every packet of the group has its program");
                let packet = &flight.packet;
                worker.stats.samples[m] += chunk.len() as u64;
                (self.materials[m].shaded)
                    .fetch_add(chunk.len() as u64, std::sync::atomic::Ordering::Relaxed);
                if let Some(cap) = capture.as_mut().filter(|c| c.plan.material == m) {
                    cap.record(
                        &self.scene.triangles,
                        &mut variant_packet,
                        packet,
                        chunk,
                        batch,
                    );
                }
                for (lane, &ri) in chunk.iter().enumerate() {
                    let ri = ri as usize;
                    let c = read_colour(packet, mat.regs.c_out, lane);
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
                    if batch.record_first_hits {
                        let first = self.first_hit(mat, m, packet, lane, batch, ri);
                        if let Some(hits) = worker.first_hits.as_mut() {
                            hits[ri] = first;
                        }
                    }
                    // NaN opacity counts as opaque (the comparison fails).
                    if opacity < 1.0 && batch.rays[ri].layers < MAX_LAYERS {
                        if let Some(cap) = capture.as_mut() {
                            cap.transparent = true;
                        }
                        let carry = self.carry_differentials;
                        behind.push(&self.scene.triangles, batch, ri, opacity.max(0.0), carry);
                    }
                }
            }
            for flight in group.drain(..) {
                worker.packets.push(flight.packet);
                worker.vms.push(flight.vm);
                worker.lane_lists.push(flight.lanes);
            }
        }
        if batch.depth == 0 {
            worker.stats.shade += start.elapsed();
        }
        worker.groups.push(group);
        worker.gathered.push(gathered);
    }

    /// Runs packet `k` of a group (`flight`) with material `mat`'s program, from its start or
    /// from where it waits, until its next `trace` or `bounce` (the rays it asks for join
    /// `gathered`) or its end; the time counts for material `m`.
    fn run_in_flight(
        &self,
        (worker, gathered, k): (&mut Worker, &mut Gathered, u32),
        flight: &mut InFlight,
        mat: &Material,
        m: usize,
        depth: u32,
    ) {
        let start = Instant::now();
        let InFlight {
            packet,
            vm,
            lanes,
            stop,
        } = flight;
        let mut host = PacketHost {
            renderer: self,
            worker,
            material: m,
            shading: mat,
            lanes,
            depth,
            gathered,
            packet: k,
        };
        *stop = match stop.take() {
            None => vm.run_deferring_rays(&mat.program, packet, &mut host),
            Some(s) => vm.resume(&mat.program, packet, &mut host, s),
        };
        // The deeper packets run between the calls, so this is the material's own time.
        let nanos = u64::try_from(start.elapsed().as_nanos()).unwrap_or(u64::MAX);
        (self.materials[m].shading_nanos).fetch_add(nanos, std::sync::atomic::Ordering::Relaxed);
    }

    /// What ray `ri` of `batch` met at its hit, shaded by `mat` (material `m`) in `lane` of
    /// `packet` (the program has run): the AOVs' values ([`FirstHit`]; an albedo or normal
    /// that is not finite as 0).
    fn first_hit(
        &self,
        mat: &Material,
        m: usize,
        packet: &Packet,
        lane: usize,
        batch: &RayBatch,
        ri: usize,
    ) -> FirstHit {
        let q = &batch.rays[ri];
        let hit = batch.hits[ri].as_ref().expect("shaded rays hit");
        let tri = &self.scene.triangles[hit.triangle as usize];
        let (position, ng, flip) = point_and_normal(tri, hit, q.ray.dir);
        let albedo = match mat.regs.kd_out {
            Some(r) => read_colour(packet, Some(r), lane),
            None => Vec3::from(mat.fields.kd),
        };
        let normal = match mat.regs.n_out {
            Some(r) => read_colour(packet, Some(r), lane),
            None => vertex_normal(tri, hit, ng, flip),
        };
        let camera = &self.scene.camera;
        let finite = |v: Vec3| if v.is_finite() { v } else { Vec3::ZERO };
        FirstHit {
            albedo: finite(albedo),
            normal: finite(normal),
            position,
            depth: (position - camera.position).dot(camera.forward),
            material: m as i32,
        }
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
        let s = surface(tri, hit, &q.ray, &mat.regs, self.carry_differentials);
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

/// What shading one material's bucket works with: the worker, the recording (if any) and the
/// rays continuing behind transparent surfaces.
type Shading<'a> = (&'a mut Worker, &'a mut Option<Capture>, &'a mut Behind);

/// How many packets of one material are shaded side by side, their secondary rays traced
/// together: up to 1024 rays a level with full packets of 64 lanes.
pub(super) const PACKETS_IN_FLIGHT: usize = 16;

/// A packet of a group in flight: its VM (which keeps the control stack while the packet
/// waits at a call), its lanes' information and where it waits, if it does.
pub(super) struct InFlight {
    packet: Packet,
    vm: Vm,
    lanes: Vec<LaneInfo>,
    stop: Option<Suspension>,
}

/// The buffers of one level of the packet path (one call of `shade_tree_rays`), kept by the
/// worker for the next call at any level.
#[derive(Default)]
pub(super) struct PathScratch {
    hits: Vec<Option<Hit>>,
    /// The rays that hit each material.
    buckets: Vec<Vec<u32>>,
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
    fn push(
        &mut self,
        triangles: &[Triangle],
        batch: &RayBatch,
        ri: usize,
        opacity: f32,
        carry_differentials: bool,
    ) {
        let q = &batch.rays[ri];
        let hit = batch.hits[ri].as_ref().expect("shaded rays hit");
        let tri = &triangles[hit.triangle as usize];
        let s = surface(tri, hit, &q.ray, &FieldRegs::default(), carry_differentials);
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
