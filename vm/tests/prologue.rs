//! The prologue: ops over parameters and constants run once per parameter block, on one
//! lane, their results uniform registers of every lane; bit-identical to running the same ops
//! per lane in the code, whatever the block, the lanes or the exec mask. The verifier keeps
//! the prologue pure and its registers read-only to the code.

use poxel_vm::asm::Assembler;
use poxel_vm::verify::Reason;
use poxel_vm::{
    verify, FieldType, Op, Packet, ParamBlock, Program, Reg, RegType, Shape, TestHost, Vm,
};

/// The ops of the F0 computation from `ior`, the tinted F0 and the mask `ior > 1.25`.
struct Uniform {
    ops: Vec<Op>,
    tinted: Reg,
    f0: Reg,
    mask: Reg,
}

/// `C = kd * tint * F0(ior)`, then `if ior > 1.25 { C += F0 }`, the uniform part in the
/// prologue (`in_prologue`) or at the top of the code.
fn program(in_prologue: bool) -> Program {
    let mut a = Assembler::new();
    let kd = a.field("kd", FieldType::Color);
    let c = a.field("C", FieldType::Color);
    let ior = a.param("ior", FieldType::Float, &[1.5]);
    let tint = a.param("tint", FieldType::Color, &[1.0, 0.5, 0.25]);
    let on = a.param("on", FieldType::Bool, &[1.0]);
    let one = a.constant(1.0);
    let limit = a.constant(1.25);
    let (t0, t1, ratio, f0) = (a.temp(), a.temp(), a.temp(), a.temp());
    let tinted = a.regs(3, RegType::Float);
    let (above, mask) = (a.regs(1, RegType::Mask), a.regs(1, RegType::Mask));
    let s1 = Shape::SCALAR;
    let u = Uniform {
        ops: vec![
            Op::Sub {
                s: s1,
                d: t0,
                a: ior,
                b: one,
            },
            Op::Add {
                s: s1,
                d: t1,
                a: ior,
                b: one,
            },
            Op::Div {
                s: s1,
                d: ratio,
                a: t0,
                b: t1,
            },
            Op::Mul {
                s: s1,
                d: f0,
                a: ratio,
                b: ratio,
            },
            // A later op of the prologue may overwrite an earlier one's register.
            Op::Sin {
                s: s1,
                d: t0,
                a: f0,
            },
            Op::Mul {
                s: Shape::new(3).with_broadcast(1),
                d: tinted,
                a: tint,
                b: f0,
            },
            Op::Gt {
                d: above,
                a: ior,
                b: limit,
            },
            Op::And {
                d: mask,
                a: above,
                b: on,
            },
        ],
        tinted,
        f0,
        mask,
    };
    for op in &u.ops {
        if in_prologue {
            a.push_prologue(*op);
        } else {
            a.push(*op);
        }
    }
    a.push(Op::Mul {
        s: Shape::VEC3,
        d: c,
        a: kd,
        b: u.tinted,
    });
    a.begin_if(u.mask);
    a.push(Op::Add {
        s: Shape::new(3).with_broadcast(1),
        d: c,
        a: c,
        b: u.f0,
    });
    a.end_if();
    a.finish()
}

/// Runs `p` over `len` lanes with kd varying per lane, after `block` (if any); returns C.
fn shade(
    p: &poxel_vm::VerifiedProgram,
    block: Option<&ParamBlock>,
    len: usize,
    dynamic: bool,
) -> Vec<[u32; 3]> {
    let mut packet = Packet::new(p, 16).unwrap();
    if let Some(b) = block {
        packet.bind_params(p, b).unwrap();
    }
    packet.set_len(len).unwrap();
    let kd = p.program().field("kd").unwrap().clone();
    for lane in 0..len {
        let x = lane as f32 * 0.37 - 1.0;
        packet.set(&kd, lane, &[x, 0.5 * x, x * x]);
    }
    let mut vm = Vm::new();
    vm.set_dynamic(dynamic);
    vm.run(p, &mut packet, &mut TestHost::default());
    let c = p.program().field("C").unwrap();
    (0..len)
        .map(|lane| packet.get(c, lane).map(f32::to_bits))
        .collect()
}

#[test]
fn the_prologue_gives_the_bits_of_the_same_ops_run_per_lane() {
    let with = verify(program(true)).unwrap();
    let without = verify(program(false)).unwrap();
    assert_eq!(with.program().prologue.len(), 8);
    assert_eq!(with.uniform_registers().len(), 9);
    let mut blocks = vec![None];
    for (ior, tint, on) in [
        (1.5, [1.0, 0.5, 0.25], 1.0),
        (1.1, [0.3, 0.2, 0.1], 1.0),
        (2.4, [f32::INFINITY, -0.0, 3.0], 0.0),
        (f32::NAN, [1.0; 3], 1.0),
        (-1.0, [0.0; 3], 1.0),
    ] {
        let mut block = ParamBlock::of(with.program());
        block.set(with.program(), "ior", &[ior]).unwrap();
        block.set(with.program(), "tint", &tint).unwrap();
        block.set(with.program(), "on", &[on]).unwrap();
        blocks.push(Some(block));
    }
    for block in &blocks {
        for len in [16, 11, 1] {
            for dynamic in [true, false] {
                let a = shade(&with, block.as_ref(), len, dynamic);
                let b = shade(&without, block.as_ref(), len, dynamic);
                assert_eq!(a, b, "block {block:?}, {len} lanes, dynamic {dynamic}");
            }
        }
    }
}

#[test]
fn binding_runs_the_prologue_for_the_block_and_bind_restores_the_programs_own() {
    let p = verify(program(true)).unwrap();
    let own = shade(&p, None, 16, true);
    let mut block = ParamBlock::of(p.program());
    block.set(p.program(), "ior", &[2.0]).unwrap();
    let other = shade(&p, Some(&block), 16, true);
    assert_ne!(own, other, "the block's ior changes F0");
    // A packet bound with the block, then rebound: the program's own values again.
    let mut packet = Packet::new(&p, 16).unwrap();
    packet.bind_params(&p, &block).unwrap();
    packet.bind(&p);
    let f0 = p.uniform_registers()[3];
    let expected = packet.lanes(f0)[0];
    assert!(packet
        .lanes(f0)
        .iter()
        .all(|x| x.to_bits() == expected.to_bits()));
    assert_eq!(expected, ((1.5f32 - 1.0) / (1.5 + 1.0)).powi(2));
    // The program given the block's values as its own computes the block's F0 once.
    let q = p.with_param_values([("ior", &[2.0f32][..])]).unwrap();
    assert_eq!(shade(&q, None, 16, true), other);
    assert_ne!(q.uniform_values(), p.uniform_values());
}

#[test]
fn the_prologue_prints_and_parses_back() {
    let p = program(true);
    let text = p.to_string();
    assert!(text.contains(".prologue\n   0: sub.1 "), "{text}");
    assert!(text.contains(".code\n   0: mul.3 "), "{text}");
    let parsed: Program = text.parse().unwrap();
    assert_eq!(parsed, p);
    assert_eq!(parsed.to_string(), text);
    let parsed = poxel_vm::text::parse_program_with_lines(&text).unwrap();
    assert_eq!(parsed.prologue_lines.len(), 8);
    for (bad, message) in [
        (
            ".regs 1\n.prologue\n.prologue",
            "line 3: `.prologue` given twice",
        ),
        (
            ".regs 1\n.code",
            "line 2: `.code` without a `.prologue` before it",
        ),
        (
            ".regs 2\nmov.1 r0, r1\n.prologue",
            "line 3: `.prologue` after ops of the code (the prologue comes first)",
        ),
    ] {
        let e = bad.parse::<Program>().unwrap_err();
        assert_eq!(e.to_string(), message);
    }
}

/// The verifier's verdict on `text`: the error's op, section and reason.
fn rejection(text: &str) -> (Option<usize>, bool, Reason) {
    let p: Program = text.parse().unwrap();
    let e = verify(p).unwrap_err();
    (e.op, e.prologue, e.reason)
}

const HEADER: &str = ".regs 8\n.mask r7\n.field C float r0 write\n.field kd float r1 read\n\
                      .param ior float r2 1.5\n.const r3 1.0\n";

#[test]
fn the_verifier_keeps_the_prologue_pure_and_its_registers_read_only() {
    let cases = [
        // Control flow and host services run per packet.
        (
            "nlights r4",
            Reason::PrologueOp {
                mnemonic: "nlights",
            },
        ),
        ("sample r4, r3", Reason::PrologueOp { mnemonic: "sample" }),
        ("endif", Reason::PrologueOp { mnemonic: "endif" }),
        // Fields and temporaries differ per lane.
        ("add.1 r4, r1, r3", Reason::PrologueReadsVarying { reg: 1 }),
        ("add.1 r4, r5, r3", Reason::PrologueReadsVarying { reg: 5 }),
        (
            "mov.1 r0, r2",
            Reason::PrologueWritesField {
                reg: 0,
                field: "C".into(),
            },
        ),
        ("mov.1 r2, r3", Reason::WriteToParam { reg: 2 }),
        ("mov.1 r3, r2", Reason::WriteToConstant { reg: 3 }),
        (
            "add.1 r7, r2, r3",
            Reason::RegisterClass {
                reg: 7,
                expected: RegType::Float,
            },
        ),
    ];
    for (op, reason) in cases {
        let text = format!("{HEADER}.prologue\nmul.1 r4, r2, r2\n{op}\n.code\nmov.1 r0, r4\n");
        assert_eq!(rejection(&text), (Some(1), true, reason), "{op}");
    }
    let text = format!("{HEADER}.prologue\nmul.1 r4, r2, r2\n.code\nadd.1 r4, r1, r4\n");
    assert_eq!(
        rejection(&text),
        (Some(0), false, Reason::WriteToUniform { reg: 4 })
    );
    let e = verify(text.parse().unwrap()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "op 0: writes r4, a uniform register (the prologue's result)"
    );
    let text = format!("{HEADER}.prologue\nadd.1 r4, r1, r3\n.code\nmov.1 r0, r4\n");
    let e = verify(text.parse().unwrap()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "prologue op 0: the prologue reads r1, which is not a parameter, a constant or a \
         register the prologue wrote before"
    );
    // The code reads the uniform registers as inputs (definite assignment holds on entry).
    let ok = format!("{HEADER}.prologue\nmul.1 r4, r2, r2\n.code\nadd.1 r0, r1, r4\n");
    let v = verify(ok.parse().unwrap()).unwrap();
    assert_eq!(v.uniform_registers(), &[Reg(4)]);
    assert_eq!(v.uniform_values(), &[2.25]);
}
