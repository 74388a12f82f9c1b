//! The surface at a hit ([`surface`]: position, normals, texture coordinates, tangents and
//! ray differentials, each computed only if the program reads it) and the fields of one
//! packet lane filled from it ([`fill`]).

use super::RayQuery;
use crate::camera::DiffRay;
use crate::geometry::{Hit, Triangle};
use crate::material::{FieldRegs, Material};
use glam::{Vec2, Vec3};
use poxel_vm::{Packet, Reg};

/// Surface attributes at a hit.
#[derive(Copy, Clone, Debug, Default)]
pub(super) struct Surface {
    pub(super) p: Vec3,
    pub(super) ng: Vec3,
    pub(super) n: Vec3,
    pub(super) uv: Vec2,
    pub(super) dpdu: Vec3,
    pub(super) dpdv: Vec3,
    pub(super) dpdx: Vec3,
    pub(super) dpdy: Vec3,
    pub(super) duvdx: Vec2,
    pub(super) duvdy: Vec2,
    /// The normals were flipped to face the viewer.
    pub(super) backface: bool,
}

/// The surface of `tri` at `hit` as `ray` sees it (normals facing the ray), with the
/// attributes `regs` reads; the position's differentials also when `carry_differentials`
/// (some material of the scene reads texture-coordinate differentials, so the rays spawned
/// from here must carry them).
pub(super) fn surface(
    tri: &Triangle,
    hit: &Hit,
    ray: &DiffRay,
    regs: &FieldRegs,
    carry_differentials: bool,
) -> Surface {
    let (b1, b2) = (hit.b1, hit.b2);
    let b0 = 1.0 - b1 - b2;
    let [p0, p1, p2] = tri.p;
    let (p, ng, flip) = point_and_normal(tri, hit, ray.dir);
    let n = if regs.n.is_some() || regs.needs_tangents() {
        vertex_normal(tri, hit, ng, flip)
    } else {
        ng
    };
    let mut s = Surface {
        p,
        ng,
        n,
        backface: flip,
        ..Surface::default()
    };
    let uvs = tri.uv;
    if regs.needs_uv() {
        if let Some([t0, t1, t2]) = uvs {
            s.uv = t0 * b0 + t1 * b1 + t2 * b2;
        } else {
            s.uv = Vec2::new(b1, b2);
        }
    }
    if regs.needs_tangents() {
        let (dpdu, dpdv) = uvs
            .and_then(|[t0, t1, t2]| {
                let (duv02, duv12) = (t0 - t2, t1 - t2);
                let (dp02, dp12) = (p0 - p2, p1 - p2);
                let det = duv02.x * duv12.y - duv02.y * duv12.x;
                if det.abs() < 1e-20 {
                    return None;
                }
                let inv = 1.0 / det;
                let dpdu = (dp02 * duv12.y - dp12 * duv02.y) * inv;
                let dpdv = (dp12 * duv02.x - dp02 * duv12.x) * inv;
                (dpdu.is_finite() && dpdv.is_finite()).then_some((dpdu, dpdv))
            })
            .unwrap_or_else(|| n.any_orthonormal_pair());
        s.dpdu = dpdu;
        s.dpdv = dpdv;
    }
    // Where the neighbouring pixels' rays meet the tangent plane (pbrt's ray differentials).
    let on_plane = |o: Vec3, d: Vec3| -> Vec3 {
        let den = ng.dot(d);
        let t = ng.dot(p - o) / den;
        let q = o + d * t;
        if den != 0.0 && q.is_finite() {
            q - p
        } else {
            Vec3::ZERO
        }
    };
    // Nothing reads them unless some material reads `duvdx`/`duvdy` (left zero otherwise).
    if carry_differentials || regs.needs_differentials() {
        s.dpdx = on_plane(ray.origin + ray.dodx, ray.dir + ray.dddx);
        s.dpdy = on_plane(ray.origin + ray.dody, ray.dir + ray.dddy);
    }
    if regs.needs_differentials() {
        let (a, b, c) = (s.dpdu.dot(s.dpdu), s.dpdu.dot(s.dpdv), s.dpdv.dot(s.dpdv));
        let det = a * c - b * b;
        let solve = |d: Vec3| -> Vec2 {
            let (r1, r2) = (s.dpdu.dot(d), s.dpdv.dot(d));
            let v = Vec2::new(c * r1 - b * r2, a * r2 - b * r1) / det;
            if v.is_finite() {
                v
            } else {
                Vec2::ZERO
            }
        };
        s.duvdx = solve(s.dpdx);
        s.duvdy = solve(s.dpdy);
    }
    s
}

/// The point of `tri` at `hit`, its geometric normal facing a ray of direction `dir`, and
/// whether that normal was flipped to face it.
pub(super) fn point_and_normal(tri: &Triangle, hit: &Hit, dir: Vec3) -> (Vec3, Vec3, bool) {
    let (b1, b2) = (hit.b1, hit.b2);
    let b0 = 1.0 - b1 - b2;
    let [p0, p1, p2] = tri.p;
    let p = p0 * b0 + p1 * b1 + p2 * b2;
    let mut ng = (p1 - p0).cross(p2 - p0).normalize_or_zero();
    // Face the viewer: the shading normal is flipped with the geometric one.
    let flip = ng.dot(dir) > 0.0;
    if flip {
        ng = -ng;
    }
    (p, ng, flip)
}

/// The shading normal of `tri` at `hit` before any shader: its vertex normals interpolated
/// (flipped with the geometric normal `ng` when `flip`), or `ng` where it has none.
pub(super) fn vertex_normal(tri: &Triangle, hit: &Hit, ng: Vec3, flip: bool) -> Vec3 {
    let (b1, b2) = (hit.b1, hit.b2);
    let b0 = 1.0 - b1 - b2;
    match tri.n {
        Some([n0, n1, n2]) => {
            let n = (n0 * b0 + n1 * b1 + n2 * b2).normalize_or_zero();
            if n == Vec3::ZERO {
                ng
            } else if flip {
                -n
            } else {
                n
            }
        }
        None => ng,
    }
}

/// Writes the fields `mat` reads for one lane.
#[allow(clippy::too_many_arguments)]
pub(super) fn fill(
    p: &mut Packet,
    mat: &Material,
    lane: usize,
    s: &Surface,
    q: &RayQuery,
    hit: &Hit,
    depth: u32,
) {
    let r = &mat.regs;
    let f = &mat.fields;
    put(p, r.p, lane, &s.p.to_array());
    put(p, r.n, lane, &s.n.to_array());
    put(p, r.ng, lane, &s.ng.to_array());
    put(p, r.uv, lane, &s.uv.to_array());
    put(p, r.dpdu, lane, &s.dpdu.to_array());
    put(p, r.dpdv, lane, &s.dpdv.to_array());
    put(p, r.i, lane, &(-q.ray.dir).to_array());
    put(p, r.eye, lane, &q.ray.origin.to_array());
    put(p, r.t, lane, &[hit.t]);
    put(p, r.duvdx, lane, &s.duvdx.to_array());
    put(p, r.duvdy, lane, &s.duvdy.to_array());
    if let Some(reg) = r.backface {
        // A mask register: all bits for true.
        p.lanes_mut(reg)[lane] = f32::from_bits(if s.backface { u32::MAX } else { 0 });
    }
    put(p, r.kd, lane, &f.kd);
    put(p, r.ks, lane, &f.ks);
    put(p, r.roughness, lane, &[f.roughness]);
    put(p, r.ior, lane, &[f.ior]);
    put(p, r.opacity, lane, &[f.opacity]);
    put(p, r.emission, lane, &f.emission);
    put(p, r.depth, lane, &[depth as f32]);
    put(p, r.ray_pdf, lane, &[q.pdf]);
}

/// The colour in registers `r`, `r + 1`, `r + 2` of `lane` (black without `r`).
pub(crate) fn read_colour(packet: &Packet, r: Option<Reg>, lane: usize) -> Vec3 {
    match r {
        Some(r) => Vec3::new(
            packet.lanes(r)[lane],
            packet.lanes(Reg(r.0 + 1))[lane],
            packet.lanes(Reg(r.0 + 2))[lane],
        ),
        None => Vec3::ZERO,
    }
}

/// Writes `v` (one number per component) into registers `r`, `r + 1`, … of `lane` (nothing
/// without `r`).
#[inline]
pub(super) fn put(p: &mut Packet, r: Option<Reg>, lane: usize, v: &[f32]) {
    if let Some(r) = r {
        for (c, &x) in v.iter().enumerate() {
            p.lanes_mut(Reg(r.0 + c as u16))[lane] = x;
        }
    }
}
