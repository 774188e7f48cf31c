//! The FMI 3.0 entry points (all 75 of fmi3FunctionTypes.h; none aborts): pointer checks, the
//! allowed-state check, the panic boundary (catch_unwind on every entry point) and status
//! escalation (any fmi3Error moves the instance to the Error state). The work is in the
//! version-neutral `Instance`. Submodules by concern: `lifecycle` (inquiry, logging,
//! instantiation, configuration, initialization, termination, reset), `values` (get/set of the
//! arrays and scalars), `states` (FMU states), `stepping` (fmi3DoStep, dependencies,
//! derivatives) and `refused` (event mode, clocks, Model Exchange and Scheduled Execution:
//! each says why it is not provided).
//!
//! # Safety
//! Every function follows the FMI 3.0 C contract: `instance` is NULL or an fmi3Instance
//! returned by fmi3InstantiateCoSimulation and not yet freed; array arguments hold at least
//! the given count of elements; strings are NUL-terminated.

mod lifecycle;
mod refused;
mod states;
mod stepping;
mod values;

pub use lifecycle::*;
pub use refused::*;
pub use states::*;
pub use stepping::*;
pub use values::*;

use crate::calls::Call;
use crate::types::*;
use safehri_fmu::boundary::run_call;
use safehri_fmu::instance::Instance;
use safehri_fmu::logging::{Level, LogSink};
use std::ffi::{CStr, CString};

/// The importer's fmi3LogMessageCallback and its instanceEnvironment.
pub struct Fmi3Sink {
    /// The importer's logger (NULL: nothing is logged).
    pub log_message: Option<Fmi3LogMessageCallback>,
    /// Passed back to the logger.
    pub environment: Fmi3InstanceEnvironment,
}

impl LogSink for Fmi3Sink {
    fn log(&self, level: Level, message: &str) {
        let status = match level {
            Level::Event => FMI3_OK,
            Level::Warning => FMI3_WARNING,
            Level::Error => FMI3_ERROR,
        };
        log_with(
            self.log_message,
            self.environment,
            status,
            level.category(),
            message,
        );
    }
}

/// Calls the importer's logger (if any) with `message` (interior NULs replaced).
pub(crate) fn log_with(
    log_message: Option<Fmi3LogMessageCallback>,
    environment: Fmi3InstanceEnvironment,
    status: Fmi3Status,
    category: &CStr,
    message: &str,
) {
    if let Some(logger) = log_message {
        let text = CString::new(message.replace('\0', " ")).unwrap_or_default();
        // SAFETY: the importer's logger, called with its environment and valid NUL-terminated
        // strings (FMI 3.0's logger takes the message itself, no format).
        unsafe { logger(environment, status, category.as_ptr(), text.as_ptr()) }
    }
}

pub(crate) use safehri_fmu::boundary::{instance, opt_str, out_ptr, slice, slice_mut};

/// Runs `f` on the instance behind `c` if `call` is allowed in its mode; logs and escalates
/// errors and panics.
///
/// # Safety
/// `c` is NULL or an instance of this FMU not yet freed, not used by another thread meanwhile.
pub(crate) unsafe fn run(
    c: Fmi3Instance,
    call: Call,
    name: &str,
    f: impl FnOnce(&mut Instance) -> Result<Fmi3Status, String>,
) -> Fmi3Status {
    // SAFETY: forwarded from this function's contract.
    match unsafe { instance(c) } {
        Some(inst) => run_call(inst, name, FMI3_ERROR, |m| call.check(m), f),
        None => FMI3_ERROR,
    }
}
