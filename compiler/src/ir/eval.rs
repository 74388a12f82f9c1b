//! Evaluation of one IR operation on known components, with the VM's exact semantics: the
//! operation runs as its VM op on one lane ([`poxel_vm::run_scalar`]), through the
//! interpreter's own handler and kernels, so a folded value has the bits the VM computes at
//! run time. Folding in the front end (`Lowerer::op`) and in the optimizer, and the
//! optimizer's reference interpreter, all call [`eval_op`].
//!
//! Booleans are 0 or 1 (the IR's constant form); on the VM side they are masks (all bits set
//! for true), converted on the way in and out.

use super::Opcode;
use poxel_vm::{run_scalar, Reg};
use smallvec::SmallVec;

/// Components of one value.
pub type Comps = SmallVec<[f32; 4]>;

/// Registers per operand: the widest IR value (`vec4`).
const SLOT: usize = 4;
/// The most operands an opcode takes.
const MAX_ARITY: usize = 4;

/// Evaluates `op` over operand components `args`, giving the op's result components (`width`,
/// the result type's width, for component-wise ops). `None` for host services, for
/// operands wider than a `vec4`, and for `fma` (only `-O3` emits it, after folding; it is left
/// to run).
pub fn eval_op(op: Opcode, args: &[&[f32]], width: usize) -> Option<Comps> {
    let arity = op.arity();
    if op == Opcode::Fma
        || width > SLOT
        || args.len() > MAX_ARITY
        || args.iter().any(|a| a.len() > SLOT)
    {
        return None;
    }
    // Registers: the result in the first slot, operand i in slot i + 1. Missing components
    // (and operands) read as 0.
    let mut regs = [0.0f32; SLOT * (MAX_ARITY + 1)];
    let sources = op
        .vm_signature()
        .iter()
        .filter(|k| k.is_reg() && !k.is_def());
    let mut widths = [0usize; MAX_ARITY];
    for (i, kind) in sources.enumerate() {
        let Some(a) = args.get(i) else { continue };
        widths[i] = a.len();
        for (c, &x) in a.iter().enumerate() {
            regs[SLOT * (i + 1) + c] = if kind.is_mask() { mask(truth(x)) } else { x };
        }
    }
    let slots = [1, 2, 3, 4].map(|i| Reg((i * SLOT) as u16));
    let vm_op = op.vm_op(Reg(0), &slots[..arity], &widths[..arity], width);
    run_scalar(&vm_op, &mut regs).ok()?;
    let mut out = Comps::new();
    vm_op.for_each_reg(|r, n, kind| {
        if kind.is_def() {
            for &x in &regs[r.index()..r.index() + n] {
                out.push(if kind.is_mask() {
                    f32::from(u8::from(truth(x)))
                } else {
                    x
                });
            }
        }
    });
    Some(out)
}

/// The truth of a boolean component (non-zero bits, as a VM mask lane).
pub fn truth(x: f32) -> bool {
    x.to_bits() != 0
}

/// A VM mask lane.
fn mask(b: bool) -> f32 {
    f32::from_bits(if b { u32::MAX } else { 0 })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_have_the_ir_form() {
        assert_eq!(
            eval_op(Opcode::Lt, &[&[1.0], &[2.0]], 1).unwrap()[..],
            [1.0]
        );
        assert_eq!(eval_op(Opcode::Not, &[&[1.0]], 1).unwrap()[..], [0.0]);
        let v = eval_op(Opcode::Add, &[&[1.0, 2.0, 3.0], &[0.5]], 3).unwrap();
        assert_eq!(v[..], [1.5, 2.5, 3.5]);
        assert_eq!(
            eval_op(Opcode::Dot, &[&[1.0, 2.0], &[3.0, 4.0]], 1).unwrap()[..],
            [11.0]
        );
        assert!(eval_op(Opcode::Visible, &[&[0.0; 3], &[0.0; 3], &[1.0]], 1).is_none());
        assert!(eval_op(Opcode::Fma, &[&[1.0], &[2.0], &[3.0]], 1).is_none());
    }
}
