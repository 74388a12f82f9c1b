//! # poxel
//!
//! The commands of the `poxel` command line as a library: the binary (`src/main.rs`) parses
//! the arguments and calls them, and the Python package (`python/`) calls the same functions,
//! so a render, a compile or a benchmark made from Python checks its input, reports its errors
//! and gives its pixels exactly as the command does.

pub mod bake_cmd;
pub mod bench;
pub mod compile_cmd;
pub mod console;
pub mod program_cmd;
pub mod render_cmd;
pub mod run_info;
pub mod signals;
pub mod stress;
