//! What a program calls of its [`Host`]: one [`HostCall`] per method, finer than
//! [`Services`] (the `lights` service is three methods), so that an embedder answering some
//! methods and not others (a C host with NULL callbacks) can tell which ones a program needs;
//! and [`LightWatch`], the host a run goes through to catch a light count above the program's
//! light-loop bound.

use poxel_vm::host::{LaneMask, Vec3Lanes, Vec3LanesMut};
use poxel_vm::{Host, Op, Program, Services};

/// One method of [`Host`], as a program's code calls it.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum HostCall {
    /// [`Host::texture`] (op `tex`).
    Texture,
    /// [`Host::visible`] (op `visible`).
    Visible,
    /// [`Host::trace`] (op `trace`).
    Trace,
    /// [`Host::radiosity`] (op `radiosity`).
    Radiosity,
    /// [`Host::light_count`] (op `nlights`).
    LightCount,
    /// [`Host::light_sample`] (op `light`).
    LightSample,
    /// [`Host::light_pick`] (op `lightpick`).
    LightPick,
    /// [`Host::bounce`] (op `bounce`).
    Bounce,
    /// [`Host::light_pdf`] (op `lightpdf`).
    LightPdf,
    /// [`Host::sample`] (op `sample`).
    Sample,
    /// [`Host::radiosity_indirect`] (op `radind`).
    RadiosityIndirect,
}

impl HostCall {
    /// Every method, in the order of the [`Host`] trait.
    pub const ALL: [HostCall; 11] = [
        HostCall::Texture,
        HostCall::Visible,
        HostCall::Trace,
        HostCall::Radiosity,
        HostCall::LightCount,
        HostCall::LightSample,
        HostCall::LightPick,
        HostCall::Bounce,
        HostCall::LightPdf,
        HostCall::Sample,
        HostCall::RadiosityIndirect,
    ];

    /// The method's name in [`Host`] (and the name of its C callback).
    pub fn name(self) -> &'static str {
        match self {
            HostCall::Texture => "texture",
            HostCall::Visible => "visible",
            HostCall::Trace => "trace",
            HostCall::Radiosity => "radiosity",
            HostCall::LightCount => "light_count",
            HostCall::LightSample => "light_sample",
            HostCall::LightPick => "light_pick",
            HostCall::Bounce => "bounce",
            HostCall::LightPdf => "light_pdf",
            HostCall::Sample => "sample",
            HostCall::RadiosityIndirect => "radiosity_indirect",
        }
    }

    /// The service the method belongs to ([`Program::services`] reports services).
    pub fn service(self) -> Services {
        match self {
            HostCall::Texture => Services::TEXTURE,
            HostCall::Visible => Services::VISIBLE,
            HostCall::Trace | HostCall::Bounce => Services::TRACE,
            HostCall::Radiosity | HostCall::RadiosityIndirect => Services::RADIOSITY,
            HostCall::LightCount | HostCall::LightSample | HostCall::LightPdf => Services::LIGHTS,
            HostCall::Sample => Services::SAMPLER,
            HostCall::LightPick => Services::LIGHT_SELECTION,
        }
    }

    /// The method `op` calls, if it calls one.
    pub fn of(op: &Op) -> Option<HostCall> {
        Some(match op {
            Op::Texture { .. } => HostCall::Texture,
            Op::Visible { .. } => HostCall::Visible,
            Op::Trace { .. } => HostCall::Trace,
            Op::Radiosity { .. } => HostCall::Radiosity,
            Op::LightCount { .. } => HostCall::LightCount,
            Op::LightSample { .. } => HostCall::LightSample,
            Op::LightPick { .. } => HostCall::LightPick,
            Op::Bounce { .. } => HostCall::Bounce,
            Op::LightPdf { .. } => HostCall::LightPdf,
            Op::Sample { .. } => HostCall::Sample,
            Op::RadiosityIndirect { .. } => HostCall::RadiosityIndirect,
            _ => return None,
        })
    }

    /// The methods `program` calls, each once, in [`HostCall::ALL`]'s order.
    pub fn in_program(program: &Program) -> Vec<HostCall> {
        let mut calls: Vec<HostCall> = program.code.iter().filter_map(HostCall::of).collect();
        calls.sort_unstable();
        calls.dedup();
        calls
    }
}

/// The host of a run whose program asks for the light count: `host` itself, noting any
/// count above `bound` (the most lights the program's light loops visit), which the loops
/// would silently cut short.
pub(crate) struct LightWatch<'a> {
    host: &'a mut dyn Host,
    bound: u32,
    /// The largest count above the bound the host gave, if any.
    pub(crate) over: Option<u32>,
}

impl<'a> LightWatch<'a> {
    pub(crate) fn new(host: &'a mut dyn Host, bound: u32) -> LightWatch<'a> {
        LightWatch {
            host,
            bound,
            over: None,
        }
    }
}

/// Every method but `light_count` passes straight through.
impl Host for LightWatch<'_> {
    fn light_count(&mut self) -> u32 {
        let count = self.host.light_count();
        if count > self.bound {
            self.over = self.over.max(Some(count));
        }
        count
    }

    fn texture(
        &mut self,
        tex: u32,
        active: LaneMask,
        uv: [&[f32]; 2],
        width: &[f32],
        out: [&mut [f32]; 4],
    ) {
        self.host.texture(tex, active, uv, width, out)
    }

    fn visible(&mut self, active: LaneMask, p: Vec3Lanes, l: Vec3Lanes, dist: &[f32]) -> LaneMask {
        self.host.visible(active, p, l, dist)
    }

    fn trace(&mut self, active: LaneMask, o: Vec3Lanes, dir: Vec3Lanes, out: Vec3LanesMut) {
        self.host.trace(active, o, dir, out)
    }

    fn radiosity(&mut self, active: LaneMask, p: Vec3Lanes, n: Vec3Lanes, out: Vec3LanesMut) {
        self.host.radiosity(active, p, n, out)
    }

    fn light_sample(
        &mut self,
        active: LaneMask,
        index: &[f32],
        p: Vec3Lanes,
        n: Vec3Lanes,
        l: Vec3LanesMut,
        cl: Vec3LanesMut,
        dist: &mut [f32],
        pdf: &mut [f32],
    ) {
        self.host
            .light_sample(active, index, p, n, l, cl, dist, pdf)
    }

    fn light_pick(
        &mut self,
        active: LaneMask,
        slot: &[f32],
        p: Vec3Lanes,
        n: Vec3Lanes,
        l: Vec3LanesMut,
        cl: Vec3LanesMut,
        dist: &mut [f32],
        pdf: &mut [f32],
    ) {
        self.host.light_pick(active, slot, p, n, l, cl, dist, pdf)
    }

    fn bounce(
        &mut self,
        active: LaneMask,
        o: Vec3Lanes,
        dir: Vec3Lanes,
        n: Vec3Lanes,
        pdf: &[f32],
        out: Vec3LanesMut,
    ) {
        self.host.bounce(active, o, dir, n, pdf, out)
    }

    fn light_pdf(&mut self, active: LaneMask, out: &mut [f32]) {
        self.host.light_pdf(active, out)
    }

    fn sample(&mut self, active: LaneMask, dim: &[f32], out: Vec3LanesMut) {
        self.host.sample(active, dim, out)
    }

    fn radiosity_indirect(
        &mut self,
        active: LaneMask,
        p: Vec3Lanes,
        n: Vec3Lanes,
        out: Vec3LanesMut,
    ) {
        self.host.radiosity_indirect(active, p, n, out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every op of the instruction set, its operands zero.
    fn every_op() -> Vec<Op> {
        Op::MNEMONICS
            .iter()
            .map(|m| {
                let n = Op::signature(m).expect("a mnemonic of the table").len();
                Op::from_operands(m, &vec![0; n]).expect("zero fits every operand")
            })
            .collect()
    }

    #[test]
    fn every_op_that_calls_the_host_is_one_call_of_its_service() {
        let ops = every_op();
        assert!(ops.len() > 50, "the whole table");
        let mut seen = Vec::new();
        for op in &ops {
            match HostCall::of(op) {
                Some(call) => {
                    assert_eq!(call.service(), op.service(), "{op:?}");
                    seen.push(call);
                }
                None => assert_eq!(op.service(), Services::NONE, "{op:?} calls the host"),
            }
        }
        seen.sort_unstable();
        assert_eq!(seen, HostCall::ALL, "one op per method, every method");
        let mut names: Vec<&str> = HostCall::ALL.iter().map(|c| c.name()).collect();
        names.dedup();
        assert_eq!(names.len(), 11);
    }
}
