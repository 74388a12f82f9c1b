//! # poxel-capi
//!
//! The C interface to [`poxel_embed`]: `libpoxel.so` / `libpoxel.a` with the header
//! `capi/include/poxel.h`, generated from these files by cbindgen (`cbindgen.toml` beside
//! `Cargo.toml`; `tests/header.rs` fails when the checked-in header is out of date and
//! rewrites it with `POXEL_BLESS=1`). The rules a C caller needs are in the header; in short:
//!
//! * Every function returns a [`PxlStatus`]; on anything but `PXL_STATUS_OK`,
//!   [`pxl_last_error`] holds the message (for source with errors: the rendered diagnostics,
//!   with file, line and column).
//! * Handles (`PxlSession*`, `PxlProgram*`, `PxlPacket*`) are opaque numbers, never
//!   dereferenced: every call looks them up in a table of live handles, so a freed handle, a
//!   handle of the wrong kind or a made-up pointer gives `PXL_STATUS_INVALID_HANDLE`, never
//!   undefined behaviour. Numbers are not reused.
//! * Null pointers, misaligned pointers and out-of-range numbers give a status. What cannot
//!   be checked: that a non-null, aligned pointer points to as many valid values as its length
//!   argument says.
//! * No panic crosses the boundary: each call runs under `catch_unwind` and a panic becomes
//!   `PXL_STATUS_PANIC`.
//! * A program may be shared by threads (it is immutable); a packet belongs to one thread at
//!   a time (a second thread using it meanwhile gets `PXL_STATUS_BUSY`); a session may be used
//!   from any thread, one call at a time (calls are serialized).
//!
//! The crate in files, one concern each: `version`, `status` (statuses, the last error, the guard),
//! `check` (the argument checks every entry point makes), `handles` (the opaque types and the
//! table of live handles), `session` (sessions and compiling), `program` (program queries),
//! `packet` (filling and reading packets) and `host` (the callbacks and `pxl_run`). cbindgen
//! reads them through the `mod` lines below, in this order: the header lists the functions
//! in the order it reads them.
#![deny(missing_docs)]

// The order of these modules is the header's: cbindgen lists the functions in the order it
// reads them (a blank line between them keeps rustfmt from sorting them).
mod version;

mod status;

mod check;
mod handles;

mod session;

mod program;

mod packet;

mod host;

pub use handles::{PxlPacket, PxlProgram, PxlSession};
pub use host::*;
pub use packet::*;
pub use program::*;
pub use session::*;
pub use status::{pxl_last_error, PxlStatus};
pub use version::*;
