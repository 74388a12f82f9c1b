//! Vector handlers: dot products, lengths, normalization, cross products, reflection,
//! refraction and face-forwarding, with the summation order the constant folder relies on.

use super::{store, Machine};
use crate::op::{Reg, Shape};

/// Reads the `min(s.n(), N)` components of a vector operand from `base`; the rest stay 0
/// (reading all `N` would run past the operand, and past the register file, for short shapes).
#[inline(always)]
fn vec<const W: usize, const N: usize>(
    r: &[[f32; W]],
    base: Reg,
    s: Shape,
    src: usize,
) -> [[f32; W]; N] {
    let mut v = [[0.0; W]; N];
    for (c, vc) in v.iter_mut().enumerate().take(s.n()) {
        *vc = r[base.offset(s.src_offset(src, c))];
    }
    v
}

#[inline(always)]
fn dot_n<const W: usize>(r: &[[f32; W]], s: Shape, a: Reg, b: Reg) -> [f32; W] {
    let mut acc = [0.0f32; W];
    for c in 0..s.n() {
        let x = &r[a.offset(s.src_offset(0, c))];
        let y = &r[b.offset(s.src_offset(1, c))];
        if c == 0 {
            for i in 0..W {
                acc[i] = x[i] * y[i];
            }
        } else {
            for i in 0..W {
                acc[i] += x[i] * y[i];
            }
        }
    }
    acc
}

/// The largest absolute component of a vector operand, lane by lane (for overflow-safe
/// lengths).
#[inline(always)]
fn max_abs<const W: usize>(r: &[[f32; W]], s: Shape, a: Reg) -> [f32; W] {
    let mut m = [0.0f32; W];
    for c in 0..s.n() {
        let x = &r[a.offset(s.src_offset(0, c))];
        for i in 0..W {
            let ax = x[i].abs();
            // NaN must propagate: `max` would drop it.
            m[i] = if ax > m[i] || ax.is_nan() { ax } else { m[i] };
        }
    }
    m
}

/// `dot`.
#[inline(always)]
pub(super) fn dot<const W: usize>(m: &mut Machine<'_, W>, s: Shape, d: Reg, a: Reg, b: Reg) {
    let out = dot_n(m.r, s, a, b);
    store(&mut m.r[d.index()], &out, &m.ex);
}

/// `len`.
#[inline(always)]
pub(super) fn length<const W: usize>(m: &mut Machine<'_, W>, s: Shape, d: Reg, a: Reg) {
    // |a| = m * |a / m| with m the largest component: no overflow or underflow.
    let big = max_abs(m.r, s, a);
    let mut acc = [0.0f32; W];
    for c in 0..s.n() {
        let x = &m.r[a.offset(s.src_offset(0, c))];
        for i in 0..W {
            let q = if big[i] > 0.0 { x[i] / big[i] } else { 0.0 };
            acc[i] += q * q;
        }
    }
    let mut out = [0.0; W];
    for i in 0..W {
        out[i] = if big[i] > 0.0 && big[i].is_finite() {
            big[i] * acc[i].sqrt()
        } else {
            big[i]
        };
    }
    store(&mut m.r[d.index()], &out, &m.ex);
}

/// `norm`.
#[inline(always)]
pub(super) fn normalize<const W: usize>(m: &mut Machine<'_, W>, s: Shape, d: Reg, a: Reg) {
    let big = max_abs(m.r, s, a);
    let v: [[f32; W]; 4] = vec(m.r, a, s, 0);
    let mut acc = [0.0f32; W];
    for vc in v.iter().take(s.n()) {
        for i in 0..W {
            let q = if big[i] > 0.0 { vc[i] / big[i] } else { 0.0 };
            acc[i] += q * q;
        }
    }
    for (c, vc) in v.iter().enumerate().take(s.n()) {
        let mut out = [0.0; W];
        for i in 0..W {
            // Zero stays zero; Inf or NaN components give NaN (Inf / Inf).
            out[i] = if big[i] == 0.0 {
                vc[i] * 0.0
            } else {
                (vc[i] / big[i]) / acc[i].sqrt()
            };
        }
        store(&mut m.r[d.offset(c)], &out, &m.ex);
    }
}

/// `cross`.
#[inline(always)]
pub(super) fn cross<const W: usize>(m: &mut Machine<'_, W>, d: Reg, a: Reg, b: Reg) {
    let x: [[f32; W]; 3] = vec(m.r, a, Shape::VEC3, 0);
    let y: [[f32; W]; 3] = vec(m.r, b, Shape::VEC3, 0);
    for c in 0..3 {
        let (i1, i2) = ((c + 1) % 3, (c + 2) % 3);
        let mut out = [0.0; W];
        for i in 0..W {
            out[i] = x[i1][i] * y[i2][i] - x[i2][i] * y[i1][i];
        }
        store(&mut m.r[d.offset(c)], &out, &m.ex);
    }
}

/// `reflect`.
#[inline(always)]
pub(super) fn reflect<const W: usize>(m: &mut Machine<'_, W>, s: Shape, d: Reg, i: Reg, n: Reg) {
    let k = dot_n(m.r, s, i, n);
    let iv: [[f32; W]; 4] = vec(m.r, i, s, 0);
    let nv: [[f32; W]; 4] = vec(m.r, n, s, 1);
    for c in 0..s.n() {
        let mut out = [0.0; W];
        for l in 0..W {
            out[l] = iv[c][l] - (2.0 * k[l]) * nv[c][l];
        }
        store(&mut m.r[d.offset(c)], &out, &m.ex);
    }
}

/// `refract`.
#[inline(always)]
pub(super) fn refract<const W: usize>(m: &mut Machine<'_, W>, d: Reg, i: Reg, n: Reg, eta: Reg) {
    let iv: [[f32; W]; 3] = vec(m.r, i, Shape::VEC3, 0);
    let nv: [[f32; W]; 3] = vec(m.r, n, Shape::VEC3, 0);
    let e = m.r[eta.index()];
    let ni = dot_n(m.r, Shape::VEC3, n, i);
    for c in 0..3 {
        let mut out = [0.0; W];
        for l in 0..W {
            let k = 1.0 - e[l] * e[l] * (1.0 - ni[l] * ni[l]);
            out[l] = if k < 0.0 {
                0.0
            } else {
                e[l] * iv[c][l] - (e[l] * ni[l] + k.sqrt()) * nv[c][l]
            };
        }
        store(&mut m.r[d.offset(c)], &out, &m.ex);
    }
}

/// `faceforward`.
#[inline(always)]
pub(super) fn faceforward<const W: usize>(
    m: &mut Machine<'_, W>,
    s: Shape,
    d: Reg,
    n: Reg,
    i: Reg,
    nref: Reg,
) {
    let mut acc = [0.0f32; W];
    for c in 0..s.n() {
        let x = &m.r[nref.offset(s.src_offset(2, c))];
        let y = &m.r[i.offset(s.src_offset(1, c))];
        for l in 0..W {
            acc[l] = if c == 0 {
                x[l] * y[l]
            } else {
                acc[l] + x[l] * y[l]
            };
        }
    }
    for c in 0..s.n() {
        let nv = m.r[n.offset(s.src_offset(0, c))];
        let mut out = [0.0; W];
        for l in 0..W {
            out[l] = if acc[l] < 0.0 { nv[l] } else { -nv[l] };
        }
        store(&mut m.r[d.offset(c)], &out, &m.ex);
    }
}
