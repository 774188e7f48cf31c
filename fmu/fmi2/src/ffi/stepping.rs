//! fmi2DoStep, the status inquiries and the derivative functions (not provided).
#![allow(non_snake_case, clippy::missing_safety_doc)]

use super::{out_ptr, run};
use crate::calls::Call;
use crate::types::*;
use std::ffi::c_int;

/// fmi2GetDirectionalDerivative: not provided (providesDirectionalDerivative = false); empty
/// lists are OK (nothing to compute).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: Fmi2Component,
    _v_unknown_ref: *const Fmi2ValueReference,
    n_unknown: usize,
    _v_known_ref: *const Fmi2ValueReference,
    n_known: usize,
    _dv_known: *const Fmi2Real,
    _dv_unknown: *mut Fmi2Real,
) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety).
    unsafe {
        run(c, Call::GetDirectionalDerivative, |_| {
            if n_unknown == 0 && n_known == 0 {
                Ok(FMI2_OK)
            } else {
                Err("not provided (providesDirectionalDerivative = false)".into())
            }
        })
    }
}

/// fmi2SetRealInputDerivatives: not supported (canInterpolateInputs = false); n = 0 is OK.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: Fmi2Component,
    _vr: *const Fmi2ValueReference,
    nvr: usize,
    _order: *const Fmi2Integer,
    _value: *const Fmi2Real,
) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety).
    unsafe {
        run(c, Call::SetRealInputDerivatives, |_| {
            if nvr == 0 {
                Ok(FMI2_OK)
            } else {
                Err("not supported (canInterpolateInputs = false)".into())
            }
        })
    }
}

/// fmi2GetRealOutputDerivatives: not supported (maxOutputDerivativeOrder = 0); n = 0 is OK.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: Fmi2Component,
    _vr: *const Fmi2ValueReference,
    nvr: usize,
    _order: *const Fmi2Integer,
    _value: *mut Fmi2Real,
) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety).
    unsafe {
        run(c, Call::GetRealOutputDerivatives, |_| {
            if nvr == 0 {
                Ok(FMI2_OK)
            } else {
                Err("not supported (maxOutputDerivativeOrder = 0)".into())
            }
        })
    }
}

/// fmi2DoStep(t, h): one control period; h must equal dt and t the FMU's time.
#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: Fmi2Component,
    current_communication_point: Fmi2Real,
    communication_step_size: Fmi2Real,
    _no_set_fmu_state_prior_to_current_point: Fmi2Boolean,
) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety).
    unsafe {
        run(c, Call::DoStep, |inst| {
            inst.do_step(current_communication_point, communication_step_size)?;
            Ok(FMI2_OK)
        })
    }
}

/// fmi2CancelStep: steps are never asynchronous, so there is nothing to cancel.
#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety).
    unsafe { run(c, Call::CancelStep, |_| Ok(FMI2_OK)) }
}

/// fmi2GetStatus: fmi2Discard (no asynchronous step has a status to report).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(
    c: Fmi2Component,
    _kind: c_int,
    _value: *mut Fmi2Status,
) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety).
    unsafe { run(c, Call::GetStatus, |_| Ok(FMI2_DISCARD)) }
}

/// fmi2GetRealStatus: fmi2LastSuccessfulTime is the FMU's time; other kinds fmi2Discard.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: Fmi2Component,
    kind: c_int,
    value: *mut Fmi2Real,
) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety); `value` is NULL (refused) or valid for writes.
    unsafe {
        run(c, Call::GetRealStatus, |inst| {
            if kind == FMI2_LAST_SUCCESSFUL_TIME {
                *out_ptr(value, "value")? = inst.model.time;
                Ok(FMI2_OK)
            } else {
                Ok(FMI2_DISCARD)
            }
        })
    }
}

/// fmi2GetIntegerStatus: fmi2Discard (no Integer status kinds in FMI 2.0 CS).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: Fmi2Component,
    _kind: c_int,
    _value: *mut Fmi2Integer,
) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety).
    unsafe { run(c, Call::GetIntegerStatus, |_| Ok(FMI2_DISCARD)) }
}

/// fmi2GetBooleanStatus: fmi2Terminated is false (the FMU never asks to stop).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: Fmi2Component,
    kind: c_int,
    value: *mut Fmi2Boolean,
) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety); `value` is NULL (refused) or valid for writes.
    unsafe {
        run(c, Call::GetBooleanStatus, |_| {
            if kind == FMI2_TERMINATED {
                *out_ptr(value, "value")? = 0;
                Ok(FMI2_OK)
            } else {
                Ok(FMI2_DISCARD)
            }
        })
    }
}

/// fmi2GetStringStatus: fmi2Discard (no pending step has a description).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: Fmi2Component,
    _kind: c_int,
    _value: *mut Fmi2String,
) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety).
    unsafe { run(c, Call::GetStringStatus, |_| Ok(FMI2_DISCARD)) }
}
