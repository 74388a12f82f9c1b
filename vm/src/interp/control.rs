//! Structured control flow: `if`/`else`/`endif` and bounded loops narrow and restore the exec
//! mask through the control stack, and skip regions no lane enters.

use super::{mask_of, none, Machine};
use crate::op::Reg;

/// `if m, @else_pc`.
#[inline(always)]
pub(super) fn begin_if<const W: usize>(m: &mut Machine<'_, W>, mask: Reg, else_pc: u32) {
    let cond = mask_of(&m.r[mask.index()]);
    let mut then = [0u32; W];
    let mut other = [0u32; W];
    for i in 0..W {
        then[i] = m.ex.mask[i] & cond[i];
        other[i] = m.ex.mask[i] & !cond[i];
    }
    m.masks[2 * m.depth] = m.ex.mask;
    m.masks[2 * m.depth + 1] = other;
    m.depth += 1;
    if m.ex.dynamic && none(&then) {
        m.pc = else_pc as usize;
    } else {
        m.ex.set(then);
    }
}

/// `else @end_pc`.
#[inline(always)]
pub(super) fn begin_else<const W: usize>(m: &mut Machine<'_, W>, end_pc: u32) {
    let other = m.masks[2 * m.depth - 1];
    if m.ex.dynamic && none(&other) {
        m.pc = end_pc as usize;
    } else {
        m.ex.set(other);
    }
}

/// `endif`.
#[inline(always)]
pub(super) fn end_if<const W: usize>(m: &mut Machine<'_, W>) {
    m.depth -= 1;
    m.ex.set(m.masks[2 * m.depth]);
}

/// `loop max, @end_pc`.
#[inline(always)]
pub(super) fn begin_loop<const W: usize>(m: &mut Machine<'_, W>, max: u32, _end_pc: u32) {
    m.masks[2 * m.depth] = m.ex.mask;
    m.counters[m.depth] = max;
    m.depth += 1;
}

/// `loopif m, @end_pc`.
#[inline(always)]
pub(super) fn loop_test<const W: usize>(m: &mut Machine<'_, W>, mask: Reg, end_pc: u32) {
    let cond = mask_of(&m.r[mask.index()]);
    let mut next = [0u32; W];
    for i in 0..W {
        next[i] = m.ex.mask[i] & cond[i];
    }
    if none(&next) || m.counters[m.depth - 1] == 0 {
        m.depth -= 1;
        m.ex.set(m.masks[2 * m.depth]);
        m.pc = end_pc as usize + 1;
    } else {
        m.counters[m.depth - 1] -= 1;
        m.ex.set(next);
    }
}

/// `endloop @head_pc`.
#[inline(always)]
pub(super) fn end_loop<const W: usize>(m: &mut Machine<'_, W>, head_pc: u32) {
    m.pc = head_pc as usize;
}
