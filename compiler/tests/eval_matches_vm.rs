//! The constant evaluator (`ir::eval::eval_op`, which folding uses) and the interpreter agree
//! bit for bit on every opcode it folds, for special values: ±0, ±Inf, NaN, denormals, huge
//! numbers, ±1 and a few ordinary ones, as scalars and as vectors with broadcast operands, on
//! both instruction sets. Any NaN matches any NaN (see the optimizer's exactness rule).

use poxel_compiler::ir::eval::eval_op;
use poxel_compiler::ir::{Function, Inst, Opcode, Stmt, Storage};
use poxel_compiler::{codegen, Type};
use poxel_vm::{Isa, Kind, Packet, TestHost, Vm};

const SPECIAL: [f32; 16] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    f32::INFINITY,
    f32::NEG_INFINITY,
    f32::NAN,
    1e-45,
    -1e-40,
    f32::MIN_POSITIVE,
    3.0e38,
    -1.0e30,
    0.5,
    2.5,
    -7.25,
    100.0,
];

const LANES: usize = 64;

/// The operand and result types of `op` at `width` (1, 2 or 3): the VM kinds decide.
fn types(op: Opcode, width: usize, scalar_operand: Option<usize>) -> (Vec<Type>, Type) {
    let vec = [Type::Float, Type::Vec2, Type::Vec3][width - 1];
    let mut operands = Vec::new();
    let mut result = Type::Float;
    for &kind in op.vm_signature() {
        match kind {
            Kind::FS => operands.push(if scalar_operand == Some(operands.len()) {
                Type::Float
            } else {
                vec
            }),
            Kind::F1S => operands.push(Type::Float),
            Kind::V2S => operands.push(Type::Vec2),
            Kind::V3S => operands.push(Type::Vec3),
            Kind::MS => operands.push(Type::Bool),
            Kind::FD => result = vec,
            Kind::F1D => result = Type::Float,
            Kind::V3D => result = Type::Vec3,
            Kind::MD => result = Type::Bool,
            _ => {}
        }
    }
    (operands, result)
}

/// `out = op(a0, a1, …)` over fields.
fn function(op: Opcode, operands: &[Type], result: Type) -> Function {
    let mut f = Function::new("t");
    let mut args = smallvec::SmallVec::new();
    for (i, &ty) in operands.iter().enumerate() {
        let field = f.field(&format!("a{i}"), ty);
        let v = f.add_value(ty, Inst::Load(Storage::Field(field)));
        f.body.push(Stmt::Def(v));
        args.push(v);
    }
    let out = f.field("out", result);
    let v = f.add_value(result, Inst::Op(op, args));
    f.body.push(Stmt::Def(v));
    f.body.push(Stmt::Store(Storage::Field(out), v, None));
    f
}

/// Operand values of case `case`: every combination of special values for scalars, rotated
/// combinations for vectors.
fn case_values(case: usize, operands: &[Type]) -> Vec<Vec<f32>> {
    let n = SPECIAL.len();
    let mut k = case;
    operands
        .iter()
        .enumerate()
        .map(|(i, ty)| {
            let pick = k % n;
            k /= n;
            (0..ty.width())
                .map(|c| {
                    if *ty == Type::Bool {
                        ((pick + c) & 1) as f32
                    } else {
                        SPECIAL[(pick + c * (3 + i)) % n]
                    }
                })
                .collect()
        })
        .collect()
}

fn check(op: Opcode, width: usize, scalar_operand: Option<usize>) -> usize {
    let (operands, result) = types(op, width, scalar_operand);
    let f = function(op, &operands, result);
    let program = poxel_vm::verify(codegen(&f)).expect("the test program verifies");
    let cases = SPECIAL.len().pow(operands.len() as u32);
    let slot = |name: &str| program.program().field(name).cloned();
    let out = slot("out").expect("out is written");
    let mut checked = 0;
    for isa in [Isa::Auto, Isa::Baseline] {
        let mut vm = Vm::with_isa(isa);
        for start in (0..cases).step_by(LANES) {
            let mut packet = Packet::new(&program, LANES).unwrap();
            let lanes: Vec<Vec<Vec<f32>>> = (start..(start + LANES).min(cases))
                .map(|c| case_values(c, &operands))
                .collect();
            packet.set_len(lanes.len()).unwrap();
            for (lane, values) in lanes.iter().enumerate() {
                for (i, v) in values.iter().enumerate() {
                    let field = slot(&format!("a{i}")).expect("operands are read");
                    packet.set(&field, lane, v);
                }
            }
            vm.run(&program, &mut packet, &mut TestHost::default());
            for (lane, values) in lanes.iter().enumerate() {
                let refs: Vec<&[f32]> = values.iter().map(|v| v.as_slice()).collect();
                let folded = eval_op(op, &refs, result.width())
                    .unwrap_or_else(|| panic!("`{}` folds", op.mnemonic()));
                let ran = packet.get(&out, lane);
                assert_eq!(folded.len(), result.width(), "`{}`", op.mnemonic());
                for (c, x) in folded.iter().enumerate() {
                    // Which NaN an operation returns is not specified (IEEE 754, and the VM:
                    // the vectorized and scalar builds order operands differently).
                    let same = x.to_bits() == ran[c].to_bits() || (x.is_nan() && ran[c].is_nan());
                    assert!(
                        same,
                        "`{}` of {values:?} ({isa:?}): folded {x:?}, ran {:?}",
                        op.mnemonic(),
                        ran[c]
                    );
                }
                checked += 1;
            }
        }
    }
    checked
}

#[test]
fn every_folded_opcode_matches_the_interpreter_on_special_values() {
    let mut tested = 0;
    for &op in Opcode::ALL {
        let (operands, _) = types(op, 1, None);
        let refs: Vec<Vec<f32>> = operands.iter().map(|t| vec![1.0; t.width()]).collect();
        let refs: Vec<&[f32]> = refs.iter().map(|v| v.as_slice()).collect();
        if eval_op(op, &refs, 1).is_none() {
            // Host services and `fma` are never folded.
            assert!(
                op == Opcode::Fma || op.service() != poxel_vm::Services::NONE,
                "`{}` does not fold",
                op.mnemonic()
            );
            continue;
        }
        // The component counts the VM op takes (the MaterialX noises: 2-D and 3-D positions).
        let regs = [poxel_vm::Reg(0); 4];
        let counts = op
            .vm_op(
                poxel_vm::Reg(0),
                &regs[..op.arity()],
                &[1; 4][..op.arity()],
                1,
            )
            .shape_counts();
        if counts.contains(&1) {
            assert!(check(op, 1, None) > 0);
        }
        let component_wise = op.vm_signature().contains(&Kind::Shape);
        if component_wise {
            if *counts.start() == 2 {
                assert!(check(op, 2, None) > 0);
            }
            assert!(check(op, 3, None) > 0);
            let float_sources = op.vm_signature().iter().filter(|k| **k == Kind::FS).count();
            // A broadcast position is one component: only for the noises that take one.
            let broadcasts = if counts.contains(&1) {
                float_sources
            } else {
                0
            };
            for broadcast in 0..broadcasts {
                assert!(check(op, 3, Some(broadcast)) > 0);
            }
        }
        tested += 1;
    }
    assert!(tested >= 50, "{tested} opcodes checked");
}
