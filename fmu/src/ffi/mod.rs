//! The 34 FMI 2.0 Co-Simulation entry points: pointer checks, the allowed-state check, the
//! panic boundary (catch_unwind on every entry point) and status escalation (any fmi2Error
//! moves the instance to the Error state). The work is in `Instance`. Submodules by FMI
//! concern: `lifecycle` (inquiry, logging, instantiation, initialization, reset), `values`
//! (get/set), `states` (FMU states), `stepping` (fmi2DoStep, status, derivatives).
//!
//! # Safety
//! Every function follows the FMI 2.0 C contract: `c` is NULL or an fmi2Component returned by
//! fmi2Instantiate and not yet freed; array arguments hold at least the given count of
//! elements; strings are NUL-terminated.

mod lifecycle;
mod states;
mod stepping;
mod values;

pub use lifecycle::*;
pub use states::*;
pub use stepping::*;
pub use values::*;

use crate::instance::{Instance, INSTANCE_TAG};
use crate::state_machine::{Call, Mode};
use crate::types::*;
use std::any::Any;
use std::ffi::{c_char, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};

fn panic_text(p: &(dyn Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".into()
    }
}

/// The instance behind `c`, or None for NULL or a pointer that is not an instance of this FMU
/// (its tag is checked).
///
/// # Safety
/// `c` is NULL or an fmi2Component returned by fmi2Instantiate and not yet freed, not used by
/// another thread during `'a`.
pub(crate) unsafe fn instance<'a>(c: Fmi2Component) -> Option<&'a mut Instance> {
    let p = c as *mut Instance;
    // SAFETY: `p` is not NULL (checked first) and, by the contract, points to a live Instance.
    if p.is_null() || unsafe { (*p).tag } != INSTANCE_TAG {
        None
    } else {
        // SAFETY: as above, and the tag says it is one of ours; the caller gives exclusive use.
        Some(unsafe { &mut *p })
    }
}

/// Runs `f` on the instance behind `c` if `call` is allowed in its state; logs and escalates
/// errors and panics.
///
/// # Safety
/// As [`instance`].
pub(crate) unsafe fn run(
    c: Fmi2Component,
    call: Call,
    f: impl FnOnce(&mut Instance) -> Result<Fmi2Status, String>,
) -> Fmi2Status {
    // SAFETY: forwarded from this function's contract.
    let Some(inst) = (unsafe { instance(c) }) else {
        return FMI2_ERROR;
    };
    let result = catch_unwind(AssertUnwindSafe(|| {
        call.check(inst.model.mode)?;
        f(inst)
    }));
    let (status, message) = match result {
        Ok(Ok(s)) => (s, None),
        Ok(Err(m)) => (FMI2_ERROR, Some(m)),
        Err(p) => (
            FMI2_ERROR,
            Some(format!(
                "internal error (panic caught): {}",
                panic_text(&*p)
            )),
        ),
    };
    if status >= FMI2_ERROR {
        inst.model.mode = Mode::Error;
        if let Some(m) = message {
            let _ = catch_unwind(AssertUnwindSafe(|| {
                inst.log.error(&format!("{}: {m}", call.name()))
            }));
        }
    }
    status
}

fn misaligned(what: &str) -> String {
    format!("{what} is not aligned for its type")
}

/// The array `p[0..n]` of an argument: empty for `n == 0` (whatever `p`), an error for NULL
/// or a misaligned pointer.
///
/// # Safety
/// `p` is NULL, misaligned, or valid for reads of `n` values of `T` for `'a`.
pub(crate) unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Result<&'a [T], String> {
    if n == 0 {
        Ok(&[])
    } else if p.is_null() {
        Err(format!("{what} is NULL but its length is {n}"))
    } else if !p.is_aligned() {
        Err(misaligned(what))
    } else {
        // SAFETY: `p` is non-NULL and aligned (checked above) and valid for `n` reads (the
        // contract).
        Ok(unsafe { std::slice::from_raw_parts(p, n) })
    }
}

/// The mutable array `p[0..n]` of an argument: empty for `n == 0` (whatever `p`), an error
/// for NULL or a misaligned pointer.
///
/// # Safety
/// `p` is NULL, misaligned, or valid for reads and writes of `n` values of `T` for `'a`, and
/// not aliased.
pub(crate) unsafe fn slice_mut<'a, T>(
    p: *mut T,
    n: usize,
    what: &str,
) -> Result<&'a mut [T], String> {
    if n == 0 {
        Ok(&mut [])
    } else if p.is_null() {
        Err(format!("{what} is NULL but its length is {n}"))
    } else if !p.is_aligned() {
        Err(misaligned(what))
    } else {
        // SAFETY: `p` is non-NULL and aligned (checked above), valid for `n` reads and writes
        // and not aliased (the contract).
        Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
    }
}

/// `&mut *p` of an output argument, or an error for NULL or a misaligned pointer.
///
/// # Safety
/// `p` is NULL, misaligned, or valid for reads and writes of a `T` for `'a`, and not aliased.
pub(crate) unsafe fn out_ptr<'a, T>(p: *mut T, what: &str) -> Result<&'a mut T, String> {
    if p.is_null() {
        Err(format!("{what} is NULL"))
    } else if !p.is_aligned() {
        Err(misaligned(what))
    } else {
        // SAFETY: `p` is non-NULL and aligned (checked above), valid and not aliased (the
        // contract).
        Ok(unsafe { &mut *p })
    }
}

/// Reads a C string argument that may be NULL.
///
/// # Safety
/// `p` is NULL or points to a NUL-terminated string.
pub(crate) unsafe fn opt_str<'a>(p: *const c_char) -> Option<&'a CStr> {
    if p.is_null() {
        None
    } else {
        // SAFETY: `p` is not NULL (checked above) and NUL-terminated (the contract).
        Some(unsafe { CStr::from_ptr(p) })
    }
}
