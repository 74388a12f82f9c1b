//! Approximations for `-O3`, each applied only if its documented error fits the budget.

use crate::walk::{const_of, defined_values, insert_before, is_const_bits};
use crate::PassContext;
use poxel_compiler::ir::{Function, Inst, Opcode};
use poxel_compiler::types::Type;
use smallvec::smallvec;

/// One approximation rule: the exact op, its replacement and the bound on the error it adds
/// per application, from `poxel_vm::math`'s documentation (relative, or absolute for
/// results in [−1, 1]).
pub struct Approximation {
    /// The op replaced.
    pub exact: Opcode,
    /// The cheaper op.
    pub fast: Opcode,
    /// The largest error one application adds (see `docs/optimizer.md`).
    pub max_error: f32,
}

/// The table of cheaper math ops, with the error bounds the VM documents (measured in
/// `vm/src/math.rs`): `fast_sin`/`fast_cos` ≤ 3.4e-7 absolute for |x| ≤ 10⁴, `fast_exp`
/// ≤ 3e-7 relative, `fast_log` ≤ 2.5e-7 relative (1.5e-7 absolute near 1).
pub const APPROXIMATIONS: &[Approximation] = &[
    Approximation {
        exact: Opcode::Sin,
        fast: Opcode::FastSin,
        max_error: 3.4e-7,
    },
    Approximation {
        exact: Opcode::Cos,
        fast: Opcode::FastCos,
        max_error: 3.4e-7,
    },
    Approximation {
        exact: Opcode::Exp,
        fast: Opcode::FastExp,
        max_error: 3e-7,
    },
    Approximation {
        exact: Opcode::Log,
        fast: Opcode::FastLog,
        max_error: 2.5e-7,
    },
    // Not `pow → fast_pow`: its error grows like 2.5e-7·(1 + |b ln a|), documented only for
    // b ∈ [−8, 8] (shading exponents reach 60 and more), and in the VM's packet loop it
    // measured slower than `pow` (`benches/levels.rs`: mtl_illum2 28 → 33 ns/sample).
];

/// The largest magnitude of one octave of noise (3-D gradient noise reaches ±1.03;
/// `vm/src/noise.rs`), which bounds what a dropped fbm octave could have added.
pub const NOISE_BOUND: f32 = 1.04;

/// Half an ulp of a value in [1, 2): the rounding one addition into an fbm sum of magnitude
/// below 2 adds.
const SUM_ROUNDING: f32 = 1.2e-7;

/// The level-of-detail decision for `fbm(p, n)` with a constant octave count: the fewest
/// octaves `m < n` whose omitted finer octaves (amplitudes 2^-(o+1), o = m..n-1) change the
/// result by at most `budget`, absolute, or `None` if every octave is needed. The bound is
/// `NOISE_BOUND · (2^-m − 2^-n)` for the omitted terms plus one rounding per omitted
/// addition.
pub fn fbm_octaves_within(n: f32, budget: f32) -> Option<f32> {
    // The VM truncates and clamps the octave count to [0, 16]; NaN counts as 0.
    let n = if n.is_nan() {
        0.0
    } else {
        n.clamp(0.0, 16.0).trunc()
    };
    let error = |m: f32| NOISE_BOUND * (0.5f32.powf(m) - 0.5f32.powf(n)) + (n - m) * SUM_ROUNDING;
    let m = (0..n as u32)
        .map(|m| m as f32)
        .find(|&m| error(m) <= budget)?;
    (m < n).then_some(m)
}

/// The error of contracting `mad` into `fma`: one rounding of the product less, at most half
/// an ulp of the product (2^-24 relative to |a·b|).
pub const FMA_ERROR: f32 = 5.97e-8;

/// Rewrites within `cx.error_budget` (the largest error one rewritten operation may add):
/// math ops to their `fast_*` versions, `mad` to `fma` (one rounding), fbm without the octaves
/// finer than the budget (a level-of-detail decision, [`fbm_octaves_within`]), and the
/// finite-math
/// folds `x * 0 → 0`, `0 * x → 0` and `x - x → 0` (exact for finite inputs but for the sign of a
/// zero, wrong
/// for NaN/Inf: `-O3` assumes finite values; their error bound is 0 under that assumption).
pub fn approximate(f: &mut Function, cx: &PassContext) {
    let budget = cx.error_budget;
    for v in defined_values(&f.body) {
        let width = f.ty(v).width();
        let Inst::Op(op, args) = f.value(v).inst.clone() else {
            continue;
        };
        if let Some(a) = APPROXIMATIONS.iter().find(|a| a.exact == op) {
            if a.max_error <= budget {
                f.values[v.0 as usize].inst = Inst::Op(a.fast, args);
            }
            continue;
        }
        let zero = || Inst::Const((0..width).map(|_| 0.0).collect());
        match (op, args.as_slice()) {
            (Opcode::Mad, _) if FMA_ERROR <= budget => {
                f.values[v.0 as usize].inst = Inst::Op(Opcode::Fma, args);
            }
            // 0 * x == 0 for finite x ≥ 0 (−0 for negative x: a sign-of-zero error, value 0).
            (Opcode::Mul, &[a, b]) if is_const_bits(f, a, 0.0) || is_const_bits(f, b, 0.0) => {
                f.values[v.0 as usize].inst = zero();
            }
            // x - x == 0 for finite x.
            (Opcode::Sub, &[a, b]) if a == b => f.values[v.0 as usize].inst = zero(),
            (Opcode::Fbm, &[p, octaves]) => {
                let Some(m) = const_of(f, octaves).and_then(|n| fbm_octaves_within(n[0], budget))
                else {
                    continue;
                };
                let shader = f.value(v).shader;
                let fewer = f.add_value_of(Type::Float, Inst::Const(smallvec![m]), shader);
                insert_before(&mut f.body, v, fewer);
                f.values[v.0 as usize].inst = Inst::Op(Opcode::Fbm, smallvec![p, fewer]);
            }
            _ => {}
        }
    }
}
