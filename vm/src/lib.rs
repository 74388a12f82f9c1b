//! # poxel-vm
//!
//! The register-based packet VM that poxel shader programs compile to.
#![deny(missing_docs)]

pub mod asm;
pub mod host;
mod interp;
pub mod math;
pub mod mx_noise;
pub mod noise;
pub mod op;
pub mod packet;
pub mod program;
pub mod testing;
pub mod text;
pub mod verify;

pub use host::Host;
pub use interp::{run_scalar, Isa, ScalarError, Suspension, Vm};
pub use op::{Kind, Op, Reg, Section, Services, Shape};
pub use packet::{Packet, PacketError, DEFAULT_WIDTH, WIDTHS};
pub use program::{
    builtin_field, BuiltinField, FieldSlot, FieldType, ParamBlock, ParamError, ParamSlot, Program,
    RegType, BUILTIN_FIELDS,
};
pub use testing::{TestHost, TestLight};
pub use verify::{verify, VerifiedProgram, VerifyError};
