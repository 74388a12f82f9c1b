//! Store-to-load forwarding and copy propagation for fields and variables.

use crate::walk::{compatible, stored_storages, Forward};
use crate::PassContext;
use poxel_compiler::ir::{Block, Function, Inst, Stmt, Storage, Value};
use std::collections::HashMap;

/// What each storage is known to hold at a program point (for every active lane).
type Known = HashMap<Storage, Value>;

/// Replaces a `load` by the value last stored to (or loaded from) the same storage when that
/// value is known on every path, and removes stores of the value the storage already holds.
///
/// Exact: a load returns exactly the bits stored. Inside an `if` only the active lanes run,
/// so what a branch stores is known inside it; after the `if` a storage is known only if both
/// branches leave the same value. A loop forgets everything its header or body stores.
pub fn forward_stores(f: &mut Function, _cx: &PassContext) {
    let mut fwd = Forward::new(f.values.len());
    let mut body = std::mem::take(&mut f.body);
    let mut known = Known::new();
    walk(f, &mut body, &mut known, &mut fwd);
    f.body = body;
    fwd.apply(f);
}

fn walk(f: &Function, b: &mut Block, known: &mut Known, fwd: &mut Forward) {
    let mut out = Vec::with_capacity(b.len());
    for mut s in b.drain(..) {
        match &mut s {
            Stmt::Def(v) => {
                if let Inst::Load(st) = f.value(*v).inst {
                    match known.get(&st) {
                        // load s after store s, w: the load is w.
                        Some(&w) if compatible(f.ty(*v), f.ty(w)) => fwd.set(*v, w),
                        Some(_) => {}
                        // The first load: later loads of s are this value.
                        None => {
                            known.insert(st, *v);
                        }
                    }
                }
            }
            Stmt::Store(st, v, _) => {
                let v2 = fwd.resolve(*v);
                *v = v2;
                // store s, w where s already holds w: a no-op for every lane.
                if known.get(st) == Some(&v2) {
                    continue;
                }
                known.insert(*st, v2);
            }
            Stmt::If {
                then, otherwise, ..
            } => {
                let mut k_then = known.clone();
                let mut k_else = known.clone();
                walk(f, then, &mut k_then, fwd);
                walk(f, otherwise, &mut k_else, fwd);
                // Keep what both paths agree on (such a value is defined before the `if`).
                known.retain(|st, v| k_then.get(st) == Some(v) && k_else.get(st) == Some(v));
                for (st, v) in &k_then {
                    if k_else.get(st) == Some(v) {
                        known.insert(*st, *v);
                    }
                }
            }
            Stmt::Loop { header, body, .. } => {
                let mut stored = stored_storages(header);
                stored.extend(stored_storages(body));
                for st in &stored {
                    known.remove(st);
                }
                // Header and body are walked from the same entry state: nothing defined in
                // the header is forwarded into the body, and nothing defined inside the loop
                // is used after it (scopes stay as the front end made them).
                walk(f, header, &mut known.clone(), fwd);
                walk(f, body, &mut known.clone(), fwd);
            }
        }
        out.push(s);
    }
    *b = out;
}
