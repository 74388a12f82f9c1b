//! The packet host ([`PacketHost`]): the VM's host services for one packet, answered lane by
//! lane — textures, shadow rays, light samples, the light hierarchy, radiosity, the sampler —
//! and the secondary rays of `trace` and `bounce`, which it gathers ([`Gathered`]) for the
//! packet path to shade one level deeper together with those of the packets beside it, while
//! the VM waits at the call (`Vm::run_deferring_rays`). The host knows nothing of how packets
//! are made.

use super::{RayQuery, Worker};
use crate::camera::DiffRay;
use crate::geometry::offset_origin;
use crate::lights::{tree, EmitterHit, Light, LightSample};
use crate::material::Material;
use crate::radiosity::{Part, BACK, FRONT};
use crate::renderer::Renderer;
use crate::sampling::mis::power_heuristic;
use crate::sampling::{Child, LightCalls, RaySampler};
use glam::Vec3;
use poxel_vm::host::{LaneMask, Vec3Lanes, Vec3LanesMut};
use poxel_vm::Host;

/// What the host needs to know about one lane of a packet.
#[derive(Copy, Clone, Debug)]
pub(super) struct LaneInfo {
    /// The camera sample (ray tree) the lane belongs to.
    pub(super) tree: u32,
    pub(super) ng: Vec3,
    /// The ray sees the side opposite the triangle's winding normal.
    pub(super) backface: bool,
    pub(super) triangle: u32,
    pub(super) b1: f32,
    pub(super) b2: f32,
    /// The point light sampling competes from ([`RayQuery::from`]).
    pub(super) origin: Vec3,
    /// Distance from the ray's origin to the hit.
    pub(super) t: f32,
    /// Cosine between the geometric normal facing the ray and the direction back along it.
    pub(super) cos: f32,
    /// The ray's `ray_pdf`.
    pub(super) ray_pdf: f32,
    /// The ray's sampler.
    pub(super) sampler: RaySampler,
    /// The children the shaders asked for so far (`trace`, `bounce`): the next one's ordinal.
    pub(super) children: u32,
    /// The light-loop calls so far.
    pub(super) light_calls: LightCalls,
    /// The `sample_lights` calls so far.
    pub(super) drawn_calls: LightCalls,
    pub(super) dpdx: Vec3,
    pub(super) dpdy: Vec3,
    pub(super) dddx: Vec3,
    pub(super) dddy: Vec3,
}

impl LaneInfo {
    /// The numbers of the point on light `light` for the lane's current light-loop call.
    fn light_point(&mut self, light: u32) -> [f32; 3] {
        let call = self.light_calls.call_of(light);
        self.sampler.light_point(call, light)
    }

    /// The number choosing the light of draw `slot` of the lane's current `sample_lights`
    /// call, and the numbers of the point on it.
    fn drawn_light_numbers(&mut self, slot: u32) -> (f32, [f32; 3]) {
        let call = self.drawn_calls.call_of(slot);
        (
            self.sampler.light_choice(call, slot),
            self.sampler.drawn_light_point(call, slot),
        )
    }
}

/// The [`Host`] for one packet: answers service calls lane by lane.
pub(super) struct PacketHost<'a> {
    pub(super) renderer: &'a Renderer,
    pub(super) worker: &'a mut Worker,
    pub(super) material: usize,
    /// The material (generic or specialized) whose program is running.
    pub(super) shading: &'a Material,
    pub(super) lanes: &'a mut [LaneInfo],
    pub(super) depth: u32,
    /// Where the secondary rays go, to be shaded with those of the packets beside this one.
    pub(super) gathered: &'a mut Gathered,
    /// This packet's number among them.
    pub(super) packet: u32,
}

/// The secondary rays the `trace` and `bounce` calls of a group of packets asked for, to
/// shade one level deeper together: which packet and lane asked for each ray, the ray's
/// weight (`1/p` of the ray budget's roulette), tree and query, and the radiance it brought
/// back. Kept by the worker for the next group at any depth.
#[derive(Default)]
pub(super) struct Gathered {
    /// (packet, lane) of each ray.
    pub(super) which: Vec<(u32, u32)>,
    pub(super) weights: Vec<f32>,
    pub(super) trees: Vec<u32>,
    pub(super) queries: Vec<RayQuery>,
    pub(super) radiance: Vec<Vec3>,
}

impl Gathered {
    /// Empties every buffer, keeping their capacity.
    pub(super) fn clear(&mut self) {
        self.which.clear();
        self.weights.clear();
        self.trees.clear();
        self.queries.clear();
        self.radiance.clear();
    }
}

/// The outputs of a light sample call, lane by lane.
struct LightLanes<'a> {
    l: Vec3LanesMut<'a>,
    cl: Vec3LanesMut<'a>,
    dist: &'a mut [f32],
    pdf: &'a mut [f32],
}

impl PacketHost<'_> {
    /// Writes `sample(pos, normal, lane info, lane)` of every active lane with a finite position
    /// into `out` (no light elsewhere): the one loop of the light services.
    fn light_lanes(
        &mut self,
        active: LaneMask,
        p: Vec3Lanes,
        n: Vec3Lanes,
        out: LightLanes,
        mut sample: impl FnMut(Vec3, Vec3, &mut LaneInfo, usize) -> LightSample,
    ) {
        let LightLanes { l, cl, dist, pdf } = out;
        let [lx, ly, lz] = l;
        let [cr, cg, cb] = cl;
        let lanes = self.lanes.len();
        for i in active.iter().take_while(|&i| i < lanes) {
            let pos = Vec3::new(p[0][i], p[1][i], p[2][i]);
            let nor = Vec3::new(n[0][i], n[1][i], n[2][i]);
            let s = if pos.is_finite() {
                sample(pos, nor, &mut self.lanes[i], i)
            } else {
                LightSample::NONE
            };
            lx[i] = s.l.x;
            ly[i] = s.l.y;
            lz[i] = s.l.z;
            cr[i] = s.cl.x;
            cg[i] = s.cl.y;
            cb[i] = s.cl.z;
            dist[i] = s.dist;
            pdf[i] = s.pdf;
        }
    }

    /// Part `part` of the radiosity solution at each active lane's hit point, on the side the
    /// ray sees (black without a solution).
    fn radiosity_part(&mut self, active: LaneMask, part: Part, out: Vec3LanesMut) {
        let [or, og, ob] = out;
        let lanes = self.lanes.len();
        for i in active.iter().take_while(|&i| i < lanes) {
            let lane = &self.lanes[i];
            let b = match &self.renderer.radiosity {
                Some(sol) => {
                    let side = if lane.backface { BACK } else { FRONT };
                    sol.lookup(lane.triangle, lane.b1, lane.b2, side, part)
                }
                None => Vec3::ZERO,
            };
            or[i] = b.x;
            og[i] = b.y;
            ob[i] = b.z;
        }
    }

    /// Secondary rays from `o` along `dir` (`trace`, or `bounce` with the normal and density
    /// of each sampled direction), within the depth limit and the ray budget, gathered to be
    /// shaded one level deeper; `out` is black in every active lane until the packet path
    /// writes the rays' radiance there, before the VM continues.
    fn spawn(
        &mut self,
        active: LaneMask,
        o: Vec3Lanes,
        dir: Vec3Lanes,
        sampled: Option<(Vec3Lanes, &[f32])>,
        out: Vec3LanesMut,
    ) {
        let lanes = self.lanes.len();
        let [or, og, ob] = out;
        let budget = self.renderer.scene.limits.rays;
        let traces = self.shading.traces;
        for i in active.iter().take_while(|&i| i < lanes) {
            or[i] = 0.0;
            og[i] = 0.0;
            ob[i] = 0.0;
            // Every request has its ordinal, traced or not: the same path position has the
            // same dimensions in every sample.
            let child = self.lanes[i].children;
            self.lanes[i].children = child.saturating_add(1);
            let pos = Vec3::new(o[0][i], o[1][i], o[2][i]);
            let d = Vec3::new(dir[0][i], dir[1][i], dir[2][i]).normalize_or_zero();
            if self.depth + 1 > self.renderer.scene.settings.max_depth
                || d == Vec3::ZERO
                || !d.is_finite()
                || !pos.is_finite()
            {
                continue;
            }
            let lane = &mut self.lanes[i];
            // The ray budget of the lane's tree.
            let traced = &mut self.worker.tree_rays[lane.tree as usize];
            if *traced >= budget.max {
                continue;
            }
            let p = budget.survival(*traced, traces);
            if p < 1.0 && lane.sampler.roulette(child) >= p {
                continue;
            }
            *traced += 1;
            let gathered = &mut *self.gathered;
            gathered.which.push((self.packet, i as u32));
            gathered.weights.push(p);
            gathered.trees.push(lane.tree);
            let ray = DiffRay {
                origin: offset_origin(pos, lane.ng, d),
                dir: d,
                dodx: lane.dpdx,
                dody: lane.dpdy,
                dddx: lane.dddx,
                dddy: lane.dddy,
            };
            let mut query = RayQuery::new(ray, lane.sampler.child(Child::Spawn(child)));
            if let Some((n, pdf)) = sampled {
                // NaN densities count as "left to light sampling" (the comparison fails).
                let pdf = if pdf[i] > 0.0 { pdf[i] } else { 0.0 };
                let n = Vec3::new(n[0][i], n[1][i], n[2][i]);
                query.pdf = pdf;
                query.from = pos;
                query.escape_weight = power_heuristic(pdf, Light::environment_pdf(n, d));
            }
            gathered.queries.push(query);
        }
    }
}

impl Host for PacketHost<'_> {
    fn texture(
        &mut self,
        tex: u32,
        active: LaneMask,
        uv: [&[f32]; 2],
        width: &[f32],
        out: [&mut [f32]; 4],
    ) {
        let mat = self.shading;
        let texture = mat
            .textures
            .get(tex as usize)
            .and_then(|&t| self.renderer.textures.get(t));
        crate::texture::sample_lanes(texture, active, self.lanes.len(), uv, width, out);
    }

    fn visible(&mut self, active: LaneMask, p: Vec3Lanes, l: Vec3Lanes, dist: &[f32]) -> LaneMask {
        let mut out = LaneMask::NONE;
        let lanes = self.lanes.len();
        for i in active.iter().take_while(|&i| i < lanes) {
            let pos = Vec3::new(p[0][i], p[1][i], p[2][i]);
            let dir = Vec3::new(l[0][i], l[1][i], l[2][i]);
            let d = dist[i];
            let visible = if d.is_nan()
                || d <= 0.0
                || !pos.is_finite()
                || !dir.is_finite()
                || dir == Vec3::ZERO
            {
                // Nothing to test: a light at the point itself, or a broken direction.
                true
            } else {
                let dir = dir.normalize();
                let o = offset_origin(pos, self.lanes[i].ng, dir);
                // Stop short of the sampled point so the emitter itself does not occlude.
                let end = (d - (o - pos).length()) * (1.0 - 1e-4);
                self.worker.stats.rays += 1;
                end <= 0.0 || self.renderer.geometry.unoccluded(o, dir, end.min(f32::MAX))
            };
            out.set(i, visible);
        }
        out
    }

    fn trace(&mut self, active: LaneMask, o: Vec3Lanes, dir: Vec3Lanes, out: Vec3LanesMut) {
        self.spawn(active, o, dir, None, out);
    }

    fn bounce(
        &mut self,
        active: LaneMask,
        o: Vec3Lanes,
        dir: Vec3Lanes,
        n: Vec3Lanes,
        pdf: &[f32],
        out: Vec3LanesMut,
    ) {
        self.spawn(active, o, dir, Some((n, pdf)), out);
    }

    /// The solution at the lane's hit point (the position and normal the shader passes are
    /// not needed: the hit's triangle and barycentrics locate the patch exactly).
    fn radiosity(&mut self, active: LaneMask, _p: Vec3Lanes, _n: Vec3Lanes, out: Vec3LanesMut) {
        self.radiosity_part(active, Part::All, out);
    }

    /// The indirect part of the solution at the lane's hit point (as for `radiosity`).
    fn radiosity_indirect(
        &mut self,
        active: LaneMask,
        _p: Vec3Lanes,
        _n: Vec3Lanes,
        out: Vec3LanesMut,
    ) {
        self.radiosity_part(active, Part::Indirect, out);
    }

    /// The density with which light sampling from the ray's origin picks the hit point: from
    /// the mesh light of the packet's material (0 if its material is no light, and not needed
    /// — so 0 — for rays no light sampling competes with).
    fn light_pdf(&mut self, active: LaneMask, out: &mut [f32]) {
        let lights = &self.renderer.scene.lights;
        let light = crate::lights::mesh_light_of(lights, self.material as u32).map(|i| &lights[i]);
        let method = self.renderer.light_sampling;
        let lanes = self.lanes.len();
        for i in active.iter().take_while(|&i| i < lanes) {
            let lane = &self.lanes[i];
            out[i] = match light {
                Some(light) if lane.ray_pdf.is_finite() => {
                    // The emitting side is the winding normal's: seen from behind, no density.
                    let cos = if lane.backface { -lane.cos } else { lane.cos };
                    let hit = EmitterHit {
                        from: lane.origin,
                        triangle: lane.triangle,
                        dist: lane.t,
                        cos,
                    };
                    light.pdf_of_point(method, &hit)
                }
                _ => 0.0,
            };
        }
    }

    /// Dimensions of the lane's sampler: [`RaySampler::shader_dimensions`] of the lane's ray
    /// (a dimension is the integer part of `dim`, negative or non-finite ones count as 0).
    fn sample(&mut self, active: LaneMask, dim: &[f32], out: Vec3LanesMut) {
        let [x, y, z] = out;
        let lanes = self.lanes.len();
        for i in active.iter().take_while(|&i| i < lanes) {
            // `as` saturates: NaN gives 0, huge values the largest dimension.
            let d = dim[i].max(0.0) as u32;
            let u = self.lanes[i].sampler.shader_dimensions(d);
            x[i] = u[0];
            y[i] = u[1];
            z[i] = u[2];
        }
    }

    fn light_count(&mut self) -> u32 {
        self.renderer.scene.lights.len() as u32
    }

    fn light_sample(
        &mut self,
        active: LaneMask,
        index: &[f32],
        p: Vec3Lanes,
        n: Vec3Lanes,
        l: Vec3LanesMut,
        cl: Vec3LanesMut,
        dist: &mut [f32],
        pdf: &mut [f32],
    ) {
        let lights = &self.renderer.scene.lights;
        let far = self.renderer.far;
        let method = self.renderer.light_sampling;
        let samples = LightLanes { l, cl, dist, pdf };
        self.light_lanes(active, p, n, samples, |pos, nor, lane, i| {
            let idx = index[i];
            let light = (idx >= 0.0 && idx.is_finite())
                .then(|| lights.get(idx as usize))
                .flatten();
            let u = light.map_or([0.0; 3], |_| lane.light_point(idx as u32));
            match light {
                Some(light) => light.sample(method, pos, nor, u, far),
                None => LightSample::NONE,
            }
        });
    }

    /// A light drawn from the light hierarchy by its importance at the lane's point: the
    /// sample of the drawn emitter, `Cl` divided by the probability of the draw and the
    /// density multiplied by it.
    fn light_pick(
        &mut self,
        active: LaneMask,
        slot: &[f32],
        p: Vec3Lanes,
        n: Vec3Lanes,
        l: Vec3LanesMut,
        cl: Vec3LanesMut,
        dist: &mut [f32],
        pdf: &mut [f32],
    ) {
        let lights = &self.renderer.scene.lights;
        let tree = self.renderer.light_tree.as_ref();
        let far = self.renderer.far;
        let method = self.renderer.light_sampling;
        let samples = LightLanes { l, cl, dist, pdf };
        self.light_lanes(active, p, n, samples, |pos, nor, lane, i| {
            let (choice, u) = lane.drawn_light_numbers(slot[i].max(0.0) as u32);
            let Some((emitter, pmf)) = tree.and_then(|t| t.draw(pos, nor, choice)) else {
                return LightSample::NONE;
            };
            let s = tree::sample_emitter(lights, emitter, method, pos, nor, u, far);
            let pmf = pmf as f32;
            if pmf > 0.0 {
                LightSample {
                    cl: s.cl / pmf,
                    pdf: s.pdf * pmf,
                    ..s
                }
            } else {
                LightSample::NONE
            }
        });
    }
}
