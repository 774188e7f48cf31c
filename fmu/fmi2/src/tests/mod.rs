//! The entry points called in-process the way a C importer calls them (the Python tests in
//! python-demo/ load the packed FMU with fmpy): the harness here (a recording logger, the
//! scripted scene, get/set helpers), the tests by FMI concern in the submodules.

mod crowds;
mod goals;
mod lifecycle;
mod logging;
mod presence;
mod states;
mod stepping;
mod values;

use crate::ffi::*;
use crate::types::*;
use safehri_fmu::instance::Instance;
use safehri_fmu::variables::vr_of;
use std::cell::RefCell;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::ptr;

#[derive(Debug, Clone)]
pub(super) struct Entry {
    pub(super) env: usize,
    pub(super) name: String,
    pub(super) status: c_int,
    pub(super) category: String,
    pub(super) format: String,
    pub(super) message: String,
}

#[derive(Default)]
pub(super) struct Log(pub(super) RefCell<Vec<Entry>>);

impl Log {
    pub(super) fn errors(&self) -> Vec<String> {
        self.0
            .borrow()
            .iter()
            .filter(|e| e.status == FMI2_ERROR)
            .map(|e| e.message.clone())
            .collect()
    }
    pub(super) fn last_error(&self) -> String {
        self.errors().pop().unwrap_or_default()
    }
}

/// # Safety
/// `p` points to a NUL-terminated string.
unsafe fn text(p: *const c_char) -> String {
    // SAFETY: the contract.
    unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
}

/// A logger with the fixed part of the printf-style signature plus one argument: what
/// ctypes-based importers (fmpy among them) install, and enough for the "%s" the FMU passes.
extern "C" fn test_logger(
    env: *mut c_void,
    name: *const c_char,
    status: c_int,
    category: *const c_char,
    format: *const c_char,
    arg: *const c_char,
) {
    // SAFETY: `env` is the `&Log` this test passed as componentEnvironment (it outlives the
    // instance); the FMU passes NUL-terminated strings.
    unsafe {
        let log = &*(env as *const Log);
        log.0.borrow_mut().push(Entry {
            env: env as usize,
            name: text(name),
            status,
            category: text(category),
            format: text(format),
            message: text(arg),
        });
    }
}

pub(super) fn callbacks(log: Option<&Log>) -> Fmi2CallbackFunctions {
    type Fixed = extern "C" fn(
        *mut c_void,
        *const c_char,
        c_int,
        *const c_char,
        *const c_char,
        *const c_char,
    );
    Fmi2CallbackFunctions {
        // SAFETY: the two pointer types differ only in the C-variadic tail; the FMU calls the
        // logger with exactly one argument after `format`, which the fixed signature takes.
        logger: log.map(|_| unsafe {
            std::mem::transmute::<Fixed, Fmi2CallbackLogger>(test_logger as Fixed)
        }),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: log.map_or(ptr::null_mut(), |l| l as *const Log as *mut c_void),
    }
}

/// The resource URI the tests instantiate with (the directory does not exist: built-in
/// network weights).
pub(super) const RESOURCES_URI: &str = "file:///tmp/safe%20hri/resources";

pub(super) fn instantiate_with(
    log: Option<&Log>,
    name: &str,
    guid: &str,
    kind: c_int,
) -> Fmi2Component {
    instantiate_at(log, name, guid, kind, Some(RESOURCES_URI))
}

pub(super) fn instantiate_at(
    log: Option<&Log>,
    name: &str,
    guid: &str,
    kind: c_int,
    resources: Option<&str>,
) -> Fmi2Component {
    let name = CString::new(name).unwrap();
    let guid = CString::new(guid).unwrap();
    let uri = resources.map(|u| CString::new(u).unwrap());
    let cb = Box::new(callbacks(log));
    // SAFETY: the strings are NUL-terminated locals (or NULL) and the callbacks a live local.
    let c = unsafe {
        fmi2Instantiate(
            name.as_ptr(),
            kind,
            guid.as_ptr(),
            uri.as_ref().map_or(ptr::null(), |u| u.as_ptr()),
            &*cb,
            0,
            0,
        )
    };
    // The importer's strings and struct may be temporary: overwrite and free them now.
    drop(name);
    drop(guid);
    drop(uri);
    drop(cb);
    c
}

pub(super) fn instantiate(log: Option<&Log>) -> Fmi2Component {
    instantiate_with(log, "inst", &crate::guid(), FMI2_CO_SIMULATION)
}

pub(super) fn vr(name: &str) -> Fmi2ValueReference {
    vr_of(name).unwrap_or_else(|| panic!("no variable {name}"))
}

pub(super) const STATE_INPUTS: [&str; 12] = [
    "robot.x",
    "robot.y",
    "robot.vx",
    "robot.vy",
    "human.x",
    "human.y",
    "human.vx",
    "human.vy",
    "human_goal.x",
    "human_goal.y",
    "robot_goal.x",
    "robot_goal.y",
];
pub(super) const REAL_OUTPUTS: [&str; 16] = [
    "u.x",
    "u.y",
    "reference.x",
    "reference.y",
    "phi",
    "distance",
    "human_pred.x",
    "human_pred.y",
    "human_pred.vx",
    "human_pred.vy",
    "human_pred_std.x",
    "human_pred_std.y",
    "human_pred_std.vx",
    "human_pred_std.vy",
    "prediction_error",
    "theta_uncertainty",
];

pub(super) fn set_reals(c: Fmi2Component, names: &[&str], values: &[f64]) -> Fmi2Status {
    let vrs: Vec<_> = names.iter().map(|n| vr(n)).collect();
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe { fmi2SetReal(c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
}

pub(super) fn get_reals(c: Fmi2Component, names: &[&str]) -> (Fmi2Status, Vec<f64>) {
    let vrs: Vec<_> = names.iter().map(|n| vr(n)).collect();
    let mut out = vec![f64::NAN; vrs.len()];
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    let s = unsafe { fmi2GetReal(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
    (s, out)
}

pub(super) fn get_int(c: Fmi2Component, name: &str) -> i32 {
    let r = vr(name);
    let mut v = -1;
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    assert_eq!(unsafe { fmi2GetInteger(c, &r, 1, &mut v) }, FMI2_OK);
    v
}

pub(super) fn set_int(c: Fmi2Component, name: &str, v: i32) -> Fmi2Status {
    let r = vr(name);
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe { fmi2SetInteger(c, &r, 1, &v) }
}

pub(super) fn initialize(c: Fmi2Component) {
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe {
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), FMI2_OK);
        assert_eq!(fmi2EnterInitializationMode(c), FMI2_OK);
        assert_eq!(fmi2ExitInitializationMode(c), FMI2_OK);
    }
}

/// The scripted scene of step k: robot heading right, person crossing.
pub(super) fn scene(k: usize) -> [f64; 12] {
    let t = k as f64 * 0.1;
    [
        -4.0 + 0.8 * t,
        0.2,
        0.8,
        0.0,
        1.0 - 0.3 * t,
        2.0 - 0.5 * t,
        -0.3,
        -0.5,
        -5.0,
        -3.0,
        6.0,
        0.0,
    ]
}

pub(super) fn step(c: Fmi2Component, k: usize) -> Vec<f64> {
    assert_eq!(set_reals(c, &STATE_INPUTS, &scene(k)), FMI2_OK);
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    assert_eq!(unsafe { fmi2DoStep(c, k as f64 * 0.1, 0.1, 1) }, FMI2_OK);
    let (s, out) = get_reals(c, &REAL_OUTPUTS);
    assert_eq!(s, FMI2_OK);
    out
}

pub(super) fn inst<'a>(c: Fmi2Component) -> &'a Instance {
    // SAFETY: `c` is a live instance from fmi2Instantiate (a boxed Instance); the tests read it
    // only between entry-point calls.
    unsafe { &*(c as *const Instance) }
}

/// Gets the instance's FMU state and its serialized bytes.
pub(super) fn save(c: Fmi2Component) -> (Fmi2FmuState, Vec<u8>) {
    let mut s: Fmi2FmuState = ptr::null_mut();
    let mut bytes = Vec::new();
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe {
        assert_eq!(fmi2GetFMUstate(c, &mut s), FMI2_OK);
        let mut size = 0usize;
        assert_eq!(fmi2SerializedFMUstateSize(c, s, &mut size), FMI2_OK);
        bytes.resize(size, 0u8);
        assert_eq!(
            fmi2SerializeFMUstate(c, s, bytes.as_mut_ptr() as *mut Fmi2Byte, size),
            FMI2_OK
        );
    }
    (s, bytes)
}

/// Restores serialized bytes into `c` (deserialize, set, free the state).
pub(super) fn restore(c: Fmi2Component, bytes: &[u8]) -> Fmi2Status {
    let mut t: Fmi2FmuState = ptr::null_mut();
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    // Nothing freed is used afterwards.
    unsafe {
        let s = fmi2DeSerializeFMUstate(c, bytes.as_ptr() as *const Fmi2Byte, bytes.len(), &mut t);
        if s != FMI2_OK {
            return s;
        }
        let s = fmi2SetFMUstate(c, t);
        assert_eq!(fmi2FreeFMUstate(c, &mut t), FMI2_OK);
        s
    }
}

pub(super) fn run_steps(c: Fmi2Component, from: usize, n: usize) -> Vec<Vec<f64>> {
    (from..from + n).map(|k| step(c, k)).collect()
}
