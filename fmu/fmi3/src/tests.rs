//! The FMI 3.0 entry points called in-process the way a C importer calls them (the Python
//! tests in python-demo/tests/test_fmu3.py load the packed FMU with fmpy).

use crate::ffi::*;
use crate::model_description::instantiation_token;
use crate::types::*;
use crate::variables::{vr3_of, HUMANS_VR};
use safehri_fmu::boundary::instance as inst;
use safehri_fmu::mode::Mode;
use std::ffi::{c_void, CStr, CString};
use std::ptr;

extern "C" fn logger(env: *mut c_void, status: Fmi3Status, _cat: Fmi3String, msg: Fmi3String) {
    // SAFETY: `env` is the test's `Vec<String>` (it outlives the instance); the FMU passes a
    // NUL-terminated message.
    unsafe {
        let log = &mut *(env as *mut Vec<(Fmi3Status, String)>);
        log.push((status, CStr::from_ptr(msg).to_string_lossy().into_owned()));
    }
}

fn instantiate(log: &mut Vec<(Fmi3Status, String)>, event_mode: bool) -> Fmi3Instance {
    let name = CString::new("t").unwrap();
    let token = CString::new(instantiation_token()).unwrap();
    // SAFETY: NUL-terminated locals; the log outlives the instance.
    unsafe {
        fmi3InstantiateCoSimulation(
            name.as_ptr(),
            token.as_ptr(),
            ptr::null(),
            0,
            0,
            u8::from(event_mode),
            1,
            ptr::null(),
            0,
            log as *mut _ as *mut c_void,
            Some(logger),
            None,
        )
    }
}

fn vr(name: &str) -> u32 {
    vr3_of(name).unwrap_or_else(|| panic!("{name}"))
}

/// # Safety
/// `c` is a live instance.
unsafe fn step(c: Fmi3Instance, t: f64, h: f64) -> Fmi3Status {
    let (mut e, mut s, mut r, mut last) = (9u8, 9u8, 9u8, f64::NAN);
    // SAFETY: `c` is live; the outputs are locals.
    let status = unsafe { fmi3DoStep(c, t, h, 0, &mut e, &mut s, &mut r, &mut last) };
    if status == FMI3_OK {
        assert_eq!((e, s, r), (0, 0, 0));
        assert!((last - (t + h)).abs() < 1e-12);
    }
    status
}

#[test]
fn arrays_follow_humans_and_a_wrong_count_or_a_late_structural_change_is_refused() {
    let mut log = Vec::new();
    let c = instantiate(&mut log, false);
    assert!(!c.is_null());
    // SAFETY: `c` is live; the arrays are locals of the given lengths.
    unsafe {
        assert_eq!(fmi3EnterConfigurationMode(c), FMI3_OK);
        assert_eq!(fmi3SetUInt64(c, &*HUMANS_VR, 1, &2u64, 1), FMI3_OK);
        assert_eq!(fmi3ExitConfigurationMode(c), FMI3_OK);
        assert_eq!(fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0), FMI3_OK);
        assert_eq!(fmi3ExitInitializationMode(c), FMI3_OK);
        let xs = [1.0, 2.0];
        assert_eq!(
            fmi3SetFloat64(c, &vr("human.x"), 1, xs.as_ptr(), 2),
            FMI3_OK
        );
        let mut got = [0.0; 2];
        assert_eq!(
            fmi3GetFloat64(c, &vr("human.x"), 1, got.as_mut_ptr(), 2),
            FMI3_OK
        );
        assert_eq!(got, xs);
        assert_eq!(step(c, 0.0, 0.1), FMI3_OK);
        let mut d = [0.0; 2];
        assert_eq!(
            fmi3GetFloat64(c, &vr("human.distance"), 1, d.as_mut_ptr(), 2),
            FMI3_OK
        );
        assert!(d.iter().all(|x| x.is_finite() && *x > 0.0), "{d:?}");
        // A structural parameter cannot change in Step Mode; the instance is then in Error.
        assert_eq!(fmi3SetUInt64(c, &*HUMANS_VR, 1, &3u64, 1), FMI3_ERROR);
        assert_eq!(inst(c).unwrap().model.mode, Mode::Error);
        assert!(
            log.last().unwrap().1.contains("structural parameter"),
            "{log:?}"
        );
        assert_eq!(fmi3Reset(c), FMI3_OK);
        assert_eq!(fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0), FMI3_OK);
        // humans = 1 after Reset: three values for `human.x` is a wrong count.
        let mut three = [0.0; 3];
        assert_eq!(
            fmi3GetFloat64(c, &vr("human.x"), 1, three.as_mut_ptr(), 3),
            FMI3_ERROR
        );
        assert!(log.last().unwrap().1.contains("nValues = 3"), "{log:?}");
        fmi3FreeInstance(c);
    }
}

#[test]
fn event_mode_is_refused_at_instantiation_and_missing_features_never_abort() {
    let mut log = Vec::new();
    assert!(instantiate(&mut log, true).is_null());
    assert!(log[0].1.contains("eventModeUsed"), "{log:?}");
    let c = instantiate(&mut log, false);
    // SAFETY: `c` is live; every refused function gets valid (or NULL, unused) arguments.
    unsafe {
        assert_eq!(fmi3EnterEventMode(c), FMI3_ERROR);
        assert_eq!(fmi3Reset(c), FMI3_OK);
        assert_eq!(fmi3GetClock(c, ptr::null(), 0, ptr::null_mut()), FMI3_OK);
        assert_eq!(fmi3SetTime(c, 1.0), FMI3_ERROR);
        assert_eq!(fmi3Reset(c), FMI3_OK);
        let mut n = 7usize;
        assert_eq!(fmi3GetNumberOfContinuousStates(c, &mut n), FMI3_OK);
        assert_eq!(n, 0);
        assert_eq!(
            fmi3GetFloat32(c, ptr::null(), 0, ptr::null_mut(), 0),
            FMI3_OK
        );
        let name = CString::new("x").unwrap();
        let me = fmi3InstantiateModelExchange(
            name.as_ptr(),
            name.as_ptr(),
            ptr::null(),
            0,
            0,
            ptr::null_mut(),
            None,
        );
        assert!(me.is_null());
        assert_eq!(CStr::from_ptr(fmi3GetVersion()).to_str(), Ok("3.0"));
        fmi3FreeInstance(c);
    }
}

#[test]
fn a_serialized_state_restores_bit_exactly_into_another_instance() {
    let mut log = Vec::new();
    let a = instantiate(&mut log, false);
    let b = instantiate(&mut log, false);
    // SAFETY: `a` and `b` are live; the buffers are locals of the given lengths.
    unsafe {
        for c in [a, b] {
            assert_eq!(fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0), FMI3_OK);
            assert_eq!(fmi3ExitInitializationMode(c), FMI3_OK);
        }
        for k in 0..5 {
            assert_eq!(step(a, k as f64 * 0.1, 0.1), FMI3_OK);
        }
        let mut s: Fmi3FmuState = ptr::null_mut();
        assert_eq!(fmi3GetFMUState(a, &mut s), FMI3_OK);
        let mut size = 0usize;
        assert_eq!(fmi3SerializedFMUStateSize(a, s, &mut size), FMI3_OK);
        let mut bytes = vec![0u8; size];
        assert_eq!(
            fmi3SerializeFMUState(a, s, bytes.as_mut_ptr(), size),
            FMI3_OK
        );
        let mut r: Fmi3FmuState = ptr::null_mut();
        assert_eq!(
            fmi3DeserializeFMUState(b, bytes.as_ptr(), size, &mut r),
            FMI3_OK
        );
        assert_eq!(fmi3SetFMUState(b, r), FMI3_OK);
        let u = [vr("u.x"), vr("u.y"), vr("phi")];
        for k in 5..15 {
            let (mut ua, mut ub) = ([0.0; 3], [0.0; 3]);
            assert_eq!(step(a, k as f64 * 0.1, 0.1), FMI3_OK);
            assert_eq!(step(b, k as f64 * 0.1, 0.1), FMI3_OK);
            assert_eq!(
                fmi3GetFloat64(a, u.as_ptr(), 3, ua.as_mut_ptr(), 3),
                FMI3_OK
            );
            assert_eq!(
                fmi3GetFloat64(b, u.as_ptr(), 3, ub.as_mut_ptr(), 3),
                FMI3_OK
            );
            assert_eq!(ua.map(f64::to_bits), ub.map(f64::to_bits), "step {k}");
        }
        assert_eq!(fmi3FreeFMUState(a, &mut s), FMI3_OK);
        assert!(s.is_null());
        assert_eq!(fmi3FreeFMUState(b, &mut r), FMI3_OK);
        fmi3FreeInstance(a);
        fmi3FreeInstance(b);
    }
}

/// Enters Step Mode with `humans` people.
///
/// # Safety
/// `c` is a live, just instantiated instance.
unsafe fn initialize(c: Fmi3Instance, humans: u64) {
    // SAFETY: `c` is live; the value is a local.
    unsafe {
        assert_eq!(fmi3SetUInt64(c, &*HUMANS_VR, 1, &humans, 1), FMI3_OK);
        assert_eq!(fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0), FMI3_OK);
        assert_eq!(fmi3ExitInitializationMode(c), FMI3_OK);
    }
}

#[test]
fn after_an_error_only_reset_free_and_set_state_are_accepted() {
    // FMI 2.0's sequence of fmu/fmi2/src/tests/lifecycle.rs, through the fmi3 functions.
    let mut log = Vec::new();
    let c = instantiate(&mut log, false);
    // SAFETY: `c` is live; the pointers are live locals; nothing freed is used afterwards.
    unsafe {
        initialize(c, 1);
        let mut saved: Fmi3FmuState = ptr::null_mut();
        assert_eq!(fmi3GetFMUState(c, &mut saved), FMI3_OK);
        // h does not divide dt.
        assert_eq!(step(c, 0.0, 0.03), FMI3_ERROR);
        assert!(log
            .last()
            .unwrap()
            .1
            .contains("must divide the control period dt"));
        assert_eq!(inst(c).unwrap().model.mode, Mode::Error);
        let mut u = 0.0;
        assert_eq!(fmi3GetFloat64(c, &vr("u.x"), 1, &mut u, 1), FMI3_ERROR);
        assert_eq!(step(c, 0.0, 0.1), FMI3_ERROR);
        assert_eq!(fmi3Terminate(c), FMI3_ERROR);
        let mut other: Fmi3FmuState = ptr::null_mut();
        assert_eq!(fmi3GetFMUState(c, &mut other), FMI3_ERROR);
        assert!(other.is_null());
        // SetFMUState leads out of Error.
        assert_eq!(fmi3SetFMUState(c, saved), FMI3_OK);
        assert_eq!(inst(c).unwrap().model.mode, Mode::Stepping);
        // t must match the FMU's time.
        assert_eq!(step(c, 0.5, 0.1), FMI3_ERROR);
        assert!(log
            .last()
            .unwrap()
            .1
            .contains("does not match the FMU's time"));
        // Reset too.
        assert_eq!(fmi3Reset(c), FMI3_OK);
        assert_eq!(inst(c).unwrap().model.mode, Mode::Instantiated);
        assert_eq!(fmi3FreeFMUState(c, &mut saved), FMI3_OK);
        assert!(saved.is_null());
        assert_eq!(fmi3FreeFMUState(c, &mut saved), FMI3_OK);
        fmi3FreeInstance(c);
    }
}

#[test]
fn a_null_logger_a_null_instance_and_a_wrong_token_are_tolerated() {
    let name = CString::new("n").unwrap();
    let token = CString::new(instantiation_token()).unwrap();
    // SAFETY: NUL-terminated locals; no logger.
    unsafe {
        let c = fmi3InstantiateCoSimulation(
            name.as_ptr(),
            token.as_ptr(),
            ptr::null(),
            0,
            0,
            0,
            0,
            ptr::null(),
            0,
            ptr::null_mut(),
            None,
            None,
        );
        assert!(!c.is_null());
        assert_eq!(step(c, 0.0, 0.1), FMI3_ERROR);
        assert_eq!(fmi3Reset(c), FMI3_OK);
        fmi3FreeInstance(c);
        fmi3FreeInstance(ptr::null_mut());
        assert_eq!(fmi3Reset(ptr::null_mut()), FMI3_ERROR);
        assert_eq!(step(ptr::null_mut(), 0.0, 0.1), FMI3_ERROR);
        let wrong = fmi3InstantiateCoSimulation(
            name.as_ptr(),
            c"{}".as_ptr(),
            ptr::null(),
            0,
            0,
            0,
            0,
            ptr::null(),
            0,
            ptr::null_mut(),
            None,
            None,
        );
        assert!(wrong.is_null());
    }
}

#[test]
fn every_humans_from_1_to_32_steps_with_its_arrays() {
    // FMI 2.0's crowd sequence: one instance per size, every person's inputs as one array each,
    // every person's distance read back as one array.
    for humans in 1..=32u64 {
        let mut log = Vec::new();
        let c = instantiate(&mut log, false);
        let n = humans as usize;
        // SAFETY: `c` is live; the arrays are locals of length n.
        unsafe {
            initialize(c, humans);
            let xs: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
            let ys = vec![3.0; n];
            assert_eq!(
                fmi3SetFloat64(c, &vr("human.x"), 1, xs.as_ptr(), n),
                FMI3_OK
            );
            assert_eq!(
                fmi3SetFloat64(c, &vr("human.y"), 1, ys.as_ptr(), n),
                FMI3_OK
            );
            for k in 0..3 {
                assert_eq!(
                    step(c, k as f64 * 0.1, 0.1),
                    FMI3_OK,
                    "humans = {humans}: {log:?}"
                );
            }
            let mut d = vec![0.0; n];
            assert_eq!(
                fmi3GetFloat64(c, &vr("human.distance"), 1, d.as_mut_ptr(), n),
                FMI3_OK
            );
            // The robot starts at (-5, 0): person i at (1 + i, 3) is farther the larger i.
            assert!(
                d.windows(2).all(|w| w[0] < w[1]),
                "humans = {humans}: {d:?}"
            );
            let mut nearest = 0.0;
            assert_eq!(
                fmi3GetFloat64(c, &vr("distance"), 1, &mut nearest, 1),
                FMI3_OK
            );
            assert_eq!(nearest, d[0]);
            fmi3FreeInstance(c);
        }
    }
}

#[test]
fn debug_logging_categories_are_honoured() {
    // FMI 2.0's logging sequence: events only when asked for, an unknown category a warning,
    // errors silenced when their category is turned off.
    let mut log = Vec::new();
    let c = instantiate(&mut log, false);
    let count =
        |log: &Vec<(Fmi3Status, String)>, status| log.iter().filter(|e| e.0 == status).count();
    // SAFETY: `c` is live; the category arrays are locals of the counts given.
    unsafe {
        let events = [c"logEvents".as_ptr()];
        assert_eq!(fmi3SetDebugLogging(c, 1, 1, events.as_ptr()), FMI3_OK);
        let before = log.len();
        initialize(c, 1);
        assert_eq!(step(c, 0.0, 0.1), FMI3_OK);
        assert!(
            log.len() >= before + 2,
            "initialization and the step are logged: {log:?}"
        );
        let unknown = [c"logNothing".as_ptr()];
        assert_eq!(fmi3SetDebugLogging(c, 1, 1, unknown.as_ptr()), FMI3_WARNING);
        let errors = [c"logStatusError".as_ptr()];
        assert_eq!(fmi3SetDebugLogging(c, 0, 1, errors.as_ptr()), FMI3_OK);
        let n = count(&log, FMI3_ERROR);
        assert_eq!(step(c, 9.0, 0.1), FMI3_ERROR);
        assert_eq!(count(&log, FMI3_ERROR), n, "the error category is off");
        fmi3FreeInstance(c);
    }
}
