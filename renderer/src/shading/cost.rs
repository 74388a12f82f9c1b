//! What shading costs, for the estimates made before a render: each op's time over a packet
//! ([`op_nanoseconds`], the table the programs' weighted cost bounds use), what the estimates
//! need to know of the materials ([`material_costs`]) and a worker's memory
//! ([`worker_bytes`]). [`crate::frame::cost`] turns them into the frame's.

use super::MAX_LAYERS;
use crate::geometry::RAY_NANOS;
use crate::material::Material;
use poxel_vm::Op;

/// Nanoseconds one op costs over a full packet of 64 lanes, measured on the development
/// machine (`cargo bench --bench vm -- op_cost`: 21 ns for `add`, 142 for `sin`, 155 for
/// `exp`, 548 for `pow` with a different exponent per lane, 800 for 3-d `noise`, 970 for one
/// 3-d `fbm` octave; the MaterialX noises at their constants), for the frame estimate. Host
/// services count their per-lane work (a texture lookup, a shadow ray, the BVH query of a
/// secondary ray; the shading of the
/// secondary ray is counted separately). `program` is the op's program (an `fbm` whose
/// octave count is a constant costs that many octaves, otherwise 16, the interpreter's
/// clamp).
pub fn op_nanoseconds(program: &poxel_vm::Program, op: &Op) -> u64 {
    let n = |s: &poxel_vm::Shape| s.n() as u64;
    match op {
        Op::Noise { s, .. } => NOISE_NS * n(s),
        Op::Fbm { s, octaves, .. } => {
            let constant = program.consts.iter().find(|(r, _)| r == octaves);
            let octaves = constant.map_or(16.0, |&(_, v)| v.clamp(0.0, 16.0).ceil()) as u64;
            octaves.max(1) * NOISE_NS * n(s)
        }
        Op::MxNoise { s, .. } | Op::MxCell { s, .. } => MX_NOISE_NS * n(s),
        Op::MxNoise3 { s, .. } => 3 * MX_NOISE_NS * n(s),
        Op::MxFractal { s, octaves, .. } | Op::MxFractal3 { s, octaves, .. } => {
            let channels = if matches!(op, Op::MxFractal3 { .. }) {
                3
            } else {
                1
            };
            let constant = program.consts.iter().find(|(r, _)| r == octaves);
            let octaves = constant.map_or(16.0, |&(_, v)| v.clamp(0.0, 16.0).ceil()) as u64;
            octaves.max(1) * channels * MX_NOISE_NS * n(s)
        }
        Op::MxWorley { s, .. } | Op::MxWorley3 { s, .. } => {
            MX_WORLEY_CELL_NS * 3u64.pow(s.n() as u32)
        }
        Op::Pow { s, .. } => POW_NS * n(s),
        Op::Atan2 { s, .. }
        | Op::Sin { s, .. }
        | Op::Cos { s, .. }
        | Op::Tan { s, .. }
        | Op::Asin { s, .. }
        | Op::Acos { s, .. }
        | Op::Atan { s, .. }
        | Op::Exp { s, .. }
        | Op::Exp2 { s, .. }
        | Op::Log { s, .. } => TRANSCENDENTAL_NS * n(s),
        Op::Texture { .. } => TEXTURE_NS,
        Op::Visible { .. } | Op::Trace { .. } | Op::Bounce { .. } => RAY_NANOS * 64,
        Op::LightSample { .. } => LIGHT_SAMPLE_NS,
        Op::LightPick { .. } => LIGHT_PICK_NS,
        Op::Radiosity { .. } | Op::RadiosityIndirect { .. } => RADIOSITY_NS,
        _ => PLAIN_NS,
    }
}

/// An arithmetic, move, mask or control op over a packet.
const PLAIN_NS: u64 = 25;
/// `exp`, `exp2`, `log`, the trigonometric functions, per component.
const TRANSCENDENTAL_NS: u64 = 200;
/// `pow`, per component.
const POW_NS: u64 = 600;
/// One noise octave, per dimension.
const NOISE_NS: u64 = 350;
/// One octave of MaterialX's Perlin noise (`mxnoise`, `mxfractal`), per dimension and channel
/// (measured on an AMD EPYC: 556 ns 2-D, 940 3-D; `mxfractal` 1171 an octave in 3-D;
/// `mxnoise3` 3007 in 3-D; `mxcell` 437 in 3-D).
const MX_NOISE_NS: u64 = 450;
/// One cell of a MaterialX Worley search (`mxworley`, 9 cells in 2-D, 27 in 3-D; measured
/// 7514 ns 2-D, 29 660 3-D, 30 490 `mxworley3` 3-D).
const MX_WORLEY_CELL_NS: u64 = 1_200;
/// A trilinear texture lookup in every lane.
const TEXTURE_NS: u64 = 4_000;
/// A light sample in every lane.
const LIGHT_SAMPLE_NS: u64 = 2_000;
/// A light drawn from the light hierarchy and sampled, in every lane: a descent of the tree
/// (two importance evaluations per level, some twenty levels for a million emitters).
const LIGHT_PICK_NS: u64 = 200_000;
/// A radiosity lookup in every lane.
const RADIOSITY_NS: u64 = 1_500;

/// The renderer's own work per shaded sample: the surface at the hit, filling the packet's
/// fields, sorting by material, reading the result back. With [`RAY_NANOS`] calibrated on the
/// example scenes (`poxel render … --stats`: 430 ns per ray in the Cornell box on two
/// threads, everything included), so that the estimate stays above the real time.
pub const SHADING_NS: u64 = 400;

/// What the frame estimates need of the materials.
pub struct MaterialCosts {
    /// Worst-case nanoseconds per traced ray: its shading and the shadings of the transparent
    /// layers it may pass, with their BVH queries.
    pub per_ray_ns: f64,
    /// The most secondary rays one ray's shadings may ask for.
    pub branching: u64,
    /// The most expensive material and its nanoseconds per packet.
    pub costliest: (String, u64),
}

/// What the estimates need to know of `materials`.
pub fn material_costs(materials: &[Material]) -> MaterialCosts {
    // The most expensive material (ns per packet), and the most expensive and most tracing
    // of those that may let rays through.
    let mut costliest = (String::new(), 0u64);
    let (mut traces, mut layer_traces, mut layer_ns) = (0u64, 0u64, 0u64);
    let mut transparent = false;
    for m in materials {
        let program = m.program.program();
        let ns = m
            .program
            .weighted_cost_bound(|op| op_nanoseconds(program, op));
        if ns > costliest.1 {
            costliest = (m.name.clone(), ns);
        }
        traces = traces.max(m.traces);
        if m.may_be_transparent {
            transparent = true;
            layer_traces = layer_traces.max(m.traces);
            layer_ns = layer_ns.max(ns);
        }
    }
    // A ray is shaded at up to MAX_LAYERS transparent surfaces, then at the surface that
    // stops it; each of those shadings may trace.
    let layers = if transparent { MAX_LAYERS as u64 } else { 0 };
    // Per ray: its share of full packets, the BVH queries of the ray and its layers.
    let per_ray_ns = (costliest.1 + layers * layer_ns) as f64 / 64.0
        + (1 + layers) as f64 * (RAY_NANOS + SHADING_NS) as f64;
    MaterialCosts {
        per_ray_ns,
        branching: traces.saturating_add(layers.saturating_mul(layer_traces)),
        costliest,
    }
}

/// Bytes one worker holds while it shades camera rays in batches of `rays_per_batch` with
/// `materials`, up to `max_depth` secondary rays deep, in packets of at most `packet_width`
/// lanes: the packets of every ray depth (a group of `PACKETS_IN_FLIGHT` (16) packets in
/// flight at each depth, all of the full width but the last, which may be of any narrower
/// width, [`narrowest_width`](super::narrowest_width)), the ray-budget counters, the
/// per-call material buckets and, per ray a depth may hold, the lanes' information, the
/// gathered rays and their hits.
pub fn worker_bytes(
    materials: &[Material],
    max_depth: u32,
    packet_width: usize,
    rays_per_batch: usize,
) -> u64 {
    use std::mem::size_of;
    let nmat = materials.len() as u64;
    let levels = max_depth as u64 + 2;
    let registers = materials
        .iter()
        .map(|m| m.program.program().regs.len() as u64)
        .max()
        .unwrap_or(0);
    let in_flight = super::packet::PACKETS_IN_FLIGHT as u64;
    let narrower_lanes: u64 = poxel_vm::WIDTHS
        .iter()
        .filter(|&&w| w < packet_width)
        .map(|&w| w as u64)
        .sum();
    let group_lanes = in_flight * packet_width as u64;
    let packets = levels * registers * (group_lanes + narrower_lanes) * 4;
    let batch = rays_per_batch as u64;
    let counters = batch * 4;
    // A ray of a group: its lane's information, its gathered ray (packet and lane, weight,
    // tree, query, radiance), and in the level below its hit, bucket entry and the rays
    // behind it (blend, tree, query, radiance).
    let per_ray = size_of::<super::host::LaneInfo>()
        + 2 * (12 + size_of::<super::RayQuery>() + size_of::<glam::Vec3>())
        + size_of::<Option<crate::geometry::Hit>>()
        + 4;
    let scratch = batch * 256 + levels * (nmat * 48 + group_lanes * per_ray as u64);
    packets + counters + scratch
}
