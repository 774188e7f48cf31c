//! fmi2Get* and fmi2Set*.
#![allow(non_snake_case, clippy::missing_safety_doc)]

use super::{run, slice, slice_mut};
use crate::calls::Call;
use crate::types::*;
use safehri_fmu::types::{Kind, Value};

/// The body of the fmi2Get* of numbers: `value[i]` is `vr[i]` converted.
///
/// # Safety
/// `c` is NULL or a live fmi2Component; `vr` and `value` are NULL, misaligned or hold `nvr`
/// elements.
unsafe fn get_values<T>(
    c: Fmi2Component,
    call: Call,
    kind: Kind,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut T,
    convert: impl Fn(Value) -> T,
) -> Fmi2Status {
    // SAFETY: forwarded from this function's contract (`c` NULL or a live instance; `vr` and
    // `value` NULL, misaligned or holding `nvr` elements: `slice`/`slice_mut` refuse NULL and
    // misaligned).
    unsafe {
        run(c, call, |inst| {
            let vrs = slice(vr, nvr, "vr")?;
            let out = slice_mut(value, nvr, "value")?;
            for (o, r) in out.iter_mut().zip(vrs) {
                *o = convert(inst.get(*r, kind)?);
            }
            Ok(FMI2_OK)
        })
    }
}

/// The body of the fmi2Set* of numbers: all of `vr[i] = value[i]` or none.
///
/// # Safety
/// As `get_values`.
unsafe fn set_values<T: Copy>(
    c: Fmi2Component,
    call: Call,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const T,
    convert: impl Fn(T) -> Value,
) -> Fmi2Status {
    // SAFETY: forwarded from this function's contract (`c` NULL or a live instance; `vr` and
    // `value` NULL, misaligned or holding `nvr` elements: `slice` refuses NULL and misaligned).
    unsafe {
        run(c, call, |inst| {
            let vrs = slice(vr, nvr, "vr")?;
            let vals = slice(value, nvr, "value")?;
            let pairs: Vec<(Fmi2ValueReference, Value)> = vrs
                .iter()
                .zip(vals)
                .map(|(r, v)| (*r, convert(*v)))
                .collect();
            inst.set(&pairs)?;
            Ok(FMI2_OK)
        })
    }
}

/// fmi2GetReal.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Real,
) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety); `vr` and `value` hold `nvr` elements (`get_values` refuses NULL and misaligned
    // arrays).
    unsafe {
        get_values(c, Call::GetReal, Kind::Real, vr, nvr, value, |v| match v {
            Value::Real(x) => x,
            _ => f64::NAN,
        })
    }
}

/// fmi2GetInteger.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Integer,
) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety); `vr` and `value` hold `nvr` elements (`get_values` refuses NULL and misaligned
    // arrays).
    unsafe {
        get_values(
            c,
            Call::GetInteger,
            Kind::Integer,
            vr,
            nvr,
            value,
            |v| match v {
                Value::Integer(i) => i,
                _ => 0,
            },
        )
    }
}

/// fmi2GetBoolean.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Boolean,
) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety); `vr` and `value` hold `nvr` elements (`get_values` refuses NULL and misaligned
    // arrays).
    unsafe {
        get_values(
            c,
            Call::GetBoolean,
            Kind::Boolean,
            vr,
            nvr,
            value,
            |v| match v {
                Value::Boolean(b) => b as Fmi2Boolean,
                _ => 0,
            },
        )
    }
}

/// fmi2GetString: the `config` text. The returned pointers stay valid until the next call
/// on this instance.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2String,
) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety); `vr` and `value` hold `nvr` elements (`slice`/`slice_mut` refuse NULL and misaligned
    // arrays).
    unsafe {
        run(c, Call::GetString, |inst| {
            let vrs = slice(vr, nvr, "vr")?;
            let out = slice_mut(value, nvr, "value")?;
            let mut texts = Vec::with_capacity(vrs.len());
            for r in vrs {
                let t = inst.get_text(*r)?;
                texts.push(
                    std::ffi::CString::new(t)
                        .map_err(|_| "the config text holds a NUL byte".to_string())?,
                );
            }
            inst.strings = texts;
            for (o, t) in out.iter_mut().zip(&inst.strings) {
                *o = t.as_ptr();
            }
            Ok(FMI2_OK)
        })
    }
}

/// fmi2SetReal: all values or none (NaN/Inf, out-of-range inputs and parameters are refused;
/// a person's NaN/Inf inputs are accepted and checked at the step while the slot is present).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Real,
) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety); `vr` and `value` hold `nvr` elements (`set_values` refuses NULL and misaligned
    // arrays).
    unsafe { set_values(c, Call::SetReal, vr, nvr, value, Value::Real) }
}

/// fmi2SetInteger: all values or none.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Integer,
) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety); `vr` and `value` hold `nvr` elements (`set_values` refuses NULL and misaligned
    // arrays).
    unsafe { set_values(c, Call::SetInteger, vr, nvr, value, Value::Integer) }
}

/// fmi2SetBoolean: all values or none.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Boolean,
) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety); `vr` and `value` hold `nvr` elements (`set_values` refuses NULL and misaligned
    // arrays).
    unsafe {
        set_values(c, Call::SetBoolean, vr, nvr, value, |b| {
            Value::Boolean(b != 0)
        })
    }
}

/// fmi2SetString: the `config` text (UTF-8 TOML), all values or none.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2String,
) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety); `vr` and `value` hold `nvr` elements, each string NULL (refused) or NUL-terminated.
    unsafe {
        run(c, Call::SetString, |inst| {
            let vrs = slice(vr, nvr, "vr")?;
            let vals = slice(value, nvr, "value")?;
            let mut pairs = Vec::with_capacity(vrs.len());
            for (r, p) in vrs.iter().zip(vals) {
                if p.is_null() {
                    return Err(format!("value reference {r}: the string is NULL"));
                }
                let text = std::ffi::CStr::from_ptr(*p)
                    .to_str()
                    .map_err(|_| format!("value reference {r}: the string is not UTF-8"))?;
                pairs.push((*r, text.to_string()));
            }
            inst.set_texts(&pairs)?;
            Ok(FMI2_OK)
        })
    }
}
