//! Pointer checks at a C boundary, one set for every front end that has one: the C ABI
//! (`capi`) and the FMU glue crates (`safehri-fmi2`, `safehri-fmi3`). A pointer is refused
//! when it is NULL or misaligned for its type; each front end turns the `Fault` into its own
//! status and message. The one rule that differs is named: the FMI standards allow a NULL
//! array of length 0 (`WhenEmpty::AcceptNull`), the C ABI does not (`WhenEmpty::RefuseNull`).
//! No math here.

use std::any::Any;
use std::ffi::{c_char, CStr};

/// Why a pointer was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fault {
    /// The pointer is NULL.
    Null,
    /// The pointer is not aligned for its type.
    Misaligned,
}

impl Fault {
    /// The message for argument `what` (`` `vr` is NULL ``).
    pub fn describe(self, what: &str) -> String {
        match self {
            Fault::Null => format!("`{what}` is NULL"),
            Fault::Misaligned => format!("`{what}` is not aligned for its type"),
        }
    }
}

/// What a NULL array of length 0 is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WhenEmpty {
    /// The empty array (the FMI standards: no values to pass, no pointer needed).
    AcceptNull,
    /// A NULL pointer like any other (the C ABI: every array argument is a real pointer).
    RefuseNull,
}

/// `Ok` when `p` is non-NULL and aligned for `T`.
#[inline(always)]
pub fn check<T>(p: *const T) -> Result<(), Fault> {
    if p.is_null() {
        Err(Fault::Null)
    } else if !p.is_aligned() {
        Err(Fault::Misaligned)
    } else {
        Ok(())
    }
}

/// `&*p`.
///
/// # Safety
/// `p` is NULL, misaligned, or valid for reads of a `T` for `'a`.
#[inline(always)]
pub unsafe fn reference<'a, T>(p: *const T) -> Result<&'a T, Fault> {
    check(p)?;
    // SAFETY: `p` is non-NULL and aligned (checked above) and valid for reads (the contract).
    Ok(unsafe { &*p })
}

/// `&mut *p`.
///
/// # Safety
/// `p` is NULL, misaligned, or valid for reads and writes of a `T` for `'a`, and not aliased.
#[inline(always)]
pub unsafe fn reference_mut<'a, T>(p: *mut T) -> Result<&'a mut T, Fault> {
    check(p)?;
    // SAFETY: `p` is non-NULL and aligned (checked above), valid for reads and writes and not
    // aliased (the contract).
    Ok(unsafe { &mut *p })
}

/// The array `p[0..len]`.
///
/// # Safety
/// `p` is NULL, misaligned, or valid for reads of `len` values of `T` for `'a`.
#[inline(always)]
pub unsafe fn slice<'a, T>(p: *const T, len: usize, empty: WhenEmpty) -> Result<&'a [T], Fault> {
    if len == 0 && empty == WhenEmpty::AcceptNull {
        return Ok(&[]);
    }
    check(p)?;
    // SAFETY: `p` is non-NULL and aligned (checked above) and valid for reads of `len` values
    // (the contract).
    Ok(unsafe { std::slice::from_raw_parts(p, len) })
}

/// The mutable array `p[0..len]`.
///
/// # Safety
/// `p` is NULL, misaligned, or valid for reads and writes of `len` values of `T` for `'a`,
/// and not aliased.
#[inline(always)]
pub unsafe fn slice_mut<'a, T>(
    p: *mut T,
    len: usize,
    empty: WhenEmpty,
) -> Result<&'a mut [T], Fault> {
    if len == 0 && empty == WhenEmpty::AcceptNull {
        return Ok(&mut []);
    }
    check(p)?;
    // SAFETY: `p` is non-NULL and aligned (checked above), valid for reads and writes of
    // `len` values and not aliased (the contract).
    Ok(unsafe { std::slice::from_raw_parts_mut(p, len) })
}

/// The NUL-terminated string at `p`, None for NULL.
///
/// # Safety
/// `p` is NULL or points to a NUL-terminated string valid for `'a`.
pub unsafe fn c_str<'a>(p: *const c_char) -> Option<&'a CStr> {
    if p.is_null() {
        None
    } else {
        // SAFETY: `p` is not NULL (checked above) and NUL-terminated (the contract).
        Some(unsafe { CStr::from_ptr(p) })
    }
}

/// The text of a caught panic's payload.
pub fn panic_message(payload: &(dyn Any + Send)) -> &str {
    if let Some(s) = payload.downcast_ref::<&str>() {
        s
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.as_str()
    } else {
        "(no message)"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn null_and_misaligned_pointers_are_refused_and_empty_null_follows_the_named_rule() {
        let xs = [1.0f64, 2.0];
        // SAFETY: `xs` is valid for 2 reads.
        assert_eq!(
            unsafe { slice(xs.as_ptr(), 2, WhenEmpty::RefuseNull) },
            Ok(&xs[..])
        );
        // SAFETY: NULL is refused before any read.
        let null = unsafe { slice::<f64>(std::ptr::null(), 0, WhenEmpty::RefuseNull) };
        assert_eq!(null, Err(Fault::Null));
        // SAFETY: a length-0 array is never read.
        let empty = unsafe { slice::<f64>(std::ptr::null(), 0, WhenEmpty::AcceptNull) };
        assert_eq!(empty, Ok(&[][..]));
        let odd = (xs.as_ptr() as *const u8).wrapping_add(1) as *const f64;
        // SAFETY: a misaligned pointer is refused before any read.
        assert_eq!(unsafe { reference(odd) }, Err(Fault::Misaligned));
        assert_eq!(Fault::Null.describe("vr"), "`vr` is NULL");
        // SAFETY: NULL gives None.
        assert!(unsafe { c_str(std::ptr::null()) }.is_none());
        let p: Box<dyn Any + Send> = Box::new(String::from("boom"));
        assert_eq!(panic_message(p.as_ref()), "boom");
    }
}
