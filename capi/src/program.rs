//! Programs: what a compiled program tells its host (fields, parameters, services,
//! textures), each query answered through one helper that checks the handle, the index and
//! the out-pointer.

use crate::check::write_out;
use crate::handles::{free, program_of, Kind, PxlProgram};
use crate::session::{PxlParam, PxlType};
use crate::status::{c_string, fail, guard, Failure, PxlStatus};
use poxel_embed::{FieldType, Shader, Value};
use std::ffi::{c_char, CString};

/// The program calls `texture`.
pub const PXL_SERVICE_TEXTURE: u32 = 1;
/// The program calls `visible`.
pub const PXL_SERVICE_VISIBLE: u32 = 2;
/// The program calls `trace` or `bounce`.
pub const PXL_SERVICE_TRACE: u32 = 4;
/// The program calls `radiosity` or `radiosity_indirect`.
pub const PXL_SERVICE_RADIOSITY: u32 = 8;
/// The program calls `light_count`, `light_sample` or `light_pdf` (the light loop and
/// multiple importance sampling against light sampling).
pub const PXL_SERVICE_LIGHTS: u32 = 16;
/// The program calls `sample`.
pub const PXL_SERVICE_SAMPLER: u32 = 32;
/// The program draws lights by importance (`sample_lights`): `light_pick`.
pub const PXL_SERVICE_LIGHT_SELECTION: u32 = 64;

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

/// A program with the C strings its queries hand out.
pub(crate) struct ProgramObject {
    pub(crate) shader: Shader,
    field_names: Vec<CString>,
    slot_names: Vec<CString>,
    param_names: Vec<CString>,
    param_strings: Vec<Option<CString>>,
    textures: Vec<CString>,
}

/// The program object of a compiled shader, its names made C strings once.
pub(crate) fn program_object(shader: Shader) -> ProgramObject {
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

/// Answers a query on a program handle: `*out` = what `query` gives.
///
/// # Safety
/// `out` must be NULL or writable.
unsafe fn answer<T>(
    program: *const PxlProgram,
    out: *mut T,
    query: impl FnOnce(&ProgramObject) -> Result<T, Failure>,
) -> PxlStatus {
    guard(|| {
        let p = program_of(program)?;
        let value = query(&p)?;
        // Safety: checked in `write_out`; valid by the caller's contract.
        unsafe { write_out(out, "out", value) }
    })
}

/// Item `index` of a program's `what`s (`field`, `texture`, …), or `OUT_OF_RANGE`.
fn nth<'a, T>(items: &'a [T], index: usize, what: &str) -> Result<&'a T, Failure> {
    items.get(index).map_or_else(
        || {
            fail(
                PxlStatus::OutOfRange,
                format!("{what} {index} of a program with {} {what}s", items.len()),
            )
        },
        Ok,
    )
}

/// Frees a program handle (NULL: nothing to do). Packets made from it stay valid.
///
/// # Safety
/// None beyond the handle rules. Strings the program handed out die with it.
#[no_mangle]
pub unsafe extern "C" fn pxl_program_free(program: *mut PxlProgram) -> PxlStatus {
    guard(|| free(program as usize, Kind::Program))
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
    // Safety: the caller's contract, passed on.
    unsafe { answer(program, out, |p| Ok(p.shader.fields().len())) }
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
    // Safety: the caller's contract, passed on.
    unsafe {
        answer(program, out, |p| {
            let f = nth(p.shader.fields(), index, "field")?;
            Ok(PxlField {
                name: p.field_names[index].as_ptr(),
                ty: c_type(f.ty) as u32,
                components: f.ty.components() as u32,
                first_register: u32::from(f.reg.0),
                read: f.read,
                written: f.written,
            })
        })
    }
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
    // Safety: the caller's contract, passed on.
    unsafe { answer(program, out, |p| Ok(u32::from(p.shader.services().0))) }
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
    // Safety: the caller's contract, passed on.
    unsafe { answer(program, out, |p| Ok(p.shader.params().len())) }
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
    // Safety: the caller's contract, passed on.
    unsafe {
        answer(program, out, |p| {
            let (_, value) = nth(p.shader.params(), index, "parameter")?;
            let (ty, v) = match value {
                Value::Float(x) => (PxlType::Float, [*x, 0.0, 0.0]),
                Value::Int(n) => (PxlType::Int, [*n as f32, 0.0, 0.0]),
                Value::Bool(b) => (PxlType::Bool, [f32::from(u8::from(*b)), 0.0, 0.0]),
                Value::Vec2([x, y]) => (PxlType::Vec2, [*x, *y, 0.0]),
                Value::Vec3(v) => (PxlType::Vec3, *v),
                Value::Str(_) => (PxlType::String, [0.0; 3]),
            };
            Ok(PxlParam {
                name: p.param_names[index].as_ptr(),
                ty: ty as u32,
                value: v,
                string: p.param_strings[index]
                    .as_ref()
                    .map_or(std::ptr::null(), |s| s.as_ptr()),
            })
        })
    }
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
    // Safety: the caller's contract, passed on.
    unsafe { answer(program, out, |p| Ok(p.shader.is_specialized())) }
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
    // Safety: the caller's contract, passed on.
    unsafe { answer(program, out, |p| Ok(p.shader.param_slots().len())) }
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
    // Safety: the caller's contract, passed on.
    unsafe {
        answer(program, out, |p| {
            let slot = nth(p.shader.param_slots(), index, "run-time parameter")?;
            let mut value = [0.0; 3];
            for (v, x) in value.iter_mut().zip(&slot.value) {
                *v = *x;
            }
            Ok(PxlParamSlot {
                name: p.slot_names[index].as_ptr(),
                ty: c_type(slot.ty) as u32,
                components: slot.ty.components() as u32,
                first_register: u32::from(slot.reg.0),
                value,
            })
        })
    }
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
    // Safety: the caller's contract, passed on.
    unsafe { answer(program, out, |p| Ok(p.textures.len())) }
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
    // Safety: the caller's contract, passed on.
    unsafe {
        answer(program, out, |p| {
            Ok(nth(&p.textures, index, "texture")?.as_ptr())
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::packet::PXL_MAX_WIDTH;
    use poxel_embed::Services;

    #[test]
    fn the_c_constants_are_the_rust_ones() {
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
        assert_eq!(
            crate::PXL_DEFAULT_LIGHT_LOOP_BOUND,
            poxel_embed::DEFAULT_LIGHT_LOOP_BOUND
        );
        assert_eq!(
            crate::PXL_MAX_LIGHT_LOOP_BOUND,
            poxel_embed::MAX_LIGHT_LOOP_BOUND
        );
        assert_eq!(
            crate::PXL_DEFAULT_ERROR_BUDGET,
            poxel_embed::DEFAULT_ERROR_BUDGET
        );
        assert_eq!(crate::PXL_MAX_ERROR_BUDGET, poxel_embed::MAX_ERROR_BUDGET);
    }
}
