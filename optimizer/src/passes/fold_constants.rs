//! Constant folding: operations over constants become constants, with the VM's own semantics.

use crate::eval::{eval_op, Comps};
use crate::walk::{const_of, defined_values};
use crate::PassContext;
use poxel_compiler::ir::{Function, Inst};

/// Replaces every pure operation whose operands are all constants by its value.
///
/// Exact for every input, NaN, ±Inf and −0 included: the value is computed by
/// [`eval_op`], which performs the same `f32` operations in the same order as the VM
/// handler and calls the same `poxel_vm::math` kernels (bit-identical to their lane
/// versions). Host services (`visible`, `trace`, `texture`, …) are never folded here; scene
/// facts may replace them in `specialize_facts`. `swizzle` and `construct` of constants
/// fold too (they only move components).
pub fn fold_constants(f: &mut Function, _cx: &PassContext) {
    for v in defined_values(&f.body) {
        let folded: Option<Comps> = match &f.value(v).inst {
            Inst::Op(op, args) => {
                let consts: Option<Vec<&[f32]>> = args.iter().map(|a| const_of(f, *a)).collect();
                consts.and_then(|c| eval_op(*op, &c, f.ty(v).width()))
            }
            Inst::Swizzle(a, comps) => const_of(f, *a).and_then(|c| {
                comps
                    .iter()
                    .map(|&i| c.get(i as usize).copied())
                    .collect::<Option<Comps>>()
            }),
            Inst::Construct(args) => {
                let parts: Option<Vec<&[f32]>> = args.iter().map(|a| const_of(f, *a)).collect();
                parts.map(|p| p.concat().into_iter().collect())
            }
            _ => None,
        };
        if let Some(c) = folded {
            if c.len() == f.ty(v).width() {
                f.values[v.0 as usize].inst = Inst::Const(c);
            }
        }
    }
}
