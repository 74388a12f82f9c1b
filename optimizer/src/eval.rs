//! Evaluation of one IR operation on known components, with the VM's exact semantics.
//!
//! Constant folding and the reference interpreter both call [`eval_op`], which mirrors the
//! handlers of `vm/src/interp.rs` operation by operation: plain `f32` IEEE arithmetic in the
//! same order (no contraction, no reassociation) and the same `poxel_vm::math` / `noise`
//! kernels, so a folded value has the bits the VM would compute at run time. Booleans are 0
//! or 1 (the IR's constant form); the VM's all-ones masks compare the same.

use poxel_compiler::ir::Opcode;
use poxel_vm::{math, noise};
use smallvec::SmallVec;

/// Components of one value.
pub type Comps = SmallVec<[f32; 4]>;

fn b(x: bool) -> f32 {
    if x {
        1.0
    } else {
        0.0
    }
}

/// Component `c` of an operand, broadcasting scalars.
fn at(a: &[f32], c: usize) -> f32 {
    if a.len() == 1 {
        a[0]
    } else {
        a.get(c).copied().unwrap_or(0.0)
    }
}

/// Component-wise map over the result width.
fn map1(n: usize, a: &[f32], f: impl Fn(f32) -> f32) -> Comps {
    (0..n).map(|c| f(at(a, c))).collect()
}

fn map2(n: usize, a: &[f32], b2: &[f32], f: impl Fn(f32, f32) -> f32) -> Comps {
    (0..n).map(|c| f(at(a, c), at(b2, c))).collect()
}

fn map3(n: usize, a: &[f32], b2: &[f32], c3: &[f32], f: impl Fn(f32, f32, f32) -> f32) -> Comps {
    (0..n).map(|c| f(at(a, c), at(b2, c), at(c3, c))).collect()
}

/// `dot` as the VM sums it: left to right, first product not added to zero.
fn dot(n: usize, a: &[f32], b2: &[f32]) -> f32 {
    let mut acc = 0.0f32;
    for c in 0..n {
        if c == 0 {
            acc = at(a, c) * at(b2, c);
        } else {
            acc += at(a, c) * at(b2, c);
        }
    }
    acc
}

/// The largest absolute component, NaN-propagating (the VM's `max_abs`).
fn max_abs(n: usize, a: &[f32]) -> f32 {
    let mut m = 0.0f32;
    for c in 0..n {
        let ax = at(a, c).abs();
        m = if ax > m || ax.is_nan() { ax } else { m };
    }
    m
}

/// Sum of squares of `a / m` (the VM's overflow-safe length).
fn scaled_sq(n: usize, a: &[f32], m: f32) -> f32 {
    let mut acc = 0.0f32;
    for c in 0..n {
        let q = if m > 0.0 { at(a, c) / m } else { 0.0 };
        acc += q * q;
    }
    acc
}

fn point(n: usize, p: &[f32]) -> [f32; 3] {
    let mut v = [0.0; 3];
    for (c, vc) in v.iter_mut().enumerate().take(n.min(3)) {
        *vc = at(p, c);
    }
    v
}

/// Evaluates `op` over operand components `args`, giving `width` result components (the
/// result type's width). `None` for host services and for `fma` (folding it would need a
/// fused multiply-add, a libm call on the baseline; it only appears at `-O3`).
pub fn eval_op(op: Opcode, args: &[&[f32]], width: usize) -> Option<Comps> {
    use Opcode as O;
    let n = width;
    // The operand width of reductions (`dot`, `len`, `noise`): the widest operand.
    let wide = args.iter().map(|a| a.len()).max().unwrap_or(1);
    let a = |i: usize| -> &[f32] { args.get(i).copied().unwrap_or(&[]) };
    Some(match op {
        O::Add => map2(n, a(0), a(1), |x, y| x + y),
        O::Sub => map2(n, a(0), a(1), |x, y| x - y),
        O::Mul => map2(n, a(0), a(1), |x, y| x * y),
        O::Div => map2(n, a(0), a(1), |x, y| x / y),
        O::Mad => map3(n, a(0), a(1), a(2), |x, y, z| x * y + z),
        O::Fma => return None,
        O::Min => map2(n, a(0), a(1), f32::min),
        O::Max => map2(n, a(0), a(1), f32::max),
        O::Mod => map2(n, a(0), a(1), math::modulo),
        O::Step => map2(n, a(0), a(1), |e, x| if x < e { 0.0 } else { 1.0 }),
        O::Pow => map2(n, a(0), a(1), math::pow),
        O::Atan2 => map2(n, a(0), a(1), math::atan2),
        O::FastPow => map2(n, a(0), a(1), math::fast_pow),
        O::Mix => map3(n, a(0), a(1), a(2), |x, y, t| x * (1.0 - t) + y * t),
        O::Clamp => map3(n, a(0), a(1), a(2), |x, lo, hi| x.max(lo).min(hi)),
        // `max` then `min`, not `clamp`: the VM's order and NaN behaviour (clamp panics).
        #[allow(clippy::manual_clamp)]
        O::Smoothstep => map3(n, a(0), a(1), a(2), |e0, e1, x| {
            let t = ((x - e0) / (e1 - e0)).max(0.0).min(1.0);
            t * t * (3.0 - 2.0 * t)
        }),
        O::Neg => map1(n, a(0), |x| -x),
        O::Abs => map1(n, a(0), f32::abs),
        O::Sign => map1(n, a(0), |x| {
            if x > 0.0 {
                1.0
            } else if x < 0.0 {
                -1.0
            } else {
                x
            }
        }),
        O::Floor => map1(n, a(0), math::floor),
        O::Ceil => map1(n, a(0), math::ceil),
        O::Fract => map1(n, a(0), math::fract),
        O::Sqrt => map1(n, a(0), f32::sqrt),
        O::Sin => map1(n, a(0), math::sin),
        O::Cos => map1(n, a(0), math::cos),
        O::Tan => map1(n, a(0), math::tan),
        O::Asin => map1(n, a(0), math::asin),
        O::Acos => map1(n, a(0), math::acos),
        O::Atan => map1(n, a(0), math::atan),
        O::Exp => map1(n, a(0), math::exp),
        O::Log => map1(n, a(0), math::log),
        O::FastSin => map1(n, a(0), math::fast_sin),
        O::FastCos => map1(n, a(0), math::fast_cos),
        O::FastExp => map1(n, a(0), math::fast_exp),
        O::FastLog => map1(n, a(0), math::fast_log),
        O::Dot => smallvec::smallvec![dot(wide, a(0), a(1))],
        O::Length => {
            let m = max_abs(wide, a(0));
            let acc = scaled_sq(wide, a(0), m);
            smallvec::smallvec![if m > 0.0 && m.is_finite() {
                m * acc.sqrt()
            } else {
                m
            }]
        }
        O::Normalize => {
            let m = max_abs(n, a(0));
            let acc = scaled_sq(n, a(0), m);
            map1(n, a(0), |v| {
                if m == 0.0 {
                    v * 0.0
                } else {
                    (v / m) / acc.sqrt()
                }
            })
        }
        O::Cross => {
            let (x, y) = (a(0), a(1));
            (0..3)
                .map(|c| {
                    let (i1, i2) = ((c + 1) % 3, (c + 2) % 3);
                    at(x, i1) * at(y, i2) - at(x, i2) * at(y, i1)
                })
                .collect()
        }
        O::Reflect => {
            let k = dot(n, a(0), a(1));
            map2(n, a(0), a(1), |i, nn| i - (2.0 * k) * nn)
        }
        O::Refract => {
            let (i, nn, e) = (a(0), a(1), at(a(2), 0));
            let ni = dot(3, nn, i);
            (0..3)
                .map(|c| {
                    let k = 1.0 - e * e * (1.0 - ni * ni);
                    if k < 0.0 {
                        0.0
                    } else {
                        e * at(i, c) - (e * ni + k.sqrt()) * at(nn, c)
                    }
                })
                .collect()
        }
        O::Faceforward => {
            let (nv, i, nref) = (a(0), a(1), a(2));
            let mut acc = 0.0f32;
            for c in 0..n {
                acc = if c == 0 {
                    at(nref, c) * at(i, c)
                } else {
                    acc + at(nref, c) * at(i, c)
                };
            }
            map1(n, nv, |x| if acc < 0.0 { x } else { -x })
        }
        O::Noise => {
            let dims = a(0).len().min(3);
            smallvec::smallvec![noise::noise(point(dims, a(0)), dims)]
        }
        O::Fbm => {
            let dims = a(0).len().min(3);
            smallvec::smallvec![noise::fbm(point(dims, a(0)), dims, at(a(1), 0))]
        }
        O::Lt => smallvec::smallvec![b(at(a(0), 0) < at(a(1), 0))],
        O::Le => smallvec::smallvec![b(at(a(0), 0) <= at(a(1), 0))],
        O::Gt => smallvec::smallvec![b(at(a(0), 0) > at(a(1), 0))],
        O::Ge => smallvec::smallvec![b(at(a(0), 0) >= at(a(1), 0))],
        O::Eq => smallvec::smallvec![b(at(a(0), 0) == at(a(1), 0))],
        O::Ne => smallvec::smallvec![b(at(a(0), 0) != at(a(1), 0))],
        // Masks: a lane is true where its bits are non-zero (so -0.0 counts as true in the VM;
        // IR booleans are only ever 0.0 or 1.0, compared by bits here to match).
        O::And => smallvec::smallvec![b(truth(at(a(0), 0)) && truth(at(a(1), 0)))],
        O::Or => smallvec::smallvec![b(truth(at(a(0), 0)) || truth(at(a(1), 0)))],
        O::Xor => smallvec::smallvec![b(truth(at(a(0), 0)) != truth(at(a(1), 0)))],
        O::Not => smallvec::smallvec![b(!truth(at(a(0), 0)))],
        O::MaskToFloat => smallvec::smallvec![b(truth(at(a(0), 0)))],
        O::FloatToMask => smallvec::smallvec![b(at(a(0), 0) != 0.0)],
        O::Select => {
            let m = truth(at(a(0), 0));
            map2(n, a(1), a(2), |x, y| if m { x } else { y })
        }
        O::Visible | O::Trace | O::Radiosity | O::LightCount | O::LightSample => return None,
    })
}

/// The truth of a boolean component (non-zero bits, as a VM mask lane).
pub fn truth(x: f32) -> bool {
    x.to_bits() != 0
}
