//! Instruction counts for the per-pass statistics.

use poxel_compiler::ir::{Block, Stmt};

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
