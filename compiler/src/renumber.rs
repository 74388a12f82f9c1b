//! Renumbers a function's values in the order their definitions appear and drops values no
//! statement defines, so the arena order is the text order (the printer/parser round-trip
//! relies on it).

use crate::ir::{Block, Function, Inst, Stmt, Value, ValueData};

/// Renumbers `f` in place.
pub fn renumber(f: &mut Function) {
    let mut map = vec![u32::MAX; f.values.len()];
    let mut order = Vec::with_capacity(f.values.len());
    collect(&f.body, &mut map, &mut order);
    let remap = |v: Value, map: &[u32]| -> Value {
        let n = map.get(v.0 as usize).copied().unwrap_or(u32::MAX);
        debug_assert!(n != u32::MAX, "value v{} used but never defined", v.0);
        Value(if n == u32::MAX { 0 } else { n })
    };
    let mut values = Vec::with_capacity(order.len());
    for old in order {
        let d = &f.values[old as usize];
        let inst = match &d.inst {
            Inst::Const(c) => Inst::Const(c.clone()),
            Inst::Load(s) => Inst::Load(*s),
            Inst::Op(op, args) => Inst::Op(*op, args.iter().map(|a| remap(*a, &map)).collect()),
            Inst::Swizzle(a, c) => Inst::Swizzle(remap(*a, &map), c.clone()),
            Inst::Construct(args) => {
                Inst::Construct(args.iter().map(|a| remap(*a, &map)).collect())
            }
            Inst::Texture(t, uv, w) => Inst::Texture(*t, remap(*uv, &map), remap(*w, &map)),
        };
        values.push(ValueData {
            ty: d.ty,
            inst,
            shader: d.shader,
        });
    }
    let mut body = std::mem::take(&mut f.body);
    rewrite(&mut body, &|v| remap(v, &map));
    f.body = body;
    f.values = values;
}

fn collect(b: &Block, map: &mut [u32], order: &mut Vec<u32>) {
    for s in b {
        match s {
            Stmt::Def(v) => {
                map[v.0 as usize] = order.len() as u32;
                order.push(v.0);
            }
            Stmt::Store(..) => {}
            Stmt::If {
                then, otherwise, ..
            } => {
                collect(then, map, order);
                collect(otherwise, map, order);
            }
            Stmt::Loop { header, body, .. } => {
                collect(header, map, order);
                collect(body, map, order);
            }
        }
    }
}

fn rewrite(b: &mut Block, f: &dyn Fn(Value) -> Value) {
    for s in b {
        match s {
            Stmt::Def(v) => *v = f(*v),
            Stmt::Store(_, v, _) => *v = f(*v),
            Stmt::If {
                cond,
                then,
                otherwise,
            } => {
                *cond = f(*cond);
                rewrite(then, f);
                rewrite(otherwise, f);
            }
            Stmt::Loop {
                header, cond, body, ..
            } => {
                rewrite(header, f);
                *cond = f(*cond);
                rewrite(body, f);
            }
        }
    }
}
