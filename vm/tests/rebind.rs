//! `Packet::bind` zeroes only the field registers: a packet that ran something else before
//! must give bit-identical fields (and host-call inputs in active lanes) to a fresh packet, for
//! programs whose temporaries and fields are written under masks.

use poxel_vm::asm::{Assembler, LightLoop};
use poxel_vm::testing::Recorder;
use poxel_vm::{
    verify, FieldType, Isa, Op, Packet, Reg, RegType, Shape, TestHost, VerifiedProgram, Vm,
};

/// Masked writes everywhere: temporaries written only inside `if`/`else` parts and read in
/// masked code, fields written only under a mask, a nested `if`, a mask temporary, a bounded
/// loop whose body writes temporaries after its `loopif`, and a light loop whose host calls
/// read masked temporaries.
fn masked_program() -> VerifiedProgram {
    let mut a = Assembler::new();
    let x = a.field("x", FieldType::Float);
    let y = a.field("y", FieldType::Float);
    let p = a.field("P", FieldType::Vec3);
    let n = a.field("N", FieldType::Vec3);
    let out = a.field("out", FieldType::Float);
    let flag = a.field("flag", FieldType::Bool);
    let c = a.field("C", FieldType::Color);
    let looped = a.field("looped", FieldType::Float);
    let zero = a.constant(0.0);
    let one = a.constant(1.0);
    let half = a.constant(0.5);
    let m = a.regs(1, RegType::Mask);
    let m2 = a.regs(1, RegType::Mask);
    let m3 = a.regs(1, RegType::Mask);
    let t = a.temp();
    let u = a.temp();
    let v = a.regs(3, RegType::Float);
    let s = Shape::SCALAR;
    a.push(Op::Gt {
        d: m,
        a: x,
        b: zero,
    });
    a.begin_if(m);
    {
        a.push(Op::Mul {
            s,
            d: t,
            a: x,
            b: y,
        });
        // A field written only where x > 0.
        a.push(Op::Add {
            s,
            d: out,
            a: t,
            b: one,
        });
        a.push(Op::Lt {
            d: m2,
            a: y,
            b: half,
        });
        a.begin_if(m2);
        a.push(Op::Mov { s, d: u, a: t });
        a.begin_else();
        a.push(Op::Neg { s, d: u, a: x });
        a.end_if();
        // C only where x > 0: C = (u, u, u) * t.
        a.push(Op::Mul {
            s: Shape::new(3).with_broadcast(0).with_broadcast(1),
            d: c,
            a: u,
            b: t,
        });
        a.push(Op::MovMask { d: flag, a: m2 });
    }
    a.begin_else();
    a.push(Op::Sqrt { s, d: t, a: y });
    a.end_if();
    // t is written on both paths: read it unmasked.
    a.push(Op::Add {
        s,
        d: u,
        a: t,
        b: x,
    });
    // A loop: count halvings of |u| while it stays above 1 (at most 6), in a temporary
    // written after the loopif, copied to a field only in the lanes still looping.
    a.push(Op::Abs { s, d: v, a: u });
    a.push(Op::Mov {
        s,
        d: looped,
        a: zero,
    });
    a.begin_loop(6);
    a.push(Op::Gt {
        d: m3,
        a: v,
        b: one,
    });
    a.loop_if(m3);
    a.push(Op::Mul {
        s,
        d: Reg(v.0 + 1),
        a: v,
        b: half,
    });
    a.push(Op::Mov {
        s,
        d: v,
        a: Reg(v.0 + 1),
    });
    a.push(Op::Add {
        s,
        d: looped,
        a: looped,
        b: one,
    });
    a.end_loop();
    // The light loop: light and visible read p, n and l; the shading temporaries are
    // written under the visibility mask.
    let lights = LightLoop {
        index: a.temp(),
        p,
        n,
        l: a.regs(3, RegType::Float),
        cl: a.regs(3, RegType::Float),
        dist: a.temp(),
    };
    let vis = a.regs(1, RegType::Mask);
    let ndotl = a.temp();
    let lit = a.regs(3, RegType::Float);
    a.begin_light_loop(4, lights);
    a.push(Op::Visible {
        d: vis,
        p,
        l: lights.l,
        dist: lights.dist,
    });
    a.begin_if(vis);
    a.push(Op::Dot {
        s: Shape::VEC3,
        d: ndotl,
        a: n,
        b: lights.l,
    });
    a.push(Op::Mul {
        s: Shape::new(3).with_broadcast(1),
        d: lit,
        a: lights.cl,
        b: ndotl,
    });
    a.push(Op::Add {
        s: Shape::VEC3,
        d: c,
        a: c,
        b: lit,
    });
    a.end_if();
    a.end_loop();
    verify(a.finish()).expect("verifies")
}

/// A different program that leaves non-zero values (NaN, infinities, mask bits) in every
/// register of a packet it runs in.
fn scribbler() -> VerifiedProgram {
    let mut a = Assembler::new();
    let x = a.field("x", FieldType::Float);
    let zero = a.constant(0.0);
    let mut last = x;
    for k in 0..64 {
        if k % 5 == 4 {
            let m = a.regs(1, RegType::Mask);
            a.push(Op::Ne {
                d: m,
                a: x,
                b: zero,
            });
            continue;
        }
        let t = a.temp();
        a.push(Op::Div {
            s: Shape::SCALAR,
            d: t,
            a: last,
            b: if k % 3 == 0 { zero } else { x },
        });
        last = t;
    }
    verify(a.finish()).expect("verifies")
}

/// The two test lights, behind a plane, logging every call's inputs.
fn host() -> Recorder<TestHost> {
    Recorder::new(TestHost::two_lights().with_occluder(0.25))
}

/// Deterministic values in about [-4, 4], a few of them special.
fn value(seed: &mut u64) -> f32 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    match (*seed >> 59) as u32 {
        0 => 0.0,
        1 => -0.0,
        2 => f32::NAN,
        _ => ((*seed >> 40) as u32 as f32 / (1u32 << 24) as f32 - 0.5) * 8.0,
    }
}

/// Fills the fields `program` reads with values from `seed` in the first `len` lanes.
fn fill_inputs(program: &VerifiedProgram, packet: &mut Packet, len: usize, seed: u64) {
    let mut s = seed;
    for f in program.program().fields.iter().filter(|f| f.read) {
        for lane in 0..len {
            let v: Vec<f32> = (0..f.ty.components()).map(|_| value(&mut s)).collect();
            packet.set(f, lane, &v);
        }
    }
}

/// Every field register's first `len` lanes, as bits, and the host's log.
fn observe(program: &VerifiedProgram, packet: &Packet, len: usize, log: Vec<u32>) -> Vec<u32> {
    let mut out = log;
    for f in &program.program().fields {
        for c in 0..f.ty.components() {
            let lanes = packet.lanes(Reg(f.reg.0 + c as u16));
            out.extend(lanes[..len].iter().map(|x| x.to_bits()));
        }
    }
    out
}

/// Runs `program` on a packet prepared by `prepare` (which binds it), with inputs from
/// `seed`, and observes the result.
fn run(
    program: &VerifiedProgram,
    vm: &mut Vm,
    packet: &mut Packet,
    len: usize,
    seed: u64,
) -> Vec<u32> {
    packet.set_len(len).unwrap();
    fill_inputs(program, packet, len, seed);
    let mut h = host();
    vm.run(program, packet, &mut h);
    observe(program, packet, len, h.log)
}

fn configurations() -> impl Iterator<Item = (usize, usize, Isa, bool)> {
    let widths = [8usize, 16, 64];
    widths.into_iter().flat_map(|w| {
        [w, w - 3, 1].into_iter().flat_map(move |len| {
            [(Isa::Auto, true), (Isa::Baseline, true), (Isa::Auto, false)]
                .into_iter()
                .map(move |(isa, dynamic)| (w, len, isa, dynamic))
        })
    })
}

#[test]
fn rebinding_after_another_packet_of_the_same_program_is_like_a_fresh_packet() {
    let b = masked_program();
    for (width, len, isa, dynamic) in configurations() {
        let mut vm = Vm::with_isa(isa);
        vm.set_dynamic(dynamic);
        let fresh = run(&b, &mut vm, &mut Packet::new(&b, width).unwrap(), len, 7);
        // Packet A: the same program on other inputs, every lane; then B on the same packet.
        let mut packet = Packet::new(&b, width).unwrap();
        let _ = run(&b, &mut vm, &mut packet, width, 99);
        packet.bind(&b);
        let again = run(&b, &mut vm, &mut packet, len, 7);
        assert_eq!(fresh, again, "width {width}, len {len}, {isa:?}, {dynamic}");
    }
}

#[test]
fn rebinding_after_another_program_is_like_a_fresh_packet() {
    let b = masked_program();
    let other = scribbler();
    for (width, len, isa, dynamic) in configurations() {
        let mut vm = Vm::with_isa(isa);
        vm.set_dynamic(dynamic);
        let fresh = run(&b, &mut vm, &mut Packet::new(&b, width).unwrap(), len, 3);
        let mut packet = Packet::new(&other, width).unwrap();
        let _ = run(&other, &mut vm, &mut packet, width, 5);
        assert!(
            packet.registers().iter().filter(|x| x.is_nan()).count() > width,
            "the scribbler leaves NaNs behind"
        );
        packet.bind(&b);
        let again = run(&b, &mut vm, &mut packet, len, 3);
        assert_eq!(fresh, again, "width {width}, len {len}, {isa:?}, {dynamic}");
    }
}

#[test]
fn rebinding_with_arbitrary_leftovers_in_every_temporary_is_like_a_fresh_packet() {
    let b = masked_program();
    let is_field = |r: usize| b.field_runs().iter().any(|run| run.contains(&r));
    let is_const = |r: usize| b.program().consts.iter().any(|c| c.0.index() == r);
    for (width, len, isa, dynamic) in configurations() {
        let mut vm = Vm::with_isa(isa);
        vm.set_dynamic(dynamic);
        let fresh = run(&b, &mut vm, &mut Packet::new(&b, width).unwrap(), len, 11);
        for pattern in [u32::MAX, 0x7fc0_0001, 0x7f80_0000, 0x3f80_0000, 0x0000_0001] {
            let mut packet = Packet::new(&b, width).unwrap();
            for r in 0..b.program().reg_count() {
                if !is_field(r) && !is_const(r) {
                    packet
                        .lanes_mut(Reg(r as u16))
                        .fill(f32::from_bits(pattern));
                }
            }
            let again = run(&b, &mut vm, &mut packet, len, 11);
            assert_eq!(
                fresh, again,
                "leftover {pattern:#x}, width {width}, len {len}"
            );
        }
    }
}

#[test]
fn bind_zeroes_fields_and_fills_constants() {
    let b = masked_program();
    let mut packet = Packet::new(&b, 16).unwrap();
    let _ = run(&b, &mut Vm::new(), &mut packet, 16, 1);
    let out = b.program().field("out").unwrap().clone();
    assert!(packet.lanes(out.reg).iter().any(|&x| x != 0.0));
    packet.bind(&b);
    for f in &b.program().fields {
        for c in 0..f.ty.components() {
            let lanes = packet.lanes(Reg(f.reg.0 + c as u16));
            assert!(lanes.iter().all(|x| x.to_bits() == 0), "field {}", f.name);
        }
    }
    for &(r, v) in &b.program().consts {
        assert!(packet.lanes(r).iter().all(|x| x.to_bits() == v.to_bits()));
    }
}
