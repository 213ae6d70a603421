//! Error codes, the per-thread last-error message, the global error callback, and the one
//! guard every `extern "C"` body runs inside.

use std::any::Any;
use std::cell::{Cell, RefCell};
use std::ffi::{c_char, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Once, RwLock};

/// The result of every fallible glints call. `GLINTS_OK` (0) means success; any other value
/// means the call did nothing observable except write the per-thread error message
/// (`glints_last_error_message`) and invoke the error callback, if one is set. A `uint32_t`
/// in C, as every enum of the API.
/// cbindgen:prefix-with-name=false
#[repr(u32)]
#[allow(non_camel_case_types)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GlintsError {
    /// Success.
    GLINTS_OK = 0,
    /// A required pointer argument was null.
    GLINTS_ERROR_NULL_ARGUMENT = 1,
    /// An argument was out of range, not finite, of the wrong size, or an unknown enum value.
    GLINTS_ERROR_INVALID_ARGUMENT = 2,
    /// A file could not be read or written, or its contents were unusable.
    GLINTS_ERROR_IO = 3,
    /// A buffer the call needed could not be allocated.
    GLINTS_ERROR_OUT_OF_MEMORY = 4,
    /// The caller's progress callback asked to stop.
    GLINTS_ERROR_CANCELLED = 5,
    /// The request is valid but this build does not support it.
    GLINTS_ERROR_UNSUPPORTED = 6,
    /// A bug in glints (an internal panic was caught); the message says where.
    GLINTS_ERROR_INTERNAL = 7,
}

impl GlintsError {
    /// The enumerator's name as spelled in the header.
    pub fn name(self) -> &'static str {
        self.c_name().to_str().unwrap_or("unknown")
    }

    /// [`GlintsError::name`] as a C string.
    pub(crate) fn c_name(self) -> &'static CStr {
        match self {
            GlintsError::GLINTS_OK => c"GLINTS_OK",
            GlintsError::GLINTS_ERROR_NULL_ARGUMENT => c"GLINTS_ERROR_NULL_ARGUMENT",
            GlintsError::GLINTS_ERROR_INVALID_ARGUMENT => c"GLINTS_ERROR_INVALID_ARGUMENT",
            GlintsError::GLINTS_ERROR_IO => c"GLINTS_ERROR_IO",
            GlintsError::GLINTS_ERROR_OUT_OF_MEMORY => c"GLINTS_ERROR_OUT_OF_MEMORY",
            GlintsError::GLINTS_ERROR_CANCELLED => c"GLINTS_ERROR_CANCELLED",
            GlintsError::GLINTS_ERROR_UNSUPPORTED => c"GLINTS_ERROR_UNSUPPORTED",
            GlintsError::GLINTS_ERROR_INTERNAL => c"GLINTS_ERROR_INTERNAL",
        }
    }
}

/// A failed call: its code and a message naming the function and what was wrong.
#[derive(Debug)]
pub(crate) struct Failure {
    pub code: GlintsError,
    pub message: String,
}

impl Failure {
    pub fn new(code: GlintsError, message: impl Into<String>) -> Self {
        Failure {
            code,
            message: message.into(),
        }
    }

    pub fn invalid(message: impl Into<String>) -> Self {
        Self::new(GlintsError::GLINTS_ERROR_INVALID_ARGUMENT, message)
    }

    pub fn null(argument: &str) -> Self {
        Self::new(
            GlintsError::GLINTS_ERROR_NULL_ARGUMENT,
            format!("`{argument}` is null"),
        )
    }

    pub fn out_of_memory(what: &str) -> Self {
        Self::new(
            GlintsError::GLINTS_ERROR_OUT_OF_MEMORY,
            format!("cannot allocate {what}"),
        )
    }
}

/// Called on every failing call, on the failing thread, after the per-thread message is
/// set. `user` is the pointer given to `glints_set_error_callback`; `message` is borrowed
/// for the duration of the call (UTF-8, NUL-terminated). The callback may call
/// `glints_set_error_callback` (e.g. to remove itself) but no other glints function that can
/// fail, and must return normally: no C++ exception or `longjmp` may leave it.
pub type GlintsErrorCallback =
    Option<unsafe extern "C" fn(user: *mut c_void, code: GlintsError, message: *const c_char)>;

#[derive(Clone, Copy)]
struct Callback {
    func: unsafe extern "C" fn(*mut c_void, GlintsError, *const c_char),
    user: usize,
}

static CALLBACK: RwLock<Option<Callback>> = RwLock::new(None);

thread_local! {
    /// The message of the last failing call on this thread (empty before any failure).
    static LAST_ERROR: RefCell<(GlintsError, CString)> =
        RefCell::new((GlintsError::GLINTS_OK, CString::default()));
}

/// Sets (or, with a null `callback`, removes) the global error callback.
pub(crate) fn set_callback(callback: GlintsErrorCallback, user: *mut c_void) {
    let mut slot = CALLBACK.write().unwrap_or_else(|e| e.into_inner());
    *slot = callback.map(|func| Callback {
        func,
        user: user as usize,
    });
}

/// The code and a pointer to the message of the last failure on this thread; the pointer
/// stays valid until the next failure on this thread.
pub(crate) fn last_error() -> (GlintsError, *const c_char) {
    LAST_ERROR.with(|e| {
        let e = e.borrow();
        (e.0, e.1.as_ptr())
    })
}

fn record(function: &str, failure: Failure) -> GlintsError {
    let text = format!("{function}: {}", failure.message).replace('\0', "\\0");
    let message = CString::new(text).unwrap_or_default();
    let code = failure.code;
    let ptr = LAST_ERROR.with(|e| {
        let mut e = e.borrow_mut();
        *e = (code, message);
        e.1.as_ptr()
    });
    // Copied out so the lock is not held during the call: the callback may set or remove
    // the callback itself (a write lock) without deadlocking.
    let callback = *CALLBACK.read().unwrap_or_else(|e| e.into_inner());
    if let Some(cb) = callback {
        // SAFETY: the caller registered `func` with `user` and promised it may be called
        // from any thread; `ptr` stays valid for the call (only a later failure on this
        // thread replaces it, and the callback must not fail).
        unsafe { (cb.func)(cb.user as *mut c_void, code, ptr) };
    }
    code
}

fn panic_text(payload: &(dyn Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_owned()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".to_owned()
    }
}

thread_local! {
    /// How many guards are running on this thread (nested calls count twice).
    static GUARD_DEPTH: Cell<usize> = const { Cell::new(0) };
    /// Where the last panic caught by a guard on this thread happened (`file:line`).
    static PANIC_LOCATION: RefCell<String> = const { RefCell::new(String::new()) };
}

/// Guards running on any thread; a panic on a rayon worker while one runs is one of ours
/// (a render's worker threads run no guard of their own).
static ACTIVE_GUARDS: AtomicUsize = AtomicUsize::new(0);

/// Installs, once per process, a panic hook that keeps the panics glints catches off the
/// host's stderr (it records where they happened for the message instead) and passes every
/// other panic to the hook that was installed before.
fn install_panic_hook() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            let ours = GUARD_DEPTH.with(|d| d.get()) > 0
                || (rayon::current_thread_index().is_some()
                    && ACTIVE_GUARDS.load(Ordering::SeqCst) > 0);
            if ours {
                if let Some(at) = info.location() {
                    let text = format!("{}:{}", at.file(), at.line());
                    PANIC_LOCATION.with(|l| *l.borrow_mut() = text);
                }
            } else {
                previous(info);
            }
        }));
    });
}

/// Runs `body` under `catch_unwind`, counted as a guard for the panic hook; `Err` holds the
/// panic's text (with its location when the hook saw it on this thread).
fn run_guarded<T>(body: impl FnOnce() -> T) -> Result<T, String> {
    install_panic_hook();
    GUARD_DEPTH.with(|d| d.set(d.get() + 1));
    ACTIVE_GUARDS.fetch_add(1, Ordering::SeqCst);
    PANIC_LOCATION.with(|l| l.borrow_mut().clear());
    let result = catch_unwind(AssertUnwindSafe(body));
    ACTIVE_GUARDS.fetch_sub(1, Ordering::SeqCst);
    GUARD_DEPTH.with(|d| d.set(d.get() - 1));
    result.map_err(|payload| {
        let text = panic_text(payload.as_ref());
        let at = PANIC_LOCATION.with(|l| std::mem::take(&mut *l.borrow_mut()));
        if at.is_empty() {
            format!("internal error (panic): {text}")
        } else {
            format!("internal error (panic): {text} (at {at})")
        }
    })
}

/// Runs the body of the fallible C function `function`: catches panics (reported as
/// `GLINTS_ERROR_INTERNAL`, never printed to stderr), records failures, and returns the
/// code.
pub(crate) fn guard(function: &str, body: impl FnOnce() -> Result<(), Failure>) -> GlintsError {
    match run_guarded(body) {
        Ok(Ok(())) => GlintsError::GLINTS_OK,
        Ok(Err(failure)) => record(function, failure),
        Err(message) => record(
            function,
            Failure::new(GlintsError::GLINTS_ERROR_INTERNAL, message),
        ),
    }
}

/// Runs the body of an infallible C function (getters, retain/release): a panic is recorded
/// like a failure and `fallback` is returned instead.
pub(crate) fn guard_value<T>(function: &str, fallback: T, body: impl FnOnce() -> T) -> T {
    match run_guarded(body) {
        Ok(v) => v,
        Err(message) => {
            record(
                function,
                Failure::new(GlintsError::GLINTS_ERROR_INTERNAL, message),
            );
            fallback
        }
    }
}

pub(crate) use crate::text::{num, nums};
