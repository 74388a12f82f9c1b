//! Specialization on parameter values: a material's generic program becomes its own.

use crate::PassContext;
use poxel_compiler::ir::{Function, Inst};

/// Replaces every read of a run-time parameter ([`Inst::Param`]) by the material's value of
/// it ([`poxel_compiler::ir::ParamDecl::value`]), so the passes after it fold what depends
/// on it: branches on parameters, lobes of weight zero, arithmetic on constants. The
/// parameters leave the function's block layout when `compact` finds them unread.
///
/// Exact: a parameter register holds that value in every lane, so the constant computes
/// the same bits.
pub fn specialize_params(f: &mut Function, _cx: &PassContext) {
    for d in &mut f.values {
        if let Inst::Param(p) = d.inst {
            d.inst = Inst::Const(f.params[p.0 as usize].value.clone());
        }
    }
}
