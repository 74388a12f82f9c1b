//! If-conversion: a small `if` of pure code becomes straight-line code and selects.

use crate::walk::{pure_branch, rebuild};
use crate::PassContext;
use poxel_compiler::ir::{Block, Function, Inst, Opcode, ShaderId, Stmt, Storage, Value};
use smallvec::smallvec;

/// The most definitions an `if` may hold to be converted (its code then runs for every lane,
/// also when no lane would have entered it).
pub const MAX_CONVERTED_DEFS: usize = 8;

/// Replaces `if c { T } else { E }` whose branches are only pure definitions and stores (no
/// host service, no texture, no nested control, no load after a store of the same storage,
/// no boolean storage) by T's and E's definitions followed by, for every stored storage `s`,
/// `store s, sel(c, value T leaves in s, value E leaves in s)` (the old value where a side does
/// not store `s`). Saves the `if`/`endif` pair and the masked stores.
///
/// Exact: pure operations give every lane the value it would have computed inside the branch;
/// `sel` picks per lane exactly the store the lane would have executed.
pub fn convert_ifs(f: &mut Function, _cx: &PassContext) {
    let body = std::mem::take(&mut f.body);
    f.body = rebuild(f, body, &mut |f, s, out| match s {
        Stmt::If {
            cond,
            then,
            otherwise,
        } if convertible(f, &then) && convertible(f, &otherwise) => {
            convert(f, cond, then, otherwise, out)
        }
        s => out.push(s),
    });
}

fn convertible(f: &Function, b: &Block) -> bool {
    pure_branch(f, b).is_some_and(|(defs, _)| defs <= MAX_CONVERTED_DEFS)
}

/// The value each storage holds at the end of `b` and the shader instance of that last store,
/// in order of first store.
fn final_stores(b: &Block) -> Vec<(Storage, Value, Option<ShaderId>)> {
    let mut out: Vec<(Storage, Value, Option<ShaderId>)> = Vec::new();
    for s in b {
        if let Stmt::Store(st, v, o) = s {
            match out.iter_mut().find(|x| x.0 == *st) {
                Some(e) => (e.1, e.2) = (*v, *o),
                None => out.push((*st, *v, *o)),
            }
        }
    }
    out
}

fn convert(f: &mut Function, cond: Value, then: Block, otherwise: Block, out: &mut Block) {
    let (t, e) = (final_stores(&then), final_stores(&otherwise));
    let mut storages: Vec<Storage> = t.iter().map(|x| x.0).collect();
    for (s, ..) in &e {
        if !storages.contains(s) {
            storages.push(*s);
        }
    }
    // The old values first, before any definition of the branches could be reordered past
    // a store (there are none yet: all stores come last).
    let mut old = Vec::new();
    for s in &storages {
        let needs_old = !t.iter().any(|x| x.0 == *s) || !e.iter().any(|x| x.0 == *s);
        if needs_old {
            let v = f.add_value(f.storage_ty(*s), Inst::Load(*s));
            out.push(Stmt::Def(v));
            old.push((*s, v));
        }
    }
    for s in then.iter().chain(&otherwise) {
        if let Stmt::Def(v) = s {
            out.push(Stmt::Def(*v));
        }
    }
    for s in storages {
        let pick = |side: &[(Storage, Value, Option<ShaderId>)]| {
            side.iter()
                .find(|x| x.0 == s)
                .map(|x| x.1)
                .or_else(|| old.iter().find(|x| x.0 == s).map(|x| x.1))
                .expect("an old value was loaded")
        };
        // The converted store does the work of the branches' last stores.
        let origin = t.iter().chain(&e).find(|x| x.0 == s).and_then(|x| x.2);
        let (a, b) = (pick(&t), pick(&e));
        let v = if a == b {
            a
        } else {
            let sel = f.add_value_of(
                f.storage_ty(s),
                Inst::Op(Opcode::Select, smallvec![cond, a, b]),
                origin,
            );
            out.push(Stmt::Def(sel));
            sel
        };
        out.push(Stmt::Store(s, v, origin));
    }
}
