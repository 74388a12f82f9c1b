//! Exact algebraic identities: rewrites that hold bit for bit for every input.
//!
//! Each rule states its identity and its NaN/Inf/−0 policy. "Exact" means the same bits for
//! every input, except that the payload and sign of a NaN are not preserved (IEEE 754 leaves
//! them unspecified, and LLVM may commute operands in the VM itself): any NaN stands for any
//! NaN. Rules that IEEE does not allow are *not* here: `x + 0 → x` (fails for x = −0),
//! `0 * x → 0` (NaN, ±Inf, and −0 for negative x), `x - x → 0` (NaN, Inf), `x / x → 1`,
//! reassociation and contraction into FMA. Those live in `approximate` (-O3 only).

use crate::walk::{compatible, const_of, defined_values, is_const_bits, Forward};
use crate::PassContext;
use poxel_compiler::ir::{Function, Inst, Opcode, Value};
use poxel_compiler::types::Type;
use smallvec::smallvec;

/// What a rule does with a value.
enum Rewrite {
    /// Every use of the value becomes a use of this one.
    Forward(Value),
    /// The value is computed by this instruction instead.
    Replace(Inst),
}

/// Applies the identities below to every definition, in program order, until none fires.
pub fn simplify(f: &mut Function, _cx: &PassContext) {
    for _round in 0..4 {
        let mut fwd = Forward::new(f.values.len());
        let mut changed = false;
        for v in defined_values(&f.body) {
            // Earlier rewrites of this round must be visible to the rules.
            crate::walk::map_operands(&mut f.values[v.0 as usize].inst, |a| fwd.resolve(a));
            match rule(f, v) {
                Some(Rewrite::Forward(w)) if compatible(f.ty(v), f.ty(w)) => {
                    fwd.set(v, w);
                    changed = true;
                }
                Some(Rewrite::Replace(inst)) => {
                    f.values[v.0 as usize].inst = inst;
                    changed = true;
                }
                _ => {}
            }
        }
        fwd.apply(f);
        if !changed {
            break;
        }
    }
}

fn same_width(f: &Function, v: Value, w: Value) -> bool {
    f.ty(v).width() == f.ty(w).width()
}

fn op_of(f: &Function, v: Value) -> Option<(Opcode, &[Value])> {
    match &f.value(v).inst {
        Inst::Op(op, args) => Some((*op, args.as_slice())),
        _ => None,
    }
}

fn const_bool(f: &Function, v: Value) -> Option<bool> {
    if f.ty(v) != Type::Bool {
        return None;
    }
    const_of(f, v).map(|c| crate::eval::truth(c[0]))
}

/// `2^k` with `2^-k` a normal `f32`: dividing by it equals multiplying by its inverse.
fn exact_reciprocal(f: &Function, v: Value) -> Option<f32> {
    let c = const_of(f, v)?;
    let k = c[0];
    if !c.iter().all(|x| x.to_bits() == k.to_bits()) || !k.is_normal() {
        return None;
    }
    let bits = k.abs().to_bits();
    if bits & 0x007f_ffff != 0 {
        return None; // not a power of two
    }
    let inv = 1.0 / k;
    inv.is_normal().then_some(inv)
}

fn rule(f: &Function, v: Value) -> Option<Rewrite> {
    use Opcode as O;
    use Rewrite::*;
    let inst = &f.value(v).inst;
    match inst {
        Inst::Swizzle(a, comps) => {
            let a = *a;
            // swizzle(x, 0..n) == x when it keeps every component in order: a move only.
            if comps.len() == f.ty(a).width()
                && comps.iter().enumerate().all(|(i, &c)| c as usize == i)
            {
                return Some(Forward(a));
            }
            // swizzle(swizzle(x, p), q) == swizzle(x, p∘q): component moves compose.
            if let Inst::Swizzle(x, inner) = &f.value(a).inst {
                let composed: Option<smallvec::SmallVec<[u8; 4]>> = comps
                    .iter()
                    .map(|&c| inner.get(c as usize).copied())
                    .collect();
                return composed.map(|c| Replace(Inst::Swizzle(*x, c)));
            }
            // swizzle(construct(a, b, …), range of one operand) == that operand (or a
            // swizzle of it): moves only.
            if let Inst::Construct(parts) = &f.value(a).inst {
                let mut start = 0usize;
                for &p in parts {
                    let w = f.ty(p).width();
                    let inside = comps
                        .iter()
                        .all(|&c| (start..start + w).contains(&(c as usize)));
                    if inside {
                        let local: smallvec::SmallVec<[u8; 4]> =
                            comps.iter().map(|&c| c - start as u8).collect();
                        return Some(Replace(Inst::Swizzle(p, local)));
                    }
                    start += w;
                }
            }
            None
        }
        Inst::Construct(parts) => {
            // construct(swizzle(x,0), swizzle(x,1), …) == x: reassembling x moves nothing.
            let mut src = None;
            for (i, &p) in parts.iter().enumerate() {
                match &f.value(p).inst {
                    Inst::Swizzle(x, c) if c.len() == 1 && c[0] as usize == i => {
                        if src.is_some_and(|s| s != *x) {
                            return None;
                        }
                        src = Some(*x);
                    }
                    _ => return None,
                }
            }
            src.filter(|x| f.ty(*x).width() == parts.len()).map(Forward)
        }
        Inst::Op(op, args) => {
            let a = |i: usize| args[i];
            let keep = |x: Value| same_width(f, v, x).then_some(Forward(x));
            match (*op, args.len()) {
                // x + (-0) == x for every x: -0 + -0 = -0, +0 + -0 = +0, NaN stays NaN.
                (O::Add, 2) if is_const_bits(f, a(1), -0.0) => keep(a(0)),
                (O::Add, 2) if is_const_bits(f, a(0), -0.0) => keep(a(1)),
                // x - (+0) == x for every x (-0 - +0 = -0).
                (O::Sub, 2) if is_const_bits(f, a(1), 0.0) => keep(a(0)),
                // (-0) - x == -x for every x (-0 - +0 = -0 = -(+0); -0 - -0 = +0 = -(-0)).
                (O::Sub, 2) if is_const_bits(f, a(0), -0.0) && same_width(f, v, a(1)) => {
                    Some(Replace(Inst::Op(O::Neg, smallvec![a(1)])))
                }
                // x * 1 == x and 1 * x == x for every x, ±Inf, ±0 and NaN included.
                (O::Mul, 2) if is_const_bits(f, a(1), 1.0) => keep(a(0)),
                (O::Mul, 2) if is_const_bits(f, a(0), 1.0) => keep(a(1)),
                // x * -1 == -x for every x (the sign bit flips; -1 * NaN is a NaN).
                (O::Mul, 2) if is_const_bits(f, a(1), -1.0) && same_width(f, v, a(0)) => {
                    Some(Replace(Inst::Op(O::Neg, smallvec![a(0)])))
                }
                // x / 1 == x for every x.
                (O::Div, 2) if is_const_bits(f, a(1), 1.0) => keep(a(0)),
                // x / -1 == -x for every x.
                (O::Div, 2) if is_const_bits(f, a(1), -1.0) && same_width(f, v, a(0)) => {
                    Some(Replace(Inst::Op(O::Neg, smallvec![a(0)])))
                }
                // (x / 2^k → x * 2^-k, pow(x, 0) → 1, pow(1, y) → 1 and x < x → false need a
                // new constant: see `simplify_with_constants`.)
                // mad(x, 1, c) == x + c: x * 1 is exact, then one rounding of the sum.
                (O::Mad, 3) if is_const_bits(f, a(1), 1.0) => {
                    Some(Replace(Inst::Op(O::Add, smallvec![a(0), a(2)])))
                }
                // mad(x, y, -0) == x * y: p + (-0) == p for every p.
                (O::Mad, 3) if is_const_bits(f, a(2), -0.0) => {
                    Some(Replace(Inst::Op(O::Mul, smallvec![a(0), a(1)])))
                }
                // min(x, x) == max(x, x) == x, NaN included (minNum of two NaNs is NaN).
                (O::Min | O::Max, 2) if a(0) == a(1) => keep(a(0)),
                // -(-x) == x for every x: the sign bit flips twice.
                (O::Neg, 1) => match op_of(f, a(0)) {
                    Some((O::Neg, inner)) if same_width(f, v, inner[0]) => Some(Forward(inner[0])),
                    _ => None,
                },
                // |-x| == |x| and ||x|| == |x| for every x.
                (O::Abs, 1) => match op_of(f, a(0)) {
                    Some((O::Neg, inner)) => Some(Replace(Inst::Op(O::Abs, smallvec![inner[0]]))),
                    Some((O::Abs, _)) => Some(Forward(a(0))),
                    _ => None,
                },
                // floor, ceil are idempotent (exact: their results are integers or ±0/±Inf/NaN).
                (O::Floor | O::Ceil, 1) => match op_of(f, a(0)) {
                    Some((inner, _)) if inner == *op => Some(Forward(a(0))),
                    _ => None,
                },
                // sel(true, a, b) == a, sel(false, a, b) == b: the mask picks per lane.
                (O::Select, 3) => {
                    if let Some(m) = const_bool(f, a(0)) {
                        keep(if m { a(1) } else { a(2) })
                    } else if a(1) == a(2) {
                        // sel(m, a, a) == a.
                        keep(a(1))
                    } else if let Some((O::Not, inner)) = op_of(f, a(0)) {
                        // sel(!m, a, b) == sel(m, b, a).
                        Some(Replace(Inst::Op(
                            O::Select,
                            smallvec![inner[0], a(2), a(1)],
                        )))
                    } else {
                        None
                    }
                }
                // Boolean algebra on masks (exact: lanes are 0 or all ones).
                (O::And, 2) => match (const_bool(f, a(0)), const_bool(f, a(1))) {
                    (_, Some(true)) => Some(Forward(a(0))),
                    (Some(true), _) => Some(Forward(a(1))),
                    (_, Some(false)) => Some(Forward(a(1))),
                    (Some(false), _) => Some(Forward(a(0))),
                    _ if a(0) == a(1) => Some(Forward(a(0))),
                    _ => None,
                },
                (O::Or, 2) => match (const_bool(f, a(0)), const_bool(f, a(1))) {
                    (_, Some(false)) => Some(Forward(a(0))),
                    (Some(false), _) => Some(Forward(a(1))),
                    (_, Some(true)) => Some(Forward(a(1))),
                    (Some(true), _) => Some(Forward(a(0))),
                    _ if a(0) == a(1) => Some(Forward(a(0))),
                    _ => None,
                },
                // x xor false == x.
                (O::Xor, 2) if const_bool(f, a(1)) == Some(false) => Some(Forward(a(0))),
                (O::Xor, 2) if const_bool(f, a(0)) == Some(false) => Some(Forward(a(1))),
                // !!m == m.
                (O::Not, 1) => match op_of(f, a(0)) {
                    Some((O::Not, inner)) => Some(Forward(inner[0])),
                    _ => None,
                },
                // f2m(m2f(m)) == m: 1.0 and 0.0 map back to true and false.
                (O::FloatToMask, 1) => match op_of(f, a(0)) {
                    Some((O::MaskToFloat, inner)) => Some(Forward(inner[0])),
                    _ => None,
                },
                _ => None,
            }
        }
        _ => None,
    }
}

/// The rules that need a new constant value: `x / 2^k → x * 2^-k`, `pow(x, 0) → 1`,
/// `pow(1, y) → 1`, `x < x → false`, `x > x → false`; then [`simplify`].
///
/// - x / 2^k == x * 2^-k when 2^-k is a normal float: both are the correctly rounded value of
///   the same real number (subnormal results, ±Inf, ±0 and NaN included); a multiply is
///   cheaper than a divide.
/// - pow(x, ±0) == 1 for every x, NaN included, and pow(1, y) == 1 for every y, NaN included
///   (C99 Annex F, as `poxel_vm::math::pow` implements).
/// - x < x and x > x are false for every x (NaN compares false). Not `x <= x`, `x == x`.
pub fn simplify_with_constants(f: &mut Function, cx: &PassContext) {
    use Opcode as O;
    for v in defined_values(&f.body) {
        let Inst::Op(op, args) = f.value(v).inst.clone() else {
            continue;
        };
        let width = f.ty(v).width();
        let new_inst = match (op, args.as_slice()) {
            (O::Div, &[x, k]) => exact_reciprocal(f, k)
                .filter(|r| r.abs() != 1.0)
                .map(|r| (Some((f.ty(k), r)), Opcode::Mul, x)),
            _ => None,
        };
        if let Some((Some((kty, r)), mop, x)) = new_inst {
            let n = kty.width();
            let c = f.add_value(kty, Inst::Const((0..n).map(|_| r).collect()));
            crate::walk::insert_before(&mut f.body, v, c);
            f.values[v.0 as usize].inst = Inst::Op(mop, smallvec![x, c]);
            continue;
        }
        let constant = match (op, args.as_slice()) {
            (O::Pow, &[_, y]) if is_const_bits(f, y, 0.0) || is_const_bits(f, y, -0.0) => Some(1.0),
            (O::Pow, &[x, _]) if is_const_bits(f, x, 1.0) => Some(1.0),
            (O::Lt | O::Gt, &[x, y]) if x == y => Some(0.0),
            _ => None,
        };
        if let Some(k) = constant {
            f.values[v.0 as usize].inst = Inst::Const((0..width).map(|_| k).collect());
        }
    }
    simplify(f, cx)
}
