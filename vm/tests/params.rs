//! Run-time parameters: registers filled from a parameter block when a packet is bound,
//! uniform over the lanes, never written by the code; a block that does not fit is refused.

use poxel_vm::verify::Reason;
use poxel_vm::{
    verify, FieldSlot, FieldType, Op, Packet, PacketError, ParamBlock, ParamError, ParamSlot,
    Program, Reg, RegType, Shape, TestHost, Vm,
};

/// `C = choose ? gain * kd : kd`, with `gain` (float) and `choose` (bool) parameters.
fn program() -> Program {
    let field = |name: &str, reg, read, written| FieldSlot {
        name: name.into(),
        ty: FieldType::Color,
        reg: Reg(reg),
        read,
        written,
    };
    Program {
        prologue: Vec::new(),
        code: vec![
            Op::Mul {
                s: Shape::new(3).with_broadcast(1),
                d: Reg(8),
                a: Reg(0),
                b: Reg(6),
            },
            Op::Select {
                s: Shape::new(3),
                d: Reg(3),
                m: Reg(7),
                a: Reg(8),
                b: Reg(0),
            },
        ],
        regs: [
            vec![RegType::Float; 7],
            vec![RegType::Mask],
            vec![RegType::Float; 3],
        ]
        .concat(),
        fields: vec![field("kd", 0, true, false), field("C", 3, false, true)],
        consts: Vec::new(),
        textures: Vec::new(),
        params: vec![
            ParamSlot {
                name: "gain".into(),
                ty: FieldType::Float,
                reg: Reg(6),
                value: vec![2.0],
            },
            ParamSlot {
                name: "choose".into(),
                ty: FieldType::Bool,
                reg: Reg(7),
                value: vec![1.0],
            },
        ],
    }
}

fn shade(p: &poxel_vm::VerifiedProgram, block: Option<&ParamBlock>) -> [f32; 3] {
    let mut packet = Packet::new(p, 8).unwrap();
    if let Some(b) = block {
        packet.bind_params(p, b).unwrap();
    }
    let (kd, c) = (
        p.program().field("kd").unwrap(),
        p.program().field("C").unwrap(),
    );
    for lane in 0..8 {
        packet.set(kd, lane, &[0.25, 0.5, 1.0]);
    }
    Vm::new().run(p, &mut packet, &mut TestHost::default());
    let first = packet.get(c, 0);
    assert!(
        (1..8).all(|lane| packet.get(c, lane) == first),
        "uniform over lanes"
    );
    first
}

#[test]
fn the_block_fills_the_parameter_registers_of_every_lane() {
    let p = verify(program()).unwrap();
    // The program's own values, then a block with others, then the program's values again.
    assert_eq!(shade(&p, None), [0.5, 1.0, 2.0]);
    let mut block = ParamBlock::of(p.program());
    block.set(p.program(), "gain", &[4.0]).unwrap();
    assert_eq!(shade(&p, Some(&block)), [1.0, 2.0, 4.0]);
    block.set(p.program(), "choose", &[0.0]).unwrap();
    assert_eq!(shade(&p, Some(&block)), [0.25, 0.5, 1.0]);
    // The program's own values can be replaced too (one program, a material's values).
    let q = p
        .with_param_values([
            ("gain", &[4.0f32][..]),
            ("choose", &[0.0][..]),
            ("gone", &[1.0][..]),
        ])
        .unwrap();
    assert_eq!(shade(&q, None), [0.25, 0.5, 1.0]);
    assert_eq!(shade(&p, None), [0.5, 1.0, 2.0]);
}

#[test]
fn a_block_or_value_that_does_not_fit_is_refused() {
    let p = verify(program()).unwrap();
    let mut block = ParamBlock::of(p.program());
    assert_eq!(
        block.set(p.program(), "nope", &[1.0]),
        Err(ParamError::NoParam("nope".into()))
    );
    assert!(matches!(
        block.set(p.program(), "gain", &[1.0, 2.0]),
        Err(ParamError::Components {
            expected: 1,
            found: 2,
            ..
        })
    ));
    let other = ParamBlock::default();
    let mut packet = Packet::new(&p, 8).unwrap();
    assert!(matches!(
        packet.bind_params(&p, &other),
        Err(PacketError::Params(ParamError::Layout {
            expected: 2,
            found: 0
        }))
    ));
    assert!(p.with_param_values([("gain", &[1.0f32, 2.0][..])]).is_err());
}

#[test]
fn the_verifier_keeps_parameters_read_only_and_apart() {
    let mut writes = program();
    writes.code.push(Op::Mul {
        s: Shape::new(1),
        d: Reg(6),
        a: Reg(6),
        b: Reg(6),
    });
    assert_eq!(
        verify(writes).unwrap_err().reason,
        Reason::WriteToParam { reg: 6 }
    );
    let mut overlaps = program();
    overlaps.params[0].reg = Reg(0);
    assert!(matches!(
        verify(overlaps).unwrap_err().reason,
        Reason::ParamOverlaps { .. }
    ));
    let mut class = program();
    class.params[1].reg = Reg(8);
    assert!(matches!(
        verify(class).unwrap_err().reason,
        Reason::ParamClass { .. }
    ));
    let mut short = program();
    short.params[0].value.clear();
    assert!(matches!(
        verify(short).unwrap_err().reason,
        Reason::ParamValue { .. }
    ));
    let mut twice = program();
    twice.params[1].name = "gain".into();
    assert!(matches!(
        verify(twice).unwrap_err().reason,
        Reason::DuplicateParam { .. }
    ));
    let mut outside = program();
    outside.params[0].reg = Reg(200);
    assert!(matches!(
        verify(outside).unwrap_err().reason,
        Reason::ParamOutOfRange { .. }
    ));
}
