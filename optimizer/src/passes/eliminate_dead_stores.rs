//! Dead store and dead field elimination: writes no one reads are removed.

use crate::PassContext;
use poxel_compiler::ir::{Block, Function, Inst, Stmt, Storage};
use std::collections::HashSet;

/// Storages whose current value may still be read.
type Live = HashSet<Storage>;

/// Removes every store whose value is overwritten before any read on every path, or never
/// read again and not an output: variables are never outputs; fields are outputs unless
/// `Facts::outputs` (a scene fact, used from `-O2` on) names the fields the caller reads.
///
/// Exact: a removed store has no observer. A shader all of whose writes go is a redundant
/// shader of the paper; the driver counts it (`stats::working_shaders`).
pub fn eliminate_dead_stores(f: &mut Function, cx: &PassContext) {
    let mut live_out = Live::new();
    for (i, fd) in f.fields.iter().enumerate() {
        let output = match &cx.facts.outputs {
            Some(names) if cx.specialize => names.contains(&fd.name),
            _ => true,
        };
        if output {
            live_out.insert(Storage::Field(poxel_compiler::ir::FieldId(i as u32)));
        }
    }
    let mut body = std::mem::take(&mut f.body);
    transfer(f, &mut body, live_out, true);
    f.body = body;
}

/// Walks `b` backwards from `live` (what is live after it) and returns what is live before
/// it; when `apply`, removes dead stores on the way.
fn transfer(f: &Function, b: &mut Block, mut live: Live, apply: bool) -> Live {
    let mut keep = vec![true; b.len()];
    for i in (0..b.len()).rev() {
        match &mut b[i] {
            Stmt::Def(v) => {
                if let Inst::Load(st) = f.value(*v).inst {
                    live.insert(st);
                }
            }
            Stmt::Store(st, _, _) => {
                if !live.remove(st) && apply {
                    keep[i] = false;
                }
            }
            Stmt::If {
                then, otherwise, ..
            } => {
                let a = transfer(f, then, live.clone(), apply);
                let b2 = transfer(f, otherwise, live, apply);
                live = a.union(&b2).copied().collect();
            }
            Stmt::Loop { header, body, .. } => {
                // Live before the header: H = header(after ∪ body(H)); iterate to the fixpoint.
                let after = live.clone();
                let mut h = after.clone();
                loop {
                    let mut tb = body.clone();
                    let into_header = transfer(f, &mut tb, h.clone(), false);
                    let mut th = header.clone();
                    let next = transfer(f, &mut th, &after | &into_header, false);
                    let next: Live = &next | &h;
                    if next == h {
                        break;
                    }
                    h = next;
                }
                if apply {
                    let into_header = transfer(f, body, h.clone(), true);
                    transfer(f, header, &after | &into_header, true);
                }
                live = h;
            }
        }
    }
    if apply {
        let mut it = keep.iter();
        b.retain(|_| *it.next().unwrap());
    }
    live
}
