//! The VM against hand-written Rust on the same work (issue 2's benchmark).
//!
//! Each group runs one computation three ways over the same samples:
//! - `vm`: the bytecode on the VM, packet by packet (fields filled from arrays, result read back);
//! - `native_scalar`: hand-written Rust, one sample at a time, with the same scalar math
//!   functions (`poxel_vm::math`);
//! - `native_packet`: hand-written Rust over the same packets, op by op over lane arrays with
//!   the same lane kernels, as a SIMD shading engine's hand-written kernels would.
//!
//! Groups: `math_chain_256` (a chain of 256 math nodes as Cycles' shader graphs build them:
//! multiply, add, sine, subtract in turn, each with `uv.y` as second operand), `phong_textured_2lights`,
//! `fbm_4oct`, and `packet_width` (the chain on the VM at every packet width).

// Sample loops index several parallel arrays with one index, as the VM's lane loops do.
#![allow(clippy::needless_range_loop)]

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use poxel_vm::asm::{Assembler, LightLoop};
use poxel_vm::{
    math, noise, verify, FieldType, Host, Op, Packet, Reg, RegType, Shape, TestHost, TestLight,
    VerifiedProgram, Vm,
};
use std::hint::black_box;

const SAMPLES: usize = 4096;
const CHAIN: usize = 256;
const S1: Shape = Shape::SCALAR;

fn random(n: usize, seed: u64) -> Vec<f32> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 40) as f32 / (1u64 << 24) as f32
        })
        .collect()
}

/// Defines `fn $name` that runs its body compiled for AVX2+FMA when the CPU has them and for
/// the baseline otherwise — the same dispatch the VM does, so native code and VM get the same
/// instruction set.
macro_rules! dispatched {
    (fn $name:ident($($arg:ident: $ty:ty),*) $body:block) => {
        fn $name($($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2,fma")]
            unsafe fn fast($($arg: $ty),*) $body
            fn base($($arg: $ty),*) $body
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                // Safety: the CPU has AVX2 and FMA (checked just above).
                return unsafe { fast($($arg),*) };
            }
            base($($arg),*)
        }
    };
}

dispatched! {
    fn chain_scalar_all(u: &[f32], v: &[f32], out: &mut [f32]) {
        for i in 0..u.len() {
            out[i] = chain_scalar(u[i], v[i]);
        }
    }
}

dispatched! {
    fn chain_packet_all(u: &[f32], v: &[f32], out: &mut [f32]) {
        for ((uc, vc), oc) in u
            .as_chunks::<64>()
            .0
            .iter()
            .zip(v.as_chunks::<64>().0)
            .zip(out.as_chunks_mut::<64>().0)
        {
            chain_packet::<64>(uc, vc, oc);
        }
    }
}

// ---- math_chain_256 ------------------------------------------------------------------------

fn chain_program() -> VerifiedProgram {
    let mut a = Assembler::new();
    let uv = a.field("uv", FieldType::Vec2);
    let c = a.field("C", FieldType::Color);
    let v = Reg(uv.0 + 1);
    let t = a.temp();
    a.push(Op::Mov { s: S1, d: t, a: uv });
    for k in 0..CHAIN {
        a.push(match k % 4 {
            0 => Op::Mul {
                s: S1,
                d: t,
                a: t,
                b: v,
            },
            1 => Op::Add {
                s: S1,
                d: t,
                a: t,
                b: v,
            },
            2 => Op::Sin { s: S1, d: t, a: t },
            _ => Op::Sub {
                s: S1,
                d: t,
                a: t,
                b: v,
            },
        });
    }
    a.push(Op::Mov {
        s: Shape::VEC3.with_broadcast(0),
        d: c,
        a: t,
    });
    verify(a.finish()).expect("chain verifies")
}

#[inline(always)]
fn chain_scalar(u: f32, v: f32) -> f32 {
    let mut t = u;
    for k in 0..CHAIN {
        t = match k % 4 {
            0 => t * v,
            1 => t + v,
            2 => math::sin(t),
            _ => t - v,
        };
    }
    t
}

#[inline(always)]
fn chain_packet<const W: usize>(u: &[f32; W], v: &[f32; W], out: &mut [f32; W]) {
    let mut t = *u;
    let mut tmp = [0.0; W];
    for k in 0..CHAIN {
        match k % 4 {
            0 => (0..W).for_each(|i| t[i] *= v[i]),
            1 => (0..W).for_each(|i| t[i] += v[i]),
            2 => {
                math::sin_lanes(&t, &mut tmp);
                t = tmp;
            }
            _ => (0..W).for_each(|i| t[i] -= v[i]),
        }
    }
    *out = t;
}

/// Runs `program` over all samples: fills `inputs` (field name, component arrays), runs, and
/// reads the first component of `C`.
fn run_vm(
    vm: &mut Vm,
    program: &VerifiedProgram,
    packet: &mut Packet,
    host: &mut dyn Host,
    inputs: &[(Reg, &[f32])],
    c: Reg,
    out: &mut [f32],
) {
    let w = packet.width();
    for start in (0..out.len()).step_by(w) {
        let n = w.min(out.len() - start);
        packet.set_len(n).unwrap();
        for (r, data) in inputs {
            packet.lanes_mut(*r)[..n].copy_from_slice(&data[start..start + n]);
        }
        vm.run(program, packet, host);
        out[start..start + n].copy_from_slice(&packet.lanes(c)[..n]);
    }
}

fn field_reg(p: &VerifiedProgram, name: &str) -> Reg {
    p.program().field(name).expect("field").reg
}

fn bench_chain(c: &mut Criterion) {
    let u = random(SAMPLES, 1);
    let v = random(SAMPLES, 2);
    let program = chain_program();
    let uv = field_reg(&program, "uv");
    let col = field_reg(&program, "C");
    let mut out = vec![0.0; SAMPLES];

    let mut g = c.benchmark_group("math_chain_256");
    g.throughput(Throughput::Elements(SAMPLES as u64));
    g.bench_function("vm", |b| {
        let mut vm = Vm::new();
        let mut packet = Packet::new(&program, poxel_vm::DEFAULT_WIDTH).unwrap();
        let inputs = [(uv, &u[..]), (Reg(uv.0 + 1), &v[..])];
        b.iter(|| {
            run_vm(
                &mut vm,
                &program,
                &mut packet,
                &mut TestHost::default(),
                &inputs,
                col,
                &mut out,
            );
            black_box(&out);
        })
    });
    g.bench_function("native_scalar", |b| {
        b.iter(|| {
            chain_scalar_all(black_box(&u), &v, &mut out);
            black_box(&out);
        })
    });
    g.bench_function("native_packet", |b| {
        b.iter(|| {
            chain_packet_all(black_box(&u), &v, &mut out);
            black_box(&out);
        })
    });
    g.finish();

    // The check that all three compute the same thing (outside the timed loops).
    let mut vm_out = vec![0.0; SAMPLES];
    let mut packet = Packet::new(&program, 64).unwrap();
    let inputs = [(uv, &u[..]), (Reg(uv.0 + 1), &v[..])];
    run_vm(
        &mut Vm::new(),
        &program,
        &mut packet,
        &mut TestHost::default(),
        &inputs,
        col,
        &mut vm_out,
    );
    for i in 0..SAMPLES {
        assert_eq!(vm_out[i].to_bits(), chain_scalar(u[i], v[i]).to_bits());
    }

    let mut g = c.benchmark_group("packet_width");
    g.throughput(Throughput::Elements(SAMPLES as u64));
    for width in poxel_vm::WIDTHS {
        g.bench_function(format!("chain_w{width}"), |b| {
            let mut vm = Vm::new();
            let mut packet = Packet::new(&program, width).unwrap();
            b.iter(|| {
                run_vm(
                    &mut vm,
                    &program,
                    &mut packet,
                    &mut TestHost::default(),
                    &inputs,
                    col,
                    &mut out,
                );
                black_box(&out);
            })
        });
    }
    for width in [16, 64] {
        g.bench_function(format!("chain_w{width}_baseline"), |b| {
            let mut vm = Vm::with_isa(poxel_vm::Isa::Baseline);
            let mut packet = Packet::new(&program, width).unwrap();
            b.iter(|| {
                run_vm(
                    &mut vm,
                    &program,
                    &mut packet,
                    &mut TestHost::default(),
                    &inputs,
                    col,
                    &mut out,
                );
                black_box(&out);
            })
        });
    }
    g.finish();
}

// ---- phong_textured_2lights ---------------------------------------------------------------

const EXPONENT: f32 = 32.0;
const KS: f32 = 0.5;

fn lights_host() -> TestHost {
    TestHost::two_lights()
}

/// `kd = texture(uv); for each light: C += kd·Cl·max(N·L, 0) + ks·Cl·max(R·I, 0)^32`.
fn phong_program() -> VerifiedProgram {
    let mut a = Assembler::new();
    let p = a.field("P", FieldType::Vec3);
    let n = a.field("N", FieldType::Vec3);
    let eye_dir = a.field("I", FieldType::Vec3);
    let uv = a.field("uv", FieldType::Vec2);
    let c = a.field("C", FieldType::Color);
    let tex = a.texture("albedo.png");
    let zero = a.constant(0.0);
    let ks = a.constant(KS);
    let exponent = a.constant(EXPONENT);
    let kd = a.regs(4, RegType::Float);
    let l = a.regs(3, RegType::Float);
    let cl = a.regs(3, RegType::Float);
    let refl = a.regs(3, RegType::Float);
    let tmp = a.regs(3, RegType::Float);
    let dist = a.temp();
    let i = a.temp();
    let ndl = a.temp();
    let spec = a.temp();
    let s3 = Shape::VEC3;
    a.push(Op::Texture {
        d: kd,
        tex,
        uv,
        width: zero,
    });
    a.push(Op::Mov {
        s: s3.with_broadcast(0),
        d: c,
        a: zero,
    });
    let regs = LightLoop {
        index: i,
        p,
        n,
        l,
        cl,
        dist,
    };
    a.begin_light_loop(16, regs);
    a.push(Op::Dot {
        s: s3,
        d: ndl,
        a: n,
        b: l,
    });
    a.push(Op::Max {
        s: S1,
        d: ndl,
        a: ndl,
        b: zero,
    });
    a.push(Op::Neg {
        s: s3,
        d: tmp,
        a: l,
    });
    a.push(Op::Reflect {
        s: s3,
        d: refl,
        i: tmp,
        n,
    });
    a.push(Op::Dot {
        s: s3,
        d: spec,
        a: refl,
        b: eye_dir,
    });
    a.push(Op::Max {
        s: S1,
        d: spec,
        a: spec,
        b: zero,
    });
    a.push(Op::Pow {
        s: S1,
        d: spec,
        a: spec,
        b: exponent,
    });
    a.push(Op::Mul {
        s: S1,
        d: spec,
        a: spec,
        b: ks,
    });
    a.push(Op::Mul {
        s: s3,
        d: tmp,
        a: kd,
        b: cl,
    });
    a.push(Op::Mad {
        s: s3.with_broadcast(1),
        d: c,
        a: tmp,
        b: ndl,
        c,
    });
    a.push(Op::Mad {
        s: s3.with_broadcast(1),
        d: c,
        a: cl,
        b: spec,
        c,
    });
    a.end_loop();
    verify(a.finish()).expect("phong verifies")
}

struct Shading {
    p: [Vec<f32>; 3],
    n: [Vec<f32>; 3],
    i: [Vec<f32>; 3],
    uv: [Vec<f32>; 2],
}

fn shading_inputs() -> Shading {
    let unit = |seed: u64| {
        let x = random(SAMPLES, seed);
        let y = random(SAMPLES, seed + 1);
        let z = random(SAMPLES, seed + 2);
        let mut v = [x, y, z];
        for k in 0..SAMPLES {
            let (a, b, c) = (v[0][k] - 0.5, v[1][k] + 0.1, v[2][k] - 0.5);
            let len = (a * a + b * b + c * c).sqrt();
            v[0][k] = a / len;
            v[1][k] = b / len;
            v[2][k] = c / len;
        }
        v
    };
    Shading {
        p: [
            random(SAMPLES, 10),
            random(SAMPLES, 11),
            random(SAMPLES, 12),
        ],
        n: unit(20),
        i: unit(30),
        uv: [random(SAMPLES, 40), random(SAMPLES, 41)],
    }
}

#[inline(always)]
fn phong_scalar(s: &Shading, k: usize, lights: &[TestLight]) -> f32 {
    let kd = [s.uv[0][k], s.uv[1][k], 0.0];
    let mut c = 0.0f32;
    for light in lights {
        let d = [0, 1, 2].map(|j| light.position[j] - s.p[j][k]);
        let len2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let len = len2.sqrt();
        let l = d.map(|x| x * (1.0 / len));
        let cl = light.intensity[0] * (1.0 / len2);
        let n = [s.n[0][k], s.n[1][k], s.n[2][k]];
        let ndl = (n[0] * l[0] + n[1] * l[1] + n[2] * l[2]).max(0.0);
        let nl2 = 2.0 * (n[0] * -l[0] + n[1] * -l[1] + n[2] * -l[2]);
        let r = [0, 1, 2].map(|j| -l[j] - nl2 * n[j]);
        let rdi = (r[0] * s.i[0][k] + r[1] * s.i[1][k] + r[2] * s.i[2][k]).max(0.0);
        let spec = math::pow(rdi, EXPONENT) * KS;
        c += kd[0] * cl * ndl;
        c += cl * spec;
    }
    c
}

#[inline(always)]
fn phong_packet<const W: usize>(s: &Shading, start: usize, host: &mut TestHost, out: &mut [f32]) {
    let sl = |v: &[f32]| -> [f32; W] { v[start..start + W].try_into().unwrap() };
    let (p, n, iv) = (
        s.p.each_ref().map(|v| sl(v)),
        s.n.each_ref().map(|v| sl(v)),
        s.i.each_ref().map(|v| sl(v)),
    );
    let active = poxel_vm::host::LaneMask::first(W);
    let kd = sl(&s.uv[0]);
    let mut c = [0.0f32; W];
    let count = host.light_count();
    for li in 0..count {
        let index = [li as f32; W];
        let (mut l, mut cl, mut dist, mut pdf) =
            ([[0.0f32; W]; 3], [[0.0f32; W]; 3], [0.0f32; W], [0.0f32; W]);
        {
            let [l0, l1, l2] = &mut l;
            let [c0, c1, c2] = &mut cl;
            host.light_sample(
                active,
                &index,
                [&p[0], &p[1], &p[2]],
                [&n[0], &n[1], &n[2]],
                [l0, l1, l2],
                [c0, c1, c2],
                &mut dist,
                &mut pdf,
            );
        }
        let mut spec = [0.0f32; W];
        let mut ndl = [0.0f32; W];
        for k in 0..W {
            ndl[k] = (n[0][k] * l[0][k] + n[1][k] * l[1][k] + n[2][k] * l[2][k]).max(0.0);
            let nl2 = 2.0 * (n[0][k] * -l[0][k] + n[1][k] * -l[1][k] + n[2][k] * -l[2][k]);
            let r = [0, 1, 2].map(|j| -l[j][k] - nl2 * n[j][k]);
            spec[k] = (r[0] * iv[0][k] + r[1] * iv[1][k] + r[2] * iv[2][k]).max(0.0);
        }
        let mut powed = [0.0f32; W];
        math::pow_lanes(&spec, &[EXPONENT; W], &mut powed);
        for k in 0..W {
            c[k] += kd[k] * cl[0][k] * ndl[k];
            c[k] += cl[0][k] * (powed[k] * KS);
        }
    }
    out[start..start + W].copy_from_slice(&c);
}

fn bench_phong(c: &mut Criterion) {
    let s = shading_inputs();
    let program = phong_program();
    let regs = ["P", "N", "I", "uv"].map(|f| field_reg(&program, f));
    let col = field_reg(&program, "C");
    let mut inputs: Vec<(Reg, &[f32])> = Vec::new();
    for k in 0..3 {
        inputs.push((Reg(regs[0].0 + k as u16), &s.p[k]));
        inputs.push((Reg(regs[1].0 + k as u16), &s.n[k]));
        inputs.push((Reg(regs[2].0 + k as u16), &s.i[k]));
    }
    inputs.push((regs[3], &s.uv[0]));
    inputs.push((Reg(regs[3].0 + 1), &s.uv[1]));
    let mut out = vec![0.0; SAMPLES];
    let lights = lights_host().lights;

    let mut g = c.benchmark_group("phong_textured_2lights");
    g.throughput(Throughput::Elements(SAMPLES as u64));
    g.bench_function("vm", |b| {
        let mut vm = Vm::new();
        let mut host = lights_host();
        let mut packet = Packet::new(&program, poxel_vm::DEFAULT_WIDTH).unwrap();
        b.iter(|| {
            run_vm(
                &mut vm,
                &program,
                &mut packet,
                &mut host,
                &inputs,
                col,
                &mut out,
            );
            black_box(&out);
        })
    });
    g.bench_function("native_scalar", |b| {
        b.iter(|| {
            phong_scalar_all(black_box(&s), &lights, &mut out);
            black_box(&out);
        })
    });
    g.bench_function("native_packet", |b| {
        let mut host = lights_host();
        b.iter(|| {
            phong_packet_all(black_box(&s), &mut host, &mut out);
            black_box(&out);
        })
    });
    g.finish();

    // All three agree to rounding (the native versions compute 1/len and multiply, as the test
    // host does; the VM's sums run in the same order).
    let mut vm_out = vec![0.0; SAMPLES];
    let mut packet = Packet::new(&program, 64).unwrap();
    run_vm(
        &mut Vm::new(),
        &program,
        &mut packet,
        &mut lights_host(),
        &inputs,
        col,
        &mut vm_out,
    );
    for k in 0..SAMPLES {
        let want = phong_scalar(&s, k, &lights);
        assert!(
            (vm_out[k] - want).abs() <= 1e-4 * want.abs().max(1.0),
            "{k}: {} vs {want}",
            vm_out[k]
        );
    }
}

dispatched! {
    fn phong_scalar_all(s: &Shading, lights: &[TestLight], out: &mut [f32]) {
        for k in 0..SAMPLES {
            out[k] = phong_scalar(s, k, lights);
        }
    }
}

dispatched! {
    fn phong_packet_all(s: &Shading, host: &mut TestHost, out: &mut [f32]) {
        for start in (0..SAMPLES).step_by(64) {
            phong_packet::<64>(s, start, host, out);
        }
    }
}

// ---- fbm_4oct ------------------------------------------------------------------------------

fn fbm_program() -> VerifiedProgram {
    let mut a = Assembler::new();
    let p = a.field("P", FieldType::Vec3);
    let c = a.field("C", FieldType::Color);
    let four = a.constant(4.0);
    let q = a.regs(3, RegType::Float);
    let f = a.temp();
    a.push(Op::Mul {
        s: Shape::VEC3.with_broadcast(1),
        d: q,
        a: p,
        b: four,
    });
    a.push(Op::Fbm {
        s: Shape::VEC3,
        d: f,
        p: q,
        octaves: four,
    });
    a.push(Op::Mov {
        s: Shape::VEC3.with_broadcast(0),
        d: c,
        a: f,
    });
    verify(a.finish()).expect("fbm verifies")
}

fn bench_fbm(c: &mut Criterion) {
    let p = [
        random(SAMPLES, 50),
        random(SAMPLES, 51),
        random(SAMPLES, 52),
    ]
    .map(|v| v.iter().map(|x| x * 10.0).collect::<Vec<f32>>());
    let program = fbm_program();
    let pr = field_reg(&program, "P");
    let col = field_reg(&program, "C");
    let inputs: Vec<(Reg, &[f32])> = (0..3).map(|k| (Reg(pr.0 + k as u16), &p[k][..])).collect();
    let mut out = vec![0.0; SAMPLES];

    let mut g = c.benchmark_group("fbm_4oct");
    g.throughput(Throughput::Elements(SAMPLES as u64));
    g.bench_function("vm", |b| {
        let mut vm = Vm::new();
        let mut packet = Packet::new(&program, poxel_vm::DEFAULT_WIDTH).unwrap();
        b.iter(|| {
            run_vm(
                &mut vm,
                &program,
                &mut packet,
                &mut TestHost::default(),
                &inputs,
                col,
                &mut out,
            );
            black_box(&out);
        })
    });
    g.bench_function("native_scalar", |b| {
        b.iter(|| {
            fbm_scalar_all(black_box(&p), &mut out);
            black_box(&out);
        })
    });
    g.bench_function("native_packet", |b| {
        b.iter(|| {
            fbm_packet_all(black_box(&p), &mut out);
            black_box(&out);
        })
    });
    g.finish();
}

dispatched! {
    fn fbm_scalar_all(p: &[Vec<f32>; 3], out: &mut [f32]) {
        for k in 0..SAMPLES {
            let q = [p[0][k] * 4.0, p[1][k] * 4.0, p[2][k] * 4.0];
            out[k] = noise::fbm(q, 3, 4.0);
        }
    }
}

dispatched! {
    fn fbm_packet_all(p: &[Vec<f32>; 3], out: &mut [f32]) {
        for start in (0..SAMPLES).step_by(64) {
            let q: [[f32; 64]; 3] = [0, 1, 2].map(|j| {
                let mut a = [0.0; 64];
                for k in 0..64 {
                    a[k] = p[j][start + k] * 4.0;
                }
                a
            });
            noise::fbm_lanes([&q[0], &q[1], &q[2]], 3, &[4.0; 64], &mut out[start..start + 64]);
        }
    }
}

// ---- op_cost -------------------------------------------------------------------------------

/// A program of `OPS` copies of one op over a 64-lane packet: one op's cost per packet, the
/// figures behind the renderer's frame-time estimate (`poxel_renderer::shading::cost::op_nanoseconds`).
/// Makes the op from the temporary (destination and first source), `P` and a constant 1.
type MakeOp = Box<dyn Fn(Reg, Reg, Reg) -> Op>;

fn op_cost_program(make: &MakeOp) -> VerifiedProgram {
    let mut a = Assembler::new();
    let p = a.field("P", FieldType::Vec3);
    let c = a.field("C", FieldType::Color);
    let octaves = a.constant(1.0);
    let t = a.regs(3, RegType::Float);
    a.push(Op::Mov {
        s: Shape::VEC3,
        d: t,
        a: p,
    });
    for _ in 0..OPS {
        a.push(make(t, p, octaves));
    }
    a.push(Op::Mov {
        s: Shape::VEC3,
        d: c,
        a: t,
    });
    verify(a.finish()).expect("op cost program verifies")
}

const OPS: usize = 256;

fn bench_op_cost(c: &mut Criterion) {
    let s3 = Shape::VEC3;
    let s2 = Shape::new(2);
    let cases: [(&str, MakeOp); 15] = [
        (
            "add.1",
            Box::new(|t, p, _| Op::Add {
                s: S1,
                d: t,
                a: t,
                b: p,
            }),
        ),
        (
            "add.3",
            Box::new(move |t, p, _| Op::Add {
                s: s3,
                d: t,
                a: t,
                b: p,
            }),
        ),
        ("sin.1", Box::new(|t, _, _| Op::Sin { s: S1, d: t, a: t })),
        (
            "pow.1",
            Box::new(|t, p, _| Op::Pow {
                s: S1,
                d: t,
                a: t,
                b: p,
            }),
        ),
        ("exp.1", Box::new(|t, _, _| Op::Exp { s: S1, d: t, a: t })),
        (
            "noise.3",
            Box::new(move |t, p, _| Op::Noise { s: s3, d: t, p }),
        ),
        (
            "fbm.3 (1 octave)",
            Box::new(move |t, p, o| Op::Fbm {
                s: s3,
                d: t,
                p,
                octaves: o,
            }),
        ),
        // MaterialX's noises (the constant 1 is every other operand: one fractal octave,
        // Worley jitter 1, style 1 (the nearest cell's noise), metric 1 (squared distance)).
        (
            "mxnoise.2",
            Box::new(move |t, p, _| Op::MxNoise { s: s2, d: t, p }),
        ),
        (
            "mxnoise.3",
            Box::new(move |t, p, _| Op::MxNoise { s: s3, d: t, p }),
        ),
        (
            "mxnoise3.3",
            Box::new(move |t, p, _| Op::MxNoise3 { s: s3, d: t, p }),
        ),
        (
            "mxcell.3",
            Box::new(move |t, p, _| Op::MxCell { s: s3, d: t, p }),
        ),
        (
            "mxfractal.3 (1 octave)",
            Box::new(move |t, p, o| Op::MxFractal {
                s: s3,
                d: t,
                p,
                octaves: o,
                lacunarity: o,
                diminish: o,
            }),
        ),
        (
            "mxworley.2",
            Box::new(move |t, p, o| Op::MxWorley {
                s: s2,
                d: t,
                p,
                jitter: o,
                style: o,
                metric: o,
            }),
        ),
        (
            "mxworley.3",
            Box::new(move |t, p, o| Op::MxWorley {
                s: s3,
                d: t,
                p,
                jitter: o,
                style: o,
                metric: o,
            }),
        ),
        (
            "mxworley3.3",
            Box::new(move |t, p, o| Op::MxWorley3 {
                s: s3,
                d: t,
                p,
                jitter: o,
                style: o,
                metric: o,
            }),
        ),
    ];
    let mut g = c.benchmark_group("op_cost");
    g.throughput(Throughput::Elements(OPS as u64));
    for (name, make) in cases {
        let program = op_cost_program(&make);
        let mut packet = Packet::new(&program, 64).expect("width 64");
        let slot = program.program().field("P").expect("P").clone();
        let xs = random(64 * 3, 7);
        for lane in 0..64 {
            packet.set(&slot, lane, &xs[lane * 3..lane * 3 + 3]);
        }
        packet.set_len(64).expect("64 lanes");
        let mut vm = Vm::new();
        let mut host = TestHost::default();
        g.bench_function(name, |b| {
            b.iter(|| vm.run(&program, black_box(&mut packet), &mut host))
        });
    }
    g.finish();
}

criterion_group!(benches, bench_chain, bench_phong, bench_fbm, bench_op_cost);
criterion_main!(benches);
