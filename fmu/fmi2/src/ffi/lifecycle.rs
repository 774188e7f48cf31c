//! Inquiry, logging, instantiation, initialization, termination and reset.
#![allow(non_snake_case, clippy::missing_safety_doc)]

use super::{log_with, opt_str, run, slice, Fmi2Sink};
use crate::calls::Call;
use crate::types::*;
use safehri_fmu::instance::Instance;
use std::ffi::{c_char, c_int};
use std::panic::catch_unwind;
use std::ptr;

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
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety); `categories` holds `n_categories` strings, each NULL or NUL-terminated.
    unsafe {
        run(c, Call::SetDebugLogging, |inst| {
            let raw = slice(categories, n_categories, "categories")?;
            let mut names = Vec::with_capacity(raw.len());
            for p in raw {
                let s = opt_str(*p).ok_or("a category is NULL")?;
                names.push(s.to_string_lossy().into_owned());
            }
            let refs: Vec<&str> = names.iter().map(String::as_str).collect();
            let known = inst
                .log
                .set_debug_logging("fmi2SetDebugLogging", logging_on != 0, &refs);
            Ok(if known { FMI2_OK } else { FMI2_WARNING })
        })
    }
}

/// The body of fmi2Instantiate.
///
/// # Safety
/// The strings are NULL or NUL-terminated; `functions` is NULL or points to an
/// fmi2CallbackFunctions struct.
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
    // SAFETY: `functions` is not NULL (checked above) and points to the importer's struct
    // (the contract).
    let callbacks = unsafe { *functions };
    // SAFETY: `instance_name` is NULL or NUL-terminated (the contract).
    let name = unsafe { opt_str(instance_name) }.map(|s| s.to_owned());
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
    // SAFETY: `fmu_guid` is NULL or NUL-terminated (the contract).
    let got = unsafe { opt_str(fmu_guid) }.map(|s| s.to_string_lossy().into_owned());
    if got.as_deref() != Some(expected.as_str()) {
        return fail(&format!(
            "GUID mismatch: the importer passed {}, this binary is {expected} \
             (modelDescription.xml and binary come from different builds)",
            got.map_or_else(|| "NULL".to_string(), |g| format!("\"{g}\""))
        ));
    }
    let mut warning = None;
    // SAFETY: `resource_location` is NULL or NUL-terminated (the contract).
    let resources = match unsafe { opt_str(resource_location) } {
        None => None,
        Some(uri) => match crate::resource_uri::resource_path(&uri.to_string_lossy()) {
            Ok(p) => Some(p),
            Err(e) => {
                warning = Some(format!("fmi2Instantiate: fmuResourceLocation ignored: {e}"));
                None
            }
        },
    };
    let sink = Fmi2Sink { callbacks, name };
    let inst = Instance::new(Box::new(sink), logging_on != 0, resources, expected.clone());
    if let Some(w) = warning {
        inst.log.warning(&w);
    }
    inst.log.event(&format!(
        "fmi2Instantiate: {expected} (resources: {})",
        inst.resources
            .as_deref()
            .map_or_else(|| "none".to_string(), |p| p.display().to_string())
    ));
    safehri_fmu::boundary::into_handle(inst) as Fmi2Component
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
        // SAFETY: the FMI 2.0 contract of fmi2Instantiate: the strings are NULL or
        // NUL-terminated, `functions` NULL or the importer's callback struct.
        unsafe {
            instantiate(
                instance_name,
                fmu_type,
                fmu_guid,
                fmu_resource_location,
                functions,
                logging_on,
            )
        }
    })
    .unwrap_or(ptr::null_mut())
}

/// fmi2FreeInstance: NULL is a no-op.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: Fmi2Component) {
    // SAFETY: `c` is NULL or a live handle (the FMI 2.0 contract), not used after this call.
    unsafe { safehri_fmu::boundary::free_instance(c) }
}

/// fmi2SetupExperiment: a defined stopTime before startTime is refused.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: Fmi2Component,
    _tolerance_defined: Fmi2Boolean,
    _tolerance: Fmi2Real,
    start_time: Fmi2Real,
    stop_time_defined: Fmi2Boolean,
    stop_time: Fmi2Real,
) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety).
    unsafe {
        run(c, Call::SetupExperiment, |inst| {
            inst.setup_experiment(start_time, (stop_time_defined != 0).then_some(stop_time))?;
            Ok(FMI2_OK)
        })
    }
}

/// fmi2EnterInitializationMode.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety).
    unsafe {
        run(c, Call::EnterInitializationMode, |inst| {
            inst.enter_initialization();
            Ok(FMI2_OK)
        })
    }
}

/// fmi2ExitInitializationMode: builds the agent (refuses human_model = 1 for now).
#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety).
    unsafe {
        run(c, Call::ExitInitializationMode, |inst| {
            inst.exit_initialization()?;
            Ok(FMI2_OK)
        })
    }
}

/// fmi2Terminate.
#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety).
    unsafe {
        run(c, Call::Terminate, |inst| {
            inst.terminate();
            Ok(FMI2_OK)
        })
    }
}

/// fmi2Reset: back to "just instantiated" (parameters at their start values).
#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: `c` is NULL or a live fmi2Component (the FMI 2.0 contract, see the `ffi` module's #
    // Safety).
    unsafe {
        run(c, Call::Reset, |inst| {
            inst.reset();
            inst.log.event("fmi2Reset");
            Ok(FMI2_OK)
        })
    }
}
