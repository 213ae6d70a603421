//! Opaque handles: an `Arc<T>` turned into a raw pointer, so C code can share one object
//! between threads and free it with `_release` when the last user is done.
//!
//! Invariant: every non-null handle a caller passes in was returned by a glints `_new`
//! function (or `_retain`) for the same type and has not been released more often than
//! retained. Null is detected; dangling or foreign pointers cannot be, and are the caller's
//! bug (as with `free`).

use super::error::Failure;
use crate::limits::MAX_DESC_STRUCT_SIZE;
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

/// Fails with `GLINTS_ERROR_INVALID_ARGUMENT` when the output arrays `[a, a + a_len)` and
/// `[b, b + b_len)` (elements of `T` and `U`) share a byte; null or empty arrays share none.
/// Compares addresses only: call it before [`slice_mut`] makes either a Rust slice.
pub(crate) fn check_disjoint<T, U>(
    (a, a_len, a_name): (*mut T, usize, &str),
    (b, b_len, b_name): (*mut U, usize, &str),
) -> Result<(), Failure> {
    let span = |p: usize, len: usize, size: usize| (p, p.saturating_add(len.saturating_mul(size)));
    let (a0, a1) = span(a as usize, a_len, std::mem::size_of::<T>());
    let (b0, b1) = span(b as usize, b_len, std::mem::size_of::<U>());
    if a.is_null() || b.is_null() || a0 == a1 || b0 == b1 || a1 <= b0 || b1 <= a0 {
        Ok(())
    } else {
        Err(Failure::invalid(format!(
            "`{a_name}` and `{b_name}` overlap (they must be separate arrays)"
        )))
    }
}

/// Reads the caller's desc struct `T` at `ptr` (named `argument`) by the `struct_size` rule.
/// Its first field, a `u32`, is the size of the struct the caller compiled against (set by
/// the `_default` function `fill`). Equal to this library's `size_of::<T>()`: read as is.
/// Smaller (an older or foreign header): refused, nothing past `struct_size` read. Larger (a
/// newer header, at most [`MAX_DESC_STRUCT_SIZE`]): accepted when every byte past this library's
/// struct is zero — newer fields left at zero, their "not used" value — else refused.
///
/// # Safety
/// `ptr` is null or readable for `struct_size` bytes (the caller's contract).
pub(crate) unsafe fn read_desc<T: Copy>(
    ptr: *const T,
    argument: &str,
    fill: &str,
) -> Result<T, Failure> {
    // SAFETY: the caller's contract.
    let size = unsafe { desc_size(ptr, argument) }?;
    // SAFETY: as above; no earlier versions.
    unsafe { read_sized_desc(ptr, size, argument, fill, &[]) }
}

/// [`read_desc`] for a desc struct that has grown: a `struct_size` equal to one of
/// `earlier` (the sizes of its earlier versions, each a field boundary below
/// `size_of::<T>()`) is also accepted, its `struct_size` bytes read over `T::default()` so
/// the fields added since take their defaults; nothing past `struct_size` is read.
///
/// # Safety
/// As for [`read_desc`]; `T` is plain data (every byte pattern of its fields is a value).
pub(crate) unsafe fn read_versioned_desc<T: Copy + Default>(
    ptr: *const T,
    argument: &str,
    fill: &str,
    earlier: &[u32],
) -> Result<T, Failure> {
    // SAFETY: the caller's contract.
    let size = unsafe { desc_size(ptr, argument) }?;
    if !(earlier.contains(&size) && (size as usize) < std::mem::size_of::<T>()) {
        // SAFETY: as above.
        return unsafe { read_sized_desc(ptr, size, argument, fill, earlier) };
    }
    let mut value = T::default();
    // SAFETY: the caller's struct is `size` readable bytes (contract), fewer than `T`'s; `T`
    // is plain data, so any bytes over its leading fields make a value.
    unsafe {
        std::ptr::copy_nonoverlapping(
            ptr.cast::<u8>(),
            (&mut value as *mut T).cast::<u8>(),
            size as usize,
        )
    };
    Ok(value)
}

/// The `struct_size` of the caller's desc struct at `ptr`, after checking it is non-null and
/// aligned.
///
/// # Safety
/// `ptr` is null or readable for its first 4 bytes.
unsafe fn desc_size<T>(ptr: *const T, argument: &str) -> Result<u32, Failure> {
    if ptr.is_null() {
        return Err(Failure::null(argument));
    }
    if !ptr.is_aligned() {
        return Err(Failure::invalid(format!(
            "`{argument}` is not aligned for its type"
        )));
    }
    // SAFETY: non-null, aligned, and every desc struct starts with its `u32` size.
    Ok(unsafe { ptr.cast::<u32>().read() })
}

/// The sizes a desc struct of `want` bytes with `earlier` versions takes, for messages:
/// `184 (an earlier version) or 240`.
fn known_sizes(earlier: &[u32], want: usize) -> String {
    let mut sizes: Vec<String> = earlier
        .iter()
        .map(|s| format!("{s} (an earlier version)"))
        .collect();
    sizes.push(want.to_string());
    sizes.join(" or ")
}

/// The [`read_desc`] rule for the caller's struct at `ptr` of `size` bytes (its
/// `struct_size`, checked here), `earlier` naming the earlier versions' sizes in messages.
///
/// # Safety
/// As for [`read_desc`].
unsafe fn read_sized_desc<T: Copy>(
    ptr: *const T,
    size: u32,
    argument: &str,
    fill: &str,
    earlier: &[u32],
) -> Result<T, Failure> {
    let want = std::mem::size_of::<T>();
    let refuse = |why: String| {
        Failure::invalid(format!(
            "{argument}->struct_size = {size}, but this library's struct is {want} bytes: \
             {why} (fill it with {fill}, or compile against the library's own glints.h)"
        ))
    };
    if (size as usize) < want {
        return Err(refuse(if earlier.is_empty() {
            "a smaller struct (an older header) is refused".into()
        } else {
            format!(
                "a smaller struct is refused unless it is an earlier version's (sizes taken: {})",
                known_sizes(earlier, want)
            )
        }));
    }
    if size > MAX_DESC_STRUCT_SIZE {
        return Err(refuse(format!(
            "sizes above {MAX_DESC_STRUCT_SIZE} are refused"
        )));
    }
    // SAFETY: the caller's struct is `size` readable bytes (contract), `want` of them ours.
    let tail =
        unsafe { std::slice::from_raw_parts(ptr.cast::<u8>().add(want), size as usize - want) };
    if let Some(i) = tail.iter().position(|&b| b != 0) {
        return Err(refuse(format!(
            "byte {} is not zero, a field of a newer header this library cannot honour",
            want + i
        )));
    }
    // SAFETY: at least `size_of::<T>()` readable bytes, aligned; `T` is plain data.
    Ok(unsafe { ptr.read() })
}

/// Writes `value` (a desc struct whose first field is its `u32` size) to the caller's
/// struct at `out` (named `argument`) of `size` bytes, the sizes [`read_versioned_desc`]
/// takes: this library's `size_of::<T>()` (the whole struct); one of `earlier` (its leading
/// `size` bytes, the fields of that version); or larger, up to [`MAX_DESC_STRUCT_SIZE`] (a
/// newer header: the whole struct, then zeros, the newer fields' "not used" value). The
/// written `struct_size` is `size`, so the struct reads back as it was written; nothing past
/// `size` bytes is written.
///
/// # Safety
/// `out` is null or writable for `size` bytes.
pub(crate) unsafe fn write_desc_sized<T: Copy>(
    out: *mut T,
    value: T,
    size: u32,
    argument: &str,
    earlier: &[u32],
) -> Result<(), Failure> {
    check_out(out, argument)?;
    if !out.is_aligned() {
        return Err(Failure::invalid(format!(
            "`{argument}` is not aligned for its type"
        )));
    }
    let want = std::mem::size_of::<T>();
    let n = size as usize;
    if !(earlier.contains(&size) && n < want || (want..=MAX_DESC_STRUCT_SIZE as usize).contains(&n))
    {
        return Err(Failure::invalid(format!(
            "struct_size = {size} is not a size of this struct (sizes taken: {}, or a newer \
             header's, at most {MAX_DESC_STRUCT_SIZE})",
            known_sizes(earlier, want)
        )));
    }
    let bytes = out.cast::<u8>();
    // SAFETY: `out` is writable for `size` bytes (contract) and aligned; `value` is `want`
    // readable bytes, of which the first `min(size, want)` are copied, then zeros up to `size`.
    unsafe {
        std::ptr::copy_nonoverlapping((&value as *const T).cast::<u8>(), bytes, n.min(want));
        if n > want {
            std::ptr::write_bytes(bytes.add(want), 0, n - want);
        }
        out.cast::<u32>().write(size);
    }
    Ok(())
}
