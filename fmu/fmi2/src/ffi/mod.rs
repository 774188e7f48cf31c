//! The 34 FMI 2.0 Co-Simulation entry points: pointer checks, the allowed-state check, the
//! panic boundary (catch_unwind on every entry point) and status escalation (any fmi2Error
//! moves the instance to the Error state). The work is in `Instance`. Submodules by FMI
//! concern: `lifecycle` (inquiry, logging, instantiation, initialization, reset), `values`
//! (get/set), `states` (FMU states), `stepping` (fmi2DoStep, status, derivatives).
//!
//! # Safety
//! Every function follows the FMI 2.0 C contract: `c` is NULL or an fmi2Component returned by
//! fmi2Instantiate and not yet freed; array arguments hold at least the given count of
//! elements; strings are NUL-terminated.

mod lifecycle;
mod states;
mod stepping;
mod values;

pub use lifecycle::*;
pub use states::*;
pub use stepping::*;
pub use values::*;

use crate::calls::Call;
use crate::types::*;
use safehri_fmu::boundary::run_call;
use safehri_fmu::instance::Instance;
use safehri_fmu::logging::{Level, LogSink};
use std::ffi::{CStr, CString};

/// The importer's fmi2CallbackLogger, its componentEnvironment and the instance name it is
/// called with (all copied at fmi2Instantiate: the importer's struct and strings may be
/// temporary).
pub struct Fmi2Sink {
    /// The importer's callbacks.
    pub callbacks: Fmi2CallbackFunctions,
    /// The instance name.
    pub name: CString,
}

impl LogSink for Fmi2Sink {
    fn log(&self, level: Level, message: &str) {
        let status = match level {
            Level::Event => FMI2_OK,
            Level::Warning => FMI2_WARNING,
            Level::Error => FMI2_ERROR,
        };
        log_with(
            &self.callbacks,
            &self.name,
            status,
            level.category(),
            message,
        );
    }
}

/// Calls the importer's logger (if any) with "%s" and `message` (interior NULs replaced).
pub fn log_with(
    callbacks: &Fmi2CallbackFunctions,
    name: &CStr,
    status: Fmi2Status,
    category: &CStr,
    message: &str,
) {
    if let Some(logger) = callbacks.logger {
        let text = CString::new(message.replace('\0', " ")).unwrap_or_default();
        // SAFETY: the importer's logger, called with valid NUL-terminated strings and a
        // "%s" format that consumes exactly the one string argument passed.
        unsafe {
            logger(
                callbacks.component_environment,
                name.as_ptr(),
                status,
                category.as_ptr(),
                c"%s".as_ptr(),
                text.as_ptr(),
            )
        }
    }
}

pub(crate) use safehri_fmu::boundary::{instance, opt_str, out_ptr, slice, slice_mut};

/// Runs `f` on the instance behind `c` if `call` is allowed in its mode; logs and escalates
/// errors and panics.
///
/// # Safety
/// `c` is NULL or an instance of this FMU not yet freed, not used by another thread meanwhile.
pub(crate) unsafe fn run(
    c: Fmi2Component,
    call: Call,
    f: impl FnOnce(&mut Instance) -> Result<Fmi2Status, String>,
) -> Fmi2Status {
    // SAFETY: forwarded from this function's contract.
    match unsafe { instance(c) } {
        Some(inst) => run_call(inst, call.name(), FMI2_ERROR, |m| call.check(m), f),
        None => FMI2_ERROR,
    }
}
