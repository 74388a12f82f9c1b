//! Canonical numbering. [`renumber`] numbers the values in the order their definitions appear
//! and drops values no statement defines; [`compact`] also drops the fields and variables
//! nothing loads or stores. The arena order is then the text order, which the printer/parser
//! round trip and the expected-output tests rely on.

use super::walk::{defined_values, for_each_stmt, for_each_stmt_mut, map_operands};
use super::{FieldId, Function, Inst, ParamId, Stmt, Storage, Value, ValueData, VarId};
use crate::types::Type;

/// Renumbers `f`'s values in definition order, dropping arena entries no statement defines.
pub fn renumber(f: &mut Function) {
    let order = defined_values(&f.body);
    let mut new_index = vec![u32::MAX; f.values.len()];
    for (i, v) in order.iter().enumerate() {
        new_index[v.0 as usize] = i as u32;
    }
    let remap = |v: Value| -> Value {
        let n = new_index.get(v.0 as usize).copied().unwrap_or(u32::MAX);
        debug_assert!(n != u32::MAX, "value v{} used but never defined", v.0);
        // An undefined value keeps its handle, so that the verifier reports it.
        Value(if n == u32::MAX { v.0 } else { n })
    };
    // Moved out of the old arena, not cloned: every defined value is taken once.
    let mut old = std::mem::take(&mut f.values);
    let taken = || ValueData {
        ty: Type::Bool,
        inst: Inst::Param(ParamId(u32::MAX)),
        shader: None,
    };
    let mut values = Vec::with_capacity(order.len());
    for v in &order {
        let mut d = std::mem::replace(&mut old[v.0 as usize], taken());
        map_operands(&mut d.inst, remap);
        values.push(d);
    }
    for_each_stmt_mut(&mut f.body, &mut |s| match s {
        Stmt::Def(v) | Stmt::Store(_, v, _) => *v = remap(*v),
        Stmt::If { cond, .. } | Stmt::Loop { cond, .. } => *cond = remap(*cond),
    });
    f.values = values;
}

/// [`renumber`]s `f` and drops the fields and variables nothing loads or stores (dead field
/// elimination), and the parameters nothing reads. The result prints canonically.
pub fn compact(f: &mut Function) {
    renumber(f);
    let mut field_used = vec![false; f.fields.len()];
    let mut var_used = vec![false; f.vars.len()];
    let mut param_used = vec![false; f.params.len()];
    for d in &f.values {
        if let Inst::Param(p) = d.inst {
            param_used[p.0 as usize] = true;
        }
    }
    let mut mark = |s: &Storage| match s {
        Storage::Field(x) => field_used[x.0 as usize] = true,
        Storage::Var(x) => var_used[x.0 as usize] = true,
    };
    for d in &f.values {
        if let Inst::Load(s) = &d.inst {
            mark(s);
        }
    }
    for_each_stmt(&f.body, &mut |s| {
        if let Stmt::Store(st, _, _) = s {
            mark(st)
        }
    });
    let field_map = dense_indices(&field_used);
    let var_map = dense_indices(&var_used);
    let remap_storage = |s: Storage| match s {
        Storage::Field(x) => Storage::Field(FieldId(field_map[x.0 as usize])),
        Storage::Var(x) => Storage::Var(VarId(var_map[x.0 as usize])),
    };
    let param_map = dense_indices(&param_used);
    for d in &mut f.values {
        match &mut d.inst {
            Inst::Load(s) => *s = remap_storage(*s),
            Inst::Param(p) => *p = ParamId(param_map[p.0 as usize]),
            _ => {}
        }
    }
    for_each_stmt_mut(&mut f.body, &mut |s| {
        if let Stmt::Store(st, _, _) = s {
            *st = remap_storage(*st);
        }
    });
    f.fields = keep_used(std::mem::take(&mut f.fields), &field_used);
    f.vars = keep_used(std::mem::take(&mut f.vars), &var_used);
    f.params = keep_used(std::mem::take(&mut f.params), &param_used);
}

/// For each entry, its index among the used ones (entries not used get the next one's).
fn dense_indices(used: &[bool]) -> Vec<u32> {
    let mut next = 0;
    used.iter()
        .map(|u| {
            let n = next;
            if *u {
                next += 1;
            }
            n
        })
        .collect()
}

fn keep_used<T>(items: Vec<T>, used: &[bool]) -> Vec<T> {
    items
        .into_iter()
        .zip(used)
        .filter(|(_, u)| **u)
        .map(|(d, _)| d)
        .collect()
}
