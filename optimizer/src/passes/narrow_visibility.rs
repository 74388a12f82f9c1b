//! Shadow rays only where their answer matters: `visible()` is asked only for the lanes whose
//! lit branch would change something.

use crate::walk::{pure_branch, rebuild, use_counts};
use crate::PassContext;
use poxel_compiler::ir::{Block, Function, Inst, Opcode, ShaderId, Stmt, Value};
use poxel_compiler::types::Type;
use smallvec::smallvec;

/// The most definitions a lit branch may hold (they then run for every lane, lit or not).
pub const MAX_LIT_DEFS: usize = 16;

/// Rewrites `v = visible(p, l, d); …; if v { T }` — `v` used by nothing else, `T` pure
/// definitions and stores (no service, no texture, no nested control, each storage stored
/// once and not loaded after its store, no boolean storage) — into
///
/// ```text
/// T's definitions
/// changed = y1 ≠bits load s1 or … or yk ≠bits load sk      (T stores yi to si)
/// if changed { v = visible(p, l, d); if v { T's stores } }
/// ```
///
/// where `a ≠bits b` is `a != b or 1/a != 1/b`, component by component: true for NaN, and for
/// `+0` against `−0` (their reciprocals are `+∞` and `−∞`), so false only when `a` and `b` have
/// the same bits. Back-facing light samples (`max(dot(N, L), 0) = 0`) and black ones (`Cl = 0`)
/// then trace no shadow ray.
///
/// Exact: a lane whose stores would all write the bits already there ends the same whether
/// or not it is lit, so it need not ask; every other lane asks `visible` with the same inputs
/// as before (services are pure). Only with [`crate::Facts::costly_visibility`]: the test costs
/// a few ops per stored component, much less than a ray but more than the test host's
/// `visible`.
pub fn narrow_visibility(f: &mut Function, cx: &PassContext) {
    if !(cx.specialize && cx.facts.costly_visibility) {
        return;
    }
    let uses = use_counts(f);
    let body = std::mem::take(&mut f.body);
    f.body = rebuild(f, body, &mut |f, s, out| match s {
        Stmt::If {
            cond,
            then,
            otherwise,
        } if otherwise.is_empty()
            && uses[cond.0 as usize] == 1
            && matches!(f.value(cond).inst, Inst::Op(Opcode::Visible, _))
            && lit_branch(f, &then) =>
        {
            match out.iter().position(|s| *s == Stmt::Def(cond)) {
                Some(at) => {
                    let visible = out.remove(at);
                    narrow(f, visible, cond, then, out);
                }
                None => out.push(Stmt::If {
                    cond,
                    then,
                    otherwise,
                }),
            }
        }
        s => out.push(s),
    });
}

/// True if `b` is a branch [`narrow_visibility`] may split into its definitions and stores:
/// pure, storing something, each storage once.
fn lit_branch(f: &Function, b: &Block) -> bool {
    pure_branch(f, b).is_some_and(|(defs, stored)| {
        let once = stored
            .iter()
            .enumerate()
            .all(|(i, s)| !stored[..i].contains(s));
        !stored.is_empty() && once && defs <= MAX_LIT_DEFS
    })
}

fn narrow(f: &mut Function, visible: Stmt, vis: Value, lit: Block, out: &mut Block) {
    let origin = f.value(vis).shader;
    let mut stores = Block::new();
    for s in lit {
        match s {
            Stmt::Def(_) => out.push(s),
            store => stores.push(store),
        }
    }
    let one = def(f, out, Type::Float, Inst::Const(smallvec![1.0]), origin);
    let mut changed: Option<Value> = None;
    for s in &stores {
        let Stmt::Store(st, y, _) = *s else {
            continue;
        };
        let old = def(f, out, f.storage_ty(st), Inst::Load(st), origin);
        for c in 0..f.ty(y).width() as u8 {
            let (new, before) = (component(f, out, y, c), component(f, out, old, c));
            let differs = differs_bitwise(f, out, new, before, one, origin);
            changed = Some(match changed {
                None => differs,
                Some(before) => op(f, out, Type::Bool, Opcode::Or, &[before, differs], origin),
            });
        }
    }
    let Some(changed) = changed else {
        // Unreachable for a lit branch (it stores something); keep the original form.
        out.push(visible);
        out.push(Stmt::If {
            cond: vis,
            then: stores,
            otherwise: Vec::new(),
        });
        return;
    };
    out.push(Stmt::If {
        cond: changed,
        then: vec![
            visible,
            Stmt::If {
                cond: vis,
                then: stores,
                otherwise: Vec::new(),
            },
        ],
        otherwise: Vec::new(),
    });
}

/// `a != b or 1/a != 1/b`: false exactly when the two floats have the same bits.
fn differs_bitwise(
    f: &mut Function,
    out: &mut Block,
    a: Value,
    b: Value,
    one: Value,
    origin: Option<ShaderId>,
) -> Value {
    let ne = op(f, out, Type::Bool, Opcode::Ne, &[a, b], origin);
    let ra = op(f, out, Type::Float, Opcode::Div, &[one, a], origin);
    let rb = op(f, out, Type::Float, Opcode::Div, &[one, b], origin);
    let signs = op(f, out, Type::Bool, Opcode::Ne, &[ra, rb], origin);
    op(f, out, Type::Bool, Opcode::Or, &[ne, signs], origin)
}

/// Component `c` of `v` as a float (`v` itself when it is a scalar).
fn component(f: &mut Function, out: &mut Block, v: Value, c: u8) -> Value {
    if f.ty(v).width() == 1 {
        return v;
    }
    let origin = f.value(v).shader;
    def(f, out, Type::Float, Inst::Swizzle(v, smallvec![c]), origin)
}

fn op(
    f: &mut Function,
    out: &mut Block,
    ty: Type,
    opcode: Opcode,
    args: &[Value],
    origin: Option<ShaderId>,
) -> Value {
    def(
        f,
        out,
        ty,
        Inst::Op(opcode, args.iter().copied().collect()),
        origin,
    )
}

fn def(f: &mut Function, out: &mut Block, ty: Type, inst: Inst, origin: Option<ShaderId>) -> Value {
    let v = f.add_value_of(ty, inst, origin);
    out.push(Stmt::Def(v));
    v
}
