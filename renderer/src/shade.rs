//! The packet path: rays → closest hits → hits sorted by material → packets of the VM's width
//! with only the fields each program reads filled in → the VM → radiance. Host services
//! (textures, shadow rays, secondary rays, radiosity, the light loop) are answered per packet
//! by the packet host (`PacketHost`); `trace` re-enters the packet path one level deeper.
//!
//! # The ray budget
//!
//! `max_depth` bounds the depth of a camera sample's ray tree, not its size: two parallel
//! glass panes grow it ×1.5 per level, `mirror(0.5) >> mirror(0.5)` in a box ×2. So every
//! camera sample counts the secondary rays of its tree ([`RayBudget`]): the first
//! [`RayBudget::split`] are traced as the shaders ask; beyond them, Russian roulette on the
//! branching — each `trace` of a shading whose program may call `trace` up to `T` times per
//! run (its static bound, [`Material::traces`]) is traced with probability `p = 1/T` and its
//! radiance weighted by `1/p`. The estimate stays unbiased, and a shading spawns at most one
//! secondary ray on average, so the rest of the tree grows like a path instead of a tree
//! (`mirror(0.5) >> mirror(0.5)` becomes exactly a path tracer: weight 2 × 0.5 per bounce).
//! Once the tree has traced [`RayBudget::max`] secondary rays, `trace` returns black (biased,
//! but far beyond what the roulette leaves: in a depth-first tree it leaves at most the pending
//! siblings along one path, each followed by a chain of expected length at most `max_depth`).
//!
//! The random numbers of the roulette come from the lane's own stream (the camera sample's,
//! forked along its tree), and a sample's tree is traced depth-first in the order its own
//! shaders call `trace`, whatever else shares its packets: a pixel's value still depends only
//! on the pixel (any thread count, any `--tile`, any optimization level). A tree that stays
//! within [`RayBudget::split`] draws no extra random number and is traced exactly as without a
//! budget.

use crate::camera::DiffRay;
use crate::geometry::{offset_origin, Hit};
use crate::lights::{Light, LightSample};
use crate::radiosity::Part;
use crate::sampling::{Child, LightCalls, RaySampler};
use crate::scene::{MaterialFields, Triangle};
use crate::Renderer;
use glam::{Vec2, Vec3};
use poxel_vm::host::{LaneMask, Vec3Lanes, Vec3LanesMut};
use poxel_vm::{Host, Packet, Reg, Services, VerifiedProgram, Vm};
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// How many transparent layers (`opacity < 1`) a ray passes through before it stops.
pub const MAX_LAYERS: u8 = 16;

/// The secondary rays one camera sample's ray tree may trace (see the module documentation).
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct RayBudget {
    /// Secondary rays per tree traced as asked; beyond, Russian roulette on the branching.
    pub split: u32,
    /// Secondary rays per tree at most; beyond, `trace` returns black.
    pub max: u32,
}

impl Default for RayBudget {
    /// 1024 rays traced as asked (a binary tree such as `glass()`'s is traced in full to
    /// depth 9), 16 384 at most.
    fn default() -> RayBudget {
        RayBudget {
            split: 1 << 10,
            max: 1 << 14,
        }
    }
}

impl RayBudget {
    /// The probability with which a `trace` is traced when its tree has traced `traced`
    /// secondary rays, from a program that may call `trace` up to `traces` times per run.
    pub fn survival(&self, traced: u32, traces: u64) -> f32 {
        if traced < self.split || traces <= 1 {
            1.0
        } else {
            1.0 / traces as f32
        }
    }

    /// The most secondary rays one camera sample may trace when each shading calls `trace` at
    /// most `branching` times and trees are at most `max_depth` deep: `Σ_{d=1..max_depth}
    /// branching^d`, at most [`RayBudget::max`].
    pub fn worst_case_rays(&self, branching: u64, max_depth: u32) -> u64 {
        let cap = self.max as u64;
        let (mut total, mut level) = (0u64, 1u64);
        for _ in 0..max_depth {
            level = level.saturating_mul(branching);
            total = total.saturating_add(level);
            if total >= cap || level == 0 {
                break;
            }
        }
        total.min(cap)
    }
}

/// The registers of the built-in fields a program reads (and of `C`/`opacity`, which the
/// renderer reads back).
#[derive(Clone, Debug, Default)]
pub struct FieldRegs {
    p: Option<Reg>,
    n: Option<Reg>,
    ng: Option<Reg>,
    uv: Option<Reg>,
    dpdu: Option<Reg>,
    dpdv: Option<Reg>,
    i: Option<Reg>,
    eye: Option<Reg>,
    t: Option<Reg>,
    duvdx: Option<Reg>,
    duvdy: Option<Reg>,
    backface: Option<Reg>,
    ray_pdf: Option<Reg>,
    kd: Option<Reg>,
    ks: Option<Reg>,
    roughness: Option<Reg>,
    ior: Option<Reg>,
    opacity: Option<Reg>,
    emission: Option<Reg>,
    depth: Option<Reg>,
    /// `C`, if the program writes it.
    c_out: Option<Reg>,
    /// `opacity`, if the program writes it.
    opacity_out: Option<Reg>,
}

impl FieldRegs {
    /// The read built-in fields of `program` (user fields start at zero, as the packet binds).
    pub fn of(program: &poxel_vm::Program) -> FieldRegs {
        let mut f = FieldRegs::default();
        for slot in &program.fields {
            let expect = poxel_vm::builtin_field(&slot.name).map(|b| b.ty);
            if expect.is_none() || expect != Some(slot.ty) {
                continue;
            }
            if slot.written {
                match slot.name.as_str() {
                    "C" => f.c_out = Some(slot.reg),
                    "opacity" => f.opacity_out = Some(slot.reg),
                    _ => {}
                }
            }
            if !slot.read {
                continue;
            }
            let r = Some(slot.reg);
            match slot.name.as_str() {
                "P" => f.p = r,
                "N" => f.n = r,
                "Ng" => f.ng = r,
                "uv" => f.uv = r,
                "dPdu" => f.dpdu = r,
                "dPdv" => f.dpdv = r,
                "I" => f.i = r,
                "eye" => f.eye = r,
                "t" => f.t = r,
                "duvdx" => f.duvdx = r,
                "duvdy" => f.duvdy = r,
                "backface" => f.backface = r,
                "ray_pdf" => f.ray_pdf = r,
                "kd" => f.kd = r,
                "ks" => f.ks = r,
                "roughness" => f.roughness = r,
                "ior" => f.ior = r,
                "opacity" => f.opacity = r,
                "emission" => f.emission = r,
                "depth" => f.depth = r,
                _ => {}
            }
        }
        f
    }

    fn needs_uv(&self) -> bool {
        self.uv.is_some() || self.needs_differentials()
    }
    fn needs_tangents(&self) -> bool {
        self.dpdu.is_some() || self.dpdv.is_some() || self.needs_differentials()
    }
    fn needs_differentials(&self) -> bool {
        self.duvdx.is_some() || self.duvdy.is_some()
    }
}

/// A material ready to shade: its verified program and what the renderer must provide.
pub struct Material {
    /// The scene's name for it.
    pub name: String,
    /// The program.
    pub program: VerifiedProgram,
    /// Initial values of the material fields.
    pub fields: MaterialFields,
    /// Field registers.
    pub regs: FieldRegs,
    /// Index into [`Renderer::textures`] of each of the program's texture slots.
    pub textures: Vec<usize>,
    /// The host services the program calls.
    pub services: Services,
    /// The most `trace` calls one lane makes per run (the program's static bound).
    pub traces: u64,
    /// False when the material is opaque for certain: its initial opacity is at least 1 and
    /// every write of `opacity` copies a constant of at least 1 (as MTL materials with `d 1`
    /// compile to). Used by the frame-time estimate.
    pub may_be_transparent: bool,
    /// The material specialized on its parameter values, once a background compile has made
    /// it (`--specialize hot`): packets started after that run it instead.
    pub specialized: std::sync::OnceLock<Box<Material>>,
    /// Samples shaded so far (all threads).
    pub shaded: std::sync::atomic::AtomicU64,
    /// Nanoseconds its packets took so far (all threads), the host services they called
    /// included but not the other materials' packets a `trace` or a bounce shaded: what
    /// `--specialize hot` ranks materials by.
    pub shading_nanos: std::sync::atomic::AtomicU64,
}

impl Material {
    /// Prepares `program` for shading.
    pub fn new(
        name: impl Into<String>,
        program: VerifiedProgram,
        fields: MaterialFields,
        textures: Vec<usize>,
    ) -> Material {
        let regs = FieldRegs::of(program.program());
        let services = program.program().services();
        let traces = program.weighted_cost_bound(|op| {
            matches!(op, poxel_vm::Op::Trace { .. } | poxel_vm::Op::Bounce { .. }) as u64
        });
        let may_be_transparent = fields.opacity < 1.0 || writes_opacity_below_one(&program);
        Material {
            name: name.into(),
            program,
            fields,
            regs,
            textures,
            services,
            traces,
            may_be_transparent,
            specialized: std::sync::OnceLock::new(),
            shaded: std::sync::atomic::AtomicU64::new(0),
            shading_nanos: std::sync::atomic::AtomicU64::new(0),
        }
    }

    /// What shades the next packet: the specialized material once there is one, else this.
    pub fn current(&self) -> &Material {
        self.specialized.get().map_or(self, |m| m)
    }
}

/// True unless every op that writes the program's `opacity` field copies a constant of at
/// least 1 into it.
fn writes_opacity_below_one(program: &VerifiedProgram) -> bool {
    let p = program.program();
    let Some(opacity) = p.field("opacity").filter(|f| f.written) else {
        return false;
    };
    let at_least_one = |r: Reg| p.consts.iter().any(|&(c, v)| c == r && v >= 1.0);
    p.code.iter().any(|op| {
        let mut writes = false;
        op.for_each_reg(|r, n, kind| {
            writes |= kind.is_def() && (r.0..r.0 + n as u16).contains(&opacity.reg.0);
        });
        writes && !matches!(*op, poxel_vm::Op::Mov { a, .. } if at_least_one(a))
    })
}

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

/// Counters and timers of one worker, summed over workers at the end.
#[derive(Clone, Debug, Default)]
pub struct WorkerStats {
    /// Rays traced (camera, shadow, secondary, continuation).
    pub rays: u64,
    /// Samples shaded, per material.
    pub samples: Vec<u64>,
    /// Non-finite results, per material.
    pub nonfinite: Vec<u64>,
    /// Time inside the VM (outermost calls only).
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

/// Per-thread scratch: VMs and packets are reused across packets (one in use per ray depth).
#[derive(Default)]
pub struct Worker {
    vms: Vec<Vm>,
    packets: Vec<Packet>,
    in_vm: bool,
    /// Nanoseconds of the packets run inside the current one (by its `trace`s and bounces).
    nested_nanos: u64,
    /// The ray budget's counter of each current camera ray's tree: secondary rays traced.
    tree_rays: Vec<u32>,
    /// The counters.
    pub stats: WorkerStats,
    /// Re-shading hook (`crate::reshade`): record the inputs of the variant program for the
    /// camera-ray hits of one material. `None` in ordinary renders.
    pub(crate) capture: Option<Capture>,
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

/// What [`Renderer::shade_rays`] records for re-shading (`crate::reshade`): for each packet of
/// depth-0 hits of the plan's material (whose program is the invariant part of a split), the
/// registers the variant part reads, filled as an ordinary render would fill them, with the
/// cache fields copied from the invariant program's packet.
pub(crate) struct CapturePlan {
    /// The material whose hits are recorded.
    pub material: usize,
    /// The variant program, with the fields it reads (filled like any material).
    pub variant: Material,
    /// (register in the invariant packet, register in the variant packet) per cache-field
    /// component.
    pub copies: Vec<(Reg, Reg)>,
    /// The variant registers recorded per lane, in order.
    pub inputs: Vec<Reg>,
}

/// A recording in progress ([`CapturePlan`]).
pub(crate) struct Capture {
    /// What to record.
    pub plan: std::sync::Arc<CapturePlan>,
    /// The recorded packets, in shading order.
    pub packets: Vec<CapturedPacket>,
    /// Set when a camera ray met a partly transparent surface (of any material): what lies
    /// behind it may be the varied material, so the frame cannot be re-shaded.
    pub transparent: bool,
}

impl Capture {
    /// An empty recording of `plan`.
    pub fn new(plan: std::sync::Arc<CapturePlan>) -> Capture {
        Capture {
            plan,
            packets: Vec::new(),
            transparent: false,
        }
    }
}

/// One recorded packet: the rays (indices into the `rays` of that `shade_rays` call) and the
/// variant's input registers, `inputs.len()` registers of `rays.len()` lanes each.
pub(crate) struct CapturedPacket {
    /// Ray index of each lane.
    pub rays: Vec<u32>,
    /// Register-major lane values.
    pub values: Vec<f32>,
}

/// The rays one call of the packet path shades, with their trees, closest hits and depth.
struct RayBatch<'a> {
    rays: &'a [RayQuery],
    trees: &'a [u32],
    hits: &'a [Option<Hit>],
    depth: u32,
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
    fn push(&mut self, renderer: &Renderer, batch: &RayBatch, ri: usize, opacity: f32) {
        let q = &batch.rays[ri];
        let hit = batch.hits[ri].as_ref().expect("shaded rays hit");
        let tri = &renderer.scene.triangles[hit.triangle as usize];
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

/// What the host needs to know about one lane of a packet.
#[derive(Copy, Clone, Debug)]
struct LaneInfo {
    /// The camera sample (ray tree) the lane belongs to.
    tree: u32,
    ng: Vec3,
    /// The ray sees the side opposite the triangle's winding normal.
    backface: bool,
    triangle: u32,
    b1: f32,
    b2: f32,
    /// The point light sampling competes from ([`RayQuery::from`]).
    origin: Vec3,
    /// Distance from the ray's origin to the hit.
    t: f32,
    /// Cosine between the geometric normal facing the ray and the direction back along it.
    cos: f32,
    /// The ray's `ray_pdf`.
    ray_pdf: f32,
    /// The ray's sampler.
    sampler: RaySampler,
    /// The children the shaders asked for so far (`trace`, `bounce`): the next one's ordinal.
    children: u32,
    /// The light-loop calls so far.
    light_calls: LightCalls,
    /// The `sample_lights` calls so far.
    drawn_calls: LightCalls,
    dpdx: Vec3,
    dpdy: Vec3,
    dddx: Vec3,
    dddy: Vec3,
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

/// Surface attributes at a hit.
#[derive(Copy, Clone, Debug, Default)]
struct Surface {
    p: Vec3,
    ng: Vec3,
    n: Vec3,
    uv: Vec2,
    dpdu: Vec3,
    dpdv: Vec3,
    dpdx: Vec3,
    dpdy: Vec3,
    duvdx: Vec2,
    duvdy: Vec2,
    /// The normals were flipped to face the viewer.
    backface: bool,
}

fn surface(tri: &Triangle, hit: &Hit, ray: &DiffRay, regs: &FieldRegs) -> Surface {
    let (b1, b2) = (hit.b1, hit.b2);
    let b0 = 1.0 - b1 - b2;
    let [p0, p1, p2] = tri.p;
    let p = p0 * b0 + p1 * b1 + p2 * b2;
    let mut ng = (p1 - p0).cross(p2 - p0).normalize_or_zero();
    // Face the viewer: the shading normal is flipped with the geometric one.
    let flip = ng.dot(ray.dir) > 0.0;
    if flip {
        ng = -ng;
    }
    let n = match tri.n {
        Some([n0, n1, n2]) if regs.n.is_some() || regs.needs_tangents() => {
            let n = (n0 * b0 + n1 * b1 + n2 * b2).normalize_or_zero();
            if n == Vec3::ZERO {
                ng
            } else if flip {
                -n
            } else {
                n
            }
        }
        _ => ng,
    };
    let mut s = Surface {
        p,
        ng,
        n,
        backface: flip,
        ..Surface::default()
    };
    let uvs = tri.uv;
    if regs.needs_uv() {
        if let Some([t0, t1, t2]) = uvs {
            s.uv = t0 * b0 + t1 * b1 + t2 * b2;
        } else {
            s.uv = Vec2::new(b1, b2);
        }
    }
    if regs.needs_tangents() {
        let (dpdu, dpdv) = uvs
            .and_then(|[t0, t1, t2]| {
                let (duv02, duv12) = (t0 - t2, t1 - t2);
                let (dp02, dp12) = (p0 - p2, p1 - p2);
                let det = duv02.x * duv12.y - duv02.y * duv12.x;
                if det.abs() < 1e-20 {
                    return None;
                }
                let inv = 1.0 / det;
                let dpdu = (dp02 * duv12.y - dp12 * duv02.y) * inv;
                let dpdv = (dp12 * duv02.x - dp02 * duv12.x) * inv;
                (dpdu.is_finite() && dpdv.is_finite()).then_some((dpdu, dpdv))
            })
            .unwrap_or_else(|| n.any_orthonormal_pair());
        s.dpdu = dpdu;
        s.dpdv = dpdv;
    }
    // Where the neighbouring pixels' rays meet the tangent plane (pbrt's ray differentials).
    let on_plane = |o: Vec3, d: Vec3| -> Vec3 {
        let den = ng.dot(d);
        let t = ng.dot(p - o) / den;
        let q = o + d * t;
        if den != 0.0 && q.is_finite() {
            q - p
        } else {
            Vec3::ZERO
        }
    };
    s.dpdx = on_plane(ray.origin + ray.dodx, ray.dir + ray.dddx);
    s.dpdy = on_plane(ray.origin + ray.dody, ray.dir + ray.dddy);
    if regs.needs_differentials() {
        let (a, b, c) = (s.dpdu.dot(s.dpdu), s.dpdu.dot(s.dpdv), s.dpdv.dot(s.dpdv));
        let det = a * c - b * b;
        let solve = |d: Vec3| -> Vec2 {
            let (r1, r2) = (s.dpdu.dot(d), s.dpdv.dot(d));
            let v = Vec2::new(c * r1 - b * r2, a * r2 - b * r1) / det;
            if v.is_finite() {
                v
            } else {
                Vec2::ZERO
            }
        };
        s.duvdx = solve(s.dpdx);
        s.duvdy = solve(s.dpdy);
    }
    s
}

/// The colour in registers `r`, `r + 1`, `r + 2` of `lane` (black without `r`).
pub(crate) fn read_colour(packet: &Packet, r: Option<Reg>, lane: usize) -> Vec3 {
    match r {
        Some(r) => Vec3::new(
            packet.lanes(r)[lane],
            packet.lanes(Reg(r.0 + 1))[lane],
            packet.lanes(Reg(r.0 + 2))[lane],
        ),
        None => Vec3::ZERO,
    }
}

#[inline]
fn put(p: &mut Packet, r: Option<Reg>, lane: usize, v: &[f32]) {
    if let Some(r) = r {
        for (c, &x) in v.iter().enumerate() {
            p.lanes_mut(Reg(r.0 + c as u16))[lane] = x;
        }
    }
}

impl Renderer {
    /// Radiance along each ray of `rays` at secondary-ray depth `depth`, into `out`. Each ray
    /// starts its own ray tree (a camera sample) with a fresh [`RayBudget`].
    pub fn shade_rays(&self, worker: &mut Worker, rays: &[RayQuery], depth: u32, out: &mut [Vec3]) {
        worker.tree_rays.clear();
        worker.tree_rays.resize(rays.len(), 0);
        let trees: Vec<u32> = (0..rays.len() as u32).collect();
        self.shade_tree_rays(worker, rays, &trees, depth, out);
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
        // Step 1: closest hits; misses see the background. Hits are bucketed by material.
        let (hits, buckets) = self.closest_hits(rays, out);
        // Step 2: shade each material's hits in packets; collect rays that continue behind
        // partly transparent surfaces.
        let batch = RayBatch {
            rays,
            trees,
            hits: &hits,
            depth,
        };
        let mut behind = Behind::default();
        for (m, bucket) in buckets.iter().enumerate() {
            if !bucket.is_empty() {
                self.shade_material(worker, &batch, m, bucket, &mut capture, out, &mut behind);
            }
        }
        if capture.is_some() {
            worker.capture = capture;
        }
        // Step 3: what lies behind transparent surfaces, blended by opacity.
        if !behind.rays.is_empty() {
            let mut radiance = vec![Vec3::ZERO; behind.rays.len()];
            self.shade_tree_rays(worker, &behind.rays, &behind.trees, depth, &mut radiance);
            for (&(ri, opacity), l) in behind.blend.iter().zip(radiance) {
                let c = out[ri as usize];
                out[ri as usize] = c * opacity + l * (1.0 - opacity);
            }
        }
    }

    /// The closest hit of each ray, and the indices of the rays that hit each material; a ray
    /// that hits nothing sees the background (written to `out`).
    fn closest_hits(
        &self,
        rays: &[RayQuery],
        out: &mut [Vec3],
    ) -> (Vec<Option<Hit>>, Vec<Vec<u32>>) {
        let nmat = self.materials.len();
        let mut hits: Vec<Option<Hit>> = Vec::with_capacity(rays.len());
        let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); nmat];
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
        (hits, buckets)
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
    /// that continue behind a partly transparent surface into `behind`.
    #[allow(clippy::too_many_arguments)]
    fn shade_material(
        &self,
        worker: &mut Worker,
        batch: &RayBatch,
        m: usize,
        bucket: &[u32],
        capture: &mut Option<Capture>,
        out: &mut [Vec3],
        behind: &mut Behind,
    ) {
        let width = self.packet_width;
        // A recorded packet keeps the full width: the re-shader replays it at that width.
        let recording = capture.as_ref().is_some_and(|c| c.plan.material == m);
        let mut packet =
            worker.take_packet(bucket.len(), width, recording, &self.materials[m].program);
        let mut vm = worker.vms.pop().unwrap_or_default();
        vm.set_dynamic(self.dynamic);
        let mut variant_packet = None;
        let mut lanes: Vec<LaneInfo> = Vec::with_capacity(width);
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
                self.fill_lane(&mut packet, mat, lane, batch, ri as usize, &mut lanes);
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
                    lanes: &mut lanes,
                    depth: batch.depth,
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
                self.record(cap, &mut variant_packet, &packet, chunk, batch);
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
                    behind.push(self, batch, ri, opacity.max(0.0));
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
        self.fill(packet, mat, lane, &s, q, hit, batch.depth);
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

    /// Re-shading: fills a packet for the plan's variant for the rays `chunk` of `batch`,
    /// copies the cache fields in from `packet` (the invariant program's, after it ran) and
    /// records the variant's inputs.
    fn record(
        &self,
        cap: &mut Capture,
        variant_packet: &mut Option<Packet>,
        packet: &Packet,
        chunk: &[u32],
        batch: &RayBatch,
    ) {
        let plan = &*cap.plan;
        let vp = variant_packet.get_or_insert_with(|| {
            Packet::new(&plan.variant.program, packet.width()).expect("packet width is checked")
        });
        vp.bind(&plan.variant.program);
        for (lane, &ri) in chunk.iter().enumerate() {
            let q = &batch.rays[ri as usize];
            let hit = batch.hits[ri as usize].as_ref().expect("bucketed rays hit");
            let tri = &self.scene.triangles[hit.triangle as usize];
            let s = surface(tri, hit, &q.ray, &plan.variant.regs);
            self.fill(vp, &plan.variant, lane, &s, q, hit, batch.depth);
        }
        let n = chunk.len();
        for &(from, to) in &plan.copies {
            vp.lanes_mut(to)[..n].copy_from_slice(&packet.lanes(from)[..n]);
        }
        let mut values = Vec::with_capacity(plan.inputs.len() * n);
        for &r in &plan.inputs {
            values.extend_from_slice(&vp.lanes(r)[..n]);
        }
        cap.packets.push(CapturedPacket {
            rays: chunk.to_vec(),
            values,
        });
    }

    /// Writes the fields `mat` reads for one lane.
    #[allow(clippy::too_many_arguments)]
    fn fill(
        &self,
        p: &mut Packet,
        mat: &Material,
        lane: usize,
        s: &Surface,
        q: &RayQuery,
        hit: &Hit,
        depth: u32,
    ) {
        let r = &mat.regs;
        let f = &mat.fields;
        put(p, r.p, lane, &s.p.to_array());
        put(p, r.n, lane, &s.n.to_array());
        put(p, r.ng, lane, &s.ng.to_array());
        put(p, r.uv, lane, &s.uv.to_array());
        put(p, r.dpdu, lane, &s.dpdu.to_array());
        put(p, r.dpdv, lane, &s.dpdv.to_array());
        put(p, r.i, lane, &(-q.ray.dir).to_array());
        put(p, r.eye, lane, &q.ray.origin.to_array());
        put(p, r.t, lane, &[hit.t]);
        put(p, r.duvdx, lane, &s.duvdx.to_array());
        put(p, r.duvdy, lane, &s.duvdy.to_array());
        if let Some(reg) = r.backface {
            // A mask register: all bits for true.
            p.lanes_mut(reg)[lane] = f32::from_bits(if s.backface { u32::MAX } else { 0 });
        }
        put(p, r.kd, lane, &f.kd);
        put(p, r.ks, lane, &f.ks);
        put(p, r.roughness, lane, &[f.roughness]);
        put(p, r.ior, lane, &[f.ior]);
        put(p, r.opacity, lane, &[f.opacity]);
        put(p, r.emission, lane, &f.emission);
        put(p, r.depth, lane, &[depth as f32]);
        put(p, r.ray_pdf, lane, &[q.pdf]);
    }
}

/// The [`Host`] for one packet: answers service calls lane by lane.
struct PacketHost<'a> {
    renderer: &'a Renderer,
    worker: &'a mut Worker,
    material: usize,
    /// The material (generic or specialized) whose program is running.
    shading: &'a Material,
    lanes: &'a mut [LaneInfo],
    depth: u32,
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
                    let side = if lane.backface {
                        crate::radiosity::BACK
                    } else {
                        crate::radiosity::FRONT
                    };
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
    /// of each sampled direction), within the depth limit and the ray budget, shaded one level
    /// deeper: their radiance into `out`.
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
        let mut which = Vec::new();
        let mut weights = Vec::new();
        let mut trees = Vec::new();
        let mut queries = Vec::new();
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
            which.push(i);
            weights.push(p);
            trees.push(lane.tree);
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
            queries.push(query);
        }
        if queries.is_empty() {
            return;
        }
        let mut radiance = vec![Vec3::ZERO; queries.len()];
        self.renderer
            .shade_tree_rays(self.worker, &queries, &trees, self.depth + 1, &mut radiance);
        for ((&i, c), &p) in which.iter().zip(radiance).zip(&weights) {
            // Within the budget p is 1 and the radiance is kept as it is.
            let c = if p < 1.0 { c / p } else { c };
            or[i] = c.x;
            og[i] = c.y;
            ob[i] = c.z;
        }
    }
}

/// The power heuristic (β = 2) weight of a strategy of density `a` against one of density
/// `b`: `a² / (a² + b²)`, 1 when `a` is infinite or `b` is 0 (and `a` is not), 0 when `a` is 0.
pub fn power_heuristic(a: f32, b: f32) -> f32 {
    if a == 0.0 {
        return 0.0;
    }
    let r = b / a;
    1.0 / (1.0 + r * r)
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
        let [r, g, b, a] = out;
        let lanes = self.lanes.len();
        for i in active.iter().take_while(|&i| i < lanes) {
            let v = texture.map_or([0.0; 4], |t| t.sample(uv[0][i], uv[1][i], width[i]));
            r[i] = v[0];
            g[i] = v[1];
            b[i] = v[2];
            a[i] = v[3];
        }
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
                    let hit = crate::lights::EmitterHit {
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
            let s = crate::light_tree::sample_emitter(lights, emitter, method, pos, nor, u, far);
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
