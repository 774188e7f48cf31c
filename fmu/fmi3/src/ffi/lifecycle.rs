//! Inquiry, logging, instantiation, configuration, initialization, termination and reset.
#![allow(non_snake_case, clippy::missing_safety_doc, clippy::too_many_arguments)]

use super::{log_with, opt_str, run, slice, Fmi3Sink};
use crate::calls::Call;
use crate::types::*;
use safehri_fmu::instance::Instance;
use safehri_fmu::mode::Mode;
use std::ffi::{c_char, CStr};
use std::panic::catch_unwind;
use std::path::PathBuf;
use std::ptr;

/// fmi3GetVersion.
#[no_mangle]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

/// fmi3SetDebugLogging.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    instance: Fmi3Instance,
    logging_on: Fmi3Boolean,
    n_categories: usize,
    categories: *const Fmi3String,
) -> Fmi3Status {
    // SAFETY: `instance` is NULL or a live fmi3Instance (the FMI 3.0 contract, see the `ffi`
    // module's # Safety); `categories` holds `n_categories` strings.
    unsafe {
        run(
            instance,
            Call::SetDebugLogging,
            "fmi3SetDebugLogging",
            |inst| {
                let raw = slice(categories, n_categories, "categories")?;
                let mut names = Vec::with_capacity(raw.len());
                for p in raw {
                    let s = opt_str(*p).ok_or("a category is NULL")?;
                    names.push(s.to_string_lossy().into_owned());
                }
                let refs: Vec<&str> = names.iter().map(String::as_str).collect();
                let known =
                    inst.log
                        .set_debug_logging("fmi3SetDebugLogging", logging_on != 0, &refs);
                Ok(if known { FMI3_OK } else { FMI3_WARNING })
            },
        )
    }
}

/// Logs a refused instantiation through the importer's logger and returns NULL.
fn refuse(
    log_message: Option<Fmi3LogMessageCallback>,
    environment: Fmi3InstanceEnvironment,
    function: &str,
    message: &str,
) -> Fmi3Instance {
    log_with(
        log_message,
        environment,
        FMI3_ERROR,
        c"logStatusError",
        &format!("{function}: {message}"),
    );
    ptr::null_mut()
}

/// The body of fmi3InstantiateCoSimulation.
///
/// # Safety
/// The strings are NULL or NUL-terminated.
unsafe fn instantiate(
    name: Fmi3String,
    token: Fmi3String,
    resource_path: Fmi3String,
    logging_on: bool,
    event_mode_used: bool,
    n_required_intermediate: usize,
    environment: Fmi3InstanceEnvironment,
    log_message: Option<Fmi3LogMessageCallback>,
) -> Fmi3Instance {
    let fail = |m: &str| refuse(log_message, environment, "fmi3InstantiateCoSimulation", m);
    // SAFETY: `name` is NULL or NUL-terminated (the contract).
    if unsafe { opt_str(name) }.is_none() {
        return fail("instanceName must not be NULL");
    }
    if event_mode_used {
        return fail(
            "eventModeUsed = true: this FMU has no event mode (hasEventMode = false; it has no \
             events and no clocks): instantiate with eventModeUsed = false",
        );
    }
    if n_required_intermediate > 0 {
        return fail(
            "requiredIntermediateVariables: this FMU provides no intermediate updates \
             (providesIntermediateUpdate = false): pass none",
        );
    }
    let expected = crate::model_description::instantiation_token();
    // SAFETY: `token` is NULL or NUL-terminated (the contract).
    let got = unsafe { opt_str(token) }.map(|s| s.to_string_lossy().into_owned());
    if got.as_deref() != Some(expected.as_str()) {
        return fail(&format!(
            "instantiationToken mismatch: the importer passed {}, this binary is {expected} \
             (modelDescription.xml and binary come from different builds)",
            got.map_or_else(|| "NULL".to_string(), |g| format!("\"{g}\""))
        ));
    }
    // FMI 3.0 passes the resources as a native path (usually ending in a separator).
    // SAFETY: `resource_path` is NULL or NUL-terminated (the contract).
    let resources = unsafe { opt_str(resource_path) }
        .map(CStr::to_string_lossy)
        .filter(|p| !p.is_empty())
        .map(|p| PathBuf::from(p.as_ref()));
    let sink = Fmi3Sink {
        log_message,
        environment,
    };
    let inst = Instance::new(Box::new(sink), logging_on, resources, expected.clone());
    inst.log.event(&format!(
        "fmi3InstantiateCoSimulation: {expected} (resources: {}; earlyReturnAllowed is \
         accepted and never used: a step is one atomic agent step)",
        inst.resources
            .as_deref()
            .map_or_else(|| "none".to_string(), |p| p.display().to_string())
    ));
    safehri_fmu::boundary::into_handle(inst) as Fmi3Instance
}

/// fmi3InstantiateCoSimulation: NULL (and a log message) for a wrong instantiationToken, a
/// NULL instance name, eventModeUsed = true (no event mode) or required intermediate
/// variables (none provided). earlyReturnAllowed is accepted: the FMU never returns early.
#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instance_name: Fmi3String,
    instantiation_token: Fmi3String,
    resource_path: Fmi3String,
    _visible: Fmi3Boolean,
    logging_on: Fmi3Boolean,
    event_mode_used: Fmi3Boolean,
    _early_return_allowed: Fmi3Boolean,
    _required_intermediate_variables: *const Fmi3ValueReference,
    n_required_intermediate_variables: usize,
    instance_environment: Fmi3InstanceEnvironment,
    log_message: Option<Fmi3LogMessageCallback>,
    _intermediate_update: Fmi3IntermediateUpdateCallback,
) -> Fmi3Instance {
    catch_unwind(|| {
        // SAFETY: the FMI 3.0 contract of fmi3InstantiateCoSimulation: the strings are NULL
        // or NUL-terminated.
        unsafe {
            instantiate(
                instance_name,
                instantiation_token,
                resource_path,
                logging_on != 0,
                event_mode_used != 0,
                n_required_intermediate_variables,
                instance_environment,
                log_message,
            )
        }
    })
    .unwrap_or(ptr::null_mut())
}

/// fmi3InstantiateModelExchange: NULL (this FMU implements Co-Simulation only).
#[no_mangle]
pub extern "C" fn fmi3InstantiateModelExchange(
    _instance_name: Fmi3String,
    _instantiation_token: Fmi3String,
    _resource_path: Fmi3String,
    _visible: Fmi3Boolean,
    _logging_on: Fmi3Boolean,
    instance_environment: Fmi3InstanceEnvironment,
    log_message: Option<Fmi3LogMessageCallback>,
) -> Fmi3Instance {
    refuse(
        log_message,
        instance_environment,
        "fmi3InstantiateModelExchange",
        "this FMU implements Co-Simulation only (a sampled controller has no continuous states)",
    )
}

/// fmi3InstantiateScheduledExecution: NULL (this FMU implements Co-Simulation only).
#[no_mangle]
pub extern "C" fn fmi3InstantiateScheduledExecution(
    _instance_name: Fmi3String,
    _instantiation_token: Fmi3String,
    _resource_path: Fmi3String,
    _visible: Fmi3Boolean,
    _logging_on: Fmi3Boolean,
    instance_environment: Fmi3InstanceEnvironment,
    log_message: Option<Fmi3LogMessageCallback>,
    _clock_update: Fmi3ClockUpdateCallback,
    _lock_preemption: Fmi3LockPreemptionCallback,
    _unlock_preemption: Fmi3UnlockPreemptionCallback,
) -> Fmi3Instance {
    refuse(
        log_message,
        instance_environment,
        "fmi3InstantiateScheduledExecution",
        "this FMU implements Co-Simulation only (no model partitions or clocks)",
    )
}

/// fmi3FreeInstance: NULL is a no-op.
#[no_mangle]
pub unsafe extern "C" fn fmi3FreeInstance(instance_: Fmi3Instance) {
    // SAFETY: `instance_` is NULL or a live handle (the FMI 3.0 contract), not used after this call.
    unsafe { safehri_fmu::boundary::free_instance(instance_) }
}

/// fmi3EnterInitializationMode: the experiment's start (and stop) time; a defined stopTime
/// before startTime is refused.
#[no_mangle]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    instance: Fmi3Instance,
    _tolerance_defined: Fmi3Boolean,
    _tolerance: f64,
    start_time: f64,
    stop_time_defined: Fmi3Boolean,
    stop_time: f64,
) -> Fmi3Status {
    // SAFETY: `instance` is NULL or a live fmi3Instance (the FMI 3.0 contract).
    unsafe {
        run(
            instance,
            Call::EnterInitializationMode,
            "fmi3EnterInitializationMode",
            |inst| {
                inst.setup_experiment(start_time, (stop_time_defined != 0).then_some(stop_time))?;
                inst.enter_initialization();
                Ok(FMI3_OK)
            },
        )
    }
}

/// fmi3ExitInitializationMode: builds the agent; the instance is then in Step Mode.
#[no_mangle]
pub unsafe extern "C" fn fmi3ExitInitializationMode(instance: Fmi3Instance) -> Fmi3Status {
    // SAFETY: `instance` is NULL or a live fmi3Instance (the FMI 3.0 contract).
    unsafe {
        run(
            instance,
            Call::ExitInitializationMode,
            "fmi3ExitInitializationMode",
            |inst| {
                inst.exit_initialization()?;
                Ok(FMI3_OK)
            },
        )
    }
}

/// fmi3EnterConfigurationMode: the structural parameter `humans` may change (from
/// Instantiated only: no structural parameter is tunable, so there is no reconfiguration).
#[no_mangle]
pub unsafe extern "C" fn fmi3EnterConfigurationMode(instance: Fmi3Instance) -> Fmi3Status {
    // SAFETY: `instance` is NULL or a live fmi3Instance (the FMI 3.0 contract).
    unsafe {
        run(
            instance,
            Call::EnterConfigurationMode,
            "fmi3EnterConfigurationMode",
            |inst| {
                inst.model.mode = Mode::Configuration;
                Ok(FMI3_OK)
            },
        )
    }
}

/// fmi3ExitConfigurationMode: back to Instantiated.
#[no_mangle]
pub unsafe extern "C" fn fmi3ExitConfigurationMode(instance: Fmi3Instance) -> Fmi3Status {
    // SAFETY: `instance` is NULL or a live fmi3Instance (the FMI 3.0 contract).
    unsafe {
        run(
            instance,
            Call::ExitConfigurationMode,
            "fmi3ExitConfigurationMode",
            |inst| {
                inst.model.mode = Mode::Instantiated;
                Ok(FMI3_OK)
            },
        )
    }
}

/// fmi3Terminate.
#[no_mangle]
pub unsafe extern "C" fn fmi3Terminate(instance: Fmi3Instance) -> Fmi3Status {
    // SAFETY: `instance` is NULL or a live fmi3Instance (the FMI 3.0 contract).
    unsafe {
        run(instance, Call::Terminate, "fmi3Terminate", |inst| {
            inst.terminate();
            Ok(FMI3_OK)
        })
    }
}

/// fmi3Reset: back to "just instantiated" (parameters at their start values).
#[no_mangle]
pub unsafe extern "C" fn fmi3Reset(instance: Fmi3Instance) -> Fmi3Status {
    // SAFETY: `instance` is NULL or a live fmi3Instance (the FMI 3.0 contract).
    unsafe {
        run(instance, Call::Reset, "fmi3Reset", |inst| {
            inst.reset();
            inst.log.event("fmi3Reset");
            Ok(FMI3_OK)
        })
    }
}
