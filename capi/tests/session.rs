//! Session settings through the exported functions: the `-O3` error budget reaches the
//! compiles that follow it (a program compiled under another budget is another program) and
//! bad budgets are refused, the session unchanged.

use poxel::*;
use std::ffi::CStr;
use std::ptr::{null, null_mut};

fn ok(status: PxlStatus) {
    assert_eq!(status, PxlStatus::Ok, "{:?}", unsafe {
        CStr::from_ptr(pxl_last_error())
    });
}

/// Compiles `m` at `level` in `session`; the program is freed.
fn compile(session: *mut PxlSession, level: u32) {
    let mut program = null_mut();
    unsafe {
        ok(pxl_compile(
            session,
            c"m".as_ptr(),
            level,
            null(),
            0,
            null(),
            &mut program,
        ));
        ok(pxl_program_free(program));
    }
}

fn cached(session: *mut PxlSession) -> usize {
    let mut n = 0;
    unsafe { ok(pxl_session_cached_programs(session, &mut n)) };
    n
}

#[test]
fn the_error_budget_applies_to_later_o3_compiles_and_bad_budgets_are_refused() {
    let mut session = null_mut();
    unsafe {
        ok(pxl_session_new(&mut session));
        ok(pxl_session_add_source(
            session,
            c"m.pxl".as_ptr(),
            c"material m = marble() >> constant();\n".as_ptr(),
        ));
    }
    compile(session, 3);
    compile(session, 2);
    assert_eq!(cached(session), 2);
    // The same budget again: the same program, nothing compiled.
    unsafe {
        ok(pxl_session_set_error_budget(
            session,
            PXL_DEFAULT_ERROR_BUDGET,
        ))
    };
    compile(session, 3);
    assert_eq!(cached(session), 2);
    // Another budget: -O3 compiles another program; -O2 does not use it.
    unsafe { ok(pxl_session_set_error_budget(session, PXL_MAX_ERROR_BUDGET)) };
    compile(session, 3);
    compile(session, 2);
    assert_eq!(cached(session), 3);
    for bad in [f32::NAN, -1.0, 1.5, f32::INFINITY] {
        let status = unsafe { pxl_session_set_error_budget(session, bad) };
        assert_eq!(status, PxlStatus::OutOfRange, "{bad}");
        let message = unsafe { CStr::from_ptr(pxl_last_error()) }.to_string_lossy();
        assert!(message.contains("error budget"), "{message}");
    }
    // Refused budgets left the session's: compiling again finds the program.
    compile(session, 3);
    assert_eq!(cached(session), 3);
    unsafe { ok(pxl_session_free(session)) };
}
