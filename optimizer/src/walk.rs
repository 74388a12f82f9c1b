//! The optimizer's predicates over IR instructions and blocks (host services, purity,
//! interchangeable types, branches that may run for more lanes). The walkers the passes use
//! are the compiler's ([`poxel_compiler::ir::walk`], re-exported here with
//! [`compact`]).

pub use poxel_compiler::ir::compact;
pub use poxel_compiler::ir::walk::*;
use poxel_compiler::ir::{Block, Function, Inst, Opcode, Stmt, Storage};
use poxel_compiler::types::Type;
use poxel_vm::Services;

/// True for opcodes that call a host service whose result depends on the scene (not CSE-able:
/// two shadow rays may be sampled differently by a stochastic host). The light count is the
/// one service answer that is the same for every lane and call.
pub fn is_service(op: Opcode) -> bool {
    op.service() != Services::NONE && op != Opcode::LightCount
}

/// Two types whose values occupy the same registers of the same class, so one value may stand
/// for the other (`int`/`float`, `vec3`/`color`).
pub fn compatible(a: Type, b: Type) -> bool {
    a.width() == b.width() && (a == Type::Bool) == (b == Type::Bool)
}

/// True if the definition `inst` may run for other lanes or at another place with the same
/// result: not a host service, not a texture lookup, and not a load of a storage in
/// `stored` (written meanwhile).
pub fn is_pure(inst: &Inst, stored: &[Storage]) -> bool {
    match inst {
        Inst::Op(op, _) => !is_service(*op),
        Inst::Load(st) => !stored.contains(st),
        Inst::Texture(..) => false,
        Inst::Const(_) | Inst::Param(_) | Inst::Swizzle(..) | Inst::Construct(_) => true,
    }
}

/// Which values are *uniform*: computed from constants and run-time parameters alone (no
/// field, variable, texture or host service but the light count), so every lane of a run
/// has the same value. The arena must be in definition order (as `compact` leaves it).
pub fn uniform_values(f: &Function) -> Vec<bool> {
    uniform_values_where(f, is_service)
}

/// For a block of only definitions and stores, whose definitions are pure (no host service, no
/// texture, no load of a storage after the block stored it) and which stores no boolean:
/// the number of definitions and the storages stored, in store order (repeats kept). `None`
/// for any other block. (Such a block may run for more lanes than entered it.)
pub fn pure_branch(f: &Function, b: &Block) -> Option<(usize, Vec<Storage>)> {
    let mut defs = 0;
    let mut stored: Vec<Storage> = Vec::new();
    for s in b {
        match s {
            Stmt::Def(v) => {
                defs += 1;
                if !is_pure(&f.value(*v).inst, &stored) {
                    return None;
                }
            }
            Stmt::Store(st, _, _) => {
                if f.storage_ty(*st) == Type::Bool {
                    return None;
                }
                stored.push(*st);
            }
            _ => return None,
        }
    }
    Some((defs, stored))
}
