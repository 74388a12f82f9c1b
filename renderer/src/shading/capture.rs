//! What the packet path records of one material's camera-ray hits for re-shading
//! ([`crate::reshade`]): the inputs of the variant part of a split, per packet.

use super::surface::{fill, surface};
use super::RayBatch;
use crate::geometry::Triangle;
use crate::material::Material;
use poxel_vm::{Packet, Reg};

/// What the packet path records for re-shading ([`crate::reshade`]): for each packet of
/// depth-0 hits of the plan's material (whose program is the invariant part of a split), the
/// registers the variant part reads, filled as an ordinary render would fill them, with the
/// cache fields copied from the invariant program's packet.
pub(crate) struct CapturePlan {
    /// The material whose hits are recorded.
    pub material: usize,
    /// The variant program, with the fields it reads (filled like any material).
    pub variant: Material,
    /// (register in the invariant packet, register in the variant packet) per cache-field
    /// component.
    pub copies: Vec<(Reg, Reg)>,
    /// The variant registers recorded per lane, in order.
    pub inputs: Vec<Reg>,
}

/// A recording in progress ([`CapturePlan`]).
pub(crate) struct Capture {
    /// What to record.
    pub plan: std::sync::Arc<CapturePlan>,
    /// The recorded packets, in shading order.
    pub packets: Vec<CapturedPacket>,
    /// Set when a camera ray met a partly transparent surface (of any material): what lies
    /// behind it may be the varied material, so the frame cannot be re-shaded.
    pub transparent: bool,
}

impl Capture {
    /// An empty recording of `plan`.
    pub fn new(plan: std::sync::Arc<CapturePlan>) -> Capture {
        Capture {
            plan,
            packets: Vec::new(),
            transparent: false,
        }
    }

    /// Fills a packet for the plan's variant for the rays `chunk` of `batch`,
    /// copies the cache fields in from `packet` (the invariant program's, after it ran) and
    /// records the variant's inputs (the hits' triangles are `triangles`).
    pub(super) fn record(
        &mut self,
        triangles: &[Triangle],
        variant_packet: &mut Option<Packet>,
        packet: &Packet,
        chunk: &[u32],
        batch: &RayBatch,
    ) {
        let plan = &*self.plan;
        let vp = variant_packet.get_or_insert_with(|| {
            Packet::new(&plan.variant.program, packet.width()).expect("packet width is checked")
        });
        vp.bind(&plan.variant.program);
        for (lane, &ri) in chunk.iter().enumerate() {
            let q = &batch.rays[ri as usize];
            let hit = batch.hits[ri as usize].as_ref().expect("bucketed rays hit");
            let tri = &triangles[hit.triangle as usize];
            // As the packet path computes them for the variant's fields.
            let s = surface(tri, hit, &q.ray, &plan.variant.regs, false);
            fill(vp, &plan.variant, lane, &s, q, hit, batch.depth);
        }
        let n = chunk.len();
        for &(from, to) in &plan.copies {
            vp.lanes_mut(to)[..n].copy_from_slice(&packet.lanes(from)[..n]);
        }
        let mut values = Vec::with_capacity(plan.inputs.len() * n);
        for &r in &plan.inputs {
            values.extend_from_slice(&vp.lanes(r)[..n]);
        }
        self.packets.push(CapturedPacket {
            rays: chunk.to_vec(),
            values,
        });
    }
}

/// One recorded packet: the rays (indices into the `rays` of that `shade_rays` call) and the
/// variant's input registers, `inputs.len()` registers of `rays.len()` lanes each.
pub(crate) struct CapturedPacket {
    /// Ray index of each lane.
    pub rays: Vec<u32>,
    /// Register-major lane values.
    pub values: Vec<f32>,
}
