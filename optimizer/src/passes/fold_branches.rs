//! Branch folding: an `if` on a constant keeps only the taken side.

use crate::eval::truth;
use crate::walk::{const_of, rebuild};
use crate::PassContext;
use poxel_compiler::ir::{Function, Inst, Opcode, Stmt};

/// Replaces `if` on a constant condition by the taken block (the untaken shader is removed),
/// swaps the branches of `if !c`, and replaces a loop whose condition is
/// constant false (or whose bound is 0) by one run of its header (the VM runs the header
/// once, then leaves).
///
/// Exact: a constant condition is the same in every lane, so exactly the taken block runs.
pub fn fold_branches(f: &mut Function, _cx: &PassContext) {
    let body = std::mem::take(&mut f.body);
    f.body = rebuild(f, body, &mut |f, s, out| match s {
        Stmt::If {
            cond,
            then,
            otherwise,
        } => {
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
            max, cond, header, ..
        } if max == 0 || const_of(f, cond).is_some_and(|c| !truth(c[0])) => out.extend(header),
        s => out.push(s),
    });
}
