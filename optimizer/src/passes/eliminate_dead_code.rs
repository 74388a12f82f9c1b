//! Dead code elimination: definitions nothing uses, and control flow that stores nothing.

use crate::walk::{for_each_stmt, has_store, operands};
use crate::PassContext;
use poxel_compiler::ir::{Block, Function, Stmt};

/// Removes every definition no store or kept condition needs (transitively), then every `if`
/// and loop that no longer stores anything.
///
/// Exact: the removed code has no effect on any storage. Host services are removed too when
/// their result is unused (a shadow ray nobody looks at changes nothing the program writes);
/// the host sees fewer calls, which is the point.
pub fn eliminate_dead_code(f: &mut Function, _cx: &PassContext) {
    let mut body = std::mem::take(&mut f.body);
    drop_empty_control(&mut body);
    // Mark: roots are stored values and conditions of the control flow that remains.
    let mut live = vec![false; f.values.len()];
    let mut work = Vec::new();
    for_each_stmt(&body, &mut |s| match s {
        Stmt::Store(_, v, _) | Stmt::If { cond: v, .. } | Stmt::Loop { cond: v, .. } => {
            work.push(*v)
        }
        Stmt::Def(_) => {}
    });
    while let Some(v) = work.pop() {
        if std::mem::replace(&mut live[v.0 as usize], true) {
            continue;
        }
        work.extend(operands(&f.value(v).inst));
    }
    sweep(&mut body, &live);
    f.body = body;
}

/// Removes `if`s and loops that store nothing (their definitions can only feed each other).
fn drop_empty_control(b: &mut Block) {
    b.retain_mut(|s| match s {
        Stmt::If {
            then, otherwise, ..
        } => {
            drop_empty_control(then);
            drop_empty_control(otherwise);
            has_store(then) || has_store(otherwise)
        }
        Stmt::Loop { header, body, .. } => {
            drop_empty_control(header);
            drop_empty_control(body);
            has_store(header) || has_store(body)
        }
        _ => true,
    });
}

fn sweep(b: &mut Block, live: &[bool]) {
    b.retain_mut(|s| match s {
        Stmt::Def(v) => live[v.0 as usize],
        Stmt::If {
            then, otherwise, ..
        } => {
            sweep(then, live);
            sweep(otherwise, live);
            true
        }
        Stmt::Loop { header, body, .. } => {
            sweep(header, live);
            sweep(body, live);
            true
        }
        Stmt::Store(..) => true,
    });
}
