//! The argument checks every entry point makes, written once: pointers (null, misaligned),
//! strings (UTF-8), arrays (a pointer and a count, the count checked first) and out-pointers.

use crate::status::{fail, Failure, Outcome, PxlStatus};
use std::ffi::{c_char, CStr};

/// `ptr` as a reference: not null, aligned.
///
/// # Safety
/// A non-null aligned `ptr` must point to a valid `T` for the call.
pub(crate) unsafe fn read_ptr<'a, T>(ptr: *const T, what: &str) -> Result<&'a T, Failure> {
    check_ptr(ptr, what)?;
    // Safety: not null and aligned (checked); valid by the caller's contract.
    Ok(unsafe { &*ptr })
}

/// `ptr` is not null and is aligned for `T`.
pub(crate) fn check_ptr<T>(ptr: *const T, what: &str) -> Outcome {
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
pub(crate) unsafe fn write_out<T>(ptr: *mut T, what: &str, value: T) -> Outcome {
    check_ptr(ptr.cast_const(), what)?;
    // Safety: not null and aligned (checked); valid by the caller's contract.
    unsafe { ptr.write(value) };
    Ok(())
}

/// The UTF-8 string at `ptr`.
///
/// # Safety
/// A non-null `ptr` must point to a NUL-terminated string.
pub(crate) unsafe fn read_str<'a>(ptr: *const c_char, what: &str) -> Result<&'a str, Failure> {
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

/// The most values an array argument can hold, known before the array is looked at: a count
/// above it is refused before a slice is made of the caller's pointer (a slice longer than the
/// memory behind it is undefined behaviour even unread).
#[derive(Copy, Clone, Debug)]
pub(crate) enum Most {
    /// A value's components: 3 at most (`vec3`, `color`).
    Components,
    /// One value per lane of a packet of this width.
    Lanes(usize),
    /// As many as an array of the type can hold (`isize::MAX` bytes).
    Memory,
}

impl Most {
    fn count<T>(self) -> usize {
        match self {
            Most::Components => 3,
            Most::Lanes(width) => width,
            Most::Memory => isize::MAX as usize / size_of::<T>().max(1),
        }
    }

    /// `count` if it is at most this.
    fn check<T>(self, count: usize, what: &str) -> Result<usize, Failure> {
        let most = self.count::<T>();
        if count <= most {
            return Ok(count);
        }
        let limit = match self {
            Most::Components => "the 3 components a value has at most".to_string(),
            Most::Lanes(width) => format!("the packet's {width} lanes"),
            Most::Memory => "an array can hold".to_string(),
        };
        fail(
            PxlStatus::OutOfRange,
            format!("`{what}`: count {count} is more than {limit}"),
        )
    }
}

/// `count` values at `ptr` (any pointer for `count == 0`), `count` checked against `most`
/// first.
///
/// # Safety
/// A non-null aligned `ptr` must point to `count` valid values.
pub(crate) unsafe fn read_slice<'a, T>(
    ptr: *const T,
    count: usize,
    most: Most,
    what: &str,
) -> Result<&'a [T], Failure> {
    if most.check::<T>(count, what)? == 0 {
        return Ok(&[]);
    }
    check_ptr(ptr, what)?;
    // Safety: not null and aligned (checked), `count` values by the caller's contract, and
    // no more than `most` (checked), which an array can hold.
    Ok(unsafe { std::slice::from_raw_parts(ptr, count) })
}

/// `count` floats to write at `ptr` (any pointer for `count == 0`), `count` checked against
/// `most` first.
///
/// # Safety
/// A non-null aligned `ptr` must point to `count` writable floats.
pub(crate) unsafe fn write_floats<'a>(
    ptr: *mut f32,
    count: usize,
    most: Most,
    what: &str,
) -> Result<&'a mut [f32], Failure> {
    if most.check::<f32>(count, what)? == 0 {
        return Ok(&mut []);
    }
    check_ptr(ptr.cast_const(), what)?;
    // Safety: as in `read_slice`.
    Ok(unsafe { std::slice::from_raw_parts_mut(ptr, count) })
}
