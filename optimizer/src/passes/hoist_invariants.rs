//! Code motion: pure computations inside an `if` or a loop whose operands come from outside
//! move before it, where value numbering can share them (`kd / π` of every light). Not out of
//! an `if` on a uniform condition (one computed from parameters and constants alone): every
//! lane takes the same side, so the VM skips the other for the whole packet, and code moved
//! out of it would run for nothing — the lobes of weight 0 of a generic program.

use crate::walk::{is_pure, operands, rebuild, stored_storages, uniform_values};
use crate::PassContext;
use poxel_compiler::ir::{Block, Function, Stmt, Storage, Value};
use std::collections::HashSet;

/// Moves definitions out of `if` branches, loop headers and loop bodies when they are pure
/// (not a host service, not a texture lookup), their operands are defined outside, and —
/// for loads — nothing in the `if` or loop stores to the storage.
///
/// Exact: a pure operation gives the same value in every lane wherever it runs; computing it
/// for more lanes (or once before a loop rather than per iteration) changes no lane that uses
/// it. A loop that runs zero times or a branch no lane takes now computes a value nobody
/// reads, which costs time only.
pub fn hoist_invariants(f: &mut Function, _cx: &PassContext) {
    let uniform = uniform_values(f);
    let body = std::mem::take(&mut f.body);
    f.body = rebuild(f, body, &mut |f, s, out| match s {
        Stmt::If { cond, .. } if uniform[cond.0 as usize] => out.push(s),
        Stmt::If {
            cond,
            then,
            otherwise,
        } => {
            let stored = stored_in(&[&then, &otherwise]);
            let mut moved = HashSet::new();
            let inside = defined(&[&then]);
            let then = hoist(f, then, &inside, &stored, &mut moved, out);
            let inside = defined(&[&otherwise]);
            let otherwise = hoist(f, otherwise, &inside, &stored, &mut moved, out);
            out.push(Stmt::If {
                cond,
                then,
                otherwise,
            });
        }
        Stmt::Loop {
            max,
            header,
            cond,
            body,
        } => {
            let stored = stored_in(&[&header, &body]);
            let mut moved = HashSet::new();
            // The body may use header values: both count as inside.
            let inside = defined(&[&header, &body]);
            let header = hoist(f, header, &inside, &stored, &mut moved, out);
            let body = hoist(f, body, &inside, &stored, &mut moved, out);
            out.push(Stmt::Loop {
                max,
                header,
                cond,
                body,
            });
        }
        s => out.push(s),
    });
}

/// The storages the blocks store to.
fn stored_in(blocks: &[&Block]) -> Vec<Storage> {
    let mut out = Vec::new();
    for s in blocks.iter().flat_map(|b| stored_storages(b)) {
        if !out.contains(&s) {
            out.push(s);
        }
    }
    out
}

fn defined(blocks: &[&Block]) -> HashSet<Value> {
    blocks
        .iter()
        .flat_map(|b| crate::walk::defined_values(b))
        .collect()
}

/// Moves the hoistable top-level definitions of `b` to `before`; returns what stays.
/// `inside` holds every value defined in the statement being left (operands among them that
/// were not moved keep a definition inside).
fn hoist(
    f: &Function,
    b: Block,
    inside: &HashSet<Value>,
    stored: &[Storage],
    moved: &mut HashSet<Value>,
    before: &mut Block,
) -> Block {
    let mut keep = Vec::with_capacity(b.len());
    for s in b {
        if let Stmt::Def(v) = s {
            let inst = &f.value(v).inst;
            let pure = is_pure(inst, stored);
            let outside = operands(inst)
                .iter()
                .all(|a| !inside.contains(a) || moved.contains(a));
            if pure && outside {
                moved.insert(v);
                before.push(Stmt::Def(v));
                continue;
            }
        }
        keep.push(s);
    }
    keep
}
