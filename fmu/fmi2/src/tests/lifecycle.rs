//! Instantiation, NULL handling, GUID, resources, the Error state and the ways out of it.

use super::*;
use crate::ffi::*;
use crate::types::*;
use safehri_fmu::mode::Mode;
use std::ffi::{CStr, CString};
use std::ptr;

#[test]
fn version_and_platform() {
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe {
        assert_eq!(CStr::from_ptr(fmi2GetVersion()).to_str().unwrap(), "2.0");
        assert_eq!(
            CStr::from_ptr(fmi2GetTypesPlatform()).to_str().unwrap(),
            "default"
        );
    }
}

#[test]
fn null_logger_and_null_instance_are_tolerated() {
    let c = instantiate(None);
    assert!(!c.is_null());
    // SAFETY: the strings are NUL-terminated locals (or NULL) and the callbacks a live local.
    unsafe {
        assert_eq!(fmi2DoStep(c, 0.0, 0.1, 1), FMI2_ERROR);
        assert_eq!(fmi2Reset(c), FMI2_OK);
        fmi2FreeInstance(c);
        fmi2FreeInstance(ptr::null_mut());
        assert_eq!(fmi2Reset(ptr::null_mut()), FMI2_ERROR);
        assert_eq!(fmi2DoStep(ptr::null_mut(), 0.0, 0.1, 1), FMI2_ERROR);
        assert!(fmi2Instantiate(
            c"x".as_ptr(),
            FMI2_CO_SIMULATION,
            c"{}".as_ptr(),
            ptr::null(),
            ptr::null(),
            0,
            0
        )
        .is_null());
    }
}

#[test]
fn wrong_guid_model_exchange_and_null_name_are_refused() {
    let log = Log::default();
    let c = instantiate_with(Some(&log), "x", "{00000000-0000-0000-0000-000000000000}", 1);
    assert!(c.is_null());
    assert!(
        log.last_error().contains("GUID mismatch"),
        "{:?}",
        log.errors()
    );
    let c = instantiate_with(Some(&log), "x", &crate::guid(), FMI2_MODEL_EXCHANGE);
    assert!(c.is_null());
    assert!(log.last_error().contains("Co-Simulation"));
    let cb = callbacks(Some(&log));
    let guid = CString::new(crate::guid()).unwrap();
    // SAFETY: the strings are NUL-terminated locals (or NULL) and the callbacks a live local.
    let c = unsafe { fmi2Instantiate(ptr::null(), 1, guid.as_ptr(), ptr::null(), &cb, 0, 0) };
    assert!(c.is_null());
    assert!(log.last_error().contains("instanceName"));
}

#[test]
fn resource_uri_is_decoded() {
    let c = instantiate(None);
    assert_eq!(
        inst(c).resources.as_deref(),
        Some(std::path::Path::new("/tmp/safe hri/resources"))
    );
    // SAFETY: the instance is live and not used afterwards.
    unsafe { fmi2FreeInstance(c) };
}

#[test]
fn after_an_error_only_reset_free_and_set_state_are_accepted() {
    let log = Log::default();
    let c = instantiate_with(Some(&log), "e", &crate::guid(), FMI2_CO_SIMULATION);
    initialize(c);
    let mut saved: Fmi2FmuState = ptr::null_mut();
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    // Nothing freed is used afterwards.
    unsafe {
        assert_eq!(fmi2GetFMUstate(c, &mut saved), FMI2_OK);
        // h does not divide dt.
        assert_eq!(fmi2DoStep(c, 0.0, 0.03, 1), FMI2_ERROR);
        assert!(log
            .last_error()
            .contains("must divide the control period dt"));
        assert_eq!(inst(c).model.mode, Mode::Error);
        let (s, _) = get_reals(c, &["u.x"]);
        assert_eq!(s, FMI2_ERROR);
        assert_eq!(fmi2DoStep(c, 0.0, 0.1, 1), FMI2_ERROR);
        assert_eq!(fmi2Terminate(c), FMI2_ERROR);
        let mut other: Fmi2FmuState = ptr::null_mut();
        assert_eq!(fmi2GetFMUstate(c, &mut other), FMI2_ERROR);
        assert!(other.is_null());
        // SetFMUstate leads out of Error.
        assert_eq!(fmi2SetFMUstate(c, saved), FMI2_OK);
        assert_eq!(inst(c).model.mode, Mode::Stepping);
        // t must match the FMU's time.
        assert_eq!(fmi2DoStep(c, 0.5, 0.1, 1), FMI2_ERROR);
        assert!(log.last_error().contains("does not match the FMU's time"));
        // Reset too.
        assert_eq!(fmi2Reset(c), FMI2_OK);
        assert_eq!(inst(c).model.mode, Mode::Instantiated);
        assert_eq!(fmi2FreeFMUstate(c, &mut saved), FMI2_OK);
        assert!(saved.is_null());
        assert_eq!(fmi2FreeFMUstate(c, &mut saved), FMI2_OK);
        // CancelStep is never allowed (no asynchronous steps).
        initialize(c);
        assert_eq!(fmi2CancelStep(c), FMI2_ERROR);
        fmi2FreeInstance(c);
    }
}

#[test]
fn setup_experiment_refuses_a_stop_time_before_the_start_time() {
    let log = Log::default();
    let c = instantiate_with(Some(&log), "stop", &crate::guid(), FMI2_CO_SIMULATION);
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    // Nothing freed is used afterwards.
    unsafe {
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 1.0, 1, 0.5), FMI2_ERROR);
        assert!(
            log.last_error()
                .contains("stopTime = 0.5 is before startTime = 1"),
            "{}",
            log.last_error()
        );
        assert_eq!(fmi2Reset(c), FMI2_OK);
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 1.0, 1, f64::NAN), FMI2_ERROR);
        assert_eq!(fmi2Reset(c), FMI2_OK);
        // An undefined stop time is not read; a stop time equal to the start time is fine.
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 1.0, 0, 0.5), FMI2_OK);
        assert_eq!(fmi2Reset(c), FMI2_OK);
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 1.0, 1, 1.0), FMI2_OK);
        assert_eq!(inst(c).model.time, 1.0);
        fmi2FreeInstance(c);
    }
}
