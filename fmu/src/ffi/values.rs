//! fmi2Get* and fmi2Set*.
#![allow(non_snake_case, clippy::missing_safety_doc)]

use super::{run, slice, slice_mut};
use crate::state_machine::Call;
use crate::types::*;
use crate::variables::{Kind, Value};

unsafe fn get_values<T>(
    c: Fmi2Component,
    call: Call,
    kind: Kind,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut T,
    convert: impl Fn(Value) -> T,
) -> Fmi2Status {
    run(c, call, |inst| {
        let vrs = slice(vr, nvr, "vr")?;
        let out = slice_mut(value, nvr, "value")?;
        for (o, r) in out.iter_mut().zip(vrs) {
            *o = convert(inst.get(*r, kind)?);
        }
        Ok(FMI2_OK)
    })
}

unsafe fn set_values<T: Copy>(
    c: Fmi2Component,
    call: Call,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const T,
    convert: impl Fn(T) -> Value,
) -> Fmi2Status {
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

/// fmi2GetReal.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Real,
) -> Fmi2Status {
    get_values(c, Call::GetReal, Kind::Real, vr, nvr, value, |v| match v {
        Value::Real(x) => x,
        _ => f64::NAN,
    })
}

/// fmi2GetInteger.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Integer,
) -> Fmi2Status {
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

/// fmi2GetBoolean.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Boolean,
) -> Fmi2Status {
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

/// fmi2GetString: this FMU has no String variables, so any value reference is refused.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2String,
) -> Fmi2Status {
    run(c, Call::GetString, |_| {
        let vrs = slice(vr, nvr, "vr")?;
        let _ = slice_mut(value, nvr, "value")?;
        match vrs.first() {
            None => Ok(FMI2_OK),
            Some(r) => Err(format!(
                "value reference {r}: this FMU has no String variables"
            )),
        }
    })
}

/// fmi2SetReal: all values or none (NaN/Inf and out-of-range parameters are refused).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Real,
) -> Fmi2Status {
    set_values(c, Call::SetReal, vr, nvr, value, Value::Real)
}

/// fmi2SetInteger: all values or none.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Integer,
) -> Fmi2Status {
    set_values(c, Call::SetInteger, vr, nvr, value, Value::Integer)
}

/// fmi2SetBoolean: all values or none.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Boolean,
) -> Fmi2Status {
    set_values(c, Call::SetBoolean, vr, nvr, value, |b| {
        Value::Boolean(b != 0)
    })
}

/// fmi2SetString: this FMU has no String variables.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2String,
) -> Fmi2Status {
    run(c, Call::SetString, |_| {
        let vrs = slice(vr, nvr, "vr")?;
        let _ = slice(value, nvr, "value")?;
        match vrs.first() {
            None => Ok(FMI2_OK),
            Some(r) => Err(format!(
                "value reference {r}: this FMU has no String variables"
            )),
        }
    })
}
