//! Instruction counts and working shaders for the per-pass statistics.

use crate::walk::for_each_stmt;
use poxel_compiler::ir::{Block, Function, Inst, ShaderId, Stmt};
use std::collections::BTreeSet;

/// The shader instances that still do run-time work in `f`: those with a store, or with a
/// value that is an operation or a texture lookup (constants, loads, swizzles and constructs
/// are data, not work). A shader instance that had work and has none after a pass was removed
/// by it — its writes were dead or overwritten, its branch was never taken, or everything it
/// computed folded into constants.
pub fn working_shaders(f: &Function) -> BTreeSet<ShaderId> {
    let mut working = BTreeSet::new();
    for_each_stmt(&f.body, &mut |s| match s {
        Stmt::Store(_, _, Some(origin)) => {
            working.insert(*origin);
        }
        Stmt::Def(v) => {
            let d = f.value(*v);
            if let (Inst::Op(..) | Inst::Texture(..), Some(origin)) = (&d.inst, d.shader) {
                working.insert(origin);
            }
        }
        _ => {}
    });
    working
}

/// The number of statements in `b`, recursively: every `Def`, `Store`, `if` and loop counts
/// one (the same measure as `Function::instruction_count`).
pub fn block_size(b: &Block) -> usize {
    b.iter()
        .map(|s| match s {
            Stmt::Def(_) | Stmt::Store(..) => 1,
            Stmt::If {
                then, otherwise, ..
            } => 1 + block_size(then) + block_size(otherwise),
            Stmt::Loop { header, body, .. } => 1 + block_size(header) + block_size(body),
        })
        .sum()
}
