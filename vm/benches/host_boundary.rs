//! The cost of the Host boundary per call: a program of nothing but host calls (`tex`,
//! `visible`, `trace`, with every lane active and under an `if` half of the lanes enter) on
//! one packet of 64 lanes, against two hosts that do almost nothing: `replay` writes every
//! lane from a tape (what a replayed run's host does), `per_lane` answers each active lane
//! (what a renderer's host does, minus the lookups). Throughput is in host calls, so
//! criterion's time per element is the time of one call, VM side and host side together.
//!
//! `cargo bench -p poxel-vm --bench host_boundary`

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use poxel_vm::asm::Assembler;
use poxel_vm::host::{LaneMask, Vec3Lanes, Vec3LanesMut};
use poxel_vm::{verify, FieldType, Host, Op, Packet, RegType, Shape, VerifiedProgram, Vm};
use std::hint::black_box;

/// Rounds of host calls in [`host_boundary_program`]: each round is one `tex`, one `visible`
/// and one `trace` with every lane active, then the same three under an `if` that about half
/// of the lanes enter.
const HOST_ROUNDS: usize = 8;
/// Host calls per run of [`host_boundary_program`].
const HOST_CALLS: usize = HOST_ROUNDS * 6;

/// A program that is almost nothing but host calls, so its time is the cost of the Host
/// boundary: the masks passed, the lanes gathered and stored, the dynamic call.
fn host_boundary_program() -> VerifiedProgram {
    let mut a = Assembler::new();
    let p = a.field("P", FieldType::Vec3);
    let n = a.field("N", FieldType::Vec3);
    let uv = a.field("uv", FieldType::Vec2);
    let c = a.field("C", FieldType::Color);
    let tex = a.texture("albedo.png");
    let half = a.constant(0.5);
    let one = a.constant(1.0);
    let rgba = a.regs(4, RegType::Float);
    let vis = a.regs(1, RegType::Mask);
    let visf = a.temp();
    let radiance = a.regs(3, RegType::Float);
    let left = a.regs(1, RegType::Mask);
    let round = |a: &mut Assembler| {
        a.push(Op::Texture {
            d: rgba,
            tex,
            uv,
            width: half,
        });
        a.push(Op::Add {
            s: Shape::VEC3,
            d: c,
            a: c,
            b: rgba,
        });
        a.push(Op::Visible {
            d: vis,
            p,
            l: n,
            dist: one,
        });
        a.push(Op::MaskToFloat { d: visf, m: vis });
        a.push(Op::Add {
            s: Shape::VEC3.with_broadcast(1),
            d: c,
            a: c,
            b: visf,
        });
        a.push(Op::Trace {
            d: radiance,
            o: p,
            dir: n,
        });
        a.push(Op::Add {
            s: Shape::VEC3,
            d: c,
            a: c,
            b: radiance,
        });
    };
    for _ in 0..HOST_ROUNDS {
        round(&mut a);
        a.push(Op::Lt {
            d: left,
            a: uv,
            b: half,
        });
        a.begin_if(left);
        round(&mut a);
        a.end_if();
    }
    verify(a.finish()).expect("host boundary program verifies")
}

/// A host that answers from a tape, the same answer every run, writing every lane as a
/// replayed run does: what it costs is the copies, so the run's time is the boundary's.
struct ReplayHost {
    answer: [f32; 64],
    visible: LaneMask,
}

impl ReplayHost {
    fn new() -> ReplayHost {
        let answer = std::array::from_fn(|i| i as f32 / 64.0);
        let visible = (0..64).filter(|i| i % 3 != 0).collect();
        ReplayHost { answer, visible }
    }
}

impl Host for ReplayHost {
    fn texture(
        &mut self,
        _tex: u32,
        _active: LaneMask,
        _uv: [&[f32]; 2],
        _width: &[f32],
        out: [&mut [f32]; 4],
    ) {
        for o in out {
            o.copy_from_slice(&self.answer[..o.len()]);
        }
    }

    fn visible(
        &mut self,
        _active: LaneMask,
        _p: Vec3Lanes,
        _l: Vec3Lanes,
        _dist: &[f32],
    ) -> LaneMask {
        self.visible
    }

    fn trace(&mut self, _active: LaneMask, _o: Vec3Lanes, _dir: Vec3Lanes, out: Vec3LanesMut) {
        for o in out {
            o.copy_from_slice(&self.answer[..o.len()]);
        }
    }
}

/// A host that answers each active lane on its own, as a renderer's host does (one lookup or
/// ray per active lane); here the answer per lane is a copy.
struct PerLaneHost {
    answer: [f32; 64],
}

impl Host for PerLaneHost {
    fn texture(
        &mut self,
        _tex: u32,
        active: LaneMask,
        _uv: [&[f32]; 2],
        _width: &[f32],
        out: [&mut [f32]; 4],
    ) {
        let [r, g, b, a] = out;
        for i in active {
            r[i] = self.answer[i];
            g[i] = self.answer[i];
            b[i] = self.answer[i];
            a[i] = self.answer[i];
        }
    }

    fn visible(
        &mut self,
        active: LaneMask,
        _p: Vec3Lanes,
        _l: Vec3Lanes,
        _dist: &[f32],
    ) -> LaneMask {
        let mut out = LaneMask::NONE;
        for i in active {
            out.set(i, i % 3 != 0);
        }
        out
    }

    fn trace(&mut self, active: LaneMask, _o: Vec3Lanes, _dir: Vec3Lanes, out: Vec3LanesMut) {
        let [x, y, z] = out;
        for i in active {
            x[i] = self.answer[i];
            y[i] = self.answer[i];
            z[i] = self.answer[i];
        }
    }
}

/// The cost of one host call: [`host_boundary_program`] on one packet of 64 lanes, throughput
/// in host calls (so criterion's time per element is the time per call, VM side and host
/// side together).
fn bench_host_boundary(c: &mut Criterion) {
    let program = host_boundary_program();
    let mut packet = Packet::new(&program, 64).expect("width 64");
    let uv = program.program().field("uv").expect("uv").clone();
    // u below 0.5 in lanes 0, 3, 4, 7, 8, 11, …: about half of the lanes enter the `if`.
    for lane in 0..64 {
        let u = if lane % 4 == 0 || lane % 4 == 3 {
            0.25
        } else {
            0.75
        };
        packet.set(&uv, lane, &[u, 0.5]);
    }
    let mut vm = Vm::new();
    let mut replay = ReplayHost::new();
    let mut per_lane = PerLaneHost {
        answer: replay.answer,
    };
    // Both hosts answer the same in active lanes, so both runs give the same colour.
    let mut check = packet.clone();
    vm.run(&program, &mut packet, &mut replay);
    vm.run(&program, &mut check, &mut per_lane);
    // (Mask registers hold NaN bit patterns: compare bits.)
    let bits = |p: &Packet| {
        p.registers()
            .iter()
            .map(|x| x.to_bits())
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&packet), bits(&check));

    let mut g = c.benchmark_group("host_boundary");
    g.throughput(Throughput::Elements(HOST_CALLS as u64));
    g.bench_function("replay", |b| {
        b.iter(|| vm.run(&program, black_box(&mut packet), &mut replay))
    });
    g.bench_function("per_lane", |b| {
        b.iter(|| vm.run(&program, black_box(&mut packet), &mut per_lane))
    });
    g.finish();
}

criterion_group!(benches, bench_host_boundary);
criterion_main!(benches);
