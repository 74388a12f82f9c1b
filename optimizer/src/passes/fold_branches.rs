//! Branch folding: an `if` on a constant keeps only the taken side.

use crate::eval::truth;
use crate::walk::const_of;
use crate::PassContext;
use poxel_compiler::ir::{Block, Function, Inst, Opcode, Stmt};

/// Replaces `if` on a constant condition by the taken block (the untaken shader is removed),
/// swaps the branches of `if !c`, and replaces a loop whose condition is
/// constant false (or whose bound is 0) by one run of its header (the VM runs the header
/// once, then leaves).
///
/// Exact: a constant condition is the same in every lane, so exactly the taken block runs.
pub fn fold_branches(f: &mut Function, _cx: &PassContext) {
    let body = std::mem::take(&mut f.body);
    f.body = walk(f, body);
}

fn walk(f: &Function, b: Block) -> Block {
    let mut out = Vec::with_capacity(b.len());
    for s in b {
        match s {
            Stmt::If {
                cond,
                then,
                otherwise,
            } => {
                let then = walk(f, then);
                let otherwise = walk(f, otherwise);
                if let Some(c) = const_of(f, cond) {
                    out.extend(if truth(c[0]) { then } else { otherwise });
                } else if let Inst::Op(Opcode::Not, args) = &f.value(cond).inst {
                    // if !c { a } else { b } == if c { b } else { a }.
                    out.push(Stmt::If {
                        cond: args[0],
                        then: otherwise,
                        otherwise: then,
                    });
                } else {
                    out.push(Stmt::If {
                        cond,
                        then,
                        otherwise,
                    });
                }
            }
            Stmt::Loop {
                max,
                header,
                cond,
                body,
            } => {
                let header = walk(f, header);
                let body = walk(f, body);
                if max == 0 || const_of(f, cond).is_some_and(|c| !truth(c[0])) {
                    out.extend(header);
                } else {
                    out.push(Stmt::Loop {
                        max,
                        header,
                        cond,
                        body,
                    });
                }
            }
            s => out.push(s),
        }
    }
    out
}
