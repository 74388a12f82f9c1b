//! What tests, benches and examples share: [`TestHost`], a small deterministic host (the
//! two-light scene of [`TestHost::two_lights`]), [`Recorder`], a host that logs what every
//! call is asked, and [`Lambert`], a Lambert shader written in bytecode.

use crate::asm::{Assembler, LightLoop};
use crate::host::{Host, LaneMask, Vec3Lanes, Vec3LanesMut};
use crate::op::{Op, Shape};
use crate::program::{FieldType, RegType};
use crate::verify::{verify, VerifiedProgram};

/// A point light of [`TestHost`].
#[derive(Clone, Debug, PartialEq)]
pub struct TestLight {
    /// Position.
    pub position: [f32; 3],
    /// Intensity (radiance arriving at distance 1).
    pub intensity: [f32; 3],
}

/// A deterministic host for tests and examples: point lights with inverse-square falloff, an
/// optional occluding plane `y = occluder_y` (a shadow ray crossing it is blocked), procedural
/// textures (`rgba = (u, v, width, 1)`), `trace` returning the direction as a colour, and a
/// constant radiosity. It counts the calls it receives.
#[derive(Clone, Debug, Default)]
pub struct TestHost {
    /// The lights.
    pub lights: Vec<TestLight>,
    /// Shadow rays crossing this plane are blocked.
    pub occluder_y: Option<f32>,
    /// What `radiosity()` returns.
    pub radiosity: [f32; 3],
    /// The number of calls per service: texture, visible, trace, radiosity, light_sample.
    pub calls: [usize; 5],
}

impl Host for TestHost {
    fn texture(
        &mut self,
        _tex: u32,
        _active: LaneMask,
        uv: [&[f32]; 2],
        width: &[f32],
        out: [&mut [f32]; 4],
    ) {
        self.calls[0] += 1;
        let [r, g, b, a] = out;
        for i in 0..width.len() {
            r[i] = uv[0][i];
            g[i] = uv[1][i];
            b[i] = width[i];
            a[i] = 1.0;
        }
    }

    fn visible(&mut self, active: LaneMask, p: Vec3Lanes, l: Vec3Lanes, dist: &[f32]) -> LaneMask {
        self.calls[1] += 1;
        match self.occluder_y {
            None => active,
            Some(y) => active & visible_past_plane(y, p[1], l[1], dist),
        }
    }

    fn trace(&mut self, _active: LaneMask, _o: Vec3Lanes, dir: Vec3Lanes, out: Vec3LanesMut) {
        self.calls[2] += 1;
        for (c, o) in out.into_iter().enumerate() {
            o.copy_from_slice(dir[c]);
        }
    }

    fn radiosity(&mut self, _active: LaneMask, _p: Vec3Lanes, _n: Vec3Lanes, out: Vec3LanesMut) {
        self.calls[3] += 1;
        for (c, o) in out.into_iter().enumerate() {
            o.fill(self.radiosity[c]);
        }
    }

    fn light_count(&mut self) -> u32 {
        self.lights.len() as u32
    }

    fn light_sample(
        &mut self,
        _active: LaneMask,
        index: &[f32],
        p: Vec3Lanes,
        _n: Vec3Lanes,
        l: Vec3LanesMut,
        cl: Vec3LanesMut,
        dist: &mut [f32],
        pdf: &mut [f32],
    ) {
        self.calls[4] += 1;
        let n = index.len();
        // Point lights: no direction finds them.
        pdf[..n].fill(f32::INFINITY);
        // The light loop gives every lane the same index: one light for the whole packet.
        let first = index.first().map_or(0, |i| i.to_bits());
        if index[..n]
            .iter()
            .fold(0, |acc, i| acc | (i.to_bits() ^ first))
            == 0
        {
            if let Some(light) = self.lights.get(f32::from_bits(first) as usize) {
                let [lx, ly, lz] = l;
                let [cr, cg, cb] = cl;
                let lanes = PointLightLanes {
                    p: [&p[0][..n], &p[1][..n], &p[2][..n]],
                    l: [&mut lx[..n], &mut ly[..n], &mut lz[..n]],
                    cl: [&mut cr[..n], &mut cg[..n], &mut cb[..n]],
                    dist: &mut dist[..n],
                };
                point_light_lanes(light, lanes);
            }
            return;
        }
        let [lx, ly, lz] = l;
        let [cr, cg, cb] = cl;
        for i in 0..n {
            let Some(light) = self.lights.get(index[i] as usize) else {
                continue;
            };
            let s = point_light(light, [p[0][i], p[1][i], p[2][i]]);
            [lx[i], ly[i], lz[i]] = s.l;
            [cr[i], cg[i], cb[i]] = s.cl;
            dist[i] = s.dist;
        }
    }

    /// Light `slot mod n` of the `n` lights, each drawn with probability `1 / n`: `Cl`
    /// times `n`.
    fn light_pick(
        &mut self,
        active: LaneMask,
        slot: &[f32],
        p: Vec3Lanes,
        _n: Vec3Lanes,
        l: Vec3LanesMut,
        cl: Vec3LanesMut,
        dist: &mut [f32],
        pdf: &mut [f32],
    ) {
        self.calls[4] += 1;
        let count = self.lights.len();
        let [lx, ly, lz] = l;
        let [cr, cg, cb] = cl;
        for i in active {
            let chosen = (slot[i].max(0.0) as usize).checked_rem(count);
            let Some(light) = chosen.and_then(|c| self.lights.get(c)) else {
                [lx[i], ly[i], lz[i], cr[i], cg[i], cb[i], dist[i], pdf[i]] = [0.0; 8];
                continue;
            };
            let s = point_light(light, [p[0][i], p[1][i], p[2][i]]);
            [lx[i], ly[i], lz[i]] = s.l;
            [cr[i], cg[i], cb[i]] = s.cl.map(|c| c * count as f32);
            dist[i] = s.dist;
            pdf[i] = f32::INFINITY;
        }
    }

    /// The fractional parts of `(dim + c) · φ⁻¹ + ½` for components `c` = 0, 1, 2: a pure
    /// function of the dimension, spread over `[0, 1)`.
    fn sample(&mut self, _active: LaneMask, dim: &[f32], out: Vec3LanesMut) {
        for (c, o) in out.into_iter().enumerate() {
            for i in 0..dim.len() {
                let x = (dim[i] + c as f32) * 0.618_034 + 0.5;
                let f = x - x.floor();
                o[i] = if f < 1.0 { f } else { 0.0 };
            }
        }
    }

    /// Half of [`TestHost::radiosity`].
    fn radiosity_indirect(
        &mut self,
        _active: LaneMask,
        _p: Vec3Lanes,
        _n: Vec3Lanes,
        out: Vec3LanesMut,
    ) {
        self.calls[3] += 1;
        for (c, o) in out.into_iter().enumerate() {
            o.fill(self.radiosity[c] * 0.5);
        }
    }
}

/// What one point light gives at one point.
struct PointSample {
    l: [f32; 3],
    cl: [f32; 3],
    dist: f32,
}

/// Light `light` seen from `p`: the one formula of [`TestHost::light_sample`], lane by lane
/// in [`point_light_lanes`] and for one lane here.
#[inline(always)]
fn point_light(light: &TestLight, p: [f32; 3]) -> PointSample {
    let d = [
        light.position[0] - p[0],
        light.position[1] - p[1],
        light.position[2] - p[2],
    ];
    let len2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    let len = len2.sqrt();
    let inv = if len > 0.0 { 1.0 / len } else { 0.0 };
    let fall = if len2 > 0.0 { 1.0 / len2 } else { 0.0 };
    PointSample {
        l: [d[0] * inv, d[1] * inv, d[2] * inv],
        cl: [
            light.intensity[0] * fall,
            light.intensity[1] * fall,
            light.intensity[2] * fall,
        ],
        dist: len,
    }
}

/// The lanes of one `light_sample` call, all slices of one length.
struct PointLightLanes<'a> {
    p: [&'a [f32]; 3],
    l: [&'a mut [f32]; 3],
    cl: [&'a mut [f32]; 3],
    dist: &'a mut [f32],
}

/// [`point_light`] in every lane, compiled for AVX2 when the CPU has it (IEEE add, sub, mul,
/// div and sqrt only, so both builds give the same bits).
fn point_light_lanes(light: &TestLight, lanes: PointLightLanes) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        #[target_feature(enable = "avx2")]
        unsafe fn wide(light: &TestLight, lanes: PointLightLanes) {
            point_light_loop(light, lanes)
        }
        // Safety: the CPU has AVX2 (checked just above).
        unsafe { wide(light, lanes) };
        return;
    }
    point_light_loop(light, lanes)
}

#[inline(always)]
fn point_light_loop(light: &TestLight, lanes: PointLightLanes) {
    let PointLightLanes { p, l, cl, dist } = lanes;
    let n = dist.len();
    let [px, py, pz] = [&p[0][..n], &p[1][..n], &p[2][..n]];
    let [lx, ly, lz] = l;
    let [cr, cg, cb] = cl;
    let [lx, ly, lz] = [&mut lx[..n], &mut ly[..n], &mut lz[..n]];
    let [cr, cg, cb] = [&mut cr[..n], &mut cg[..n], &mut cb[..n]];
    for i in 0..n {
        let s = point_light(light, [px[i], py[i], pz[i]]);
        lx[i] = s.l[0];
        ly[i] = s.l[1];
        lz[i] = s.l[2];
        cr[i] = s.cl[0];
        cg[i] = s.cl[1];
        cb[i] = s.cl[2];
        dist[i] = s.dist;
    }
}

/// The lanes where the segment from `p` along `l` up to `dist` stays on one side of the plane
/// `y = plane` (only the y components matter), compiled for AVX2 when the CPU has it.
fn visible_past_plane(plane: f32, py: &[f32], ly: &[f32], dist: &[f32]) -> LaneMask {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        #[target_feature(enable = "avx2")]
        unsafe fn wide(plane: f32, py: &[f32], ly: &[f32], dist: &[f32]) -> LaneMask {
            visible_past_plane_loop(plane, py, ly, dist)
        }
        // Safety: the CPU has AVX2 (checked just above).
        return unsafe { wide(plane, py, ly, dist) };
    }
    visible_past_plane_loop(plane, py, ly, dist)
}

#[inline(always)]
fn visible_past_plane_loop(plane: f32, py: &[f32], ly: &[f32], dist: &[f32]) -> LaneMask {
    let n = py.len().min(64);
    let (py, ly, dist) = (&py[..n], &ly[..n], &dist[..n]);
    let mut bits = 0u64;
    for i in 0..n {
        let end = py[i] + ly[i] * dist[i];
        bits |= u64::from((py[i] - plane) * (end - plane) > 0.0) << i;
    }
    LaneMask::from_bits(bits)
}

impl TestHost {
    /// The two point lights the test trees and benches share (a bright warm one above, a dim
    /// blue one to the side), nothing occluding, black radiosity.
    pub fn two_lights() -> TestHost {
        TestHost {
            lights: vec![
                TestLight {
                    position: [1.0, 4.0, 2.0],
                    intensity: [10.0, 9.0, 8.0],
                },
                TestLight {
                    position: [-3.0, 2.0, 1.0],
                    intensity: [2.0, 3.0, 4.0],
                },
            ],
            ..TestHost::default()
        }
    }

    /// This host with shadow rays crossing the plane `y = y` blocked.
    pub fn with_occluder(self, y: f32) -> TestHost {
        TestHost {
            occluder_y: Some(y),
            ..self
        }
    }

    /// This host with `radiosity()` returning `rgb`.
    pub fn with_radiosity(self, rgb: [f32; 3]) -> TestHost {
        TestHost {
            radiosity: rgb,
            ..self
        }
    }
}

/// A host that answers as `inner` and logs what each call is asked: per call, the service
/// ([`Recorder::TEXTURE`] …), then for every active lane its index and the bits of every
/// input, then `u32::MAX`. Two runs that ask the same questions log the same.
#[derive(Clone, Debug, Default)]
pub struct Recorder<H> {
    /// The host that answers.
    pub inner: H,
    /// The log.
    pub log: Vec<u32>,
}

impl<H> Recorder<H> {
    /// The log entry of a `texture` call (followed by the slot).
    pub const TEXTURE: u32 = 0xffff_ff00;
    /// The log entry of a `visible` call.
    pub const VISIBLE: u32 = 0xffff_ff01;
    /// The log entry of a `trace` call.
    pub const TRACE: u32 = 0xffff_ff02;
    /// The log entry of a `radiosity` call.
    pub const RADIOSITY: u32 = 0xffff_ff03;
    /// The log entry of a `light_sample` call.
    pub const LIGHT_SAMPLE: u32 = 0xffff_ff04;
    /// The log entry of a `bounce` call.
    pub const BOUNCE: u32 = 0xffff_ff05;
    /// The log entry of a `light_pdf` call.
    pub const LIGHT_PDF: u32 = 0xffff_ff06;
    /// The log entry of a `sample` call.
    pub const SAMPLE: u32 = 0xffff_ff07;
    /// The log entry of a `radiosity_indirect` call.
    pub const RADIOSITY_INDIRECT: u32 = 0xffff_ff08;
    /// The log entry of a `light_pick` call.
    pub const LIGHT_PICK: u32 = 0xffff_ff09;

    /// A recorder answering as `inner`, with an empty log.
    pub fn new(inner: H) -> Recorder<H> {
        Recorder {
            inner,
            log: Vec::new(),
        }
    }

    fn record(&mut self, call: u32, active: LaneMask, inputs: &[&[f32]]) {
        self.log.push(call);
        for i in active {
            self.log.push(i as u32);
            self.log.extend(inputs.iter().map(|x| x[i].to_bits()));
        }
        self.log.push(u32::MAX);
    }
}

impl<H: Host> Host for Recorder<H> {
    fn texture(
        &mut self,
        tex: u32,
        active: LaneMask,
        uv: [&[f32]; 2],
        width: &[f32],
        out: [&mut [f32]; 4],
    ) {
        self.log.push(Self::TEXTURE);
        self.record(tex, active, &[uv[0], uv[1], width]);
        self.inner.texture(tex, active, uv, width, out)
    }
    fn visible(&mut self, active: LaneMask, p: Vec3Lanes, l: Vec3Lanes, dist: &[f32]) -> LaneMask {
        let inputs = [p[0], p[1], p[2], l[0], l[1], l[2], dist];
        self.record(Self::VISIBLE, active, &inputs);
        self.inner.visible(active, p, l, dist)
    }
    fn trace(&mut self, active: LaneMask, o: Vec3Lanes, dir: Vec3Lanes, out: Vec3LanesMut) {
        let inputs = [o[0], o[1], o[2], dir[0], dir[1], dir[2]];
        self.record(Self::TRACE, active, &inputs);
        self.inner.trace(active, o, dir, out)
    }
    fn radiosity(&mut self, active: LaneMask, p: Vec3Lanes, n: Vec3Lanes, out: Vec3LanesMut) {
        let inputs = [p[0], p[1], p[2], n[0], n[1], n[2]];
        self.record(Self::RADIOSITY, active, &inputs);
        self.inner.radiosity(active, p, n, out)
    }
    fn light_count(&mut self) -> u32 {
        self.inner.light_count()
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
        let inputs = [index, p[0], p[1], p[2], n[0], n[1], n[2]];
        self.record(Self::LIGHT_SAMPLE, active, &inputs);
        self.inner
            .light_sample(active, index, p, n, l, cl, dist, pdf)
    }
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
        let inputs = [slot, p[0], p[1], p[2], n[0], n[1], n[2]];
        self.record(Self::LIGHT_PICK, active, &inputs);
        self.inner.light_pick(active, slot, p, n, l, cl, dist, pdf)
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
        let inputs = [
            o[0], o[1], o[2], dir[0], dir[1], dir[2], n[0], n[1], n[2], pdf,
        ];
        self.record(Self::BOUNCE, active, &inputs);
        self.inner.bounce(active, o, dir, n, pdf, out)
    }
    fn light_pdf(&mut self, active: LaneMask, out: &mut [f32]) {
        self.record(Self::LIGHT_PDF, active, &[]);
        self.inner.light_pdf(active, out)
    }
    fn sample(&mut self, active: LaneMask, dim: &[f32], out: Vec3LanesMut) {
        self.record(Self::SAMPLE, active, &[dim]);
        self.inner.sample(active, dim, out)
    }
    fn radiosity_indirect(
        &mut self,
        active: LaneMask,
        p: Vec3Lanes,
        n: Vec3Lanes,
        out: Vec3LanesMut,
    ) {
        let inputs = [p[0], p[1], p[2], n[0], n[1], n[2]];
        self.record(Self::RADIOSITY_INDIRECT, active, &inputs);
        self.inner.radiosity_indirect(active, p, n, out)
    }
}

/// `C = Σ lights kd · Cl · max(N·L, 0)`, optionally only for lights `visible()` from `P`: a
/// Lambert shader written in bytecode with the [`Assembler`], reading `P` and `N` and writing
/// `C`.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Lambert {
    /// The bound of the light loop.
    pub max_lights: u32,
    /// The diffuse reflectance, one for every channel.
    pub kd: f32,
    /// Only lights visible from `P` count (a shadow ray per light).
    pub shadowed: bool,
}

impl Lambert {
    /// The program, verified.
    pub fn program(&self) -> VerifiedProgram {
        let mut a = Assembler::new();
        let p = a.field("P", FieldType::Vec3);
        let n = a.field("N", FieldType::Vec3);
        let c = a.field("C", FieldType::Color);
        let zero = a.constant(0.0);
        let kd = a.constant(self.kd);
        let (l, cl) = (a.regs(3, RegType::Float), a.regs(3, RegType::Float));
        let (dist, index, cos) = (a.temp(), a.temp(), a.temp());
        a.push(Op::Mov {
            s: Shape::VEC3.with_broadcast(0),
            d: c,
            a: zero,
        });
        // Each iteration: L, Cl and Ldist of light `index` from (P, N).
        let regs = LightLoop {
            index,
            p,
            n,
            l,
            cl,
            dist,
        };
        a.begin_light_loop(self.max_lights, regs);
        if self.shadowed {
            let visible = a.regs(1, RegType::Mask);
            a.push(Op::Visible {
                d: visible,
                p,
                l,
                dist,
            });
            a.begin_if(visible);
        }
        a.push(Op::Dot {
            s: Shape::VEC3,
            d: cos,
            a: n,
            b: l,
        });
        a.push(Op::Max {
            s: Shape::SCALAR,
            d: cos,
            a: cos,
            b: zero,
        });
        a.push(Op::Mul {
            s: Shape::SCALAR,
            d: cos,
            a: cos,
            b: kd,
        });
        a.push(Op::Mad {
            s: Shape::VEC3.with_broadcast(1),
            d: c,
            a: cl,
            b: cos,
            c,
        });
        if self.shadowed {
            a.end_if();
        }
        a.end_loop();
        verify(a.finish()).expect("the Lambert program verifies")
    }
}
