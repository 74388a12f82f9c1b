//! Statuses and errors: what a call returns, the message of the last failure, and the guard
//! every entry point runs under (no failure or panic crosses the boundary unreported).

use poxel_embed::EmbedError;
use std::cell::RefCell;
use std::ffi::{c_char, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// What a call did: `PXL_STATUS_OK`, or why it did nothing.
#[repr(C)]
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum PxlStatus {
    /// Done.
    Ok = 0,
    /// A pointer argument that must not be null was null.
    NullArgument = 1,
    /// A pointer argument not aligned for its type.
    Misaligned = 2,
    /// A number out of its range: a lane, a component, a width, a count, an index, a level,
    /// a type, a value that does not fit.
    OutOfRange = 3,
    /// A handle that is not a live handle of the kind the function takes (freed, never made,
    /// or of another kind).
    InvalidHandle = 4,
    /// A packet made by another program.
    WrongProgram = 5,
    /// Source with errors: [`pxl_last_error`] has the diagnostics.
    SourceError = 6,
    /// A material that does not compile (unknown name or parameter, wrong parameter type, a
    /// program the VM refuses to run — too costly, too many registers): [`pxl_last_error`]
    /// has the diagnostics.
    CompileError = 7,
    /// The program has no field of that name.
    NoField = 8,
    /// A string that is not UTF-8.
    InvalidUtf8 = 9,
    /// The packet is in use by another thread.
    Busy = 10,
    /// An internal error (a bug in poxel), caught before it crossed the boundary.
    Panic = 11,
    /// The program has no run-time parameter of that name (nor did its material).
    NoParam = 12,
    /// The parameter's value is folded into the program: it was compiled specialized
    /// ([`pxl_compile`] at `-O2`/`-O3`); compile it with [`pxl_compile_generic`] to vary it.
    Specialized = 13,
    /// The program calls a host callback that the `PxlHost` given to [`pxl_run`] does not
    /// have (NULL, or past its `struct_size`): the message names it. Nothing ran.
    MissingService = 14,
    /// More lights than the program's light loops visit (its session's light-loop bound,
    /// `PXL_DEFAULT_LIGHT_LOOP_BOUND` unless set): the host's `light_count` (from [`pxl_run`],
    /// before anything runs; after the run, its outputs partial, if the answer changed during
    /// it) or `PxlFacts.light_count` (from [`pxl_compile`]). Set a bound that covers it
    /// ([`pxl_session_set_light_loop_bound`]) and compile again.
    TooManyLights = 15,
}

/// A failed call: its status and message.
pub(crate) struct Failure(pub(crate) PxlStatus, pub(crate) String);

impl From<EmbedError> for Failure {
    fn from(e: EmbedError) -> Failure {
        let status = match &e {
            EmbedError::Source(_) => PxlStatus::SourceError,
            EmbedError::Compile(_) => PxlStatus::CompileError,
            // The program exceeds a limit of the VM (or a compiler bug made it wrong): the
            // material does not compile, whatever the cause.
            EmbedError::Verify(_) => PxlStatus::CompileError,
            EmbedError::Packet(_)
            | EmbedError::Components { .. }
            | EmbedError::Component { .. }
            | EmbedError::Lane { .. }
            | EmbedError::LightLoopBound { .. }
            | EmbedError::ErrorBudget(_) => PxlStatus::OutOfRange,
            EmbedError::NoField(_) => PxlStatus::NoField,
            EmbedError::NoParam { .. } => PxlStatus::NoParam,
            EmbedError::Specialized { .. } => PxlStatus::Specialized,
            EmbedError::ParamValue { .. } => PxlStatus::OutOfRange,
            EmbedError::WrongShader { .. } => PxlStatus::WrongProgram,
            EmbedError::TooManyLights { .. } => PxlStatus::TooManyLights,
        };
        Failure(status, e.to_string())
    }
}

/// What a call that hands nothing back gives: done, or the failure.
pub(crate) type Outcome = Result<(), Failure>;

thread_local! {
    /// The message of the last call on this thread that failed.
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

fn set_last_error(message: &str) {
    LAST_ERROR.with(|e| *e.borrow_mut() = c_string(message));
}

/// `s` as a C string: a NUL inside it (from a source file, say) would end the C string early,
/// so it is written `\0`.
pub(crate) fn c_string(s: &str) -> CString {
    CString::new(s.replace('\0', "\\0")).unwrap_or_default()
}

/// Runs `body`, turning a failure or a panic into a status and the thread's last error.
pub(crate) fn guard(body: impl FnOnce() -> Outcome) -> PxlStatus {
    match catch_unwind(AssertUnwindSafe(body)) {
        Ok(Ok(())) => PxlStatus::Ok,
        Ok(Err(Failure(status, message))) => {
            set_last_error(&message);
            status
        }
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_string());
            set_last_error(&format!("internal error: {what}"));
            PxlStatus::Panic
        }
    }
}

/// A failure of `status` with `message`.
pub(crate) fn fail<T>(status: PxlStatus, message: impl Into<String>) -> Result<T, Failure> {
    Err(Failure(status, message.into()))
}

/// The message of the last call on this thread that did not return `PXL_STATUS_OK` (an empty
/// string if none failed): for source or materials with errors, the rendered diagnostics.
/// Valid until the next failing call on this thread; never NULL.
#[no_mangle]
pub extern "C" fn pxl_last_error() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}
