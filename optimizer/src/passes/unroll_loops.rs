//! Unrolling of loops whose trip count is a compile-time constant (the light loop once the
//! number of lights is known).

use crate::eval::{eval_op, truth, Comps};
use crate::walk::{clone_block, stored_storages};
use crate::PassContext;
use poxel_compiler::ir::{Block, Function, Inst, Stmt, Storage, Value};
use std::collections::HashMap;

/// The most iterations a loop is unrolled to.
pub const MAX_TRIPS: u32 = 16;
/// The most statements an unrolled loop may grow to.
pub const MAX_UNROLLED_SIZE: usize = 2000;

/// Replaces a loop whose condition follows from constants alone (a counter stored before the
/// loop and stepped by constants) by `trips` copies of header and body, then the header once
/// more (its last, failing run).
///
/// Exact: the trip count is computed with the VM's semantics and is the same in every lane,
/// so the copies run exactly what the loop ran, in the same order. The bound `max` is
/// honoured (`trips ≤ max`).
pub fn unroll_loops(f: &mut Function, _cx: &PassContext) {
    let body = std::mem::take(&mut f.body);
    f.body = walk(f, body);
}

/// Constant contents of storages, from straight-line stores of constants.
type Env = HashMap<Storage, Comps>;

fn walk(f: &mut Function, b: Block) -> Block {
    let mut env = Env::new();
    let mut out = Vec::with_capacity(b.len());
    for s in b {
        match s {
            Stmt::Store(st, v, o) => {
                match &f.value(v).inst {
                    Inst::Const(c) => env.insert(st, c.clone()),
                    _ => env.remove(&st),
                };
                out.push(Stmt::Store(st, v, o));
            }
            Stmt::Def(v) => out.push(Stmt::Def(v)),
            Stmt::If {
                cond,
                then,
                otherwise,
            } => {
                for st in stored_storages(&then)
                    .into_iter()
                    .chain(stored_storages(&otherwise))
                {
                    env.remove(&st);
                }
                let then = walk(f, then);
                let otherwise = walk(f, otherwise);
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
                let header = walk(f, header);
                let body = walk(f, body);
                let stored: Vec<Storage> = stored_storages(&header)
                    .into_iter()
                    .chain(stored_storages(&body))
                    .collect();
                let size = crate::stats::block_size(&header) + crate::stats::block_size(&body);
                match trip_count(f, &env, max, &header, cond, &body) {
                    Some(trips) if (trips as usize + 1) * size <= MAX_UNROLLED_SIZE => {
                        for _ in 0..trips {
                            let mut map = HashMap::new();
                            out.extend(clone_block(f, &header, &mut map));
                            out.extend(clone_block(f, &body, &mut map));
                        }
                        // The last run of the header (the one that fails) defines values
                        // only; keep it so stores in a header, if any, still happen.
                        out.extend(header);
                    }
                    _ => {
                        out.push(Stmt::Loop {
                            max,
                            header,
                            cond,
                            body,
                        });
                    }
                }
                // Forget what the loop stored (its values are not tracked here).
                for st in &stored {
                    env.remove(st);
                }
            }
        }
    }
    out
}

/// Simulates the loop on constants: the number of body runs, if the condition is known at
/// every test and the loop ends within `MAX_TRIPS`.
fn trip_count(
    f: &Function,
    env: &Env,
    max: u32,
    header: &Block,
    cond: Value,
    body: &Block,
) -> Option<u32> {
    let mut env = env.clone();
    let mut trips = 0;
    loop {
        let mut vals: HashMap<Value, Comps> = HashMap::new();
        run(f, header, &mut env, &mut vals)?;
        let c = vals
            .get(&cond)
            .cloned()
            .or_else(|| match &f.value(cond).inst {
                Inst::Const(c) => Some(c.clone()),
                _ => None,
            })?;
        if !truth(c[0]) || trips == max {
            return Some(trips);
        }
        if trips == MAX_TRIPS {
            return None;
        }
        run(f, body, &mut env, &mut vals)?;
        trips += 1;
    }
}

/// Evaluates what can be evaluated of a straight-line block; `None` if it has control flow
/// that stores (the simulation would need per-lane state).
fn run(f: &Function, b: &Block, env: &mut Env, vals: &mut HashMap<Value, Comps>) -> Option<()> {
    for s in b {
        match s {
            Stmt::Def(v) => {
                let known = |a: Value, vals: &HashMap<Value, Comps>| -> Option<Comps> {
                    vals.get(&a).cloned().or_else(|| match &f.value(a).inst {
                        Inst::Const(c) => Some(c.clone()),
                        _ => None,
                    })
                };
                let r = match &f.value(*v).inst {
                    Inst::Const(c) => Some(c.clone()),
                    Inst::Load(st) => env.get(st).cloned(),
                    Inst::Op(op, args) => {
                        let a: Option<Vec<Comps>> = args.iter().map(|a| known(*a, vals)).collect();
                        a.and_then(|a| {
                            let refs: Vec<&[f32]> = a.iter().map(|x| x.as_slice()).collect();
                            eval_op(*op, &refs, f.ty(*v).width())
                        })
                    }
                    Inst::Swizzle(a, comps) => known(*a, vals)
                        .and_then(|c| comps.iter().map(|&i| c.get(i as usize).copied()).collect()),
                    Inst::Construct(parts) => {
                        let p: Option<Vec<Comps>> = parts.iter().map(|a| known(*a, vals)).collect();
                        p.map(|p| p.concat().into_iter().collect())
                    }
                    // Unknown until run time (`specialize_params` binds it first at -O2).
                    Inst::Texture(..) | Inst::Param(_) => None,
                };
                if let Some(r) = r {
                    vals.insert(*v, r);
                }
            }
            Stmt::Store(st, v, _) => {
                match vals.get(v).cloned().or_else(|| match &f.value(*v).inst {
                    Inst::Const(c) => Some(c.clone()),
                    _ => None,
                }) {
                    Some(c) => env.insert(*st, c),
                    None => env.remove(st),
                };
            }
            Stmt::If {
                then, otherwise, ..
            } => {
                for st in stored_storages(then)
                    .into_iter()
                    .chain(stored_storages(otherwise))
                {
                    env.remove(&st);
                }
            }
            Stmt::Loop { header, body, .. } => {
                for st in stored_storages(header)
                    .into_iter()
                    .chain(stored_storages(body))
                {
                    env.remove(&st);
                }
            }
        }
    }
    Some(())
}
