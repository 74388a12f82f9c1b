//! Handles: the opaque C types and the table of live objects behind them. A handle is a
//! number looked up here on every call, never dereferenced, so a freed, made-up or
//! wrong-kind handle is an error instead of undefined behaviour.

use crate::program::ProgramObject;
use crate::status::{fail, Failure, Outcome, PxlStatus};
use poxel_embed::{Session, ShaderPacket};
use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, LazyLock, Mutex, RwLock, TryLockError};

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

/// The kinds of handle.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub(crate) enum Kind {
    Session,
    Program,
    Packet,
}

impl Kind {
    /// The kind's name: `session`.
    fn noun(self) -> &'static str {
        match self {
            Kind::Session => "session",
            Kind::Program => "program",
            Kind::Packet => "packet",
        }
    }

    /// The kind's name with its article: `a session`.
    fn article(self) -> String {
        format!("a {}", self.noun())
    }
}

/// A live object behind a handle.
#[derive(Clone)]
pub(crate) enum Object {
    Session(Arc<Mutex<Session>>),
    Program(Arc<ProgramObject>),
    Packet(Arc<Mutex<ShaderPacket>>),
}

impl Object {
    fn kind(&self) -> Kind {
        match self {
            Object::Session(_) => Kind::Session,
            Object::Program(_) => Kind::Program,
            Object::Packet(_) => Kind::Packet,
        }
    }
}

/// Every live handle. Handles are multiples of 8 counting up from 8, never reused.
static OBJECTS: LazyLock<RwLock<HashMap<usize, Object>>> =
    LazyLock::new(|| RwLock::new(HashMap::new()));
static NEXT_HANDLE: AtomicUsize = AtomicUsize::new(1);

/// Adds `object` to the table: its new handle.
pub(crate) fn register(object: Object) -> usize {
    let handle = NEXT_HANDLE.fetch_add(1, Ordering::Relaxed) << 3;
    OBJECTS
        .write()
        .unwrap_or_else(|e| e.into_inner())
        .insert(handle, object);
    handle
}

/// The live object of `handle`, which must be of kind `want`.
fn lookup(handle: usize, want: Kind) -> Result<Object, Failure> {
    if handle == 0 {
        return fail(
            PxlStatus::NullArgument,
            format!("the {} handle is NULL", want.noun()),
        );
    }
    let objects = OBJECTS.read().unwrap_or_else(|e| e.into_inner());
    match objects.get(&handle) {
        Some(o) if o.kind() == want => Ok(o.clone()),
        Some(o) => wrong_kind(o, want),
        None => fail(
            PxlStatus::InvalidHandle,
            format!(
                "{handle:#x} is not a live {} handle (freed, or never made)",
                want.noun()
            ),
        ),
    }
}

fn wrong_kind<T>(o: &Object, want: Kind) -> Result<T, Failure> {
    fail(
        PxlStatus::InvalidHandle,
        format!(
            "the handle is {}, not {}",
            o.kind().article(),
            want.article()
        ),
    )
}

/// The session of a session handle.
pub(crate) fn session_of(h: *mut PxlSession) -> Result<Arc<Mutex<Session>>, Failure> {
    match lookup(h as usize, Kind::Session)? {
        Object::Session(s) => Ok(s),
        o => wrong_kind(&o, Kind::Session),
    }
}

/// The program of a program handle.
pub(crate) fn program_of(h: *const PxlProgram) -> Result<Arc<ProgramObject>, Failure> {
    match lookup(h as usize, Kind::Program)? {
        Object::Program(p) => Ok(p),
        o => wrong_kind(&o, Kind::Program),
    }
}

/// Runs `f` on the packet of a packet handle, or fails with `Busy` if another thread is using
/// it.
pub(crate) fn with_packet<T>(
    h: *const PxlPacket,
    f: impl FnOnce(&mut ShaderPacket) -> Result<T, Failure>,
) -> Result<T, Failure> {
    let packet = match lookup(h as usize, Kind::Packet)? {
        Object::Packet(p) => p,
        o => return wrong_kind(&o, Kind::Packet),
    };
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

/// Removes `handle` if it is a live handle of kind `want` (NULL: nothing to do).
pub(crate) fn free(handle: usize, want: Kind) -> Outcome {
    if handle == 0 {
        return Ok(());
    }
    let mut objects = OBJECTS.write().unwrap_or_else(|e| e.into_inner());
    match objects.get(&handle) {
        Some(o) if o.kind() == want => {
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
