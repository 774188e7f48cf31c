//! The 34 FMI 2.0 Co-Simulation entry points: pointer checks, the allowed-state check, the
//! panic boundary (catch_unwind on every entry point) and status escalation (any fmi2Error
//! moves the instance to the Error state). The work is in `Instance`.
//!
//! # Safety
//! Every function follows the FMI 2.0 C contract: `c` is NULL or an fmi2Component returned by
//! fmi2Instantiate and not yet freed; array arguments hold at least the given count of
//! elements; strings are NUL-terminated.
#![allow(non_snake_case, clippy::missing_safety_doc)]

use crate::instance::*;
use crate::types::*;
use crate::variables::{Kind, Value};
use std::any::Any;
use std::ffi::{c_char, c_int};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr;

fn panic_text(p: &(dyn Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".into()
    }
}

unsafe fn instance<'a>(c: Fmi2Component) -> Option<&'a mut Instance> {
    let p = c as *mut Instance;
    if p.is_null() || (*p).tag != INSTANCE_TAG {
        None
    } else {
        Some(&mut *p)
    }
}

/// Runs `f` on the instance behind `c` if `call` is allowed in its state; logs and escalates
/// errors and panics.
pub(crate) unsafe fn run(
    c: Fmi2Component,
    call: Call,
    f: impl FnOnce(&mut Instance) -> Result<Fmi2Status, String>,
) -> Fmi2Status {
    let Some(inst) = instance(c) else {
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
                inst.error(&format!("{}: {m}", call.name()))
            }));
        }
    }
    status
}

unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Result<&'a [T], String> {
    if n == 0 {
        Ok(&[])
    } else if p.is_null() {
        Err(format!("{what} is NULL but its length is {n}"))
    } else {
        Ok(std::slice::from_raw_parts(p, n))
    }
}

unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> Result<&'a mut [T], String> {
    if n == 0 {
        Ok(&mut [])
    } else if p.is_null() {
        Err(format!("{what} is NULL but its length is {n}"))
    } else {
        Ok(std::slice::from_raw_parts_mut(p, n))
    }
}

unsafe fn out_ptr<'a, T>(p: *mut T, what: &str) -> Result<&'a mut T, String> {
    if p.is_null() {
        Err(format!("{what} is NULL"))
    } else {
        Ok(&mut *p)
    }
}

// ---------------------------------------------------------------- inquiry, logging, lifetime

/// fmi2GetTypesPlatform.
#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

/// fmi2GetVersion.
#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// fmi2SetDebugLogging.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: Fmi2Component,
    logging_on: Fmi2Boolean,
    n_categories: usize,
    categories: *const Fmi2String,
) -> Fmi2Status {
    run(c, Call::SetDebugLogging, |inst| {
        let raw = slice(categories, n_categories, "categories")?;
        let mut names = Vec::with_capacity(raw.len());
        for p in raw {
            let s = opt_str(*p).ok_or("a category is NULL")?;
            names.push(s.to_string_lossy().into_owned());
        }
        let refs: Vec<&str> = names.iter().map(String::as_str).collect();
        Ok(inst.set_debug_logging(logging_on != 0, &refs))
    })
}

unsafe fn instantiate(
    instance_name: Fmi2String,
    fmu_type: c_int,
    fmu_guid: Fmi2String,
    resource_location: Fmi2String,
    functions: *const Fmi2CallbackFunctions,
    logging_on: Fmi2Boolean,
) -> Fmi2Component {
    if functions.is_null() {
        return ptr::null_mut();
    }
    // Copies: the importer's struct and strings may be temporary.
    let callbacks = *functions;
    let name = opt_str(instance_name).map(|s| s.to_owned());
    let fail = |msg: &str| {
        let n = name.clone().unwrap_or_else(|| c"SafeHri".to_owned());
        log_with(
            &callbacks,
            &n,
            FMI2_ERROR,
            c"logStatusError",
            &format!("fmi2Instantiate: {msg}"),
        );
        ptr::null_mut()
    };
    let Some(name) = name.clone() else {
        return fail("instanceName must not be NULL");
    };
    if fmu_type != FMI2_CO_SIMULATION {
        return fail(&format!(
            "fmuType {fmu_type}: this FMU implements Co-Simulation (fmi2CoSimulation = 1) only"
        ));
    }
    let expected = crate::model_description::guid();
    let got = opt_str(fmu_guid).map(|s| s.to_string_lossy().into_owned());
    if got.as_deref() != Some(expected.as_str()) {
        return fail(&format!(
            "GUID mismatch: the importer passed {got:?}, this binary is {expected} \
             (modelDescription.xml and binary come from different builds)"
        ));
    }
    let mut warning = None;
    let resources = match opt_str(resource_location) {
        None => None,
        Some(uri) => match crate::uri::resource_path(&uri.to_string_lossy()) {
            Ok(p) => Some(p),
            Err(e) => {
                warning = Some(format!("fmi2Instantiate: fmuResourceLocation ignored: {e}"));
                None
            }
        },
    };
    let inst = Instance::new(name, callbacks, logging_on != 0, resources);
    if let Some(w) = warning {
        inst.warning(&w);
    }
    inst.event(&format!(
        "fmi2Instantiate: {} (resources: {:?})",
        expected, inst.resources
    ));
    Box::into_raw(Box::new(inst)) as Fmi2Component
}

/// fmi2Instantiate: NULL (and a log message) for a wrong GUID, a wrong fmuType or a NULL
/// instance name.
#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: Fmi2String,
    fmu_type: c_int,
    fmu_guid: Fmi2String,
    fmu_resource_location: Fmi2String,
    functions: *const Fmi2CallbackFunctions,
    _visible: Fmi2Boolean,
    logging_on: Fmi2Boolean,
) -> Fmi2Component {
    catch_unwind(|| {
        instantiate(
            instance_name,
            fmu_type,
            fmu_guid,
            fmu_resource_location,
            functions,
            logging_on,
        )
    })
    .unwrap_or(ptr::null_mut())
}

/// fmi2FreeInstance: NULL is a no-op.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: Fmi2Component) {
    let Some(inst) = instance(c) else {
        return;
    };
    let _ = catch_unwind(AssertUnwindSafe(|| {
        inst.tag = 0;
        drop(Box::from_raw(c as *mut Instance));
    }));
}

// ---------------------------------------------------------------- initialization, reset

/// fmi2SetupExperiment.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: Fmi2Component,
    _tolerance_defined: Fmi2Boolean,
    _tolerance: Fmi2Real,
    start_time: Fmi2Real,
    _stop_time_defined: Fmi2Boolean,
    _stop_time: Fmi2Real,
) -> Fmi2Status {
    run(c, Call::SetupExperiment, |inst| {
        inst.setup_experiment(start_time)?;
        Ok(FMI2_OK)
    })
}

/// fmi2EnterInitializationMode.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Fmi2Component) -> Fmi2Status {
    run(c, Call::EnterInitializationMode, |inst| {
        inst.model.mode = Mode::InitializationMode;
        Ok(FMI2_OK)
    })
}

/// fmi2ExitInitializationMode: builds the agent (refuses human_model = 1 for now).
#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Fmi2Component) -> Fmi2Status {
    run(c, Call::ExitInitializationMode, |inst| {
        inst.exit_initialization()?;
        Ok(FMI2_OK)
    })
}

/// fmi2Terminate.
#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: Fmi2Component) -> Fmi2Status {
    run(c, Call::Terminate, |inst| {
        inst.model.mode = Mode::Terminated;
        Ok(FMI2_OK)
    })
}

/// fmi2Reset: back to "just instantiated" (parameters at their start values).
#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: Fmi2Component) -> Fmi2Status {
    run(c, Call::Reset, |inst| {
        inst.reset();
        inst.event("fmi2Reset");
        Ok(FMI2_OK)
    })
}

// ---------------------------------------------------------------- get / set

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

// ---------------------------------------------------------------- FMU states

unsafe fn saved<'a>(s: Fmi2FmuState) -> Result<&'a mut SavedState, String> {
    let p = s as *mut SavedState;
    if p.is_null() || (*p).tag != SAVED_TAG {
        Err("FMUstate is NULL or not a state of this FMU".into())
    } else {
        Ok(&mut *p)
    }
}

/// fmi2GetFMUstate: a new state, or the given one overwritten.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: Fmi2Component, state: *mut Fmi2FmuState) -> Fmi2Status {
    run(c, Call::GetFmuState, |inst| {
        let slot = out_ptr(state, "FMUstate")?;
        if slot.is_null() {
            let s = Box::new(SavedState {
                tag: SAVED_TAG,
                model: inst.model.clone(),
            });
            *slot = Box::into_raw(s) as Fmi2FmuState;
        } else {
            saved(*slot)?.model = inst.model.clone();
        }
        Ok(FMI2_OK)
    })
}

/// fmi2SetFMUstate: also leaves the Error state.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: Fmi2Component, state: Fmi2FmuState) -> Fmi2Status {
    run(c, Call::SetFmuState, |inst| {
        inst.model = saved(state)?.model.clone();
        Ok(FMI2_OK)
    })
}

/// fmi2FreeFMUstate: frees *state and sets it to NULL (NULL is a no-op).
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(
    c: Fmi2Component,
    state: *mut Fmi2FmuState,
) -> Fmi2Status {
    run(c, Call::FreeFmuState, |_| {
        let slot = out_ptr(state, "FMUstate")?;
        if slot.is_null() {
            return Ok(FMI2_OK);
        }
        let s = saved(*slot)?;
        s.tag = 0;
        drop(Box::from_raw(s as *mut SavedState));
        *slot = ptr::null_mut();
        Ok(FMI2_OK)
    })
}

/// fmi2SerializedFMUstateSize.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: Fmi2Component,
    state: Fmi2FmuState,
    size: *mut usize,
) -> Fmi2Status {
    run(c, Call::SerializedFmuStateSize, |inst| {
        let s = saved(state)?;
        *out_ptr(size, "size")? = inst.serialize(s).len();
        Ok(FMI2_OK)
    })
}

/// fmi2SerializeFMUstate: versioned bytes, no pointers (mode and time included).
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: Fmi2Component,
    state: Fmi2FmuState,
    serialized: *mut Fmi2Byte,
    size: usize,
) -> Fmi2Status {
    run(c, Call::SerializeFmuState, |inst| {
        let bytes = inst.serialize(saved(state)?);
        if size < bytes.len() {
            return Err(format!(
                "buffer of {size} bytes is too small for {} (see fmi2SerializedFMUstateSize)",
                bytes.len()
            ));
        }
        let out = slice_mut(serialized as *mut u8, bytes.len(), "serializedState")?;
        out.copy_from_slice(&bytes);
        Ok(FMI2_OK)
    })
}

/// fmi2DeSerializeFMUstate.
#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: Fmi2Component,
    serialized: *const Fmi2Byte,
    size: usize,
    state: *mut Fmi2FmuState,
) -> Fmi2Status {
    run(c, Call::DeSerializeFmuState, |inst| {
        let bytes = slice(serialized as *const u8, size, "serializedState")?;
        let slot = out_ptr(state, "FMUstate")?;
        let restored = inst.deserialize(bytes)?;
        if slot.is_null() {
            *slot = Box::into_raw(Box::new(restored)) as Fmi2FmuState;
        } else {
            *saved(*slot)? = restored;
        }
        Ok(FMI2_OK)
    })
}

// ---------------------------------------------------------------- derivatives (not provided)

/// fmi2GetDirectionalDerivative: not provided (providesDirectionalDerivative = false).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: Fmi2Component,
    _v_unknown_ref: *const Fmi2ValueReference,
    _n_unknown: usize,
    _v_known_ref: *const Fmi2ValueReference,
    _n_known: usize,
    _dv_known: *const Fmi2Real,
    _dv_unknown: *mut Fmi2Real,
) -> Fmi2Status {
    run(c, Call::GetDirectionalDerivative, |_| {
        Err("not provided (providesDirectionalDerivative = false)".into())
    })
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
    run(c, Call::SetRealInputDerivatives, |_| {
        if nvr == 0 {
            Ok(FMI2_OK)
        } else {
            Err("not supported (canInterpolateInputs = false)".into())
        }
    })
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
    run(c, Call::GetRealOutputDerivatives, |_| {
        if nvr == 0 {
            Ok(FMI2_OK)
        } else {
            Err("not supported (maxOutputDerivativeOrder = 0)".into())
        }
    })
}

// ---------------------------------------------------------------- stepping, status

/// fmi2DoStep(t, h): one control period; h must equal dt and t the FMU's time.
#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: Fmi2Component,
    current_communication_point: Fmi2Real,
    communication_step_size: Fmi2Real,
    _no_set_fmu_state_prior_to_current_point: Fmi2Boolean,
) -> Fmi2Status {
    run(c, Call::DoStep, |inst| {
        inst.do_step(current_communication_point, communication_step_size)?;
        Ok(FMI2_OK)
    })
}

/// fmi2CancelStep: steps are never asynchronous, so there is nothing to cancel.
#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: Fmi2Component) -> Fmi2Status {
    run(c, Call::CancelStep, |_| Ok(FMI2_OK))
}

/// fmi2GetStatus: fmi2Discard (no asynchronous step has a status to report).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(
    c: Fmi2Component,
    _kind: c_int,
    _value: *mut Fmi2Status,
) -> Fmi2Status {
    run(c, Call::GetStatus, |_| Ok(FMI2_DISCARD))
}

/// fmi2GetRealStatus: fmi2LastSuccessfulTime is the FMU's time; other kinds fmi2Discard.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: Fmi2Component,
    kind: c_int,
    value: *mut Fmi2Real,
) -> Fmi2Status {
    run(c, Call::GetRealStatus, |inst| {
        if kind == FMI2_LAST_SUCCESSFUL_TIME {
            *out_ptr(value, "value")? = inst.model.time;
            Ok(FMI2_OK)
        } else {
            Ok(FMI2_DISCARD)
        }
    })
}

/// fmi2GetIntegerStatus: fmi2Discard (no Integer status kinds in FMI 2.0 CS).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: Fmi2Component,
    _kind: c_int,
    _value: *mut Fmi2Integer,
) -> Fmi2Status {
    run(c, Call::GetIntegerStatus, |_| Ok(FMI2_DISCARD))
}

/// fmi2GetBooleanStatus: fmi2Terminated is false (the FMU never asks to stop).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: Fmi2Component,
    kind: c_int,
    value: *mut Fmi2Boolean,
) -> Fmi2Status {
    run(c, Call::GetBooleanStatus, |_| {
        if kind == FMI2_TERMINATED {
            *out_ptr(value, "value")? = 0;
            Ok(FMI2_OK)
        } else {
            Ok(FMI2_DISCARD)
        }
    })
}

/// fmi2GetStringStatus: fmi2Discard (no pending step has a description).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: Fmi2Component,
    _kind: c_int,
    _value: *mut Fmi2String,
) -> Fmi2Status {
    run(c, Call::GetStringStatus, |_| Ok(FMI2_DISCARD))
}
