//! Comparisons into masks and mask logic: the macros the dispatch expands for `compare(…)`
//! and `logic(…)` rows, and the conversions between masks and floats.

use super::{store, Machine};
use crate::op::Reg;
use crate::packet::mask_value;

/// Scalar comparison into a mask: `|x, y| bool`.
macro_rules! cmp {
    ($m:ident, $d:ident, $a:ident, $b:ident, |$x:ident, $y:ident| $e:expr) => {{
        let xv = $m.r[$a.index()];
        let yv = $m.r[$b.index()];
        let mut out = [0.0; W];
        for i in 0..W {
            let ($x, $y) = (xv[i], yv[i]);
            out[i] = $crate::packet::mask_value($e);
        }
        store(&mut $m.r[$d.index()], &out, &$m.ex);
    }};
}

/// Mask op on the lanes' bits: `|x, y| u32`.
macro_rules! mask2 {
    ($m:ident, $d:ident, $a:ident, $b:ident, |$x:ident, $y:ident| $e:expr) => {{
        let xv = $m.r[$a.index()];
        let yv = $m.r[$b.index()];
        let mut out = [0.0; W];
        for i in 0..W {
            let ($x, $y) = (xv[i].to_bits(), yv[i].to_bits());
            out[i] = f32::from_bits($e);
        }
        store(&mut $m.r[$d.index()], &out, &$m.ex);
    }};
}

/// A mask lane in canonical form: all bits for true.
#[inline(always)]
pub(super) fn canon(x: u32) -> u32 {
    if x != 0 {
        u32::MAX
    } else {
        0
    }
}

/// `m2f`: 1.0 where the mask holds, else 0.0.
#[inline(always)]
pub(super) fn to_float<const W: usize>(m: &mut Machine<'_, W>, d: Reg, mask: Reg) {
    let x = m.r[mask.index()];
    let mut out = [0.0; W];
    for i in 0..W {
        out[i] = if x[i].to_bits() != 0 { 1.0 } else { 0.0 };
    }
    store(&mut m.r[d.index()], &out, &m.ex);
}

/// `f2m`: true where the float is not zero.
#[inline(always)]
pub(super) fn from_float<const W: usize>(m: &mut Machine<'_, W>, d: Reg, a: Reg) {
    let x = m.r[a.index()];
    let mut out = [0.0; W];
    for i in 0..W {
        // `x != 0.0` is true for NaN, as documented.
        out[i] = mask_value(x[i] != 0.0);
    }
    store(&mut m.r[d.index()], &out, &m.ex);
}
