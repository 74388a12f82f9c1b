//! [`Packet`]: the register file for one packet of samples, structure of arrays.
//!
//! Register `r` holds lanes `r * width .. (r + 1) * width` of one flat buffer, so each scalar
//! component of a field is one contiguous lane array and the interpreter's lane loops vectorize.

use crate::op::Reg;
use crate::program::{FieldSlot, FieldType, ParamBlock, ParamError, ParamSlot, RegType};
use crate::verify::VerifiedProgram;
use thiserror::Error;

/// The packet widths the interpreter is compiled for.
pub const WIDTHS: [usize; 4] = [8, 16, 32, 64];

/// The width chosen by benchmark (see `docs/vm.md`): dispatch is paid once per op for this many
/// samples, and the register file of a typical material still fits in L1/L2.
pub const DEFAULT_WIDTH: usize = 64;

/// Errors from building or filling a packet.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum PacketError {
    /// The width is not one of [`WIDTHS`].
    #[error("packet width {0} is not supported (use one of 8, 16, 32, 64)")]
    Width(usize),
    /// More lanes than the width.
    #[error("{len} lanes do not fit a packet of width {width}")]
    Len {
        /// Requested lanes.
        len: usize,
        /// The packet's width.
        width: usize,
    },
    /// The program has no such field.
    #[error("the program has no field `{0}`")]
    NoField(String),
    /// A parameter block that does not fit the program.
    #[error("{0}")]
    Params(#[from] ParamError),
}

/// The register file of one packet of samples.
#[derive(Clone, Debug)]
pub struct Packet {
    width: usize,
    len: usize,
    regs: Vec<f32>,
    /// One lane of registers the prologue runs in ([`Packet::bind_params`]), kept to reuse
    /// its allocation.
    uniform_scratch: Vec<f32>,
}

impl Packet {
    /// A packet of `width` lanes (all active) bound to `program`.
    pub fn new(program: &VerifiedProgram, width: usize) -> Result<Packet, PacketError> {
        if !WIDTHS.contains(&width) {
            return Err(PacketError::Width(width));
        }
        let mut p = Packet {
            width,
            len: width,
            regs: Vec::new(),
            uniform_scratch: Vec::new(),
        };
        p.bind(program);
        Ok(p)
    }

    /// Rebinds the packet to `program`, reusing its allocation: every field register is zeroed
    /// and the constants are filled in. Temporaries keep whatever the last run left there.
    ///
    /// # What needs a value before a run
    ///
    /// * **Constants** and **parameters**: filled here (the parameters with the values the
    ///   program was compiled with; [`Packet::bind_params`] gives others).
    /// * **Uniform registers** (the prologue's results): filled here with the values the
    ///   prologue computed for the program's own parameters when it was verified
    ///   ([`VerifiedProgram::uniform_values`]); [`Packet::bind_params`] runs it again for
    ///   another block.
    /// * **Fields**, read or written, in every lane: zeroed here. The host fills the fields a
    ///   program reads, but perhaps not all of them nor every lane; and a written field keeps
    ///   its pre-run value in every lane its writes skip (writes inside an `if` are masked),
    ///   so that value is observable and must not depend on an earlier packet.
    /// * **Temporaries**: nothing. The verifier's definite assignment proves that on every
    ///   path a temporary is written before it is read, and a masked write covers every lane
    ///   the later read is active in (control flow is structured: a lane that reaches the read
    ///   passed through the write while active). Ops combine lanes only position by position
    ///   and store only to active lanes, so a leftover in an inactive lane of a temporary never
    ///   reaches an active lane of anything. What a host service sees in its inactive lanes may
    ///   be leftovers (the [`Host`](crate::Host) contract ignores those lanes), and lanes at or
    ///   beyond [`len`](Packet::len) hold unspecified values, as before.
    ///
    /// So the fields of every lane below `len`, and every input of a host call in an active
    /// lane, are bit-identical whatever ran in this packet before (`tests/interp.rs`,
    /// `rebinding_after_another_packet_*`).
    pub fn bind(&mut self, program: &VerifiedProgram) {
        let p = program.program();
        let w = self.width;
        // Growing fills the new registers with zeros; shrinking keeps a prefix.
        self.regs.resize(p.regs.len() * w, 0.0);
        for run in program.field_runs() {
            self.regs[run.start * w..run.end * w].fill(0.0);
        }
        for &(r, v) in &p.consts {
            self.lanes_mut(r).fill(v);
        }
        for slot in &p.params {
            self.fill_param(slot, &slot.value);
        }
        for (&r, &v) in program
            .uniform_registers()
            .iter()
            .zip(program.uniform_values())
        {
            self.lanes_mut(r).fill(v);
        }
    }

    /// Zeroes every field register of `program` (the program this packet is bound to) for the
    /// next samples, as [`Packet::bind`] does, and keeps everything else binding filled: the
    /// constants, the parameters and the uniform registers (the code never writes them), so
    /// a block bound with [`Packet::bind_params`] stays without running the prologue again.
    pub fn clear_fields(&mut self, program: &VerifiedProgram) {
        let w = self.width;
        for run in program.field_runs() {
            self.regs[run.start * w..run.end * w].fill(0.0);
        }
    }

    /// Fills the parameter registers of `program` (the program this packet is bound to) with
    /// `block`, and the uniform registers with what the program's prologue computes from it
    /// (run here, once, on one lane): uniform values, the same in every lane, until the next
    /// bind.
    pub fn bind_params(
        &mut self,
        program: &VerifiedProgram,
        block: &ParamBlock,
    ) -> Result<(), PacketError> {
        let p = program.program();
        let expected = p.param_components();
        if block.values().len() != expected || self.regs.len() < p.regs.len() * self.width {
            return Err(PacketError::Params(ParamError::Layout {
                expected,
                found: block.values().len(),
            }));
        }
        let mut offset = 0;
        for slot in &p.params {
            let n = slot.ty.components();
            self.fill_param(slot, &block.values()[offset..offset + n]);
            offset += n;
        }
        let mut scratch = std::mem::take(&mut self.uniform_scratch);
        let values = program.eval_prologue(block.values(), &mut scratch);
        for (&r, &v) in program.uniform_registers().iter().zip(values) {
            self.lanes_mut(r).fill(v);
        }
        self.uniform_scratch = scratch;
        Ok(())
    }

    fn fill_param(&mut self, slot: &ParamSlot, value: &[f32]) {
        let mask = slot.ty == FieldType::Bool;
        for (k, &x) in value.iter().enumerate() {
            let v = if mask { mask_value(x != 0.0) } else { x };
            self.lanes_mut(Reg(slot.reg.0 + k as u16)).fill(v);
        }
    }

    /// The number of lanes per register.
    #[inline]
    pub fn width(&self) -> usize {
        self.width
    }

    /// The number of lanes that hold samples (the rest are ignored).
    #[inline]
    pub fn len(&self) -> usize {
        self.len
    }

    /// True if no lane holds a sample.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Sets how many lanes, from lane 0, hold samples.
    pub fn set_len(&mut self, len: usize) -> Result<(), PacketError> {
        if len > self.width {
            return Err(PacketError::Len {
                len,
                width: self.width,
            });
        }
        self.len = len;
        Ok(())
    }

    /// The lanes of register `r`. Panics if `r` is out of range.
    #[inline]
    pub fn lanes(&self, r: Reg) -> &[f32] {
        let w = self.width;
        &self.regs[r.index() * w..(r.index() + 1) * w]
    }

    /// The lanes of register `r`, mutably. Panics if `r` is out of range.
    #[inline]
    pub fn lanes_mut(&mut self, r: Reg) -> &mut [f32] {
        let w = self.width;
        &mut self.regs[r.index() * w..(r.index() + 1) * w]
    }

    /// The whole register file, `width` lanes per register.
    #[inline]
    pub fn registers(&self) -> &[f32] {
        &self.regs
    }

    /// The whole register file, mutably (the interpreter's view).
    pub(crate) fn registers_mut(&mut self) -> &mut [f32] {
        &mut self.regs
    }

    /// Writes `value` (one number per component) into `field` at `lane`. Booleans are true
    /// for non-zero values.
    pub fn set(&mut self, field: &FieldSlot, lane: usize, value: &[f32]) {
        for (c, &v) in value.iter().enumerate().take(field.ty.components()) {
            let stored = match field.ty.reg_type() {
                RegType::Mask => mask_value(v != 0.0),
                RegType::Float => v,
            };
            self.lanes_mut(Reg(field.reg.0 + c as u16))[lane] = stored;
        }
    }

    /// Reads `field` at `lane`, one number per component (booleans as 0 or 1).
    pub fn get(&self, field: &FieldSlot, lane: usize) -> [f32; 3] {
        let mut out = [0.0; 3];
        for (c, o) in out.iter_mut().enumerate().take(field.ty.components()) {
            let v = self.lanes(Reg(field.reg.0 + c as u16))[lane];
            *o = match field.ty {
                FieldType::Bool => (v.to_bits() != 0) as u32 as f32,
                _ => v,
            };
        }
        out
    }
}

/// The stored form of a mask lane.
pub(crate) fn mask_value(b: bool) -> f32 {
    f32::from_bits(if b { u32::MAX } else { 0 })
}
