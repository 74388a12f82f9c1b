//! Packets: made for a program, filled by field name (a lane at a time or a component's
//! lanes at once), given run-time parameter values, read back.

use crate::check::{check_ptr, read_slice, read_str, write_floats, write_out, Most};
use crate::handles::{
    free, program_of, register, with_packet, Kind, Object, PxlPacket, PxlProgram,
};
use crate::status::{fail, guard, Failure, PxlStatus};
use poxel_embed::ShaderPacket;
use std::ffi::c_char;
use std::sync::{Arc, Mutex};

/// The most lanes a packet has: an active-lane mask is a `uint64_t`, bit `i` for lane `i`.
pub const PXL_MAX_WIDTH: usize = 64;

/// Runs `f` on the packet of a handle, under the guard.
fn on_packet(
    packet: *const PxlPacket,
    f: impl FnOnce(&mut ShaderPacket) -> Result<(), Failure>,
) -> PxlStatus {
    guard(|| with_packet(packet, f))
}

/// Copies `value`, the `what` named `name`, to the `count` floats at `out`: `count` must be
/// its number of components.
///
/// # Safety
/// A non-null aligned `out` must point to `count` writable floats.
unsafe fn copy_out(
    value: &[f32],
    what: &str,
    name: &str,
    out: *mut f32,
    count: usize,
) -> Result<(), Failure> {
    if count != value.len() {
        return fail(
            PxlStatus::OutOfRange,
            format!(
                "{what} `{name}` has {} components; count is {count}",
                value.len()
            ),
        );
    }
    // Safety: by the caller's contract.
    let out = unsafe { write_floats(out, count, Most::Components, "out")? };
    out.copy_from_slice(value);
    Ok(())
}

/// A name and a value of `count` components, as the setters of one value take them.
///
/// # Safety
/// `name` must be NULL or NUL-terminated; `value` NULL or pointing to `count` floats.
unsafe fn named_value<'a>(
    name: *const c_char,
    name_what: &str,
    value: *const f32,
    count: usize,
) -> Result<(&'a str, &'a [f32]), Failure> {
    // Safety: by the caller's contract.
    unsafe {
        Ok((
            read_str(name, name_what)?,
            read_slice(value, count, Most::Components, "value")?,
        ))
    }
}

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
    guard(|| free(packet as usize, Kind::Packet))
}

/// Sets how many lanes, from lane 0, hold samples (0 to the width): a run shades only those.
///
/// # Safety
/// None beyond the handle rules.
#[no_mangle]
pub unsafe extern "C" fn pxl_packet_set_len(packet: *mut PxlPacket, len: usize) -> PxlStatus {
    on_packet(packet, |p| Ok(p.set_len(len)?))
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
    on_packet(packet, |p| {
        p.clear();
        Ok(())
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
        let (name, value) = unsafe { named_value(name, "name", value, count)? };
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
        // Safety: by the caller's contract.
        unsafe { copy_out(&value, "parameter", name, out, count) }
    })
}

/// Gives every run-time parameter of the packet the program's own value again (as a new
/// packet has).
///
/// # Safety
/// None beyond the handle rules.
#[no_mangle]
pub unsafe extern "C" fn pxl_packet_reset_params(packet: *mut PxlPacket) -> PxlStatus {
    on_packet(packet, |p| {
        p.reset_params();
        Ok(())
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
        let (field, value) = unsafe { named_value(field, "field", value, count)? };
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
        // Safety: by the caller's contract.
        unsafe { copy_out(&value, "field", field, out, count) }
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
        let field = unsafe { read_str(field, "field")? };
        with_packet(packet, |p| {
            // Safety: by the caller's contract; the count is checked against the width first.
            let values = unsafe { read_slice(values, count, Most::Lanes(p.width()), "values")? };
            Ok(p.set_lanes(field, component, values)?)
        })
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
        let field = unsafe { read_str(field, "field")? };
        with_packet(packet, |p| {
            // Safety: by the caller's contract; the count is checked against the width first.
            let out = unsafe { write_floats(out, count, Most::Lanes(p.width()), "out")? };
            Ok(p.get_lanes(field, component, out)?)
        })
    })
}
