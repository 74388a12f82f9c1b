//! Shared helpers of the optimizer's integration tests: running programs on the VM and
//! comparing results bit for bit.
#![allow(dead_code)]

use poxel_vm::host::{LaneMask, Vec3Lanes, Vec3LanesMut};
use poxel_vm::{FieldType, Host, Packet, Program, Services, TestHost, TestLight, Vm};

/// Interesting floats: specials, extremes, denormals and ordinary values.
pub const SPECIALS: &[f32] = &[
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    2.0,
    f32::NAN,
    f32::INFINITY,
    f32::NEG_INFINITY,
    1e-40,
    -1e-40,
    f32::MIN_POSITIVE,
    1e38,
    -1e38,
    1e-38,
    3.0e38,
    0.25,
    0.75,
];

/// A small deterministic generator (xorshift), so tests need no seed plumbing.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u32(&mut self) -> u32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 16) as u32
    }
    /// A float that is special a quarter of the time, else in [-2, 2].
    pub fn float(&mut self, specials: bool) -> f32 {
        let r = self.next_u32();
        if specials && r.is_multiple_of(4) {
            SPECIALS[(r as usize / 4) % SPECIALS.len()]
        } else {
            (self.next_u32() as f32 / u32::MAX as f32) * 4.0 - 2.0
        }
    }
}

/// A host with two lights and an occluder, the same for every run.
pub fn host() -> TestHost {
    TestHost::two_lights()
        .with_occluder(1.5)
        .with_radiosity([0.1, 0.2, 0.3])
}

/// Random inputs for every field the program reads: `lanes` samples, one `Vec<f32>` per
/// field (its components) per sample, by field name.
pub fn inputs(
    p: &Program,
    lanes: usize,
    rng: &mut Rng,
    specials: bool,
) -> Vec<Vec<(String, Vec<f32>)>> {
    (0..lanes)
        .map(|_| {
            p.fields
                .iter()
                .filter(|f| f.read)
                .map(|f| {
                    let n = f.ty.components();
                    let v: Vec<f32> = match f.ty {
                        FieldType::Bool => (0..n).map(|_| (rng.next_u32() % 2) as f32).collect(),
                        FieldType::Int => (0..n).map(|_| (rng.next_u32() % 4) as f32).collect(),
                        _ => (0..n).map(|_| rng.float(specials)).collect(),
                    };
                    (f.name.clone(), v)
                })
                .collect()
        })
        .collect()
}

/// Runs `p` on the samples and returns, per sample, the final value of every field the
/// sample or the program has (name, components), sorted by name: a field the program does not
/// write keeps its input value, one nobody set reads as zero.
pub fn run(p: &Program, samples: &[Vec<(String, Vec<f32>)>]) -> Vec<Vec<(String, Vec<f32>)>> {
    run_on(p, samples, &mut host())
}

/// [`run`] with a chosen host.
pub fn run_on(
    p: &Program,
    samples: &[Vec<(String, Vec<f32>)>],
    h: &mut dyn Host,
) -> Vec<Vec<(String, Vec<f32>)>> {
    run_with_params(p, samples, h, None)
}

/// As [`run_on`], with the parameters `params` names (those `p` has) bound from a parameter
/// block ([`Packet::bind_params`], which runs the prologue) instead of the program's own.
pub fn run_with_params(
    p: &Program,
    samples: &[Vec<(String, Vec<f32>)>],
    h: &mut dyn Host,
    params: Option<&[(String, Vec<f32>)]>,
) -> Vec<Vec<(String, Vec<f32>)>> {
    let vp = poxel_vm::verify(p.clone()).expect("the program verifies");
    let mut packet = Packet::new(&vp, 8).expect("a packet");
    let block = params.map(|values| {
        let mut block = poxel_vm::ParamBlock::of(p);
        for (name, v) in values {
            if p.param(name).is_some() {
                block
                    .set(p, name, v)
                    .expect("a value of the parameter's type");
            }
        }
        block
    });
    let mut out = Vec::new();
    let mut vm = Vm::new();
    for chunk in samples.chunks(8) {
        packet.bind(&vp);
        if let Some(block) = &block {
            packet.bind_params(&vp, block).expect("the block fits");
        }
        packet.set_len(chunk.len()).unwrap();
        for (lane, s) in chunk.iter().enumerate() {
            for (name, v) in s {
                if let Some(slot) = p.field(name) {
                    packet.set(slot, lane, v);
                }
            }
        }
        vm.run(&vp, &mut packet, h);
        for (lane, s) in chunk.iter().enumerate() {
            let mut fields: Vec<(String, Vec<f32>)> = s.clone();
            for f in p.fields.iter().filter(|f| f.written) {
                let v = packet.get(f, lane)[..f.ty.components()].to_vec();
                match fields.iter_mut().find(|x| x.0 == f.name) {
                    Some(x) => x.1 = v,
                    None => fields.push((f.name.clone(), v)),
                }
            }
            fields.sort_by(|a, b| a.0.cmp(&b.0));
            out.push(fields);
        }
    }
    out
}

/// The names of the fields `p` writes.
pub fn written(p: &Program) -> Vec<String> {
    p.fields
        .iter()
        .filter(|f| f.written)
        .map(|f| f.name.clone())
        .collect()
}

/// Bit-identical, except that any NaN equals any NaN.
pub fn same_bits(a: f32, b: f32) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

/// Compares two runs on the fields `names`; returns a description of the first difference.
pub fn compare_exact(
    a: &[Vec<(String, Vec<f32>)>],
    b: &[Vec<(String, Vec<f32>)>],
    names: &[String],
) -> Result<(), String> {
    let zero = vec![0.0; 3];
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        for n in names {
            let get = |s: &[(String, Vec<f32>)]| {
                s.iter()
                    .find(|f| f.0 == *n)
                    .map(|f| f.1.clone())
                    .unwrap_or(zero.clone())
            };
            let (p, q) = (get(x), get(y));
            if !p.iter().zip(&q).all(|(p, q)| same_bits(*p, *q)) {
                return Err(format!("sample {i}: {n} = {p:?} vs {q:?}"));
            }
        }
    }
    Ok(())
}

/// A host that has only `services` (the others behave as the `Host` defaults: the empty
/// scene) and `lights` of the test lights: what scene facts describe.
pub struct FactHost {
    pub inner: TestHost,
    pub services: Services,
}

/// The host the facts describe.
pub fn host_for(facts: &poxel_optimizer::Facts) -> FactHost {
    let mut inner = host();
    if let Some(n) = facts.light_count {
        inner.lights.truncate(n as usize);
        while inner.lights.len() < n as usize {
            let k = inner.lights.len() as f32;
            inner.lights.push(TestLight {
                position: [k, 3.0 + k, -k],
                intensity: [1.0 + k, 2.0, 3.0],
            });
        }
    }
    FactHost {
        inner,
        services: facts.services.unwrap_or(Services(0xff)),
    }
}

/// The empty scene of the `Host` defaults.
struct Empty;
impl Host for Empty {}

impl Host for FactHost {
    fn texture(
        &mut self,
        tex: u32,
        active: LaneMask,
        uv: [&[f32]; 2],
        width: &[f32],
        out: [&mut [f32]; 4],
    ) {
        if self.services.contains(Services::TEXTURE) {
            self.inner.texture(tex, active, uv, width, out)
        } else {
            Empty.texture(tex, active, uv, width, out)
        }
    }
    fn visible(&mut self, active: LaneMask, p: Vec3Lanes, l: Vec3Lanes, dist: &[f32]) -> LaneMask {
        if self.services.contains(Services::VISIBLE) {
            self.inner.visible(active, p, l, dist)
        } else {
            Empty.visible(active, p, l, dist)
        }
    }
    fn trace(&mut self, active: LaneMask, o: Vec3Lanes, dir: Vec3Lanes, out: Vec3LanesMut) {
        if self.services.contains(Services::TRACE) {
            self.inner.trace(active, o, dir, out)
        } else {
            Empty.trace(active, o, dir, out)
        }
    }
    fn radiosity(&mut self, active: LaneMask, p: Vec3Lanes, n: Vec3Lanes, out: Vec3LanesMut) {
        if self.services.contains(Services::RADIOSITY) {
            self.inner.radiosity(active, p, n, out)
        } else {
            Empty.radiosity(active, p, n, out)
        }
    }
    fn light_count(&mut self) -> u32 {
        if self.services.contains(Services::LIGHTS) {
            self.inner.light_count()
        } else {
            0
        }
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
        if self.services.contains(Services::LIGHTS) {
            self.inner
                .light_sample(active, index, p, n, l, cl, dist, pdf)
        } else {
            Empty.light_sample(active, index, p, n, l, cl, dist, pdf)
        }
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
        if self.services.contains(Services::TRACE) {
            self.inner.bounce(active, o, dir, n, pdf, out)
        } else {
            Empty.bounce(active, o, dir, n, pdf, out)
        }
    }
    fn light_pdf(&mut self, active: LaneMask, out: &mut [f32]) {
        if self.services.contains(Services::LIGHTS) {
            self.inner.light_pdf(active, out)
        } else {
            Empty.light_pdf(active, out)
        }
    }
    fn sample(&mut self, active: LaneMask, dim: &[f32], out: Vec3LanesMut) {
        if self.services.contains(Services::SAMPLER) {
            self.inner.sample(active, dim, out)
        } else {
            Empty.sample(active, dim, out)
        }
    }
    fn radiosity_indirect(
        &mut self,
        active: LaneMask,
        p: Vec3Lanes,
        n: Vec3Lanes,
        out: Vec3LanesMut,
    ) {
        if self.services.contains(Services::RADIOSITY) {
            self.inner.radiosity_indirect(active, p, n, out)
        } else {
            Empty.radiosity_indirect(active, p, n, out)
        }
    }
}
