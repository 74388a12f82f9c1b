//! Ops whose destination is one of their sources, under a partial mask, a full mask and with
//! dynamic optimization off: every active lane gets the op of the old values, every inactive
//! lane keeps its old value (the interpreter reads sources in place and copies only a source
//! it is about to overwrite).

// Lane loops index several arrays with one lane index.
#![allow(clippy::needless_range_loop)]

use poxel_vm::asm::Assembler;
use poxel_vm::{math, verify, FieldType, Isa, Op, Packet, Reg, RegType, Shape, TestHost, Vm};

const W: usize = 16;

/// Which register an op writes: one of its sources or a fresh field.
#[derive(Copy, Clone, Debug)]
enum Dest {
    Source(usize),
    Fresh,
}

/// A case: the op built from (shape, dest, sources), its arity, its component count, whether
/// the operands are masks, and the reference for one lane.
struct Case {
    name: &'static str,
    arity: usize,
    n: usize,
    masks: bool,
    /// The second source holds one value in every lane.
    uniform: bool,
    build: fn(Shape, Reg, [Reg; 3]) -> Op,
    reference: fn([f32; 3]) -> f32,
}

fn cases() -> Vec<Case> {
    fn m(b: bool) -> f32 {
        f32::from_bits(if b { u32::MAX } else { 0 })
    }
    vec![
        Case {
            name: "add.3",
            arity: 2,
            n: 3,
            masks: false,
            uniform: false,
            build: |s, d, x| Op::Add {
                s,
                d,
                a: x[0],
                b: x[1],
            },
            reference: |v| v[0] + v[1],
        },
        Case {
            name: "neg.2",
            arity: 1,
            n: 2,
            masks: false,
            uniform: false,
            build: |s, d, x| Op::Neg { s, d, a: x[0] },
            reference: |v| -v[0],
        },
        Case {
            name: "sin.1",
            arity: 1,
            n: 1,
            masks: false,
            uniform: false,
            build: |s, d, x| Op::Sin { s, d, a: x[0] },
            reference: |v| math::sin(v[0]),
        },
        Case {
            name: "pow.3",
            arity: 2,
            n: 3,
            masks: false,
            uniform: false,
            build: |s, d, x| Op::Pow {
                s,
                d,
                a: x[0],
                b: x[1],
            },
            reference: |v| math::pow(v[0], v[1]),
        },
        Case {
            name: "pow.3 uniform",
            arity: 2,
            n: 3,
            masks: false,
            uniform: true,
            build: |s, d, x| Op::Pow {
                s,
                d,
                a: x[0],
                b: x[1],
            },
            reference: |v| math::pow(v[0], v[1]),
        },
        Case {
            name: "mad.3",
            arity: 3,
            n: 3,
            masks: false,
            uniform: false,
            build: |s, d, x| Op::Mad {
                s,
                d,
                a: x[0],
                b: x[1],
                c: x[2],
            },
            reference: |v| v[0] * v[1] + v[2],
        },
        Case {
            name: "mov.2",
            arity: 1,
            n: 2,
            masks: false,
            uniform: false,
            build: |s, d, x| Op::Mov { s, d, a: x[0] },
            reference: |v| v[0],
        },
        Case {
            name: "and",
            arity: 2,
            n: 1,
            masks: true,
            uniform: false,
            build: |_, d, x| Op::And {
                d,
                a: x[0],
                b: x[1],
            },
            reference: |v| m(v[0].to_bits() != 0 && v[1].to_bits() != 0),
        },
        Case {
            name: "not",
            arity: 1,
            n: 1,
            masks: true,
            uniform: false,
            build: |_, d, x| Op::Not { d, a: x[0] },
            reference: |v| m(v[0].to_bits() == 0),
        },
    ]
}

/// Lane values: ordinary numbers, specials, and (for masks) arbitrary non-zero bit patterns.
fn value(seed: &mut u64, masks: bool) -> f32 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let bits = (*seed >> 32) as u32;
    if masks {
        return f32::from_bits(if bits & 1 == 0 { 0 } else { u32::MAX });
    }
    match bits % 8 {
        0 => f32::from_bits(bits),
        1 => -0.0,
        2 => 1.0,
        _ => (bits as f32 / u32::MAX as f32 - 0.3) * 6.0,
    }
}

/// Runs `case` with destination `dest`, source layout `broadcast` (the second source one
/// register for every component), gate `gate` (which lanes run the op), returns the mismatches.
fn check(case: &Case, dest: Dest, broadcast: bool, gate: &[bool; W], isa: Isa, dynamic: bool) {
    let mut a = Assembler::new();
    let ty = match (case.masks, case.n) {
        (true, _) => FieldType::Bool,
        (false, 1) => FieldType::Float,
        (false, 2) => FieldType::Vec2,
        _ => FieldType::Vec3,
    };
    let one_ty = if case.masks {
        FieldType::Bool
    } else {
        FieldType::Float
    };
    let src: Vec<Reg> = (0..case.arity)
        .map(|k| {
            let name = ["x", "y", "z"][k];
            if broadcast && k == 1 {
                a.field(name, one_ty)
            } else {
                a.field(name, ty)
            }
        })
        .collect();
    let fresh = a.field("out", ty);
    let gate_field = a.field("gate", FieldType::Float);
    let zero = a.constant(0.0);
    let run_it = a.regs(1, RegType::Mask);
    let d = match dest {
        Dest::Source(k) => src[k],
        Dest::Fresh => fresh,
    };
    let mut shape = Shape::new(case.n as u8);
    if broadcast {
        shape = shape.with_broadcast(1);
    }
    a.push(Op::Gt {
        d: run_it,
        a: gate_field,
        b: zero,
    });
    a.begin_if(run_it);
    let mut regs = [src[0]; 3];
    for (k, r) in src.iter().enumerate() {
        regs[k] = *r;
    }
    a.push((case.build)(shape, d, regs));
    a.end_if();
    let program = verify(a.finish()).unwrap_or_else(|e| panic!("{}: {e}", case.name));
    let p = program.program();
    let mut packet = Packet::new(&program, W).unwrap();
    let mut seed = 0x5eed ^ case.name.len() as u64;
    let width_of = |r: Reg| {
        if broadcast && src.get(1) == Some(&r) {
            1
        } else {
            case.n
        }
    };
    let mut before = vec![[0.0f32; W]; p.reg_count()];
    for (k, &r) in src.iter().chain([&fresh]).enumerate() {
        for c in 0..width_of(r) {
            let same = value(&mut seed, case.masks);
            for lane in 0..W {
                // A uniform second source takes the interpreter's one-value paths.
                let v = if case.uniform && k == 1 {
                    same
                } else {
                    value(&mut seed, case.masks)
                };
                packet.lanes_mut(Reg(r.0 + c as u16))[lane] = v;
                before[r.index() + c][lane] = v;
            }
        }
    }
    for lane in 0..W {
        packet.lanes_mut(gate_field)[lane] = if gate[lane] { 1.0 } else { -1.0 };
    }
    let mut vm = Vm::with_isa(isa);
    vm.set_dynamic(dynamic);
    vm.run(&program, &mut packet, &mut TestHost::default());
    for c in 0..case.n {
        for lane in 0..W {
            let operand = |k: usize| {
                let r = src[k];
                let comp = if width_of(r) == 1 { 0 } else { c };
                before[r.index() + comp][lane]
            };
            let mut v = [0.0f32; 3];
            for (k, x) in v.iter_mut().enumerate().take(case.arity) {
                *x = operand(k);
            }
            let want = if gate[lane] {
                (case.reference)(v)
            } else {
                before[d.index() + c][lane]
            };
            let got = packet.lanes(Reg(d.0 + c as u16))[lane];
            assert!(
                got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()),
                "{} into {dest:?} (broadcast {broadcast}, {isa:?}, dynamic {dynamic}), \
                 component {c}, lane {lane}: got {got:e}, want {want:e}, inputs {v:?}",
                case.name
            );
        }
    }
}

#[test]
fn destinations_that_are_sources_get_the_op_of_the_old_values() {
    let mut partial = [false; W];
    for (i, g) in partial.iter_mut().enumerate() {
        *g = i % 3 != 1;
    }
    for case in cases() {
        let dests = (0..case.arity)
            .map(Dest::Source)
            .chain([Dest::Fresh])
            .collect::<Vec<_>>();
        for dest in dests {
            // A broadcast source may not lie in a wider destination; it may only be broadcast
            // when it is not the destination or the op has one component.
            let broadcasts = [false, true].into_iter().filter(|&b| {
                !b || (!case.masks && case.arity >= 2 && !matches!(dest, Dest::Source(1)))
            });
            for broadcast in broadcasts.collect::<Vec<_>>() {
                for gate in [partial, [true; W]] {
                    for (isa, dynamic) in
                        [(Isa::Auto, true), (Isa::Baseline, true), (Isa::Auto, false)]
                    {
                        check(&case, dest, broadcast, &gate, isa, dynamic);
                    }
                }
            }
        }
    }
}
