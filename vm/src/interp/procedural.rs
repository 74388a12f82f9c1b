//! Procedural handlers: gradient noise and fbm of one to three dimensions.

use super::{store, Machine};
use crate::noise;
use crate::op::{Reg, Shape};

/// The first `min(n, 3)` components of a noise position; missing ones are 0.
#[inline(always)]
fn point<const W: usize>(r: &[[f32; W]], p: Reg, s: Shape) -> [[f32; W]; 3] {
    let mut v = [[0.0; W]; 3];
    for (c, vc) in v.iter_mut().enumerate().take(s.n().min(3)) {
        *vc = r[p.offset(s.src_offset(0, c))];
    }
    v
}

/// `noise`.
#[inline(always)]
pub(super) fn noise<const W: usize>(m: &mut Machine<'_, W>, s: Shape, d: Reg, p: Reg) {
    let pv = point(m.r, p, s);
    let mut out = [0.0; W];
    let p3 = [&pv[0][..], &pv[1][..], &pv[2][..]];
    // A constant dimension per call site lets each kernel specialize.
    match s.n() {
        1 => noise::noise_lanes(p3, 1, &mut out),
        2 => noise::noise_lanes(p3, 2, &mut out),
        _ => noise::noise_lanes(p3, 3, &mut out),
    }
    store(&mut m.r[d.index()], &out, &m.ex);
}

/// `fbm`.
#[inline(always)]
pub(super) fn fbm<const W: usize>(m: &mut Machine<'_, W>, s: Shape, d: Reg, p: Reg, octaves: Reg) {
    let pv = point(m.r, p, s);
    let oct = m.r[octaves.index()];
    let mut out = [0.0; W];
    let p3 = [&pv[0][..], &pv[1][..], &pv[2][..]];
    match s.n() {
        1 => noise::fbm_lanes(p3, 1, &oct, &mut out),
        2 => noise::fbm_lanes(p3, 2, &oct, &mut out),
        _ => noise::fbm_lanes(p3, 3, &oct, &mut out),
    }
    store(&mut m.r[d.index()], &out, &m.ex);
}
