//! Host calls: texture lookups, shadow and secondary rays, radiosity and the light loop's
//! samples, each one call of the [`Host`](crate::Host) for the active lanes of the packet.
//!
//! These handlers are kept out of the packet loop (`#[inline(never)]`): each is a dynamic call
//! into the host whose own lane work is a few copies, and inlined they only grow the loop, which
//! at 8 and 16 lanes is sensitive to its size (adding `exp2` made 16 lanes 50 % slower while
//! these were inlined; `packet_width` in `benches/vm.rs`).

use super::{store, Machine};
use crate::host::{LaneMask, Vec3LanesMut};
use crate::op::Reg;
use crate::packet::mask_value;
use crate::Host;

/// The three lane arrays of the vector in registers `reg`, `reg + 1`, `reg + 2`.
fn lanes3<const W: usize>(r: &[[f32; W]], reg: Reg) -> [&[f32]; 3] {
    [&r[reg.index()], &r[reg.offset(1)], &r[reg.offset(2)]]
}

/// A host call that answers a vector (a colour or a direction) per lane: `call` gets the
/// host, the active lanes, the registers and the three components to write; what it writes
/// goes to `d` in the active lanes.
fn vec3_call<const W: usize>(
    m: &mut Machine<'_, W>,
    d: Reg,
    call: impl FnOnce(&mut dyn Host, LaneMask, &[[f32; W]], [&mut [f32]; 3]),
) {
    let active = m.ex.lanes();
    let mut out = [[0.0f32; W]; 3];
    {
        let [o0, o1, o2] = &mut out;
        call(&mut *m.host, active, m.r, [o0, o1, o2]);
    }
    for (c, v) in out.iter().enumerate() {
        store(&mut m.r[d.offset(c)], v, &m.ex);
    }
}

/// `tex`.
#[inline(never)]
pub(super) fn texture<const W: usize>(
    m: &mut Machine<'_, W>,
    d: Reg,
    tex: u16,
    uv: Reg,
    width: Reg,
) {
    let active = m.ex.lanes();
    let mut out = [[0.0f32; W]; 4];
    {
        let [o0, o1, o2, o3] = &mut out;
        m.host.texture(
            tex as u32,
            active,
            [&m.r[uv.index()], &m.r[uv.offset(1)]],
            &m.r[width.index()],
            [o0, o1, o2, o3],
        );
    }
    for (c, o) in out.iter().enumerate() {
        store(&mut m.r[d.offset(c)], o, &m.ex);
    }
}

/// `visible`.
#[inline(never)]
pub(super) fn visible<const W: usize>(m: &mut Machine<'_, W>, d: Reg, p: Reg, l: Reg, dist: Reg) {
    let active = m.ex.lanes();
    let r = &*m.r;
    let vis = m
        .host
        .visible(active, lanes3(r, p), lanes3(r, l), &r[dist.index()])
        .bits();
    let mut out = [0.0; W];
    for i in 0..W {
        out[i] = mask_value((vis >> i) & 1 != 0);
    }
    store(&mut m.r[d.index()], &out, &m.ex);
}

/// `trace`.
#[inline(never)]
pub(super) fn trace<const W: usize>(m: &mut Machine<'_, W>, d: Reg, o: Reg, dir: Reg) {
    vec3_call(m, d, |host, active, r, out| {
        host.trace(active, lanes3(r, o), lanes3(r, dir), out)
    });
    m.stop_after_rays(d);
}

/// `radiosity`.
#[inline(never)]
pub(super) fn radiosity<const W: usize>(m: &mut Machine<'_, W>, d: Reg, p: Reg, n: Reg) {
    vec3_call(m, d, |host, active, r, out| {
        host.radiosity(active, lanes3(r, p), lanes3(r, n), out)
    });
}

/// `nlights`.
#[inline(always)]
pub(super) fn light_count<const W: usize>(m: &mut Machine<'_, W>, d: Reg) {
    let n = m.host.light_count() as f32;
    store(&mut m.r[d.index()], &[n; W], &m.ex);
}

/// The light sample of one light-loop step: the lights' or the light selection's.
#[derive(Copy, Clone)]
enum LightQuery {
    /// `light`: the light of the index register.
    Light,
    /// `lightpick`: a light drawn by importance, choice `slot` of the shading point.
    Pick,
}

/// `light` and `lightpick`.
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn light_query<const W: usize>(
    m: &mut Machine<'_, W>,
    query: LightQuery,
    [l, cl, dist, pdf]: [Reg; 4],
    which: Reg,
    p: Reg,
    n: Reg,
) {
    let active = m.ex.lanes();
    let mut out = [[0.0f32; W]; 8];
    {
        let [l0, l1, l2, c0, c1, c2, ds, pd] = &mut out;
        let r = &*m.r;
        let (which, p, n) = (&r[which.index()], lanes3(r, p), lanes3(r, n));
        let (l, c): (Vec3LanesMut, Vec3LanesMut) = ([l0, l1, l2], [c0, c1, c2]);
        match query {
            LightQuery::Light => m.host.light_sample(active, which, p, n, l, c, ds, pd),
            LightQuery::Pick => m.host.light_pick(active, which, p, n, l, c, ds, pd),
        }
    }
    for c in 0..3 {
        store(&mut m.r[l.offset(c)], &out[c], &m.ex);
        store(&mut m.r[cl.offset(c)], &out[3 + c], &m.ex);
    }
    store(&mut m.r[dist.index()], &out[6], &m.ex);
    store(&mut m.r[pdf.index()], &out[7], &m.ex);
}

/// `light`.
#[allow(clippy::too_many_arguments)]
pub(super) fn light_sample<const W: usize>(
    m: &mut Machine<'_, W>,
    l: Reg,
    cl: Reg,
    dist: Reg,
    pdf: Reg,
    index: Reg,
    p: Reg,
    n: Reg,
) {
    light_query(m, LightQuery::Light, [l, cl, dist, pdf], index, p, n);
}

/// `lightpick`.
#[allow(clippy::too_many_arguments)]
pub(super) fn light_pick<const W: usize>(
    m: &mut Machine<'_, W>,
    l: Reg,
    cl: Reg,
    dist: Reg,
    pdf: Reg,
    slot: Reg,
    p: Reg,
    n: Reg,
) {
    light_query(m, LightQuery::Pick, [l, cl, dist, pdf], slot, p, n);
}

/// `bounce`.
#[inline(never)]
pub(super) fn bounce<const W: usize>(
    m: &mut Machine<'_, W>,
    d: Reg,
    o: Reg,
    dir: Reg,
    n: Reg,
    pdf: Reg,
) {
    vec3_call(m, d, |host, active, r, out| {
        let (o, dir, n) = (lanes3(r, o), lanes3(r, dir), lanes3(r, n));
        host.bounce(active, o, dir, n, &r[pdf.index()], out)
    });
    m.stop_after_rays(d);
}

/// `lightpdf`.
#[inline(never)]
pub(super) fn light_pdf<const W: usize>(m: &mut Machine<'_, W>, d: Reg) {
    let active = m.ex.lanes();
    let mut out = [0.0f32; W];
    m.host.light_pdf(active, &mut out);
    store(&mut m.r[d.index()], &out, &m.ex);
}

/// `sample`.
#[inline(never)]
pub(super) fn sample<const W: usize>(m: &mut Machine<'_, W>, d: Reg, dim: Reg) {
    vec3_call(m, d, |host, active, r, out| {
        host.sample(active, &r[dim.index()], out)
    });
}

/// `radind`.
#[inline(never)]
pub(super) fn radiosity_indirect<const W: usize>(m: &mut Machine<'_, W>, d: Reg, p: Reg, n: Reg) {
    vec3_call(m, d, |host, active, r, out| {
        host.radiosity_indirect(active, lanes3(r, p), lanes3(r, n), out)
    });
}
