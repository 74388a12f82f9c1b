//! Walkers over the IR: operands, statements in program order, use counts, forwarding,
//! bottom-up rebuilding, cloning. Codegen, the verifier, renumbering and the optimizer's
//! passes all walk the IR through these.

use super::{Block, Function, Inst, Stmt, Storage, Value};
use smallvec::SmallVec;
use std::collections::HashMap;

/// The values an instruction reads.
pub fn operands(inst: &Inst) -> SmallVec<[Value; 4]> {
    match inst {
        Inst::Const(_) | Inst::Load(_) | Inst::Param(_) => SmallVec::new(),
        Inst::Op(_, args) => args.iter().copied().collect(),
        Inst::Swizzle(a, _) => smallvec::smallvec![*a],
        Inst::Construct(args) => args.iter().copied().collect(),
        Inst::Texture(_, uv, w) => smallvec::smallvec![*uv, *w],
    }
}

/// Rewrites every operand of `inst` through `f`.
pub fn map_operands(inst: &mut Inst, mut f: impl FnMut(Value) -> Value) {
    match inst {
        Inst::Const(_) | Inst::Load(_) | Inst::Param(_) => {}
        Inst::Op(_, args) => args.iter_mut().for_each(|a| *a = f(*a)),
        Inst::Swizzle(a, _) => *a = f(*a),
        Inst::Construct(args) => args.iter_mut().for_each(|a| *a = f(*a)),
        Inst::Texture(_, uv, w) => {
            *uv = f(*uv);
            *w = f(*w);
        }
    }
}

/// Calls `f` on every statement of `b`, recursively, in program order.
pub fn for_each_stmt(b: &Block, f: &mut impl FnMut(&Stmt)) {
    for s in b {
        f(s);
        match s {
            Stmt::If {
                then, otherwise, ..
            } => {
                for_each_stmt(then, f);
                for_each_stmt(otherwise, f);
            }
            Stmt::Loop { header, body, .. } => {
                for_each_stmt(header, f);
                for_each_stmt(body, f);
            }
            _ => {}
        }
    }
}

/// Calls `f` on every statement of `b`, recursively, allowing changes in place.
pub fn for_each_stmt_mut(b: &mut Block, f: &mut impl FnMut(&mut Stmt)) {
    for s in b {
        f(s);
        match s {
            Stmt::If {
                then, otherwise, ..
            } => {
                for_each_stmt_mut(then, f);
                for_each_stmt_mut(otherwise, f);
            }
            Stmt::Loop { header, body, .. } => {
                for_each_stmt_mut(header, f);
                for_each_stmt_mut(body, f);
            }
            _ => {}
        }
    }
}

/// The values defined in `b` (recursively), in program order.
pub fn defined_values(b: &Block) -> Vec<Value> {
    let mut out = Vec::new();
    for_each_stmt(b, &mut |s| {
        if let Stmt::Def(v) = s {
            out.push(*v);
        }
    });
    out
}

/// How often each value is used by a defined instruction, a store or a condition.
pub fn use_counts(f: &Function) -> Vec<u32> {
    let mut uses = vec![0u32; f.values.len()];
    for_each_stmt(&f.body, &mut |s| match s {
        Stmt::Def(v) => {
            for a in operands(&f.value(*v).inst) {
                uses[a.0 as usize] += 1;
            }
        }
        Stmt::Store(_, v, _) => uses[v.0 as usize] += 1,
        Stmt::If { cond, .. } | Stmt::Loop { cond, .. } => uses[cond.0 as usize] += 1,
    });
    uses
}

/// True if `b` stores to anything (recursively).
pub fn has_store(b: &Block) -> bool {
    let mut any = false;
    for_each_stmt(b, &mut |s| any |= matches!(s, Stmt::Store(..)));
    any
}

/// Rebuilds `b` bottom up: the blocks nested in each `if` and loop are rebuilt first, then
/// `rewrite` gets the statement and pushes what replaces it onto `out`, the block built so far
/// (so a rewrite may look back into it, or move definitions before the statement).
pub fn rebuild(
    f: &mut Function,
    b: Block,
    rewrite: &mut impl FnMut(&mut Function, Stmt, &mut Block),
) -> Block {
    let mut out = Vec::with_capacity(b.len());
    for s in b {
        let s = match s {
            Stmt::If {
                cond,
                then,
                otherwise,
            } => Stmt::If {
                cond,
                then: rebuild(f, then, rewrite),
                otherwise: rebuild(f, otherwise, rewrite),
            },
            Stmt::Loop {
                max,
                header,
                cond,
                body,
            } => Stmt::Loop {
                max,
                header: rebuild(f, header, rewrite),
                cond,
                body: rebuild(f, body, rewrite),
            },
            s => s,
        };
        rewrite(f, s, &mut out);
    }
    out
}

/// The storages `b` stores to (recursively).
pub fn stored_storages(b: &Block) -> Vec<Storage> {
    let mut out = Vec::new();
    for_each_stmt(b, &mut |s| {
        if let Stmt::Store(st, _, _) = s {
            if !out.contains(st) {
                out.push(*st);
            }
        }
    });
    out
}

/// A value-to-value forwarding table: `resolve(v)` follows chains of replacements.
#[derive(Debug, Clone)]
pub struct Forward {
    to: Vec<Value>,
    changed: bool,
}

impl Forward {
    /// No replacement yet, for a function of `n` values.
    pub fn new(n: usize) -> Forward {
        Forward {
            to: (0..n as u32).map(Value).collect(),
            changed: false,
        }
    }
    /// Uses of `from` become uses of `to`.
    pub fn set(&mut self, from: Value, to: Value) {
        let to = self.resolve(to);
        if to != from {
            self.to[from.0 as usize] = to;
            self.changed = true;
        }
    }
    /// What `v` stands for now.
    pub fn resolve(&self, mut v: Value) -> Value {
        while let Some(&next) = self.to.get(v.0 as usize) {
            if next == v {
                break;
            }
            v = next;
        }
        v
    }
    /// True once any replacement was recorded.
    pub fn changed(&self) -> bool {
        self.changed
    }
    /// Rewrites every use in `f` (instructions, stores, conditions). The definitions of
    /// replaced values stay; dead-code elimination removes them.
    pub fn apply(&self, f: &mut Function) {
        if !self.changed {
            return;
        }
        for vd in &mut f.values {
            map_operands(&mut vd.inst, |a| self.resolve(a));
        }
        for_each_stmt_mut(&mut f.body, &mut |s| match s {
            Stmt::Store(_, v, _) => *v = self.resolve(*v),
            Stmt::If { cond, .. } | Stmt::Loop { cond, .. } => *cond = self.resolve(*cond),
            Stmt::Def(_) => {}
        });
    }
}

/// Copies `b` with fresh values for everything it defines (for unrolling). Operands defined
/// outside `b` are kept; `map` carries the renaming and may be pre-seeded.
pub fn clone_block(f: &mut Function, b: &Block, map: &mut HashMap<Value, Value>) -> Block {
    let mut out = Vec::with_capacity(b.len());
    for s in b {
        out.push(match s {
            Stmt::Def(v) => {
                let mut data = f.value(*v).clone();
                map_operands(&mut data.inst, |a| *map.get(&a).unwrap_or(&a));
                let nv = f.add_value_of(data.ty, data.inst, data.shader);
                map.insert(*v, nv);
                Stmt::Def(nv)
            }
            Stmt::Store(st, v, o) => Stmt::Store(*st, *map.get(v).unwrap_or(v), *o),
            Stmt::If {
                cond,
                then,
                otherwise,
            } => {
                let cond = *map.get(cond).unwrap_or(cond);
                let then = clone_block(f, then, map);
                let otherwise = clone_block(f, otherwise, map);
                Stmt::If {
                    cond,
                    then,
                    otherwise,
                }
            }
            Stmt::Loop {
                max,
                header,
                cond,
                body,
            } => {
                let header = clone_block(f, header, map);
                let cond = *map.get(cond).unwrap_or(cond);
                let body = clone_block(f, body, map);
                Stmt::Loop {
                    max: *max,
                    header,
                    cond,
                    body,
                }
            }
        });
    }
    out
}

/// The constant components of `v`, if it is a constant.
pub fn const_of(f: &Function, v: Value) -> Option<&[f32]> {
    match &f.value(v).inst {
        Inst::Const(c) => Some(c),
        _ => None,
    }
}

/// True if `v` is a constant whose every component has the bits of `x`.
pub fn is_const_bits(f: &Function, v: Value, x: f32) -> bool {
    const_of(f, v).is_some_and(|c| !c.is_empty() && c.iter().all(|k| k.to_bits() == x.to_bits()))
}

/// Inserts `Def(new)` just before the statement `Def(before)`, wherever it is.
pub fn insert_before(b: &mut Block, before: Value, new: Value) -> bool {
    for i in 0..b.len() {
        let found = match &mut b[i] {
            Stmt::Def(v) if *v == before => {
                b.insert(i, Stmt::Def(new));
                return true;
            }
            Stmt::If {
                then, otherwise, ..
            } => insert_before(then, before, new) || insert_before(otherwise, before, new),
            Stmt::Loop { header, body, .. } => {
                insert_before(header, before, new) || insert_before(body, before, new)
            }
            _ => false,
        };
        if found {
            return true;
        }
    }
    false
}

/// Which values are *uniform*: computed from constants and run-time parameters alone (no
/// field, variable, texture, and no op for which `varying(op)` holds), so every lane of a run
/// has the same value. The arena must be in definition order (as `compact` leaves it).
pub fn uniform_values_where(f: &Function, varying: impl Fn(super::Opcode) -> bool) -> Vec<bool> {
    let mut uniform = vec![false; f.values.len()];
    for (i, d) in f.values.iter().enumerate() {
        let from_uniform = |args: &[Value]| {
            args.iter()
                .all(|a| uniform.get(a.0 as usize) == Some(&true))
        };
        uniform[i] = match &d.inst {
            Inst::Const(_) | Inst::Param(_) => true,
            Inst::Op(op, args) => !varying(*op) && from_uniform(args),
            Inst::Swizzle(a, _) => from_uniform(&[*a]),
            Inst::Construct(args) => from_uniform(args),
            Inst::Load(_) | Inst::Texture(..) => false,
        };
    }
    uniform
}
