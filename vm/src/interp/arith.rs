//! Component-wise handlers: the lane macros the dispatch expands for `lanes(…)` and
//! `kernel(…)` rows, `sel`, copies and `pow`'s choice of kernel.
//!
//! The lane macros are macros, not functions taking closures: a closure that LLVM leaves
//! outlined is called per lane and compiled without the AVX2 features of the packet loop it
//! came from.

use super::{mask_of, store, Machine};
use crate::math;
use crate::op::{Reg, Shape};

/// Component-wise unary op: `|x, o| body` with `x: &[f32; W]` (a copy of the source) and
/// `o: &mut [f32; W]` (the destination itself when every lane is active), or
/// `lanes1(|x| expr)` / `lanes1(path)` per lane.
macro_rules! un {
    ($m:ident, $s:ident, $d:ident, $a:ident, lanes1(|$x:ident| $e:expr) $(,)?) => {
        un!($m, $s, $d, $a, |xs, o| for i in 0..W {
            let $x = xs[i];
            o[i] = $e;
        })
    };
    ($m:ident, $s:ident, $d:ident, $a:ident, lanes1($f:path)) => {
        un!($m, $s, $d, $a, |xs, o| for i in 0..W {
            o[i] = $f(xs[i]);
        })
    };
    ($m:ident, $s:ident, $d:ident, $a:ident, |$x:ident, $o:ident| $body:expr) => {
        for c in 0..$s.n() {
            let xv = $m.r[$a.offset($s.src_offset(0, c))];
            let $x = &xv;
            if $m.ex.full {
                let $o = &mut $m.r[$d.offset(c)];
                $body;
            } else {
                masked_path();
                let mut out = [0.0; W];
                {
                    let $o = &mut out;
                    $body;
                }
                store(&mut $m.r[$d.offset(c)], &out, &$m.ex);
            }
        }
    };
}

/// Component-wise binary op, as [`un!`] with two sources.
macro_rules! bin {
    ($m:ident, $s:ident, $d:ident, $a:ident, $b:ident, lanes2(|$x:ident, $y:ident| $e:expr) $(,)?) => {
        bin!($m, $s, $d, $a, $b, |xs, ys, o| for i in 0..W {
            let $x = xs[i];
            let $y = ys[i];
            o[i] = $e;
        })
    };
    ($m:ident, $s:ident, $d:ident, $a:ident, $b:ident, lanes2($f:path)) => {
        bin!($m, $s, $d, $a, $b, |xs, ys, o| for i in 0..W {
            o[i] = $f(xs[i], ys[i]);
        })
    };
    ($m:ident, $s:ident, $d:ident, $a:ident, $b:ident, |$x:ident, $y:ident, $o:ident| $body:expr) => {
        for c in 0..$s.n() {
            let xv = $m.r[$a.offset($s.src_offset(0, c))];
            let yv = $m.r[$b.offset($s.src_offset(1, c))];
            let ($x, $y) = (&xv, &yv);
            if $m.ex.full {
                let $o = &mut $m.r[$d.offset(c)];
                $body;
            } else {
                masked_path();
                let mut out = [0.0; W];
                {
                    let $o = &mut out;
                    $body;
                }
                store(&mut $m.r[$d.offset(c)], &out, &$m.ex);
            }
        }
    };
}

/// Component-wise ternary op on lanes: `|x, y, z| expr` or a function path.
macro_rules! tern {
    ($m:ident, $s:ident, $d:ident, $a:ident, $b:ident, $c3:ident, |$x:ident, $y:ident, $z:ident| $e:expr) => {
        for c in 0..$s.n() {
            let xv = $m.r[$a.offset($s.src_offset(0, c))];
            let yv = $m.r[$b.offset($s.src_offset(1, c))];
            let zv = $m.r[$c3.offset($s.src_offset(2, c))];
            let mut out = [0.0; W];
            for i in 0..W {
                let ($x, $y, $z) = (xv[i], yv[i], zv[i]);
                out[i] = $e;
            }
            store(&mut $m.r[$d.offset(c)], &out, &$m.ex);
        }
    };
    ($m:ident, $s:ident, $d:ident, $a:ident, $b:ident, $c3:ident, $f:path) => {
        tern!($m, $s, $d, $a, $b, $c3, |x, y, z| $f(x, y, z))
    };
}

/// `mov`: a copy of the source's lanes.
#[inline(always)]
pub(super) fn copy<const W: usize>(x: &[f32; W], out: &mut [f32; W]) {
    *out = *x;
}

/// `pow`: exponents are nearly always constants, and one exponent for the whole packet takes
/// the specialised loop (bit-identical, see `math::pow_lanes_uniform`).
#[inline(always)]
pub(super) fn pow<const W: usize>(x: &[f32; W], y: &[f32; W], out: &mut [f32; W]) {
    if uniform(y) {
        math::pow_lanes_uniform(x, y[0], out)
    } else {
        math::pow_lanes(x, y, out)
    }
}

/// True when every lane holds the same bits.
#[inline(always)]
fn uniform<const W: usize>(x: &[f32; W]) -> bool {
    let first = x[0].to_bits();
    let mut differ = 0;
    for &v in x {
        differ |= v.to_bits() ^ first;
    }
    differ == 0
}

/// `sel`: per lane, `a` where the mask holds, else `b`.
#[inline(always)]
pub(super) fn select<const W: usize>(
    m: &mut Machine<'_, W>,
    s: Shape,
    d: Reg,
    mask: Reg,
    a: Reg,
    b: Reg,
) {
    let mk = mask_of(&m.r[mask.index()]);
    for c in 0..s.n() {
        let x = m.r[a.offset(s.src_offset(0, c))];
        let y = m.r[b.offset(s.src_offset(1, c))];
        let mut out = [0.0; W];
        for i in 0..W {
            out[i] = if mk[i] != 0 { x[i] } else { y[i] };
        }
        store(&mut m.r[d.offset(c)], &out, &m.ex);
    }
}
