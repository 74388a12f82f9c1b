//! # poxel-capi
//!
//! The C interface to [`poxel_embed`]: `libpoxel.so` / `libpoxel.a` with the header
//! `capi/include/poxel.h`, generated from this file by cbindgen (`cbindgen.toml` beside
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
#![deny(missing_docs)]

use poxel_embed::{
    EmbedError, Facts, FieldType, Host, LaneMask, Level, Request, Services, Session, Shader,
    ShaderPacket, Value, Vec3Lanes, Vec3LanesMut, Vm,
};
use std::cell::{Cell, RefCell};
use std::collections::HashMap;
use std::ffi::{c_char, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, LazyLock, Mutex, RwLock, TryLockError};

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
    /// A material that does not compile (unknown name or parameter, wrong parameter type):
    /// [`pxl_last_error`] has the diagnostics.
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
}

/// A session: source files and the programs compiled from them.
pub struct PxlSession {
    _opaque: [u8; 0],
}

/// A compiled, verified program (immutable; may be shared by threads).
pub struct PxlProgram {
    _opaque: [u8; 0],
}

/// One packet of samples of one program (belongs to one thread at a time).
pub struct PxlPacket {
    _opaque: [u8; 0],
}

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
    /// `O2` plus approximations within the default error budget.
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

/// The program calls `texture`.
pub const PXL_SERVICE_TEXTURE: u32 = 1;
/// The program calls `visible`.
pub const PXL_SERVICE_VISIBLE: u32 = 2;
/// The program calls `trace` or `bounce`.
pub const PXL_SERVICE_TRACE: u32 = 4;
/// The program calls `radiosity` or `radiosity_indirect`.
pub const PXL_SERVICE_RADIOSITY: u32 = 8;
/// The program calls `light_count`, `light_sample` or `light_pdf`.
pub const PXL_SERVICE_LIGHTS: u32 = 16;
/// The program calls `sample`.
pub const PXL_SERVICE_SAMPLER: u32 = 32;
/// The program draws lights by importance (`sample_lights`); a C host answers as an empty
/// scene (no light drawn).
pub const PXL_SERVICE_LIGHT_SELECTION: u32 = 64;

/// The most lanes a packet has: an active-lane mask is a `uint64_t`, bit `i` for lane `i`.
pub const PXL_MAX_WIDTH: usize = 64;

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

/// A field of a program: what [`pxl_program_field`] gives.
#[repr(C)]
#[derive(Copy, Clone, Debug)]
pub struct PxlField {
    /// The field's name (NUL-terminated; valid while the program lives).
    pub name: *const c_char,
    /// Its type, a `PxlType`.
    pub ty: u32,
    /// Its number of components (1 to 3).
    pub components: u32,
    /// Its first register (components in consecutive registers).
    pub first_register: u32,
    /// The program reads it: fill it before a run.
    pub read: bool,
    /// The program writes it: read it back after a run.
    pub written: bool,
}

/// A run-time parameter of a program: what [`pxl_program_param_slot`] gives.
#[repr(C)]
#[derive(Copy, Clone, Debug)]
pub struct PxlParamSlot {
    /// The parameter's name, unique in the program (`kd`, `kd.1`, … when two shader calls
    /// have a parameter of the same name; NUL-terminated, valid while the program lives).
    pub name: *const c_char,
    /// Its type, a `PxlType` (never `PXL_TYPE_STRING`: file names are compiled in).
    pub ty: u32,
    /// Its number of components (1 to 3).
    pub components: u32,
    /// Its first register (components in consecutive registers, the same in every lane).
    pub first_register: u32,
    /// The value a new packet starts with (`value[0]` for float, int and bool — 0 or 1;
    /// unused components 0).
    pub value: [f32; 3],
}

/// Three lane arrays, one per component of a vector (`x[i]`, `y[i]`, `z[i]` for lane `i`).
#[repr(C)]
#[derive(Copy, Clone, Debug)]
pub struct PxlLanes3 {
    /// First components.
    pub x: *const f32,
    /// Second components.
    pub y: *const f32,
    /// Third components.
    pub z: *const f32,
}

/// Three lane arrays to write, one per component of a vector.
#[repr(C)]
#[derive(Copy, Clone, Debug)]
pub struct PxlLanes3Mut {
    /// First components.
    pub x: *mut f32,
    /// Second components.
    pub y: *mut f32,
    /// Third components.
    pub z: *mut f32,
}

/// Four lane arrays to write: an RGBA colour per lane.
#[repr(C)]
#[derive(Copy, Clone, Debug)]
pub struct PxlLanes4Mut {
    /// Red.
    pub r: *mut f32,
    /// Green.
    pub g: *mut f32,
    /// Blue.
    pub b: *mut f32,
    /// Alpha.
    pub a: *mut f32,
}

/// (NULL: black.) Filtered RGBA lookup of texture slot `texture` at `(u[i], v[i])`, footprint `width[i]`.
pub type PxlTextureFn = Option<
    unsafe extern "C" fn(
        user_data: *mut c_void,
        texture: u32,
        active: u64,
        lanes: usize,
        u: *const f32,
        v: *const f32,
        width: *const f32,
        out: PxlLanes4Mut,
    ),
>;

/// (NULL: nothing occludes.) Shadow rays: returns the lanes of `active` where nothing blocks the segment from `p`
/// along the unit direction `l` up to distance `dist` (bit `i` for lane `i`).
pub type PxlVisibleFn = Option<
    unsafe extern "C" fn(
        user_data: *mut c_void,
        active: u64,
        lanes: usize,
        p: PxlLanes3,
        l: PxlLanes3,
        dist: *const f32,
    ) -> u64,
>;

/// (NULL: black.) Secondary rays: radiance arriving at `o` from direction `dir`, into `out`.
pub type PxlTraceFn = Option<
    unsafe extern "C" fn(
        user_data: *mut c_void,
        active: u64,
        lanes: usize,
        o: PxlLanes3,
        dir: PxlLanes3,
        out: PxlLanes3Mut,
    ),
>;

/// (NULL: no lights.) The number of lights the light loop visits.
pub type PxlLightCountFn = Option<unsafe extern "C" fn(user_data: *mut c_void) -> u32>;

/// (NULL: zeros.) Samples light `index[i]` (an integer-valued float) from `p` with normal `n`: the unit
/// direction to the light `l`, the light arriving `cl`, the distance `dist` and the
/// solid-angle density `pdf` of the direction (`INFINITY` for point lights).
pub type PxlLightSampleFn = Option<
    unsafe extern "C" fn(
        user_data: *mut c_void,
        active: u64,
        lanes: usize,
        index: *const f32,
        p: PxlLanes3,
        n: PxlLanes3,
        l: PxlLanes3Mut,
        cl: PxlLanes3Mut,
        dist: *mut f32,
        pdf: *mut f32,
    ),
>;

/// The services a C renderer provides to a run. Each callback gets `user_data`, the active
/// lanes as a bitmask and `lanes`, the length of every array (the packet's width); it writes
/// the outputs of the active lanes (the others are ignored). A NULL callback answers as an
/// empty scene: black textures and traces, nothing occludes, no lights. Services not listed
/// here (radiosity, the sampler, bounce densities) answer as an empty scene too. Callbacks
/// must not unwind (no C++ exception, no `longjmp` out of them).
#[repr(C)]
#[derive(Copy, Clone, Debug)]
pub struct PxlHost {
    /// Passed to every callback.
    pub user_data: *mut c_void,
    /// `texture`, or NULL.
    pub texture: PxlTextureFn,
    /// `visible`, or NULL.
    pub visible: PxlVisibleFn,
    /// `trace` (and `bounce`), or NULL.
    pub trace: PxlTraceFn,
    /// `light_count`, or NULL.
    pub light_count: PxlLightCountFn,
    /// `light_sample`, or NULL.
    pub light_sample: PxlLightSampleFn,
}

// ---- errors and the guard every entry point runs under ------------------------------------

/// A failed call: its status and message.
struct Failure(PxlStatus, String);

impl From<EmbedError> for Failure {
    fn from(e: EmbedError) -> Failure {
        let status = match &e {
            EmbedError::Source(_) => PxlStatus::SourceError,
            EmbedError::Compile(_) => PxlStatus::CompileError,
            EmbedError::Verify(_) => PxlStatus::Panic,
            EmbedError::Packet(_)
            | EmbedError::Components { .. }
            | EmbedError::Component { .. }
            | EmbedError::Lane { .. } => PxlStatus::OutOfRange,
            EmbedError::NoField(_) => PxlStatus::NoField,
            EmbedError::NoParam { .. } => PxlStatus::NoParam,
            EmbedError::Specialized { .. } => PxlStatus::Specialized,
            EmbedError::ParamValue { .. } => PxlStatus::OutOfRange,
            EmbedError::WrongShader { .. } => PxlStatus::WrongProgram,
        };
        Failure(status, e.to_string())
    }
}

type Outcome = Result<(), Failure>;

thread_local! {
    /// The message of the last call on this thread that failed.
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

fn set_last_error(message: &str) {
    // A NUL inside a message (from a source file, say) would end the C string early.
    let text = CString::new(message.replace('\0', "\\0")).unwrap_or_default();
    LAST_ERROR.with(|e| *e.borrow_mut() = text);
}

/// Runs `body`, turning a failure or a panic into a status and the thread's last error.
fn guard(body: impl FnOnce() -> Outcome) -> PxlStatus {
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

fn fail<T>(status: PxlStatus, message: impl Into<String>) -> Result<T, Failure> {
    Err(Failure(status, message.into()))
}

// ---- pointer checks -----------------------------------------------------------------------

/// `ptr` as a reference: not null, aligned.
///
/// # Safety
/// A non-null aligned `ptr` must point to a valid `T` for the call.
unsafe fn read_ptr<'a, T>(ptr: *const T, what: &str) -> Result<&'a T, Failure> {
    check_ptr(ptr, what)?;
    // Safety: not null and aligned (checked); valid by the caller's contract.
    Ok(unsafe { &*ptr })
}

fn check_ptr<T>(ptr: *const T, what: &str) -> Outcome {
    if ptr.is_null() {
        return fail(PxlStatus::NullArgument, format!("`{what}` is NULL"));
    }
    if !ptr.is_aligned() {
        return fail(
            PxlStatus::Misaligned,
            format!(
                "`{what}` ({ptr:p}) is not aligned to {} bytes",
                align_of::<T>()
            ),
        );
    }
    Ok(())
}

/// Writes `value` through the out-pointer `ptr`.
///
/// # Safety
/// A non-null aligned `ptr` must be valid for a write of `T`.
unsafe fn write_out<T>(ptr: *mut T, what: &str, value: T) -> Outcome {
    check_ptr(ptr.cast_const(), what)?;
    // Safety: not null and aligned (checked); valid by the caller's contract.
    unsafe { ptr.write(value) };
    Ok(())
}

/// The UTF-8 string at `ptr`.
///
/// # Safety
/// A non-null `ptr` must point to a NUL-terminated string.
unsafe fn read_str<'a>(ptr: *const c_char, what: &str) -> Result<&'a str, Failure> {
    if ptr.is_null() {
        return fail(PxlStatus::NullArgument, format!("`{what}` is NULL"));
    }
    // Safety: non-null, NUL-terminated by the caller's contract.
    let bytes = unsafe { CStr::from_ptr(ptr) };
    bytes.to_str().map_err(|e| {
        Failure(
            PxlStatus::InvalidUtf8,
            format!("`{what}` is not UTF-8: {e}"),
        )
    })
}

/// `count` floats at `ptr` (any pointer for `count == 0`).
///
/// # Safety
/// A non-null aligned `ptr` must point to `count` valid floats.
unsafe fn read_floats<'a>(ptr: *const f32, count: usize, what: &str) -> Result<&'a [f32], Failure> {
    if count == 0 {
        return Ok(&[]);
    }
    check_ptr(ptr, what)?;
    // Safety: not null and aligned (checked), `count` floats by the caller's contract.
    Ok(unsafe { std::slice::from_raw_parts(ptr, count) })
}

/// `count` floats to write at `ptr`.
///
/// # Safety
/// A non-null aligned `ptr` must point to `count` writable floats.
unsafe fn write_floats<'a>(
    ptr: *mut f32,
    count: usize,
    what: &str,
) -> Result<&'a mut [f32], Failure> {
    if count == 0 {
        return Ok(&mut []);
    }
    check_ptr(ptr.cast_const(), what)?;
    // Safety: not null and aligned (checked), `count` floats by the caller's contract.
    Ok(unsafe { std::slice::from_raw_parts_mut(ptr, count) })
}

// ---- handles ------------------------------------------------------------------------------

/// A live object behind a handle.
#[derive(Clone)]
enum Object {
    Session(Arc<Mutex<Session>>),
    Program(Arc<ProgramObject>),
    Packet(Arc<Mutex<ShaderPacket>>),
}

impl Object {
    fn kind(&self) -> &'static str {
        match self {
            Object::Session(_) => "a session",
            Object::Program(_) => "a program",
            Object::Packet(_) => "a packet",
        }
    }
}

/// A program with the C strings its queries hand out.
struct ProgramObject {
    shader: Shader,
    field_names: Vec<CString>,
    slot_names: Vec<CString>,
    param_names: Vec<CString>,
    param_strings: Vec<Option<CString>>,
    textures: Vec<CString>,
}

/// Every live handle. Handles are multiples of 8 counting up from 8, never reused.
static OBJECTS: LazyLock<RwLock<HashMap<usize, Object>>> =
    LazyLock::new(|| RwLock::new(HashMap::new()));
static NEXT_HANDLE: AtomicUsize = AtomicUsize::new(1);

fn register(object: Object) -> usize {
    let handle = NEXT_HANDLE.fetch_add(1, Ordering::Relaxed) << 3;
    OBJECTS
        .write()
        .unwrap_or_else(|e| e.into_inner())
        .insert(handle, object);
    handle
}

fn lookup(handle: usize, want: &'static str) -> Result<Object, Failure> {
    if handle == 0 {
        return fail(
            PxlStatus::NullArgument,
            format!("the {want} handle is NULL"),
        );
    }
    let objects = OBJECTS.read().unwrap_or_else(|e| e.into_inner());
    match objects.get(&handle) {
        Some(o) => Ok(o.clone()),
        None => fail(
            PxlStatus::InvalidHandle,
            format!("{handle:#x} is not a live {want} handle (freed, or never made)"),
        ),
    }
}

fn wrong_kind<T>(o: &Object, want: &str) -> Result<T, Failure> {
    fail(
        PxlStatus::InvalidHandle,
        format!("the handle is {}, not {want}", o.kind()),
    )
}

fn session_of(h: *mut PxlSession) -> Result<Arc<Mutex<Session>>, Failure> {
    match lookup(h as usize, "session")? {
        Object::Session(s) => Ok(s),
        o => wrong_kind(&o, "a session"),
    }
}

fn program_of(h: *const PxlProgram) -> Result<Arc<ProgramObject>, Failure> {
    match lookup(h as usize, "program")? {
        Object::Program(p) => Ok(p),
        o => wrong_kind(&o, "a program"),
    }
}

fn packet_of(h: *const PxlPacket) -> Result<Arc<Mutex<ShaderPacket>>, Failure> {
    match lookup(h as usize, "packet")? {
        Object::Packet(p) => Ok(p),
        o => wrong_kind(&o, "a packet"),
    }
}

/// Runs `f` on the packet, or fails with `Busy` if another thread is using it.
fn with_packet<T>(
    h: *const PxlPacket,
    f: impl FnOnce(&mut ShaderPacket) -> Result<T, Failure>,
) -> Result<T, Failure> {
    let packet = packet_of(h)?;
    let mut guard =
        match packet.try_lock() {
            Ok(g) => g,
            // Packets hold plain numbers: a panic while one was locked left nothing half-built
            // that later calls could trip over.
            Err(TryLockError::Poisoned(e)) => e.into_inner(),
            Err(TryLockError::WouldBlock) => return fail(
                PxlStatus::Busy,
                "the packet is in use (by another thread, or by the run whose callback this is)",
            ),
        };
    f(&mut guard)
}

/// Removes `handle` if it is a live handle of kind `want`.
fn free(handle: usize, want: &'static str, is_kind: fn(&Object) -> bool) -> Outcome {
    if handle == 0 {
        return Ok(());
    }
    let mut objects = OBJECTS.write().unwrap_or_else(|e| e.into_inner());
    match objects.get(&handle) {
        Some(o) if is_kind(o) => {
            objects.remove(&handle);
            Ok(())
        }
        Some(o) => wrong_kind(o, want),
        None => fail(
            PxlStatus::InvalidHandle,
            format!("{handle:#x} is not a live handle (freed already, or never made)"),
        ),
    }
}

// ---- the last error -----------------------------------------------------------------------

/// The message of the last call on this thread that did not return `PXL_STATUS_OK` (an empty
/// string if none failed): for source or materials with errors, the rendered diagnostics.
/// Valid until the next failing call on this thread; never NULL.
#[no_mangle]
pub extern "C" fn pxl_last_error() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}

// ---- sessions -----------------------------------------------------------------------------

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
    guard(|| {
        free(session as usize, "a session", |o| {
            matches!(o, Object::Session(_))
        })
    })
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

/// Bounds every light loop of programs compiled from now on to `lights` iterations: the most
/// lights the host will ever report.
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
        s.lock()
            .unwrap_or_else(|e| e.into_inner())
            .set_light_loop_bound(lights);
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
/// compile. Asking again with the same arguments compiles nothing (the session keeps the
/// programs by what they were specialized on) but gives a new handle.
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
    if param_count > 0 {
        check_ptr(params, "params")?;
        // Safety: checked, `param_count` entries by the caller's contract.
        let params = unsafe { std::slice::from_raw_parts(params, param_count) };
        for p in params {
            // Safety: the strings by the caller's contract.
            let (name, value) = unsafe { param_value(p)? };
            request.set_param(&name, value);
        }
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

fn c_string(s: &str) -> CString {
    CString::new(s.replace('\0', "\\0")).unwrap_or_default()
}

fn program_object(shader: Shader) -> ProgramObject {
    let field_names = shader.fields().iter().map(|f| c_string(&f.name)).collect();
    let slot_names = shader
        .param_slots()
        .iter()
        .map(|p| c_string(&p.name))
        .collect();
    let param_names = shader.params().iter().map(|(n, _)| c_string(n)).collect();
    let param_strings = shader
        .params()
        .iter()
        .map(|(_, v)| match v {
            Value::Str(s) => Some(c_string(s)),
            _ => None,
        })
        .collect();
    let textures = shader.textures().iter().map(|t| c_string(t)).collect();
    ProgramObject {
        shader,
        field_names,
        slot_names,
        param_names,
        param_strings,
        textures,
    }
}

// ---- programs -----------------------------------------------------------------------------

/// Frees a program handle (NULL: nothing to do). Packets made from it stay valid.
///
/// # Safety
/// None beyond the handle rules. Strings the program handed out die with it.
#[no_mangle]
pub unsafe extern "C" fn pxl_program_free(program: *mut PxlProgram) -> PxlStatus {
    guard(|| {
        free(program as usize, "a program", |o| {
            matches!(o, Object::Program(_))
        })
    })
}

/// `*out` = the number of fields of the program.
///
/// # Safety
/// `out` must be NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn pxl_program_field_count(
    program: *const PxlProgram,
    out: *mut usize,
) -> PxlStatus {
    guard(|| {
        let p = program_of(program)?;
        // Safety: checked in `write_out`; valid by the caller's contract.
        unsafe { write_out(out, "out", p.shader.fields().len()) }
    })
}

fn c_type(ty: FieldType) -> PxlType {
    match ty {
        FieldType::Float => PxlType::Float,
        FieldType::Int => PxlType::Int,
        FieldType::Bool => PxlType::Bool,
        FieldType::Vec2 => PxlType::Vec2,
        FieldType::Vec3 => PxlType::Vec3,
        FieldType::Color => PxlType::Color,
    }
}

/// `*out` = field `index` (0 to count − 1) of the program.
///
/// # Safety
/// `out` must be NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn pxl_program_field(
    program: *const PxlProgram,
    index: usize,
    out: *mut PxlField,
) -> PxlStatus {
    guard(|| {
        let p = program_of(program)?;
        let fields = p.shader.fields();
        let Some(f) = fields.get(index) else {
            return fail(
                PxlStatus::OutOfRange,
                format!("field {index} of a program with {} fields", fields.len()),
            );
        };
        let field = PxlField {
            name: p.field_names[index].as_ptr(),
            ty: c_type(f.ty) as u32,
            components: f.ty.components() as u32,
            first_register: u32::from(f.reg.0),
            read: f.read,
            written: f.written,
        };
        // Safety: checked in `write_out`; valid by the caller's contract.
        unsafe { write_out(out, "out", field) }
    })
}

/// `*out` = the services the program calls (`PXL_SERVICE_*` bits): the callbacks its runs
/// need.
///
/// # Safety
/// `out` must be NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn pxl_program_services(
    program: *const PxlProgram,
    out: *mut u32,
) -> PxlStatus {
    guard(|| {
        let p = program_of(program)?;
        // Safety: checked in `write_out`; valid by the caller's contract.
        unsafe { write_out(out, "out", u32::from(p.shader.services().0)) }
    })
}

/// `*out` = the number of parameter values the compile call was given (the run-time
/// parameters of a generic program, defaults included, are [`pxl_program_param_slot`]).
///
/// # Safety
/// `out` must be NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn pxl_program_param_count(
    program: *const PxlProgram,
    out: *mut usize,
) -> PxlStatus {
    guard(|| {
        let p = program_of(program)?;
        // Safety: checked in `write_out`; valid by the caller's contract.
        unsafe { write_out(out, "out", p.shader.params().len()) }
    })
}

/// `*out` = parameter value `index` the compile call was given (strings valid while the
/// program lives).
///
/// # Safety
/// `out` must be NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn pxl_program_param(
    program: *const PxlProgram,
    index: usize,
    out: *mut PxlParam,
) -> PxlStatus {
    guard(|| {
        let p = program_of(program)?;
        let params = p.shader.params();
        let Some((_, value)) = params.get(index) else {
            return fail(
                PxlStatus::OutOfRange,
                format!(
                    "parameter {index} of a program with {} parameters",
                    params.len()
                ),
            );
        };
        let (ty, v) = match value {
            Value::Float(x) => (PxlType::Float, [*x, 0.0, 0.0]),
            Value::Int(n) => (PxlType::Int, [*n as f32, 0.0, 0.0]),
            Value::Bool(b) => (PxlType::Bool, [f32::from(u8::from(*b)), 0.0, 0.0]),
            Value::Vec2([x, y]) => (PxlType::Vec2, [*x, *y, 0.0]),
            Value::Vec3(v) => (PxlType::Vec3, *v),
            Value::Str(_) => (PxlType::String, [0.0; 3]),
        };
        let param = PxlParam {
            name: p.param_names[index].as_ptr(),
            ty: ty as u32,
            value: v,
            string: p.param_strings[index]
                .as_ref()
                .map_or(std::ptr::null(), |s| s.as_ptr()),
        };
        // Safety: checked in `write_out`; valid by the caller's contract.
        unsafe { write_out(out, "out", param) }
    })
}

/// `*out` = true if the program was compiled specialized (by [`pxl_compile`] at `-O2`/`-O3`):
/// its parameter values are folded into its code and it has no run-time parameters.
///
/// # Safety
/// `out` must be NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn pxl_program_is_specialized(
    program: *const PxlProgram,
    out: *mut bool,
) -> PxlStatus {
    guard(|| {
        let p = program_of(program)?;
        // Safety: checked in `write_out`; valid by the caller's contract.
        unsafe { write_out(out, "out", p.shader.is_specialized()) }
    })
}

/// `*out` = the number of run-time parameters of the program (0 for a specialized one; a
/// generic one at `-O2`/`-O3` leaves out those its code does not read).
///
/// # Safety
/// `out` must be NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn pxl_program_param_slot_count(
    program: *const PxlProgram,
    out: *mut usize,
) -> PxlStatus {
    guard(|| {
        let p = program_of(program)?;
        // Safety: checked in `write_out`; valid by the caller's contract.
        unsafe { write_out(out, "out", p.shader.param_slots().len()) }
    })
}

/// `*out` = run-time parameter `index` (0 to count − 1) of the program: name, type,
/// registers and the value new packets start with (the name valid while the program lives).
///
/// # Safety
/// `out` must be NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn pxl_program_param_slot(
    program: *const PxlProgram,
    index: usize,
    out: *mut PxlParamSlot,
) -> PxlStatus {
    guard(|| {
        let p = program_of(program)?;
        let slots = p.shader.param_slots();
        let Some(slot) = slots.get(index) else {
            return fail(
                PxlStatus::OutOfRange,
                format!(
                    "run-time parameter {index} of a program with {} run-time parameters",
                    slots.len()
                ),
            );
        };
        let mut value = [0.0; 3];
        for (v, x) in value.iter_mut().zip(&slot.value) {
            *v = *x;
        }
        let out_slot = PxlParamSlot {
            name: p.slot_names[index].as_ptr(),
            ty: c_type(slot.ty) as u32,
            components: slot.ty.components() as u32,
            first_register: u32::from(slot.reg.0),
            value,
        };
        // Safety: checked in `write_out`; valid by the caller's contract.
        unsafe { write_out(out, "out", out_slot) }
    })
}

/// `*out` = the number of texture slots of the program (the `texture` callback's slot is an
/// index below it).
///
/// # Safety
/// `out` must be NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn pxl_program_texture_count(
    program: *const PxlProgram,
    out: *mut usize,
) -> PxlStatus {
    guard(|| {
        let p = program_of(program)?;
        // Safety: checked in `write_out`; valid by the caller's contract.
        unsafe { write_out(out, "out", p.textures.len()) }
    })
}

/// `*out` = the file name of texture slot `index` (valid while the program lives).
///
/// # Safety
/// `out` must be NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn pxl_program_texture(
    program: *const PxlProgram,
    index: usize,
    out: *mut *const c_char,
) -> PxlStatus {
    guard(|| {
        let p = program_of(program)?;
        let Some(name) = p.textures.get(index) else {
            return fail(
                PxlStatus::OutOfRange,
                format!(
                    "texture {index} of a program with {} textures",
                    p.textures.len()
                ),
            );
        };
        // Safety: checked in `write_out`; valid by the caller's contract.
        unsafe { write_out(out, "out", name.as_ptr()) }
    })
}

// ---- packets ------------------------------------------------------------------------------

/// Makes a packet of `width` lanes (8, 16, 32 or 64) for `program`, every field zero and
/// every lane holding a sample: `*out` gets its handle.
///
/// # Safety
/// `out` must be NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn pxl_packet_new(
    program: *const PxlProgram,
    width: usize,
    out: *mut *mut PxlPacket,
) -> PxlStatus {
    guard(|| {
        let p = program_of(program)?;
        check_ptr(out.cast_const(), "out")?;
        let packet = p.shader.packet(width)?;
        let handle = register(Object::Packet(Arc::new(Mutex::new(packet))));
        // Safety: checked above.
        unsafe { write_out(out, "out", handle as *mut PxlPacket) }
    })
}

/// Frees a packet (NULL: nothing to do).
///
/// # Safety
/// None beyond the handle rules.
#[no_mangle]
pub unsafe extern "C" fn pxl_packet_free(packet: *mut PxlPacket) -> PxlStatus {
    guard(|| {
        free(packet as usize, "a packet", |o| {
            matches!(o, Object::Packet(_))
        })
    })
}

/// Sets how many lanes, from lane 0, hold samples (0 to the width): a run shades only those.
///
/// # Safety
/// None beyond the handle rules.
#[no_mangle]
pub unsafe extern "C" fn pxl_packet_set_len(packet: *mut PxlPacket, len: usize) -> PxlStatus {
    guard(|| with_packet(packet, |p| Ok(p.set_len(len)?)))
}

/// `*out` = the packet's width.
///
/// # Safety
/// `out` must be NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn pxl_packet_width(packet: *const PxlPacket, out: *mut usize) -> PxlStatus {
    guard(|| {
        let width = with_packet(packet, |p| Ok(p.width()))?;
        // Safety: checked in `write_out`; valid by the caller's contract.
        unsafe { write_out(out, "out", width) }
    })
}

/// Zeroes every field for the next samples (as a new packet starts); parameter values set
/// with [`pxl_packet_set_param`] stay.
///
/// # Safety
/// None beyond the handle rules.
#[no_mangle]
pub unsafe extern "C" fn pxl_packet_clear(packet: *mut PxlPacket) -> PxlStatus {
    guard(|| {
        with_packet(packet, |p| {
            p.clear();
            Ok(())
        })
    })
}

/// Sets run-time parameter `name` of the packet's program to `value`: `count` numbers,
/// exactly the parameter's components (an int an integer of at most 2^24 in magnitude; a
/// bool non-zero for true), the same in every lane, for this and every later run of the
/// packet (`pxl_packet_clear` keeps it) until [`pxl_packet_reset_params`].
/// `PXL_STATUS_SPECIALIZED` if the program was compiled specialized and has folded the
/// parameter into its code ([`pxl_compile_generic`] keeps it), `PXL_STATUS_NO_PARAM` if its
/// material has no such run-time parameter, `PXL_STATUS_OUT_OF_RANGE` for the wrong count or
/// an int that is not one. A parameter of the material that a generic program at `-O2`/`-O3`
/// does not read (so no value changes a result) is checked and ignored.
///
/// # Safety
/// `name` must be NULL or NUL-terminated; `value` NULL or pointing to `count` floats.
#[no_mangle]
pub unsafe extern "C" fn pxl_packet_set_param(
    packet: *mut PxlPacket,
    name: *const c_char,
    value: *const f32,
    count: usize,
) -> PxlStatus {
    guard(|| {
        // Safety: by the caller's contract.
        let (name, value) =
            unsafe { (read_str(name, "name")?, read_floats(value, count, "value")?) };
        with_packet(packet, |p| Ok(p.set_param(name, value)?))
    })
}

/// Reads the value of run-time parameter `name` the packet's runs use into `out`: `count`
/// must be the parameter's components (booleans as 0 or 1). Statuses as
/// [`pxl_packet_set_param`] (a parameter the program does not read: `PXL_STATUS_NO_PARAM`).
///
/// # Safety
/// `name` must be NULL or NUL-terminated; `out` NULL or pointing to `count` floats.
#[no_mangle]
pub unsafe extern "C" fn pxl_packet_get_param(
    packet: *const PxlPacket,
    name: *const c_char,
    out: *mut f32,
    count: usize,
) -> PxlStatus {
    guard(|| {
        // Safety: by the caller's contract.
        let name = unsafe { read_str(name, "name")? };
        let value = with_packet(packet, |p| Ok(p.param(name)?))?;
        if count != value.len() {
            return fail(
                PxlStatus::OutOfRange,
                format!(
                    "parameter `{name}` has {} components; count is {count}",
                    value.len()
                ),
            );
        }
        // Safety: by the caller's contract.
        let out = unsafe { write_floats(out, count, "out")? };
        out.copy_from_slice(&value);
        Ok(())
    })
}

/// Gives every run-time parameter of the packet the program's own value again (as a new
/// packet has).
///
/// # Safety
/// None beyond the handle rules.
#[no_mangle]
pub unsafe extern "C" fn pxl_packet_reset_params(packet: *mut PxlPacket) -> PxlStatus {
    guard(|| {
        with_packet(packet, |p| {
            p.reset_params();
            Ok(())
        })
    })
}

/// Writes `count` numbers (exactly the field's components) into `field` at `lane`
/// (booleans: non-zero is true).
///
/// # Safety
/// `field` must be NULL or NUL-terminated; `value` NULL or pointing to `count` floats.
#[no_mangle]
pub unsafe extern "C" fn pxl_packet_set(
    packet: *mut PxlPacket,
    field: *const c_char,
    lane: usize,
    value: *const f32,
    count: usize,
) -> PxlStatus {
    guard(|| {
        // Safety: by the caller's contract.
        let (field, value) = unsafe {
            (
                read_str(field, "field")?,
                read_floats(value, count, "value")?,
            )
        };
        with_packet(packet, |p| Ok(p.set(field, lane, value)?))
    })
}

/// Reads `field` at `lane` into `out`: `count` must be the field's components (booleans as
/// 0 or 1).
///
/// # Safety
/// `field` must be NULL or NUL-terminated; `out` NULL or pointing to `count` floats.
#[no_mangle]
pub unsafe extern "C" fn pxl_packet_get(
    packet: *const PxlPacket,
    field: *const c_char,
    lane: usize,
    out: *mut f32,
    count: usize,
) -> PxlStatus {
    guard(|| {
        // Safety: by the caller's contract.
        let field = unsafe { read_str(field, "field")? };
        let value = with_packet(packet, |p| Ok(p.get(field, lane)?))?;
        if count != value.len() {
            return fail(
                PxlStatus::OutOfRange,
                format!(
                    "field `{field}` has {} components; count is {count}",
                    value.len()
                ),
            );
        }
        // Safety: by the caller's contract.
        let out = unsafe { write_floats(out, count, "out")? };
        out.copy_from_slice(&value);
        Ok(())
    })
}

/// Writes component `component` of `field` in lanes `0..count` from `values` at once
/// (booleans: non-zero is true).
///
/// # Safety
/// `field` must be NULL or NUL-terminated; `values` NULL or pointing to `count` floats.
#[no_mangle]
pub unsafe extern "C" fn pxl_packet_set_lanes(
    packet: *mut PxlPacket,
    field: *const c_char,
    component: usize,
    values: *const f32,
    count: usize,
) -> PxlStatus {
    guard(|| {
        // Safety: by the caller's contract.
        let (field, values) = unsafe {
            (
                read_str(field, "field")?,
                read_floats(values, count, "values")?,
            )
        };
        with_packet(packet, |p| Ok(p.set_lanes(field, component, values)?))
    })
}

/// Reads component `component` of `field` in lanes `0..count` into `out` at once (booleans
/// as 0 or 1).
///
/// # Safety
/// `field` must be NULL or NUL-terminated; `out` NULL or pointing to `count` floats.
#[no_mangle]
pub unsafe extern "C" fn pxl_packet_get_lanes(
    packet: *const PxlPacket,
    field: *const c_char,
    component: usize,
    out: *mut f32,
    count: usize,
) -> PxlStatus {
    guard(|| {
        // Safety: by the caller's contract.
        let (field, out) = unsafe { (read_str(field, "field")?, write_floats(out, count, "out")?) };
        with_packet(packet, |p| Ok(p.get_lanes(field, component, out)?))
    })
}

// ---- running ------------------------------------------------------------------------------

/// The [`Host`] a run gets: the C callbacks, an empty scene where one is NULL.
struct CHost<'a> {
    host: &'a PxlHost,
}

/// The `Host` defaults: what a NULL callback answers.
struct EmptyScene;

impl Host for EmptyScene {}

fn lanes3(v: Vec3Lanes) -> PxlLanes3 {
    PxlLanes3 {
        x: v[0].as_ptr(),
        y: v[1].as_ptr(),
        z: v[2].as_ptr(),
    }
}

fn lanes3_mut(v: Vec3LanesMut) -> PxlLanes3Mut {
    let [x, y, z] = v;
    PxlLanes3Mut {
        x: x.as_mut_ptr(),
        y: y.as_mut_ptr(),
        z: z.as_mut_ptr(),
    }
}

impl Host for CHost<'_> {
    fn texture(
        &mut self,
        tex: u32,
        active: LaneMask,
        uv: [&[f32]; 2],
        width: &[f32],
        out: [&mut [f32]; 4],
    ) {
        let Some(f) = self.host.texture else {
            return EmptyScene.texture(tex, active, uv, width, out);
        };
        let [r, g, b, a] = out;
        let out = PxlLanes4Mut {
            r: r.as_mut_ptr(),
            g: g.as_mut_ptr(),
            b: b.as_mut_ptr(),
            a: a.as_mut_ptr(),
        };
        // Safety: every array has `width.len()` lanes, as the callback is told.
        unsafe {
            f(
                self.host.user_data,
                tex,
                active.bits(),
                width.len(),
                uv[0].as_ptr(),
                uv[1].as_ptr(),
                width.as_ptr(),
                out,
            )
        }
    }

    fn visible(&mut self, active: LaneMask, p: Vec3Lanes, l: Vec3Lanes, dist: &[f32]) -> LaneMask {
        let Some(f) = self.host.visible else {
            return EmptyScene.visible(active, p, l, dist);
        };
        // Safety: every array has `dist.len()` lanes, as the callback is told.
        let bits = unsafe {
            f(
                self.host.user_data,
                active.bits(),
                dist.len(),
                lanes3(p),
                lanes3(l),
                dist.as_ptr(),
            )
        };
        LaneMask::from_bits(bits)
    }

    fn trace(&mut self, active: LaneMask, o: Vec3Lanes, dir: Vec3Lanes, out: Vec3LanesMut) {
        let Some(f) = self.host.trace else {
            return EmptyScene.trace(active, o, dir, out);
        };
        let lanes = o[0].len();
        // Safety: every array has `lanes` lanes, as the callback is told.
        unsafe {
            f(
                self.host.user_data,
                active.bits(),
                lanes,
                lanes3(o),
                lanes3(dir),
                lanes3_mut(out),
            )
        }
    }

    fn light_count(&mut self) -> u32 {
        match self.host.light_count {
            // Safety: a callback of the documented type.
            Some(f) => unsafe { f(self.host.user_data) },
            None => EmptyScene.light_count(),
        }
    }

    fn light_sample(
        &mut self,
        active: LaneMask,
        index: &[f32],
        p: Vec3Lanes,
        n: Vec3Lanes,
        l: Vec3LanesMut,
        cl: Vec3LanesMut,
        dist: &mut [f32],
        pdf: &mut [f32],
    ) {
        let Some(f) = self.host.light_sample else {
            return EmptyScene.light_sample(active, index, p, n, l, cl, dist, pdf);
        };
        // Safety: every array has `index.len()` lanes, as the callback is told.
        unsafe {
            f(
                self.host.user_data,
                active.bits(),
                index.len(),
                index.as_ptr(),
                lanes3(p),
                lanes3(n),
                lanes3_mut(l),
                lanes3_mut(cl),
                dist.as_mut_ptr(),
                pdf.as_mut_ptr(),
            )
        }
    }
}

thread_local! {
    /// This thread's interpreter, reused across runs (its scratch memory). A run inside a
    /// callback of another run (a renderer shading secondary rays) finds it taken and uses a
    /// fresh one.
    static VM: Cell<Option<Box<Vm>>> = const { Cell::new(None) };
}

/// Runs `program` over the first `len` lanes of `packet` (made by this program), calling
/// `host`'s callbacks for services (`host` NULL: an empty scene). Callbacks may run other
/// packets (shading secondary rays), not this one.
///
/// # Safety
/// `host` must be NULL or valid for the call, its callbacks of the documented types.
#[no_mangle]
pub unsafe extern "C" fn pxl_run(
    program: *const PxlProgram,
    packet: *mut PxlPacket,
    host: *const PxlHost,
) -> PxlStatus {
    guard(|| {
        let p = program_of(program)?;
        let empty = PxlHost {
            user_data: std::ptr::null_mut(),
            texture: None,
            visible: None,
            trace: None,
            light_count: None,
            light_sample: None,
        };
        let host = if host.is_null() {
            &empty
        } else {
            // Safety: non-null, alignment checked in `read_ptr`; valid by contract.
            unsafe { read_ptr(host, "host")? }
        };
        with_packet(packet, |packet| {
            let mut vm = VM.take().unwrap_or_default();
            let result = p.shader.run(&mut vm, packet, &mut CHost { host });
            VM.set(Some(vm));
            Ok(result?)
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_service_bits_are_the_vms() {
        let pairs = [
            (PXL_SERVICE_TEXTURE, Services::TEXTURE),
            (PXL_SERVICE_VISIBLE, Services::VISIBLE),
            (PXL_SERVICE_TRACE, Services::TRACE),
            (PXL_SERVICE_RADIOSITY, Services::RADIOSITY),
            (PXL_SERVICE_LIGHTS, Services::LIGHTS),
            (PXL_SERVICE_SAMPLER, Services::SAMPLER),
            (PXL_SERVICE_LIGHT_SELECTION, Services::LIGHT_SELECTION),
        ];
        for (c, rust) in pairs {
            assert_eq!(c, u32::from(rust.0));
        }
        assert_eq!(
            Services::ALL.len(),
            pairs.len(),
            "a service without a C constant"
        );
        assert_eq!(PXL_MAX_WIDTH, *poxel_embed::WIDTHS.iter().max().unwrap());
    }
}
