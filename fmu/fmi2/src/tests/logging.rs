//! The logger contract, log categories and the panic boundary.

use super::*;
use crate::ffi::*;
use crate::types::*;
use safehri_fmu::mode::Mode;
use std::ptr;

#[test]
fn logger_gets_percent_s_the_importers_environment_and_a_copied_name() {
    let log = Log::default();
    let c = instantiate_with(Some(&log), "robot-1", &crate::guid(), FMI2_CO_SIMULATION);
    assert!(!c.is_null());
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe {
        // Illegal: DoStep before initialization.
        assert_eq!(fmi2DoStep(c, 0.0, 0.1, 1), FMI2_ERROR);
    }
    let entries = log.0.borrow().clone();
    let e = entries.last().expect("an error was logged");
    assert_eq!(e.env, &log as *const Log as usize);
    assert_eq!(e.name, "robot-1");
    assert_eq!(e.format, "%s");
    assert_eq!(e.category, "logStatusError");
    assert!(e.message.contains("fmi2DoStep") && e.message.contains("instantiated"));
    // SAFETY: the instance is live and not used afterwards.
    unsafe { fmi2FreeInstance(c) };
}

#[test]
fn debug_logging_categories_are_honoured_and_panics_are_caught() {
    let log = Log::default();
    let c = instantiate_with(Some(&log), "log", &crate::guid(), FMI2_CO_SIMULATION);
    let events = || {
        log.0
            .borrow()
            .iter()
            .filter(|e| e.category == "logEvents")
            .count()
    };
    assert_eq!(events(), 0, "loggingOn = false: no events");
    let cats = [c"logEvents".as_ptr()];
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe { assert_eq!(fmi2SetDebugLogging(c, 1, 1, cats.as_ptr()), FMI2_OK) };
    initialize(c);
    step(c, 0);
    assert!(events() >= 2, "initialization and the step are logged");
    let unknown = [c"logNothing".as_ptr()];
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe { assert_eq!(fmi2SetDebugLogging(c, 1, 1, unknown.as_ptr()), FMI2_WARNING) };
    // Errors off: an error is returned but not logged.
    let cats = [c"logStatusError".as_ptr()];
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe { assert_eq!(fmi2SetDebugLogging(c, 0, 1, cats.as_ptr()), FMI2_OK) };
    let n = log.errors().len();
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe { assert_eq!(fmi2DoStep(c, 9.0, 0.1, 1), FMI2_ERROR) };
    assert_eq!(log.errors().len(), n);
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    // Nothing freed is used afterwards.
    unsafe {
        assert_eq!(fmi2Reset(c), FMI2_OK);
        assert_eq!(fmi2SetDebugLogging(c, 1, 0, ptr::null()), FMI2_OK);
        // A panic inside an entry point becomes fmi2Error and the Error state.
        let s = run(c, crate::calls::Call::Reset, |_| panic!("boom"));
        assert_eq!(s, FMI2_ERROR);
        assert_eq!(inst(c).model.mode, Mode::Error);
        assert!(
            log.last_error().contains("(panic caught): boom"),
            "{:?}",
            log.errors()
        );
        assert_eq!(fmi2Reset(c), FMI2_OK);
        fmi2FreeInstance(c);
    }
}
