//! The entry points called in-process the way a C importer calls them (the Python tests in
//! python-demo/ load the packed FMU with fmpy).

use crate::ffi::*;
use crate::instance::{Instance, Mode};
use crate::types::*;
use crate::variables::vr_of;
use safehri::any_agent::{AnyAgent, FlatInput};
use safehri::config::Config;
use std::cell::RefCell;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::ptr;

#[derive(Debug, Clone)]
struct Entry {
    env: usize,
    name: String,
    status: c_int,
    category: String,
    format: String,
    message: String,
}

#[derive(Default)]
struct Log(RefCell<Vec<Entry>>);

impl Log {
    fn errors(&self) -> Vec<String> {
        self.0
            .borrow()
            .iter()
            .filter(|e| e.status == FMI2_ERROR)
            .map(|e| e.message.clone())
            .collect()
    }
    fn last_error(&self) -> String {
        self.errors().pop().unwrap_or_default()
    }
}

unsafe fn text(p: *const c_char) -> String {
    CStr::from_ptr(p).to_string_lossy().into_owned()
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

fn callbacks(log: Option<&Log>) -> Fmi2CallbackFunctions {
    type Fixed = extern "C" fn(
        *mut c_void,
        *const c_char,
        c_int,
        *const c_char,
        *const c_char,
        *const c_char,
    );
    Fmi2CallbackFunctions {
        logger: log.map(|_| unsafe {
            std::mem::transmute::<Fixed, Fmi2CallbackLogger>(test_logger as Fixed)
        }),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: log.map_or(ptr::null_mut(), |l| l as *const Log as *mut c_void),
    }
}

fn instantiate_with(log: Option<&Log>, name: &str, guid: &str, kind: c_int) -> Fmi2Component {
    let name = CString::new(name).unwrap();
    let guid = CString::new(guid).unwrap();
    let cb = Box::new(callbacks(log));
    let c = unsafe {
        fmi2Instantiate(
            name.as_ptr(),
            kind,
            guid.as_ptr(),
            c"file:///tmp/safe%20hri/resources".as_ptr(),
            &*cb,
            0,
            0,
        )
    };
    // The importer's strings and struct may be temporary: overwrite and free them now.
    drop(name);
    drop(guid);
    drop(cb);
    c
}

fn instantiate(log: Option<&Log>) -> Fmi2Component {
    instantiate_with(log, "inst", &crate::guid(), FMI2_CO_SIMULATION)
}

fn vr(name: &str) -> Fmi2ValueReference {
    vr_of(name).unwrap_or_else(|| panic!("no variable {name}"))
}

const STATE_INPUTS: [&str; 12] = [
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
const REAL_OUTPUTS: [&str; 16] = [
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

fn set_reals(c: Fmi2Component, names: &[&str], values: &[f64]) -> Fmi2Status {
    let vrs: Vec<_> = names.iter().map(|n| vr(n)).collect();
    unsafe { fmi2SetReal(c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
}

fn get_reals(c: Fmi2Component, names: &[&str]) -> (Fmi2Status, Vec<f64>) {
    let vrs: Vec<_> = names.iter().map(|n| vr(n)).collect();
    let mut out = vec![f64::NAN; vrs.len()];
    let s = unsafe { fmi2GetReal(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
    (s, out)
}

fn get_int(c: Fmi2Component, name: &str) -> i32 {
    let r = vr(name);
    let mut v = -1;
    assert_eq!(unsafe { fmi2GetInteger(c, &r, 1, &mut v) }, FMI2_OK);
    v
}

fn set_int(c: Fmi2Component, name: &str, v: i32) -> Fmi2Status {
    let r = vr(name);
    unsafe { fmi2SetInteger(c, &r, 1, &v) }
}

fn initialize(c: Fmi2Component) {
    unsafe {
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), FMI2_OK);
        assert_eq!(fmi2EnterInitializationMode(c), FMI2_OK);
        assert_eq!(fmi2ExitInitializationMode(c), FMI2_OK);
    }
}

/// The scripted scene of step k: robot heading right, person crossing.
fn scene(k: usize) -> [f64; 12] {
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

fn step(c: Fmi2Component, k: usize) -> Vec<f64> {
    assert_eq!(set_reals(c, &STATE_INPUTS, &scene(k)), FMI2_OK);
    assert_eq!(unsafe { fmi2DoStep(c, k as f64 * 0.1, 0.1, 1) }, FMI2_OK);
    let (s, out) = get_reals(c, &REAL_OUTPUTS);
    assert_eq!(s, FMI2_OK);
    out
}

fn inst<'a>(c: Fmi2Component) -> &'a Instance {
    unsafe { &*(c as *const Instance) }
}

#[test]
fn version_and_platform() {
    unsafe {
        assert_eq!(CStr::from_ptr(fmi2GetVersion()).to_str().unwrap(), "2.0");
        assert_eq!(
            CStr::from_ptr(fmi2GetTypesPlatform()).to_str().unwrap(),
            "default"
        );
    }
}

#[test]
fn outputs_before_the_first_step_are_start_values_and_a_step_equals_the_agent_step() {
    let c = instantiate(None);
    assert!(!c.is_null());
    initialize(c);
    let (s, before) = get_reals(c, &REAL_OUTPUTS);
    assert_eq!(s, FMI2_OK);
    assert!(before.iter().all(|x| *x == 0.0), "{before:?}");
    let mut agent = AnyAgent::new(Config::default()).unwrap();
    for k in 0..30 {
        let out = step(c, k);
        let x = scene(k);
        let want = agent
            .step(&FlatInput {
                robot: &x[0..4],
                robot_goal: &x[10..12],
                humans: &x[4..10],
                external_reference: None,
            })
            .unwrap();
        assert_eq!(out[0..2], want.u[0..2], "step {k}");
        assert_eq!(out[2..4], want.reference[0..2]);
        assert_eq!(out[4], want.phi);
        assert_eq!(out[5], want.distance);
        assert_eq!(out[6..10], want.predicted[0..4]);
        for i in 0..4 {
            assert_eq!(out[10 + i], want.covariance[i * 4 + i].sqrt());
        }
        assert_eq!(get_int(c, "interventions") as u64, want.interventions);
    }
    assert!(
        get_int(c, "interventions") > 0,
        "the scene makes the monitor act"
    );
    let mut t = 0.0;
    assert_eq!(
        unsafe { fmi2GetRealStatus(c, FMI2_LAST_SUCCESSFUL_TIME, &mut t) },
        FMI2_OK
    );
    assert!((t - 3.0).abs() < 1e-9);
    unsafe {
        assert_eq!(fmi2Terminate(c), FMI2_OK);
        fmi2FreeInstance(c);
    }
}

#[test]
fn logger_gets_percent_s_the_importers_environment_and_a_copied_name() {
    let log = Log::default();
    let c = instantiate_with(Some(&log), "robot-1", &crate::guid(), FMI2_CO_SIMULATION);
    assert!(!c.is_null());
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
    assert!(e.message.contains("fmi2DoStep") && e.message.contains("Instantiated"));
    unsafe { fmi2FreeInstance(c) };
}

#[test]
fn null_logger_and_null_instance_are_tolerated() {
    let c = instantiate(None);
    assert!(!c.is_null());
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
    unsafe { fmi2FreeInstance(c) };
}

#[test]
fn after_an_error_only_reset_free_and_set_state_are_accepted() {
    let log = Log::default();
    let c = instantiate_with(Some(&log), "e", &crate::guid(), FMI2_CO_SIMULATION);
    initialize(c);
    let mut saved: Fmi2FmuState = ptr::null_mut();
    unsafe {
        assert_eq!(fmi2GetFMUstate(c, &mut saved), FMI2_OK);
        // h != dt.
        assert_eq!(fmi2DoStep(c, 0.0, 0.05, 1), FMI2_ERROR);
        assert!(log
            .last_error()
            .contains("must equal the control period dt"));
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
        assert_eq!(inst(c).model.mode, Mode::StepComplete);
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
fn nan_inputs_and_bad_parameters_are_refused_whole() {
    let log = Log::default();
    let c = instantiate_with(Some(&log), "nan", &crate::guid(), FMI2_CO_SIMULATION);
    initialize(c);
    step(c, 0);
    let inputs_before = inst(c).model.inputs;
    let config_before = inst(c).model.agent.as_ref().unwrap().config().clone();
    assert_eq!(
        set_reals(c, &["robot.x", "human.vy"], &[7.0, f64::NAN]),
        FMI2_ERROR
    );
    let msg = log.last_error();
    assert!(msg.contains("`human.vy`") && msg.contains("NaN"), "{msg}");
    assert_eq!(inst(c).model.inputs, inputs_before, "nothing half-applied");
    unsafe { assert_eq!(fmi2Reset(c), FMI2_OK) };
    initialize(c);
    assert_eq!(set_reals(c, &["robot_goal.y"], &[2e6]), FMI2_ERROR);
    assert!(log.last_error().contains("`robot_goal.y` must be within"));
    unsafe { assert_eq!(fmi2Reset(c), FMI2_OK) };
    initialize(c);
    step(c, 0);
    // A tunable parameter out of range, batched with a valid one.
    assert_eq!(set_reals(c, &["k_phi", "d_min"], &[4.0, -1.0]), FMI2_ERROR);
    let msg = log.last_error();
    assert!(
        msg.contains("`d_min`") && msg.contains("must be > 0"),
        "{msg}"
    );
    assert_eq!(
        inst(c).model.agent.as_ref().unwrap().config(),
        &config_before
    );
    assert_eq!(inst(c).model.params.config, config_before);
    assert_eq!(
        set_reals(c, &["robot.x"], &[f64::INFINITY]),
        FMI2_ERROR,
        "in Error nothing is accepted"
    );
    unsafe { fmi2FreeInstance(c) };
}

#[test]
fn parameters_fixed_tunable_and_the_neural_network() {
    let log = Log::default();
    let c = instantiate_with(Some(&log), "p", &crate::guid(), FMI2_CO_SIMULATION);
    assert_eq!(
        get_reals(c, &["dt"]).0,
        FMI2_ERROR,
        "no get in Instantiated"
    );
    unsafe { fmi2Reset(c) };
    // The network model adapts its whole last layer: it needs full uncertainty.
    assert_eq!(set_int(c, "human_model", 1), FMI2_OK);
    assert_eq!(set_int(c, "uncertainty", 1), FMI2_OK);
    unsafe {
        assert_eq!(fmi2EnterInitializationMode(c), FMI2_OK);
        assert_eq!(fmi2ExitInitializationMode(c), FMI2_ERROR);
        assert!(
            log.last_error().contains("uncertainty"),
            "{}",
            log.last_error()
        );
        assert_eq!(fmi2Reset(c), FMI2_OK);
    }
    assert_eq!(set_int(c, "human_model", 1), FMI2_OK);
    initialize(c);
    assert!(matches!(
        inst(c).model.agent.as_ref().unwrap(),
        safehri::any_agent::AnyAgent::PlanarMlp(_)
    ));
    unsafe { assert_eq!(fmi2Reset(c), FMI2_OK) };
    assert_eq!(set_int(c, "strategy", 3), FMI2_OK);
    assert_eq!(set_int(c, "seed", 42), FMI2_OK);
    initialize(c);
    assert_eq!(get_int(c, "strategy"), 3);
    assert_eq!(
        get_int(c, "human_model"),
        0,
        "Reset restored the start value"
    );
    // Fixed after initialization; tunable ones go to the agent.
    assert_eq!(set_reals(c, &["dt"], &[0.05]), FMI2_ERROR);
    assert!(log.last_error().contains("fixed"));
    unsafe { fmi2Reset(c) };
    assert_eq!(set_int(c, "strategy", 3), FMI2_OK);
    initialize(c);
    assert_eq!(
        set_reals(c, &["d_min", "u_ref.x", "u_ref.y"], &[1.5, 0.5, -0.25]),
        FMI2_OK
    );
    assert_eq!(
        inst(c).model.agent.as_ref().unwrap().config().safety.d_min,
        1.5
    );
    let r = vr("safety_enabled");
    assert_eq!(unsafe { fmi2SetBoolean(c, &r, 1, &0) }, FMI2_OK);
    assert!(
        !inst(c)
            .model
            .agent
            .as_ref()
            .unwrap()
            .config()
            .safety
            .enabled
    );
    // External strategy, monitor off: u = u_ref.
    assert_eq!(set_reals(c, &STATE_INPUTS, &scene(0)), FMI2_OK);
    unsafe { assert_eq!(fmi2DoStep(c, 0.0, 0.1, 1), FMI2_OK) };
    assert_eq!(get_reals(c, &["u.x", "u.y"]).1, vec![0.5, -0.25]);
    // Type mismatch and unknown value references.
    let bad = 10_000;
    let mut x = 0.0;
    assert_eq!(unsafe { fmi2GetReal(c, &bad, 1, &mut x) }, FMI2_ERROR);
    assert!(log.last_error().contains("unknown value reference"));
    unsafe { fmi2FreeInstance(c) };
}

fn run_steps(c: Fmi2Component, from: usize, n: usize) -> Vec<Vec<f64>> {
    (from..from + n).map(|k| step(c, k)).collect()
}

#[test]
fn state_get_set_and_serialize_continue_bit_identically() {
    let a = instantiate(None);
    assert_eq!(set_int(a, "strategy", 1), FMI2_OK);
    initialize(a);
    run_steps(a, 0, 5);
    let mut s: Fmi2FmuState = ptr::null_mut();
    let mut bytes = Vec::new();
    unsafe {
        assert_eq!(fmi2GetFMUstate(a, &mut s), FMI2_OK);
        let mut size = 0usize;
        assert_eq!(fmi2SerializedFMUstateSize(a, s, &mut size), FMI2_OK);
        bytes.resize(size, 0u8);
        assert_eq!(
            fmi2SerializeFMUstate(a, s, bytes.as_mut_ptr() as *mut Fmi2Byte, size),
            FMI2_OK
        );
    }
    let reference = run_steps(a, 5, 10);
    // The in-memory state, in the same instance.
    unsafe { assert_eq!(fmi2SetFMUstate(a, s), FMI2_OK) };
    assert_eq!(run_steps(a, 5, 10), reference);
    // The serialized bytes, in a fresh instance (mode and time come with them).
    let b = instantiate(None);
    let mut t: Fmi2FmuState = ptr::null_mut();
    unsafe {
        assert_eq!(
            fmi2DeSerializeFMUstate(b, bytes.as_ptr() as *const Fmi2Byte, bytes.len(), &mut t),
            FMI2_OK
        );
        assert_eq!(fmi2SetFMUstate(b, t), FMI2_OK);
    }
    assert_eq!(inst(b).model.mode, Mode::StepComplete);
    assert!((inst(b).model.time - 0.5).abs() < 1e-12);
    assert_eq!(get_int(b, "strategy"), 1);
    assert_eq!(run_steps(b, 5, 10), reference);
    // Corrupt, truncated and foreign bytes are refused.
    let mut broken = bytes.clone();
    broken[4] = 99;
    let mut u: Fmi2FmuState = ptr::null_mut();
    unsafe {
        assert_eq!(
            fmi2DeSerializeFMUstate(b, broken.as_ptr() as *const Fmi2Byte, broken.len(), &mut u),
            FMI2_ERROR
        );
        assert_eq!(fmi2Reset(b), FMI2_OK);
        assert_eq!(
            fmi2DeSerializeFMUstate(
                b,
                bytes.as_ptr() as *const Fmi2Byte,
                bytes.len() - 3,
                &mut u
            ),
            FMI2_ERROR
        );
        assert!(u.is_null());
        assert_eq!(fmi2Reset(b), FMI2_OK);
        let mut too_small = [0 as Fmi2Byte; 8];
        assert_eq!(
            fmi2SerializeFMUstate(a, s, too_small.as_mut_ptr(), 8),
            FMI2_ERROR
        );
        assert_eq!(fmi2Reset(a), FMI2_OK);
        assert_eq!(fmi2FreeFMUstate(a, &mut s), FMI2_OK);
        assert_eq!(fmi2FreeFMUstate(b, &mut t), FMI2_OK);
        fmi2FreeInstance(a);
        fmi2FreeInstance(b);
    }
}

#[test]
fn instances_in_threads_are_independent() {
    let solo = |strategy: i32| {
        let c = instantiate(None);
        assert_eq!(set_int(c, "strategy", strategy), FMI2_OK);
        initialize(c);
        let out = run_steps(c, 0, 20);
        unsafe { fmi2FreeInstance(c) };
        out
    };
    let alone = [solo(0), solo(2)];
    // Interleaved in one thread.
    let a = instantiate(None);
    let b = instantiate(None);
    assert_eq!(set_int(b, "strategy", 2), FMI2_OK);
    initialize(a);
    initialize(b);
    for (k, (want_a, want_b)) in alone[0].iter().zip(&alone[1]).enumerate() {
        assert_eq!(&step(a, k), want_a);
        assert_eq!(&step(b, k), want_b);
    }
    unsafe {
        fmi2FreeInstance(a);
        fmi2FreeInstance(b);
    }
    // In parallel threads.
    let handles: Vec<_> = (0..4)
        .map(|i| std::thread::spawn(move || solo(if i % 2 == 0 { 0 } else { 2 })))
        .collect();
    for (i, h) in handles.into_iter().enumerate() {
        assert_eq!(h.join().unwrap(), alone[i % 2]);
    }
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
    unsafe { assert_eq!(fmi2SetDebugLogging(c, 1, 1, cats.as_ptr()), FMI2_OK) };
    initialize(c);
    step(c, 0);
    assert!(events() >= 2, "initialization and the step are logged");
    let unknown = [c"logNothing".as_ptr()];
    unsafe { assert_eq!(fmi2SetDebugLogging(c, 1, 1, unknown.as_ptr()), FMI2_WARNING) };
    // Errors off: an error is returned but not logged.
    let cats = [c"logStatusError".as_ptr()];
    unsafe { assert_eq!(fmi2SetDebugLogging(c, 0, 1, cats.as_ptr()), FMI2_OK) };
    let n = log.errors().len();
    unsafe { assert_eq!(fmi2DoStep(c, 9.0, 0.1, 1), FMI2_ERROR) };
    assert_eq!(log.errors().len(), n);
    unsafe {
        assert_eq!(fmi2Reset(c), FMI2_OK);
        assert_eq!(fmi2SetDebugLogging(c, 1, 0, ptr::null()), FMI2_OK);
        // A panic inside an entry point becomes fmi2Error and the Error state.
        let s = run(c, crate::instance::Call::Reset, |_| panic!("boom"));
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
