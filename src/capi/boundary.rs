//! The panic boundary every entry point goes through, the status codes, and the thread-local
//! last-error message.

use crate::error::Error;
use crate::ffi_support::{self, Fault, WhenEmpty};
use std::cell::RefCell;
use std::ffi::{c_char, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// Status returned by every fallible safehri function. `SAFEHRI_STATUS_OK` is 0; codes 2 to 8
/// are the library's own errors (the same numbers as the Rust `Error::code`), codes from 100 on
/// come from the C boundary. Values are fixed forever; new codes are only ever added.
#[repr(C)]
#[allow(non_camel_case_types)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SafeHriStatus {
    /// Success.
    SAFEHRI_STATUS_OK = 0,
    /// A configuration value is out of range; the message names the field (dotted path).
    SAFEHRI_STATUS_INVALID_CONFIG = 2,
    /// A per-step input or a parameter array is not finite, has the wrong length or is
    /// otherwise invalid (also: the external strategy stepped without a reference); the message
    /// names the input.
    SAFEHRI_STATUS_INVALID_INPUT = 3,
    /// Configuration text (TOML or JSON) could not be parsed, or is not UTF-8.
    SAFEHRI_STATUS_PARSE = 4,
    /// Saved state bytes are truncated, corrupt or of another version.
    SAFEHRI_STATUS_STATE = 5,
    /// The QP solver failed in a way the fallback could not absorb.
    SAFEHRI_STATUS_SOLVER = 6,
    /// The network human model's weights file is missing, of another version or malformed.
    SAFEHRI_STATUS_WEIGHTS = 7,
    /// A step produced a non-finite value (an intermediate or an output); the agent is as it
    /// was before the call (ABI 3).
    SAFEHRI_STATUS_NUMERICAL = 8,
    /// A required pointer argument was NULL.
    SAFEHRI_STATUS_NULL_POINTER = 100,
    /// The caller's buffer is too small; the required size was written to the size argument.
    SAFEHRI_STATUS_BUFFER_TOO_SMALL = 101,
    /// The call is not allowed in the handle's current state: using an agent after it reported
    /// `SAFEHRI_STATUS_PANIC`, before `safehri_agent_reset` or `safehri_agent_restore`.
    SAFEHRI_STATUS_WRONG_ORDER = 102,
    /// An argument has a value outside its domain (unknown enum value, unknown config path,
    /// index out of range, misaligned pointer).
    SAFEHRI_STATUS_INVALID_ARGUMENT = 103,
    /// An internal error (a Rust panic) was caught at the boundary. An agent that reports it
    /// refuses further calls with `SAFEHRI_STATUS_WRONG_ORDER` until it is reset or restored.
    SAFEHRI_STATUS_PANIC = 199,
}

use SafeHriStatus::*;

/// `SafeHriStatus`'s lists, generated from the rows of `crate::error::status_table!`, and the
/// checks that the literal enum above is those rows: a row naming no variant, a variant with
/// no row, an `Error` variant with no row, or a code that is not the variant's value does not
/// compile (the meanings are checked against the doc comments by a test).
macro_rules! status_impls {
    ($($code:literal $c_name:ident $(($variant:ident => $py:ident))?: $meaning:literal;)+) => {
        const _: () = {
            $(assert!(
                SafeHriStatus::$c_name as i32 == $code,
                concat!(stringify!($c_name), " is not ", stringify!($code))
            );)+
        };

        impl SafeHriStatus {
            /// Every status, in code order, for `safehri_status_name` and the tests.
            pub(crate) const ALL: [SafeHriStatus; [$($code),+].len()] = [$($c_name),+];

            /// The C name of this status, NUL-terminated.
            pub(crate) fn name(self) -> &'static str {
                match self {
                    $($c_name => concat!(stringify!($c_name), "\0"),)+
                }
            }
        }

        impl From<&Error> for SafeHriStatus {
            fn from(e: &Error) -> Self {
                match e {
                    $($(Error::$variant { .. } => $c_name,)?)+
                }
            }
        }
    };
}
crate::error::status_table!(status_impls);

/// A failed call: its status and the message for `safehri_last_error`.
#[derive(Debug)]
pub(crate) struct Failure {
    pub status: SafeHriStatus,
    pub message: String,
}

impl Failure {
    /// A failure with this status and message.
    pub fn new(status: SafeHriStatus, message: impl Into<String>) -> Self {
        Failure {
            status,
            message: message.into(),
        }
    }
}

impl From<Error> for Failure {
    fn from(e: Error) -> Self {
        Failure::new(SafeHriStatus::from(&e), e.to_string())
    }
}

/// Result of the body of an entry point.
pub(crate) type CResult<T = ()> = std::result::Result<T, Failure>;

thread_local! {
    /// The message of the latest failed call on this thread (the library's only state outside
    /// the handles; it is per thread, so handles on different threads never share it).
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

/// Records `message` as this thread's last error (interior NULs become spaces).
pub(crate) fn set_last_error(func: &str, message: &str) {
    let text = format!("{func}: {message}").replace('\0', " ");
    let c = CString::new(text).unwrap_or_default();
    LAST_ERROR.with(|e| *e.borrow_mut() = c);
}

/// Pointer to this thread's last-error text; valid until the next failing call on this thread.
pub(crate) fn last_error_ptr() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}

/// Runs `body` behind the panic boundary: its failure or a caught panic becomes the status and
/// this thread's last error. `on_panic` runs after a panic (for example to poison a handle).
#[inline(always)]
pub(crate) fn guard_with<F, P>(func: &'static str, body: F, on_panic: P) -> SafeHriStatus
where
    F: FnOnce() -> CResult,
    P: FnOnce(),
{
    match catch_unwind(AssertUnwindSafe(body)) {
        Ok(Ok(())) => SAFEHRI_STATUS_OK,
        Ok(Err(f)) => {
            set_last_error(func, &f.message);
            f.status
        }
        Err(payload) => {
            on_panic();
            set_last_error(
                func,
                &format!(
                    "internal error (panic): {}",
                    crate::ffi_support::panic_message(payload.as_ref())
                ),
            );
            SAFEHRI_STATUS_PANIC
        }
    }
}

/// `guard_with` without a panic action.
#[inline(always)]
pub(crate) fn guard<F: FnOnce() -> CResult>(func: &'static str, body: F) -> SafeHriStatus {
    guard_with(func, body, || {})
}

/// Runs `body` behind the panic boundary for a function that returns no status; a panic only
/// records the last error.
pub(crate) fn guard_void<F: FnOnce()>(func: &'static str, body: F) {
    let _ = guard(func, || {
        body();
        Ok(())
    });
}

/// The C ABI's failure for a refused pointer: NULL is `SAFEHRI_STATUS_NULL_POINTER`, a
/// misaligned pointer `SAFEHRI_STATUS_INVALID_ARGUMENT`.
fn refused(what: &str) -> impl FnOnce(Fault) -> Failure + '_ {
    move |fault| {
        let status = match fault {
            Fault::Null => SAFEHRI_STATUS_NULL_POINTER,
            Fault::Misaligned => SAFEHRI_STATUS_INVALID_ARGUMENT,
        };
        Failure::new(status, fault.describe(what))
    }
}

fn null(what: &str) -> Failure {
    refused(what)(Fault::Null)
}

/// `&*p`, or a NULL-pointer failure naming `what`.
///
/// # Safety
/// `p` is NULL or valid for reads of a `T` for `'a`.
#[inline(always)]
pub(crate) unsafe fn get_ref<'a, T>(p: *const T, what: &str) -> CResult<&'a T> {
    // SAFETY: forwarded (the contract).
    unsafe { ffi_support::reference(p) }.map_err(refused(what))
}

/// `&mut *p`, or a NULL-pointer failure naming `what`.
///
/// # Safety
/// `p` is NULL or valid for reads and writes of a `T` for `'a`, and not aliased.
#[inline(always)]
pub(crate) unsafe fn get_mut<'a, T>(p: *mut T, what: &str) -> CResult<&'a mut T> {
    // SAFETY: forwarded (the contract).
    unsafe { ffi_support::reference_mut(p) }.map_err(refused(what))
}

/// The slice `p[0..len]`, or a NULL-pointer failure (even for `len == 0`).
///
/// # Safety
/// `p` is NULL or valid for reads of `len` values of `T` for `'a`.
#[inline(always)]
pub(crate) unsafe fn get_slice<'a, T>(p: *const T, len: usize, what: &str) -> CResult<&'a [T]> {
    // SAFETY: forwarded (the contract).
    unsafe { ffi_support::slice(p, len, WhenEmpty::RefuseNull) }.map_err(refused(what))
}

/// The mutable slice `p[0..len]`, or a NULL-pointer failure (even for `len == 0`).
///
/// # Safety
/// `p` is NULL or valid for writes of `len` values of `T` for `'a`, and not aliased.
pub(crate) unsafe fn get_slice_mut<'a, T>(
    p: *mut T,
    len: usize,
    what: &str,
) -> CResult<&'a mut [T]> {
    // SAFETY: forwarded (the contract).
    unsafe { ffi_support::slice_mut(p, len, WhenEmpty::RefuseNull) }.map_err(refused(what))
}

/// Reads a NUL-terminated UTF-8 string (not UTF-8: a parse failure).
///
/// # Safety
/// `p` is NULL or points to a NUL-terminated string valid for `'a`.
pub(crate) unsafe fn get_str<'a>(p: *const c_char, what: &str) -> CResult<&'a str> {
    if p.is_null() {
        return Err(null(what));
    }
    // SAFETY: `p` is not NULL (checked above) and NUL-terminated (the contract).
    let text = unsafe { std::ffi::CStr::from_ptr(p) };
    text.to_str().map_err(|e| {
        Failure::new(
            SAFEHRI_STATUS_PARSE,
            format!("`{what}` is not valid UTF-8: {e}"),
        )
    })
}

/// Reads a NUL-terminated name (a configuration path, a channel): one that is not UTF-8
/// names nothing in the tables, so it is an invalid argument like any other unknown name.
///
/// # Safety
/// `p` is NULL or points to a NUL-terminated string valid for `'a`.
pub(crate) unsafe fn get_name<'a>(p: *const c_char, what: &str) -> CResult<&'a str> {
    if p.is_null() {
        return Err(null(what));
    }
    // SAFETY: `p` is not NULL (checked above) and NUL-terminated (the contract).
    let text = unsafe { std::ffi::CStr::from_ptr(p) };
    text.to_str().map_err(|e| {
        Failure::new(
            SAFEHRI_STATUS_INVALID_ARGUMENT,
            format!("`{what}` is not valid UTF-8 (so it names nothing): {e}"),
        )
    })
}

/// Fails unless `p` is non-NULL and aligned for `T`.
#[inline(always)]
pub(crate) fn check_ptr<T>(p: *mut T, what: &str) -> CResult {
    ffi_support::check(p as *const T).map_err(refused(what))
}

/// Writes `value` through an output pointer, or fails if it is NULL.
///
/// # Safety
/// `p` is NULL or valid for writes of a `T`.
#[inline(always)]
pub(crate) unsafe fn put<T>(p: *mut T, what: &str, value: T) -> CResult {
    check_ptr(p, what)?;
    // SAFETY: `p` is non-NULL and aligned (checked above) and valid for writes (the contract).
    unsafe { p.write(value) };
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::STATUS_TABLE;

    /// The literal enum (kept for cbindgen) says what the table says: each value's doc comment
    /// is its row's meaning, and its value its row's code.
    #[test]
    fn the_c_enum_is_the_status_table() {
        let source = include_str!("boundary.rs");
        let start = source.find("pub enum SafeHriStatus {").unwrap();
        let body = &source[start..start + source[start..].find("\n}").unwrap()];
        let mut doc = Vec::new();
        let mut seen = Vec::new();
        for line in body.lines().skip(1).map(str::trim) {
            if let Some(text) = line.strip_prefix("///") {
                doc.push(text.trim());
                continue;
            }
            let (name, value) = line.trim_end_matches(',').split_once(" = ").unwrap();
            let row = STATUS_TABLE
                .iter()
                .find(|r| r.c_name == name)
                .unwrap_or_else(|| panic!("{name} has no row"));
            assert_eq!(value.parse::<i32>().unwrap(), row.code, "{name}");
            assert_eq!(doc.join(" "), row.meaning, "{name}");
            doc.clear();
            seen.push(row.code);
        }
        let all: Vec<i32> = STATUS_TABLE.iter().map(|r| r.code).collect();
        assert_eq!(seen, all);
        let values: Vec<i32> = SafeHriStatus::ALL.iter().map(|s| *s as i32).collect();
        assert_eq!(values, all);
    }
}
