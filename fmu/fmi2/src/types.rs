//! The C types of fmi2TypesPlatform.h and fmi2FunctionTypes.h (FMI 2.0), for the platform
//! "default": fmi2Real = double, fmi2Integer = fmi2Boolean = int, fmi2ValueReference = unsigned.

use std::ffi::{c_char, c_int, c_uint, c_void};

/// fmi2Component: the instance handle.
pub type Fmi2Component = *mut c_void;
/// fmi2ComponentEnvironment: the importer's pointer, passed back to its logger.
pub type Fmi2ComponentEnvironment = *mut c_void;
/// fmi2FMUstate: a saved state.
pub type Fmi2FmuState = *mut c_void;
/// fmi2ValueReference.
pub type Fmi2ValueReference = c_uint;
/// fmi2Real.
pub type Fmi2Real = f64;
/// fmi2Integer.
pub type Fmi2Integer = c_int;
/// fmi2Boolean (fmi2True = 1, fmi2False = 0).
pub type Fmi2Boolean = c_int;
/// fmi2String.
pub type Fmi2String = *const c_char;
/// fmi2Byte.
pub type Fmi2Byte = c_char;
/// fmi2Status.
pub type Fmi2Status = c_int;

/// fmi2OK.
pub const FMI2_OK: Fmi2Status = 0;
/// fmi2Warning.
pub const FMI2_WARNING: Fmi2Status = 1;
/// fmi2Discard.
pub const FMI2_DISCARD: Fmi2Status = 2;
/// fmi2Error.
pub const FMI2_ERROR: Fmi2Status = 3;
/// fmi2Fatal.
pub const FMI2_FATAL: Fmi2Status = 4;
/// fmi2Pending.
pub const FMI2_PENDING: Fmi2Status = 5;

/// fmi2Type: fmi2ModelExchange.
pub const FMI2_MODEL_EXCHANGE: c_int = 0;
/// fmi2Type: fmi2CoSimulation.
pub const FMI2_CO_SIMULATION: c_int = 1;

/// fmi2StatusKind: fmi2DoStepStatus.
pub const FMI2_DO_STEP_STATUS: c_int = 0;
/// fmi2StatusKind: fmi2PendingStatus.
pub const FMI2_PENDING_STATUS: c_int = 1;
/// fmi2StatusKind: fmi2LastSuccessfulTime.
pub const FMI2_LAST_SUCCESSFUL_TIME: c_int = 2;
/// fmi2StatusKind: fmi2Terminated.
pub const FMI2_TERMINATED: c_int = 3;

/// fmi2CallbackLogger: printf-style and variadic; always called here with "%s".
pub type Fmi2CallbackLogger = unsafe extern "C" fn(
    Fmi2ComponentEnvironment,
    Fmi2String,
    Fmi2Status,
    Fmi2String,
    Fmi2String,
    ...
);

/// fmi2CallbackFunctions (copied at fmi2Instantiate: the importer's struct may be temporary).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct Fmi2CallbackFunctions {
    /// May be NULL: then nothing is logged.
    pub logger: Option<Fmi2CallbackLogger>,
    /// Unused (canNotUseMemoryManagementFunctions = true).
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    /// Unused.
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    /// Unused (no asynchronous steps).
    pub step_finished: Option<unsafe extern "C" fn(Fmi2ComponentEnvironment, Fmi2Status)>,
    /// Passed back to the logger.
    pub component_environment: Fmi2ComponentEnvironment,
}
