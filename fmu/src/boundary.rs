//! The C boundary both glues share, with the FMI rule for arrays (a NULL array of length 0 is
//! the empty array): the instance behind a handle (its tag checked), the guarded run of one
//! call (allowed-state check, panic boundary, escalation to the Error mode, the message
//! logged), and the argument checks as messages. The pointer checks themselves are the C
//! ABI's (`safehri::ffi_support`).

use crate::instance::{Instance, INSTANCE_TAG};
use crate::mode::Mode;
use safehri::ffi_support::{self, panic_message, WhenEmpty};
use std::ffi::{c_char, c_void, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// The instance behind `c`, or None for NULL or a pointer that is not an instance of this FMU
/// (its tag is checked).
///
/// # Safety
/// `c` is NULL or an instance handle of this FMU not yet freed, not used by another thread
/// during `'a`.
pub unsafe fn instance<'a>(c: *mut c_void) -> Option<&'a mut Instance> {
    let p = c as *mut Instance;
    // SAFETY: `p` is not NULL (checked first) and, by the contract, points to a live Instance.
    if p.is_null() || unsafe { (*p).tag } != INSTANCE_TAG {
        None
    } else {
        // SAFETY: as above, and the tag says it is one of ours; the caller gives exclusive use.
        Some(unsafe { &mut *p })
    }
}

/// A new instance as the handle the importer holds (freed by `free_instance`).
pub fn into_handle(inst: Instance) -> *mut c_void {
    Box::into_raw(Box::new(inst)) as *mut c_void
}

/// Frees the instance behind `c` (each standard's FreeInstance): NULL or a pointer that
/// is not one of ours is a no-op; the tag is cleared first, so that a stale handle used later
/// is refused rather than read; nothing panics out.
///
/// # Safety
/// `c` is NULL or a handle of `into_handle` not yet freed, not used by another thread; it is
/// not used after this call.
pub unsafe fn free_instance(c: *mut c_void) {
    // SAFETY: the contract above.
    let Some(inst) = (unsafe { instance(c) }) else {
        return;
    };
    let _ = catch_unwind(AssertUnwindSafe(|| {
        inst.tag = 0;
        // SAFETY: a live instance (its tag was checked), allocated by `into_handle` with
        // Box::into_raw and not freed yet; `inst` is not used after this.
        drop(unsafe { Box::from_raw(c as *mut Instance) });
    }));
}

/// Runs one call on `inst`: `allowed` (the standard's allowed-state check) then `f`, behind
/// the panic boundary. A status at or above `error` (an `Err`, a caught panic) moves the
/// instance to the Error mode and logs the message, prefixed with the call's `name`.
pub fn run_call<S: Copy + Ord>(
    inst: &mut Instance,
    name: &str,
    error: S,
    allowed: impl FnOnce(Mode) -> Result<(), String>,
    f: impl FnOnce(&mut Instance) -> Result<S, String>,
) -> S {
    let result = catch_unwind(AssertUnwindSafe(|| {
        allowed(inst.model.mode)?;
        f(inst)
    }));
    let (status, message) = match result {
        Ok(Ok(s)) => (s, None),
        Ok(Err(m)) => (error, Some(m)),
        Err(p) => (
            error,
            Some(format!(
                "internal error (panic caught): {}",
                panic_message(&*p)
            )),
        ),
    };
    if status >= error {
        inst.model.mode = Mode::Error;
        if let Some(m) = message {
            let _ = catch_unwind(AssertUnwindSafe(|| inst.log.error(&format!("{name}: {m}"))));
        }
    }
    status
}

/// The array `p[0..n]` of an argument: empty for `n == 0` (whatever `p`), an error for NULL
/// or a misaligned pointer.
///
/// # Safety
/// `p` is NULL, misaligned, or valid for reads of `n` values of `T` for `'a`.
pub unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Result<&'a [T], String> {
    // SAFETY: forwarded (the contract).
    unsafe { ffi_support::slice(p, n, WhenEmpty::AcceptNull) }
        .map_err(|f| format!("{} (its length is {n})", f.describe(what)))
}

/// The mutable array `p[0..n]` of an argument: empty for `n == 0` (whatever `p`), an error
/// for NULL or a misaligned pointer.
///
/// # Safety
/// `p` is NULL, misaligned, or valid for reads and writes of `n` values of `T` for `'a`, and
/// not aliased.
pub unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> Result<&'a mut [T], String> {
    // SAFETY: forwarded (the contract).
    unsafe { ffi_support::slice_mut(p, n, WhenEmpty::AcceptNull) }
        .map_err(|f| format!("{} (its length is {n})", f.describe(what)))
}

/// `&mut *p` of an output argument, or an error for NULL or a misaligned pointer.
///
/// # Safety
/// `p` is NULL, misaligned, or valid for reads and writes of a `T` for `'a`, and not aliased.
pub unsafe fn out_ptr<'a, T>(p: *mut T, what: &str) -> Result<&'a mut T, String> {
    // SAFETY: forwarded (the contract).
    unsafe { ffi_support::reference_mut(p) }.map_err(|f| f.describe(what))
}

/// Reads a C string argument that may be NULL.
///
/// # Safety
/// `p` is NULL or points to a NUL-terminated string.
pub unsafe fn opt_str<'a>(p: *const c_char) -> Option<&'a CStr> {
    // SAFETY: forwarded (the contract).
    unsafe { ffi_support::c_str(p) }
}
