//! Superinstruction fusion: `mul` then `add` becomes one `mad` (two roundings, exact).

use crate::walk::{const_of, defined_values, use_counts};
use crate::PassContext;
use poxel_compiler::ir::{Function, Inst, Opcode, Value};
use smallvec::smallvec;

/// Fuses `add(mul(a, b), c)` and `add(c, mul(a, b))` into `mad a, b, c`, and
/// `sub(mul(a, b), k)` with a constant `k` into `mad a, b, -k`, when the `mul` has no other
/// use. One dispatch instead of two.
///
/// Exact: the VM's `mad` computes `(a * b) + c` with two roundings, exactly `mul` then `add`
/// (not a fused multiply-add). `c + p == p + c` in IEEE (up to a NaN's payload) and
/// `p - k == p + (-k)` for every p and k (negation is exact). Never `mul` + `sub` with a
/// non-constant subtrahend (that would need a `neg` and gain nothing), never an FMA.
pub fn fuse_mad(f: &mut Function, _cx: &PassContext) {
    let uses = use_counts(f);
    let single_mul = |f: &Function, v: Value| -> Option<(Value, Value)> {
        match &f.value(v).inst {
            Inst::Op(Opcode::Mul, a) if uses[v.0 as usize] == 1 => Some((a[0], a[1])),
            _ => None,
        }
    };
    let mut new_consts = Vec::new();
    for v in defined_values(&f.body) {
        let width = f.ty(v).width();
        let Inst::Op(op, args) = f.value(v).inst.clone() else {
            continue;
        };
        let fits = |f: &Function, m: Value| f.ty(m).width() <= width;
        let fused = match (op, args.as_slice()) {
            (Opcode::Add, &[p, c]) if fits(f, p) && single_mul(f, p).is_some() => {
                single_mul(f, p).map(|(a, b)| (a, b, c))
            }
            (Opcode::Add, &[c, p]) if fits(f, p) && single_mul(f, p).is_some() => {
                single_mul(f, p).map(|(a, b)| (a, b, c))
            }
            (Opcode::Sub, &[p, k]) if fits(f, p) && const_of(f, k).is_some() => {
                match single_mul(f, p) {
                    Some((a, b)) => {
                        let neg: smallvec::SmallVec<[f32; 4]> =
                            const_of(f, k).unwrap().iter().map(|x| -x).collect();
                        let nk = f.add_value(f.ty(k), Inst::Const(neg));
                        new_consts.push((v, nk));
                        Some((a, b, nk))
                    }
                    None => None,
                }
            }
            _ => None,
        };
        if let Some((a, b, c)) = fused {
            f.values[v.0 as usize].inst = Inst::Op(Opcode::Mad, smallvec![a, b, c]);
        }
    }
    for (before, c) in new_consts {
        crate::walk::insert_before(&mut f.body, before, c);
    }
}
