//! Sessions and compiling: sources in, programs out (parameter values, facts, levels).

use crate::check::{check_ptr, read_ptr, read_slice, read_str, write_out, Most};
use crate::handles::{free, register, session_of, Kind, Object, PxlProgram, PxlSession};
use crate::program::program_object;
use crate::status::{fail, guard, Failure, Outcome, PxlStatus};
use poxel_embed::{Facts, Level, Request, Services, Session, Value};
use std::ffi::c_char;
use std::sync::{Arc, Mutex};

/// The light-loop bound of a new session: the most lights one `each_light` visits (a host's
/// `light_count` above it is `PXL_STATUS_TOO_MANY_LIGHTS`) until
/// [`pxl_session_set_light_loop_bound`] sets another.
pub const PXL_DEFAULT_LIGHT_LOOP_BOUND: u32 = 64;

/// The largest light-loop bound [`pxl_session_set_light_loop_bound`] takes: the most
/// iterations the VM lets one loop have.
pub const PXL_MAX_LIGHT_LOOP_BOUND: u32 = 65536;

/// The `-O3` error budget of a new session ([`pxl_session_set_error_budget`]).
pub const PXL_DEFAULT_ERROR_BUDGET: f32 = 1e-5;

/// The largest error budget [`pxl_session_set_error_budget`] takes (a relative error of 100%).
pub const PXL_MAX_ERROR_BUDGET: f32 = 1.0;

/// How many compiled programs a new session keeps for requests asked again
/// ([`pxl_session_set_cache_capacity`]).
pub const PXL_DEFAULT_CACHE_CAPACITY: usize = 256;

/// An optimization level. `O1` and `O2` give the same bits as `O0`.
#[repr(C)]
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum PxlLevel {
    /// No optimization.
    O0 = 0,
    /// Cheap exact passes.
    O1 = 1,
    /// Every exact pass plus specialization on the facts.
    O2 = 2,
    /// `O2` plus approximations within the session's error budget
    /// ([`pxl_session_set_error_budget`]).
    O3 = 3,
}

/// The type of a field or a parameter value.
#[repr(C)]
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum PxlType {
    /// One float.
    Float = 0,
    /// An integer (held exactly in a float, |n| ≤ 2^24).
    Int = 1,
    /// A boolean (0 false, anything else true).
    Bool = 2,
    /// Two floats.
    Vec2 = 3,
    /// Three floats.
    Vec3 = 4,
    /// Three floats, linear RGB.
    Color = 5,
    /// A string (a file name); only for parameters.
    String = 6,
}

/// A parameter value: for [`pxl_compile`] (in) and [`pxl_program_param`] (out).
#[repr(C)]
#[derive(Copy, Clone, Debug)]
pub struct PxlParam {
    /// The parameter's name (UTF-8, NUL-terminated).
    pub name: *const c_char,
    /// The value's type, a `PxlType` (`PXL_TYPE_COLOR` and `PXL_TYPE_VEC3` are the same).
    pub ty: u32,
    /// The value's components (`value[0]` for float, int — integral — and bool).
    pub value: [f32; 3],
    /// For `PXL_TYPE_STRING`: the string (UTF-8, NUL-terminated); else ignored.
    pub string: *const c_char,
}

/// What the embedder knows about its scene, for `-O2` specialization.
#[repr(C)]
#[derive(Copy, Clone, Debug)]
pub struct PxlFacts {
    /// The exact number of lights, or -1 for unknown.
    pub light_count: i64,
    /// The services the host answers (`PXL_SERVICE_*` bits), or -1 for unknown.
    pub services: i64,
}

/// Makes a session with the standard library loaded: `*out` gets its handle.
///
/// # Safety
/// `out` must be NULL or point to a writable `PxlSession*`.
#[no_mangle]
pub unsafe extern "C" fn pxl_session_new(out: *mut *mut PxlSession) -> PxlStatus {
    guard(|| {
        check_ptr(out.cast_const(), "out")?;
        let handle = register(Object::Session(Arc::new(Mutex::new(Session::new()))));
        // Safety: `out` is checked; valid by the caller's contract.
        unsafe { write_out(out, "out", handle as *mut PxlSession) }
    })
}

/// Frees a session (NULL: nothing to do). Programs compiled in it stay valid.
///
/// # Safety
/// None beyond the handle rules: any value is checked.
#[no_mangle]
pub unsafe extern "C" fn pxl_session_free(session: *mut PxlSession) -> PxlStatus {
    guard(|| free(session as usize, Kind::Session))
}

/// Adds a `.pxl` file's text under `name` (the name diagnostics show).
/// `PXL_STATUS_SOURCE_ERROR` if it does not parse or check; the session is then as before.
///
/// # Safety
/// `name` and `text` must be NULL or NUL-terminated strings.
#[no_mangle]
pub unsafe extern "C" fn pxl_session_add_source(
    session: *mut PxlSession,
    name: *const c_char,
    text: *const c_char,
) -> PxlStatus {
    guard(|| {
        let s = session_of(session)?;
        // Safety: NUL-terminated by the caller's contract.
        let (name, text) = unsafe { (read_str(name, "name")?, read_str(text, "text")?) };
        let mut s = s.lock().unwrap_or_else(|e| e.into_inner());
        Ok(s.add_source(name, text)?)
    })
}

/// Bounds every light loop (`each_light`) of programs compiled from now on to `lights`
/// iterations: the most lights the host will ever report (`PXL_DEFAULT_LIGHT_LOOP_BOUND`, 64,
/// until set). A run whose host reports more lights than its program's bound is refused with
/// `PXL_STATUS_TOO_MANY_LIGHTS`, never cut short. At most `PXL_MAX_LIGHT_LOOP_BOUND` (the
/// most iterations the VM lets a loop have; `PXL_STATUS_OUT_OF_RANGE` above it, the session
/// unchanged); 0 is taken as 1. A material whose loops nest may still be too costly for the VM
/// at a large bound: its compile gives `PXL_STATUS_COMPILE_ERROR` with the reason.
///
/// # Safety
/// None beyond the handle rules.
#[no_mangle]
pub unsafe extern "C" fn pxl_session_set_light_loop_bound(
    session: *mut PxlSession,
    lights: u32,
) -> PxlStatus {
    guard(|| {
        let s = session_of(session)?;
        let mut s = s.lock().unwrap_or_else(|e| e.into_inner());
        Ok(s.set_light_loop_bound(lights)?)
    })
}

/// Sets the `-O3` error budget of programs compiled from now on: the largest error, relative
/// to its result, one approximated operation may add (`PXL_DEFAULT_ERROR_BUDGET`, 1e-5, until
/// set; 0 approximates nothing). From 0 to `PXL_MAX_ERROR_BUDGET` (`PXL_STATUS_OUT_OF_RANGE`
/// otherwise, NaN included; the session unchanged). Programs compiled before keep theirs;
/// below `-O3` it is not used.
///
/// # Safety
/// None beyond the handle rules.
#[no_mangle]
pub unsafe extern "C" fn pxl_session_set_error_budget(
    session: *mut PxlSession,
    budget: f32,
) -> PxlStatus {
    guard(|| {
        let s = session_of(session)?;
        let mut s = s.lock().unwrap_or_else(|e| e.into_inner());
        Ok(s.set_error_budget(budget)?)
    })
}

/// `*out` = how many compiled programs the session keeps for requests asked again: at most
/// its cache capacity (`PXL_DEFAULT_CACHE_CAPACITY` until set), the least recently used
/// dropped first, so that memory stays bounded however many distinct programs it compiles.
///
/// # Safety
/// `out` must be NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn pxl_session_cached_programs(
    session: *mut PxlSession,
    out: *mut usize,
) -> PxlStatus {
    guard(|| {
        let s = session_of(session)?;
        let count = s.lock().unwrap_or_else(|e| e.into_inner()).cached_shaders();
        // Safety: checked in `write_out`; valid by the caller's contract.
        unsafe { write_out(out, "out", count) }
    })
}

/// Keeps at most `capacity` compiled programs in the session from now on, dropping the least
/// recently used beyond it (0: none; every compile compiles). Program handles stay valid.
///
/// # Safety
/// None beyond the handle rules.
#[no_mangle]
pub unsafe extern "C" fn pxl_session_set_cache_capacity(
    session: *mut PxlSession,
    capacity: usize,
) -> PxlStatus {
    guard(|| {
        let s = session_of(session)?;
        s.lock()
            .unwrap_or_else(|e| e.into_inner())
            .set_cache_capacity(capacity);
        Ok(())
    })
}

/// Drops every compiled program the session keeps (program handles stay valid): the memory of
/// programs no handle holds goes back.
///
/// # Safety
/// None beyond the handle rules.
#[no_mangle]
pub unsafe extern "C" fn pxl_session_clear_cache(session: *mut PxlSession) -> PxlStatus {
    guard(|| {
        let s = session_of(session)?;
        s.lock().unwrap_or_else(|e| e.into_inner()).clear_cache();
        Ok(())
    })
}

/// The value of one [`PxlParam`].
///
/// # Safety
/// The param's strings must be NULL or NUL-terminated.
unsafe fn param_value(p: &PxlParam) -> Result<(String, Value), Failure> {
    // Safety: NUL-terminated by the caller's contract.
    let name = unsafe { read_str(p.name, "param.name")? }.to_string();
    let [x, y, z] = p.value;
    const FLOAT: u32 = PxlType::Float as u32;
    const INT: u32 = PxlType::Int as u32;
    const BOOL: u32 = PxlType::Bool as u32;
    const VEC2: u32 = PxlType::Vec2 as u32;
    const VEC3: u32 = PxlType::Vec3 as u32;
    const COLOR: u32 = PxlType::Color as u32;
    const STRING: u32 = PxlType::String as u32;
    let value = match p.ty {
        FLOAT => Value::Float(x),
        INT => {
            if x.fract() != 0.0 || !(-16_777_216.0..=16_777_216.0).contains(&x) {
                return fail(
                    PxlStatus::OutOfRange,
                    format!("int parameter `{name}`: {x} is not an integer of at most 2^24"),
                );
            }
            Value::Int(x as i32)
        }
        BOOL => Value::Bool(x != 0.0),
        VEC2 => Value::Vec2([x, y]),
        VEC3 | COLOR => Value::Vec3([x, y, z]),
        // Safety: NUL-terminated by the caller's contract.
        STRING => Value::Str(unsafe { read_str(p.string, "param.string")? }.to_string()),
        t => {
            return fail(
                PxlStatus::OutOfRange,
                format!("parameter `{name}`: type {t} is not a PxlType"),
            )
        }
    };
    Ok((name, value))
}

/// The level of a C enum value (checked: C may pass any integer).
fn level_of(level: u32) -> Result<Level, Failure> {
    Ok(match level {
        0 => Level::O0,
        1 => Level::O1,
        2 => Level::O2,
        3 => Level::O3,
        _ => return fail(PxlStatus::OutOfRange, format!("level {level} (0 to 3)")),
    })
}

/// Compiles `material` at `level` (a `PxlLevel`) with the given parameter values (the
/// others keep their defaults) and facts (NULL: nothing known): `*out` gets the program.
/// At `-O2`/`-O3` the program is specialized on the parameter values (they are folded into
/// its code, which has no run-time parameters left); at `-O0`/`-O1` it is generic, as with
/// [`pxl_compile_generic`]. `PXL_STATUS_COMPILE_ERROR` with the diagnostics if it does not
/// compile. Asking again with the same arguments compiles nothing (the session keeps its most
/// recently used programs by what they were specialized on, up to its cache capacity) but
/// gives a new handle.
///
/// # Safety
/// `material` must be NULL or NUL-terminated; `params` NULL (with `param_count` 0) or
/// pointing to `param_count` parameters; `facts` NULL or valid; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn pxl_compile(
    session: *mut PxlSession,
    material: *const c_char,
    level: u32,
    params: *const PxlParam,
    param_count: usize,
    facts: *const PxlFacts,
    out: *mut *mut PxlProgram,
) -> PxlStatus {
    // Safety: the caller's contract, passed on.
    guard(|| unsafe {
        compile(
            session,
            material,
            level,
            params,
            param_count,
            facts,
            false,
            out,
        )
    })
}

/// As [`pxl_compile`], but the program is generic at every level: its numeric, vector,
/// colour, int and bool parameters stay run-time parameters ([`pxl_program_param_slot`]),
/// starting at the values given (the others at their defaults), and each packet may be given
/// other values ([`pxl_packet_set_param`]) without compiling again. One generic program
/// serves every material of its graph; it gives the same bits as the program specialized on
/// the same values up to `-O2` (at `-O3` within its error budget), usually a little slower
/// (`docs/embedding.md`).
///
/// # Safety
/// As [`pxl_compile`].
#[no_mangle]
pub unsafe extern "C" fn pxl_compile_generic(
    session: *mut PxlSession,
    material: *const c_char,
    level: u32,
    params: *const PxlParam,
    param_count: usize,
    facts: *const PxlFacts,
    out: *mut *mut PxlProgram,
) -> PxlStatus {
    // Safety: the caller's contract, passed on.
    guard(|| unsafe {
        compile(
            session,
            material,
            level,
            params,
            param_count,
            facts,
            true,
            out,
        )
    })
}

/// The body of [`pxl_compile`] and [`pxl_compile_generic`].
///
/// # Safety
/// As [`pxl_compile`].
#[allow(clippy::too_many_arguments)]
unsafe fn compile(
    session: *mut PxlSession,
    material: *const c_char,
    level: u32,
    params: *const PxlParam,
    param_count: usize,
    facts: *const PxlFacts,
    generic: bool,
    out: *mut *mut PxlProgram,
) -> Outcome {
    let s = session_of(session)?;
    // Safety (all four): by the caller's contract, as documented above.
    let material = unsafe { read_str(material, "material")? };
    check_ptr(out.cast_const(), "out")?;
    let mut request = Request::new(level_of(level)?).generic(generic);
    // Safety: `param_count` entries by the caller's contract.
    for p in unsafe { read_slice(params, param_count, Most::Memory, "params")? } {
        // Safety: the strings by the caller's contract.
        let (name, value) = unsafe { param_value(p)? };
        request.set_param(&name, value);
    }
    if !facts.is_null() {
        // Safety: non-null, checked for alignment in `read_ptr`; valid by contract.
        let f = unsafe { read_ptr(facts, "facts")? };
        request.facts = facts_of(f)?;
    }
    let shader = s
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .compile(material, &request)?;
    let handle = register(Object::Program(Arc::new(program_object(shader))));
    // Safety: `out` checked above.
    unsafe { write_out(out, "out", handle as *mut PxlProgram) }
}

fn facts_of(f: &PxlFacts) -> Result<Facts, Failure> {
    let light_count = match f.light_count {
        -1 => None,
        n => Some(u32::try_from(n).map_err(|_| {
            Failure(
                PxlStatus::OutOfRange,
                format!("facts.light_count {n} (-1 or 0 to 2^32-1)"),
            )
        })?),
    };
    let services = match f.services {
        -1 => None,
        s if (0..128).contains(&s) => Some(Services(s as u8)),
        s => {
            return fail(
                PxlStatus::OutOfRange,
                format!("facts.services {s} (-1 or PXL_SERVICE_* bits)"),
            )
        }
    };
    Ok(Facts {
        light_count,
        services,
        ..Facts::default()
    })
}
