//! The passes, one per file; each is `fn(&mut Function, &PassContext)`.

pub mod approximate;
pub mod convert_ifs;
pub mod eliminate_dead_code;
pub mod eliminate_dead_stores;
pub mod fold_branches;
pub mod fold_constants;
pub mod forward_stores;
pub mod fuse_mad;
pub mod hoist_invariants;
pub mod narrow_visibility;
pub mod number_values;
pub mod simplify;
pub mod specialize_facts;
pub mod specialize_params;
pub mod unroll_loops;
