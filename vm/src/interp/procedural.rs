//! Procedural handlers: gradient noise and fbm of one to three dimensions, and MaterialX's
//! noises (`mx_noise`).

use super::{store, Machine};
use crate::op::{Reg, Shape};
use crate::{mx_noise, noise};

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

/// Runs a MaterialX noise kernel on the position `p` of shape `s`, with the dimension a
/// constant in each arm so that each kernel specializes.
macro_rules! by_dims {
    ($s:expr, $dims:ident => $e:expr) => {
        match $s.n() {
            1 => {
                let $dims = 1;
                $e
            }
            2 => {
                let $dims = 2;
                $e
            }
            _ => {
                let $dims = 3;
                $e
            }
        }
    };
}

/// Stores the three lane arrays of a `vec3` result from register `d` on.
#[inline(always)]
fn store3<const W: usize>(m: &mut Machine<'_, W>, d: Reg, out: &[[f32; W]; 3]) {
    for (c, v) in out.iter().enumerate() {
        store(&mut m.r[d.offset(c)], v, &m.ex);
    }
}

/// `mxnoise`.
#[inline(always)]
pub(super) fn mx_noise<const W: usize>(m: &mut Machine<'_, W>, s: Shape, d: Reg, p: Reg) {
    let pv = point(m.r, p, s);
    let p3 = [&pv[0][..], &pv[1][..], &pv[2][..]];
    let mut out = [0.0; W];
    by_dims!(s, dims => mx_noise::perlin_lanes(p3, dims, &mut out));
    store(&mut m.r[d.index()], &out, &m.ex);
}

/// `mxnoise3`.
#[inline(always)]
pub(super) fn mx_noise3<const W: usize>(m: &mut Machine<'_, W>, s: Shape, d: Reg, p: Reg) {
    let pv = point(m.r, p, s);
    let p3 = [&pv[0][..], &pv[1][..], &pv[2][..]];
    let mut out = [[0.0; W]; 3];
    {
        let [a, b, c] = &mut out;
        by_dims!(s, dims => mx_noise::perlin_vec3_lanes(p3, dims, [a, b, c]));
    }
    store3(m, d, &out);
}

/// `mxcell`.
#[inline(always)]
pub(super) fn mx_cell<const W: usize>(m: &mut Machine<'_, W>, s: Shape, d: Reg, p: Reg) {
    let pv = point(m.r, p, s);
    let p3 = [&pv[0][..], &pv[1][..], &pv[2][..]];
    let mut out = [0.0; W];
    by_dims!(s, dims => mx_noise::cell_lanes(p3, dims, &mut out));
    store(&mut m.r[d.index()], &out, &m.ex);
}

/// `mxfractal`.
#[inline(always)]
pub(super) fn mx_fractal<const W: usize>(
    m: &mut Machine<'_, W>,
    s: Shape,
    d: Reg,
    p: Reg,
    octaves: Reg,
    lacunarity: Reg,
    diminish: Reg,
) {
    let pv = point(m.r, p, s);
    let p3 = [&pv[0][..], &pv[1][..], &pv[2][..]];
    let (o, l, g) = (
        &m.r[octaves.index()],
        &m.r[lacunarity.index()],
        &m.r[diminish.index()],
    );
    let mut out = [0.0; W];
    by_dims!(s, dims => mx_noise::fractal_lanes(p3, dims, o, l, g, &mut out));
    store(&mut m.r[d.index()], &out, &m.ex);
}

/// `mxfractal3`.
#[inline(always)]
pub(super) fn mx_fractal3<const W: usize>(
    m: &mut Machine<'_, W>,
    s: Shape,
    d: Reg,
    p: Reg,
    octaves: Reg,
    lacunarity: Reg,
    diminish: Reg,
) {
    let pv = point(m.r, p, s);
    let p3 = [&pv[0][..], &pv[1][..], &pv[2][..]];
    let (o, l, g) = (
        &m.r[octaves.index()],
        &m.r[lacunarity.index()],
        &m.r[diminish.index()],
    );
    let mut out = [[0.0; W]; 3];
    {
        let [a, b, c] = &mut out;
        by_dims!(s, dims => mx_noise::fractal_vec3_lanes(p3, dims, o, l, g, [a, b, c]));
    }
    store3(m, d, &out);
}

/// `mxworley`.
#[inline(always)]
pub(super) fn mx_worley<const W: usize>(
    m: &mut Machine<'_, W>,
    s: Shape,
    d: Reg,
    p: Reg,
    jitter: Reg,
    style: Reg,
    metric: Reg,
) {
    let pv = point(m.r, p, s);
    let p3 = [&pv[0][..], &pv[1][..], &pv[2][..]];
    let (j, st, me) = (
        &m.r[jitter.index()],
        &m.r[style.index()],
        &m.r[metric.index()],
    );
    let mut out = [0.0; W];
    by_dims!(s, dims => mx_noise::worley_lanes(p3, dims, j, st, me, &mut out));
    store(&mut m.r[d.index()], &out, &m.ex);
}

/// `mxworley3`.
#[inline(always)]
pub(super) fn mx_worley3<const W: usize>(
    m: &mut Machine<'_, W>,
    s: Shape,
    d: Reg,
    p: Reg,
    jitter: Reg,
    style: Reg,
    metric: Reg,
) {
    let pv = point(m.r, p, s);
    let p3 = [&pv[0][..], &pv[1][..], &pv[2][..]];
    let (j, st, me) = (
        &m.r[jitter.index()],
        &m.r[style.index()],
        &m.r[metric.index()],
    );
    let mut out = [[0.0; W]; 3];
    {
        let [a, b, c] = &mut out;
        by_dims!(s, dims => mx_noise::worley_vec3_lanes(p3, dims, j, st, me, [a, b, c]));
    }
    store3(m, d, &out);
}
