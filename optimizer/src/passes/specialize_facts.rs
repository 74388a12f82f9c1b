//! Specialization on scene facts: the light count and the host services that exist.

use crate::walk::defined_values;
use crate::PassContext;
use poxel_compiler::ir::{Function, Inst, Opcode};
use poxel_vm::Services;

/// Replaces service calls by what the host returns when it lacks the service (the `Host`
/// trait's defaults: black texels, nothing occludes so `visible` is true, black `trace`,
/// `bounce` and `radiosity`, no lights and no light density, the middle of the unit cube for
/// `sample`) and `nlights` by `Facts::light_count`.
///
/// Exact given true facts: the replaced call returns exactly that constant for every lane.
/// Material parameters are `specialize_params`'s.
pub fn specialize_facts(f: &mut Function, cx: &PassContext) {
    let facts = cx.facts;
    for v in defined_values(&f.body) {
        let width = f.ty(v).width();
        let constant = |x: f32| Some(Inst::Const((0..width).map(|_| x).collect()));
        let has = |s: Services| facts.services.is_none_or(|have| have.contains(s));
        let new = match &f.value(v).inst {
            Inst::Texture(..) if !has(Services::TEXTURE) => constant(0.0),
            Inst::Op(op, _) => match op {
                Opcode::Visible if !has(Services::VISIBLE) => constant(1.0),
                Opcode::Trace | Opcode::Bounce if !has(Services::TRACE) => constant(0.0),
                Opcode::Radiosity | Opcode::RadiosityIndirect if !has(Services::RADIOSITY) => {
                    constant(0.0)
                }
                Opcode::LightSample | Opcode::LightPdf if !has(Services::LIGHTS) => constant(0.0),
                Opcode::Sample if !has(Services::SAMPLER) => constant(0.5),
                Opcode::LightPick if !has(Services::LIGHT_SELECTION) => constant(0.0),
                Opcode::LightCount if !has(Services::LIGHTS) => constant(0.0),
                Opcode::LightCount => facts.light_count.and_then(|n| constant(n as f32)),
                _ => None,
            },
            _ => None,
        };
        if let Some(inst) = new {
            f.values[v.0 as usize].inst = inst;
        }
    }
}
