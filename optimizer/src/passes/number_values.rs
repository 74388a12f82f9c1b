//! Value numbering: an instruction computed again with the same operands reuses the first.

use crate::walk::{is_service, map_operands, Forward};
use crate::PassContext;
use poxel_compiler::ir::{Block, Function, Inst, Opcode, Stmt, Value};
use smallvec::SmallVec;
use std::collections::HashMap;

/// The identity of a pure computation: what it does, on which values, at which width.
#[derive(Clone, PartialEq, Eq, Hash)]
enum Key {
    /// Constants by bits (so NaNs and ±0 are told apart).
    Const(SmallVec<[u32; 4]>, usize, bool),
    Op(Opcode, SmallVec<[Value; 3]>, usize),
    Swizzle(Value, SmallVec<[u8; 4]>, usize),
    Construct(SmallVec<[Value; 4]>, usize),
    Texture(u16, Value, Value),
    Param(u32),
}

/// Opcodes whose operands may be swapped: `a + b == b + a`, `a * b == b * a` (IEEE, up to
/// the payload of a NaN), and the symmetric mask and equality tests. Not `min`/`max`
/// (minNum(+0, −0) depends on the order).
fn commutative(op: Opcode) -> bool {
    use Opcode as O;
    matches!(
        op,
        O::Add | O::Mul | O::And | O::Or | O::Xor | O::Eq | O::Ne
    )
}

fn key(f: &Function, v: Value) -> Option<Key> {
    let width = f.ty(v).width();
    Some(match &f.value(v).inst {
        Inst::Const(c) => Key::Const(
            c.iter().map(|x| x.to_bits()).collect(),
            width,
            f.ty(v) == poxel_compiler::types::Type::Bool,
        ),
        Inst::Load(_) => return None, // memory: `forward_stores` handles loads
        // A parameter is uniform over the run: two reads are one value.
        Inst::Param(p) => Key::Param(p.0),
        Inst::Op(op, _) if is_service(*op) => return None,
        Inst::Op(op, args) => {
            let mut args = args.clone();
            if commutative(*op) && args.len() == 2 && args[1] < args[0] {
                args.swap(0, 1);
            }
            Key::Op(*op, args, width)
        }
        Inst::Swizzle(a, c) => Key::Swizzle(*a, c.clone(), width),
        Inst::Construct(a) => Key::Construct(a.clone(), width),
        // Texture lookups are pure: the same texture, uv and width give the same texel.
        Inst::Texture(t, uv, w) => Key::Texture(*t, *uv, *w),
    })
}

/// Replaces each pure instruction that repeats an earlier one in an enclosing scope (same
/// opcode, same operand values, same width) by that earlier value. Exact: pure operations
/// are deterministic. Host services other than `texture` are never merged (two shadow rays
/// or two traced rays may be sampled differently).
pub fn number_values(f: &mut Function, _cx: &PassContext) {
    let mut fwd = Forward::new(f.values.len());
    let mut scopes: Vec<HashMap<Key, Value>> = vec![HashMap::new()];
    let body = std::mem::take(&mut f.body);
    let body = walk(f, body, &mut scopes, &mut fwd);
    f.body = body;
    fwd.apply(f);
}

fn lookup(scopes: &[HashMap<Key, Value>], k: &Key) -> Option<Value> {
    scopes.iter().rev().find_map(|s| s.get(k).copied())
}

fn walk(
    f: &mut Function,
    b: Block,
    scopes: &mut Vec<HashMap<Key, Value>>,
    fwd: &mut Forward,
) -> Block {
    let mut out = Vec::with_capacity(b.len());
    for s in b {
        match s {
            Stmt::Def(v) => {
                map_operands(&mut f.values[v.0 as usize].inst, |a| fwd.resolve(a));
                if let Some(k) = key(f, v) {
                    if let Some(prev) = lookup(scopes, &k) {
                        fwd.set(v, prev);
                        continue;
                    }
                    scopes.last_mut().unwrap().insert(k, v);
                }
                out.push(Stmt::Def(v));
            }
            Stmt::If {
                cond,
                then,
                otherwise,
            } => {
                scopes.push(HashMap::new());
                let then = walk(f, then, scopes, fwd);
                scopes.pop();
                scopes.push(HashMap::new());
                let otherwise = walk(f, otherwise, scopes, fwd);
                scopes.pop();
                out.push(Stmt::If {
                    cond: fwd.resolve(cond),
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
                scopes.push(HashMap::new());
                let header = walk(f, header, scopes, fwd);
                scopes.pop();
                scopes.push(HashMap::new());
                let body = walk(f, body, scopes, fwd);
                scopes.pop();
                out.push(Stmt::Loop {
                    max,
                    header,
                    cond: fwd.resolve(cond),
                    body,
                });
            }
            Stmt::Store(st, v, o) => out.push(Stmt::Store(st, fwd.resolve(v), o)),
        }
    }
    out
}
