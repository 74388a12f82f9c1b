//! [`Packet`]: the register file for one packet of samples, structure of arrays.
//!
//! Register `r` holds lanes `r * width .. (r + 1) * width` of one flat buffer, so each scalar
//! component of a field is one contiguous lane array and the interpreter's lane loops vectorize.

use crate::op::Reg;
use crate::program::{FieldSlot, FieldType, RegType};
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
}

/// The register file of one packet of samples.
#[derive(Clone, Debug)]
pub struct Packet {
    width: usize,
    len: usize,
    regs: Vec<f32>,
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
        };
        p.bind(program);
        Ok(p)
    }

    /// Rebinds the packet to `program`, reusing its allocation: every register is zeroed and
    /// the constants are filled in.
    pub fn bind(&mut self, program: &VerifiedProgram) {
        let p = program.program();
        self.regs.clear();
        self.regs.resize(p.regs.len() * self.width, 0.0);
        for &(r, v) in &p.consts {
            self.lanes_mut(r).fill(v);
        }
    }

    /// The number of lanes per register.
    pub fn width(&self) -> usize {
        self.width
    }

    /// The number of lanes that hold samples (the rest are ignored).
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
    pub fn lanes(&self, r: Reg) -> &[f32] {
        let w = self.width;
        &self.regs[r.index() * w..(r.index() + 1) * w]
    }

    /// The lanes of register `r`, mutably. Panics if `r` is out of range.
    pub fn lanes_mut(&mut self, r: Reg) -> &mut [f32] {
        let w = self.width;
        &mut self.regs[r.index() * w..(r.index() + 1) * w]
    }

    /// The whole register file, `width` lanes per register.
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
