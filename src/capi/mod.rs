//! The C ABI: the `extern "C"` surface that cbindgen turns into `include/glints.h`.
//!
//! Style (as Embree and OpenImageDenoise): opaque, reference-counted handles with
//! `_retain`/`_release`; every fallible call returns a [`GlintsError`] code and leaves a
//! per-thread message for `glints_last_error_message`; an optional global error callback.
//! Every body runs inside [`error::guard`], so a Rust panic becomes
//! `GLINTS_ERROR_INTERNAL`, never an unwind into C.
//!
//! Regenerate the header after changing anything here:
//! `GLINTS_BLESS=1 cargo test --release --test capi_header`.

// The safety contract of each `unsafe extern "C"` function is its pointer-ownership doc
// (which cbindgen copies into the header), not a `# Safety` section.
#![allow(clippy::missing_safety_doc)]

mod arguments;
mod error;
mod handle;
mod material;
mod normal_map;
mod scene;
mod turning;

// The header's limit macros (`GLINTS_MAX_*`, `GLINTS_MIN_*`) are `crate::limits`' constants:
// cbindgen reads that file through this declaration and `cbindgen.toml` gives the C names;
// rustc never compiles it here (`any()` is never true).
#[cfg(any())]
#[path = "../limits.rs"]
mod limits;

// Everything public in the submodules is the C API (types and `extern "C"` functions).
pub use error::{GlintsError, GlintsErrorCallback};
pub use material::*;
pub use normal_map::*;
pub use scene::*;
pub use turning::*;

/// The limits the header exposes, under their C names.
pub use crate::limits::{
    MAX_COORD as GLINTS_MAX_COORD, MAX_DEPTH as GLINTS_MAX_DEPTH,
    MAX_FILM_SIDE as GLINTS_MAX_IMAGE_SIDE, MAX_RADIANCE as GLINTS_MAX_RADIANCE,
    MAX_REFERENCE_SAMPLES as GLINTS_MAX_REFERENCE_SAMPLES, MAX_ROUGHNESS as GLINTS_MAX_ALPHA,
    MAX_SPP as GLINTS_MAX_SPP, MAX_THREADS as GLINTS_MAX_THREADS, MIN_KAPPA as GLINTS_MIN_KAPPA,
    MIN_ROUGHNESS as GLINTS_MIN_ROUGHNESS,
};

use error::{guard_value, last_error};
use std::ffi::{c_char, c_void};

/// Major version of the glints library these declarations belong to.
pub const GLINTS_VERSION_MAJOR: u32 = 0;
/// Minor version.
pub const GLINTS_VERSION_MINOR: u32 = 1;
/// Patch version.
pub const GLINTS_VERSION_PATCH: u32 = 0;

/// Parses a decimal version component at compile time.
const fn parse_u32(s: &str) -> u32 {
    let b = s.as_bytes();
    let mut i = 0;
    let mut v = 0u32;
    while i < b.len() {
        assert!(b[i].is_ascii_digit(), "version component is not a number");
        v = v * 10 + (b[i] - b'0') as u32;
        i += 1;
    }
    v
}

// The header's version macros must follow Cargo.toml (cbindgen needs them as literals).
const _: () = {
    assert!(parse_u32(env!("CARGO_PKG_VERSION_MAJOR")) == GLINTS_VERSION_MAJOR);
    assert!(parse_u32(env!("CARGO_PKG_VERSION_MINOR")) == GLINTS_VERSION_MINOR);
    assert!(parse_u32(env!("CARGO_PKG_VERSION_PATCH")) == GLINTS_VERSION_PATCH);
};

static VERSION_C: &str = concat!(env!("CARGO_PKG_VERSION"), "\0");

/// The library's version as `"MAJOR.MINOR.PATCH"` (static storage; never free it). Compare
/// with the `GLINTS_VERSION_*` macros to detect a header/library mismatch.
#[no_mangle]
pub extern "C" fn glints_version() -> *const c_char {
    VERSION_C.as_ptr().cast()
}

/// The code of the last failing glints call on this thread (`GLINTS_OK` if none has failed).
/// Successful calls do not reset it.
#[no_mangle]
pub extern "C" fn glints_last_error() -> GlintsError {
    guard_value(
        "glints_last_error",
        GlintsError::GLINTS_ERROR_INTERNAL,
        || last_error().0,
    )
}

/// The message of the last failing glints call on this thread: UTF-8, NUL-terminated, naming
/// the function and what was wrong; `""` if none has failed. Successful calls do not reset
/// it. Borrowed: valid until the next failing call on this thread; never free it.
#[no_mangle]
pub extern "C" fn glints_last_error_message() -> *const c_char {
    guard_value("glints_last_error_message", c"".as_ptr(), || last_error().1)
}

/// The enumerator name of `code` (`"GLINTS_OK"`, `"GLINTS_ERROR_IO"`, ...; static storage),
/// or `"unknown"` for a value that is not a `GlintsError`.
///
/// `code`: a `GlintsError` value, taken as `uint32_t` as every enum-valued argument, so any
/// value is safe to pass.
#[no_mangle]
pub extern "C" fn glints_error_name(code: u32) -> *const c_char {
    use GlintsError::*;
    let all = [
        GLINTS_OK,
        GLINTS_ERROR_NULL_ARGUMENT,
        GLINTS_ERROR_INVALID_ARGUMENT,
        GLINTS_ERROR_IO,
        GLINTS_ERROR_OUT_OF_MEMORY,
        GLINTS_ERROR_CANCELLED,
        GLINTS_ERROR_UNSUPPORTED,
        GLINTS_ERROR_INTERNAL,
    ];
    let name = all.iter().find(|e| **e as u32 == code).map(|e| e.c_name());
    name.unwrap_or(c"unknown").as_ptr()
}

/// Sets the global error callback, called on the failing thread after each failing call with
/// `user`, the code and the message; a null `callback` removes it. Setting it while other
/// threads make glints calls is safe. The callback may run on any thread that calls glints
/// and must not itself call glints functions that can fail.
///
/// `callback`: copied. `user`: borrowed, passed through untouched; it must stay valid while
/// the callback is set.
#[no_mangle]
pub extern "C" fn glints_set_error_callback(callback: GlintsErrorCallback, user: *mut c_void) {
    guard_value("glints_set_error_callback", (), || {
        error::set_callback(callback, user)
    })
}

/// Bounds the memory the normal index (what `exact` and `auto` prune with) keeps, for every
/// map and material in the process, to `bytes`; `UINT64_MAX` (the default) for no bound.
/// Tiles kept already stay; beyond the budget, index tiles are built for the query that
/// needs them and dropped: the same answers, slower (about 50 µs per tile of 16×16 texels a
/// query touches). Safe to call at any time from any thread. Returns the bytes kept now.
#[no_mangle]
pub extern "C" fn glints_set_index_memory_budget(bytes: u64) -> u64 {
    guard_value("glints_set_index_memory_budget", 0, || {
        use crate::ndf::map::index;
        index::set_index_memory_budget(usize::try_from(bytes).unwrap_or(usize::MAX));
        index::index_memory_kept() as u64
    })
}
