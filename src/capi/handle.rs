//! Opaque handles: an `Arc<T>` turned into a raw pointer, so C code can share one object
//! between threads and free it with `_release` when the last user is done.
//!
//! Invariant: every non-null handle a caller passes in was returned by a glints `_new`
//! function (or `_retain`) for the same type and has not been released more often than
//! retained. Null is detected; dangling or foreign pointers cannot be, and are the caller's
//! bug (as with `free`).

use super::error::Failure;
use std::sync::Arc;

/// Moves `value` into a new handle with a reference count of 1.
pub(crate) fn new_handle<T>(value: T) -> *mut T {
    Arc::into_raw(Arc::new(value)) as *mut T
}

/// Borrows the object behind `handle` (or any readable struct the caller passes) for the
/// duration of the call.
///
/// # Safety
/// `handle` is null, or a live handle of type `T` (module invariant), or points to a `T`
/// readable for the call.
pub(crate) unsafe fn borrow<'a, T>(handle: *const T, argument: &str) -> Result<&'a T, Failure> {
    if !handle.is_aligned() {
        return Err(Failure::invalid(format!(
            "`{argument}` is not aligned for its type"
        )));
    }
    // SAFETY: a live handle points to the `T` inside an `Arc` that outlives the call; other
    // pointers are readable for the call (each function's contract); alignment checked.
    unsafe { handle.as_ref() }.ok_or_else(|| Failure::null(argument))
}

/// Adds a reference; null is ignored.
///
/// # Safety
/// As for [`borrow`].
pub(crate) unsafe fn retain<T>(handle: *const T) {
    if !handle.is_null() {
        // SAFETY: module invariant.
        unsafe { Arc::increment_strong_count(handle) };
    }
}

/// Drops a reference, freeing the object with the last one; null is ignored.
///
/// # Safety
/// As for [`borrow`]; the caller gives up this reference.
pub(crate) unsafe fn release<T>(handle: *const T) {
    if !handle.is_null() {
        // SAFETY: module invariant; this reference is the caller's to give up.
        unsafe { Arc::decrement_strong_count(handle) };
    }
}

/// Writes `value` to the caller's out-pointer `out`, which must not be null.
///
/// # Safety
/// `out` is null or valid for one write of `T`.
pub(crate) unsafe fn write_out<T>(out: *mut T, value: T) {
    // SAFETY: the caller checked `out` for null (see `check_out`) and it is writable.
    unsafe { out.write(value) };
}

/// Fails with `GLINTS_ERROR_NULL_ARGUMENT` when the out-pointer `out` is null.
pub(crate) fn check_out<T>(out: *mut T, argument: &str) -> Result<(), Failure> {
    if out.is_null() {
        Err(Failure::null(argument))
    } else {
        Ok(())
    }
}

/// `len` elements of `T` must span at most `isize::MAX` bytes (what a slice can address; a
/// larger count from C is an overflow, never a read past the buffer).
fn check_extent<T>(len: usize, argument: &str) -> Result<(), Failure> {
    match len.checked_mul(std::mem::size_of::<T>()) {
        Some(bytes) if bytes <= isize::MAX as usize => Ok(()),
        _ => Err(Failure::invalid(format!(
            "`{argument}`: {len} elements of {} bytes overflow the address space",
            std::mem::size_of::<T>()
        ))),
    }
}

/// The C slice `[ptr, ptr + len)` as a Rust slice; null is allowed only when `len` is 0, and
/// a `len` whose byte size overflows is an error.
///
/// # Safety
/// A non-null `ptr` is valid for reads of `len` elements of `T` for the call.
pub(crate) unsafe fn slice<'a, T>(
    ptr: *const T,
    len: usize,
    argument: &str,
) -> Result<&'a [T], Failure> {
    if len == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return Err(Failure::null(argument));
    }
    check_extent::<T>(len, argument)?;
    if !ptr.is_aligned() {
        return Err(Failure::invalid(format!(
            "`{argument}` is not aligned for its element type"
        )));
    }
    // SAFETY: caller's contract above; non-null and aligned checked.
    Ok(unsafe { std::slice::from_raw_parts(ptr, len) })
}

/// The mutable C slice `[ptr, ptr + len)`; null is allowed only when `len` is 0.
///
/// # Safety
/// A non-null `ptr` is valid for writes of `len` elements of `T` for the call and does not
/// alias any input.
pub(crate) unsafe fn slice_mut<'a, T>(
    ptr: *mut T,
    len: usize,
    argument: &str,
) -> Result<&'a mut [T], Failure> {
    if len == 0 {
        return Ok(&mut []);
    }
    if ptr.is_null() {
        return Err(Failure::null(argument));
    }
    check_extent::<T>(len, argument)?;
    if !ptr.is_aligned() {
        return Err(Failure::invalid(format!(
            "`{argument}` is not aligned for its element type"
        )));
    }
    // SAFETY: caller's contract above; non-null and aligned checked.
    Ok(unsafe { std::slice::from_raw_parts_mut(ptr, len) })
}

/// A desc struct's `struct_size` member (named `field`, e.g. `desc->struct_size`) must be
/// `sizeof` the struct this library was built with: a caller compiled against another
/// header gets an error instead of a misread struct. `fill` names the function that sets it.
pub(crate) fn check_struct_size<T>(size: u32, field: &str, fill: &str) -> Result<(), Failure> {
    let want = std::mem::size_of::<T>();
    if size as usize == want {
        Ok(())
    } else {
        Err(Failure::invalid(format!(
            "{field} = {size}, but this library's struct is {want} bytes (fill it with {fill}, \
             or compile against the library's own glints.h)"
        )))
    }
}
