//! Get/set: NaN and range checks (a person's NaN is checked at the step: tests/presence.rs), fixed and tunable parameters, the human model.

use super::*;
use crate::ffi::*;
use crate::types::*;

#[test]
fn nan_inputs_and_bad_parameters_are_refused_whole() {
    let log = Log::default();
    let c = instantiate_with(Some(&log), "nan", &crate::guid(), FMI2_CO_SIMULATION);
    initialize(c);
    step(c, 0);
    let inputs_before = inst(c).model.inputs.clone();
    let config_before = inst(c).model.agent.as_ref().unwrap().config().clone();
    assert_eq!(
        set_reals(c, &["human.x", "robot.vy"], &[7.0, f64::NAN]),
        FMI2_ERROR
    );
    let msg = log.last_error();
    assert!(msg.contains("`robot.vy`") && msg.contains("NaN"), "{msg}");
    assert_eq!(inst(c).model.inputs, inputs_before, "nothing half-applied");
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe { assert_eq!(fmi2Reset(c), FMI2_OK) };
    initialize(c);
    assert_eq!(set_reals(c, &["robot_goal.y"], &[2e6]), FMI2_ERROR);
    assert!(log.last_error().contains("`robot_goal.y` must be within"));
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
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
    // SAFETY: the instance is live and not used afterwards.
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
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe { fmi2Reset(c) };
    // The network model adapts its whole last layer: it needs full uncertainty.
    assert_eq!(set_int(c, "human_model", 1), FMI2_OK);
    assert_eq!(set_int(c, "uncertainty", 1), FMI2_OK);
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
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
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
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
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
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
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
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
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe { assert_eq!(fmi2DoStep(c, 0.0, 0.1, 1), FMI2_OK) };
    assert_eq!(get_reals(c, &["u.x", "u.y"]).1, vec![0.5, -0.25]);
    // Type mismatch and unknown value references.
    let bad = 10_000;
    let mut x = 0.0;
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    assert_eq!(unsafe { fmi2GetReal(c, &bad, 1, &mut x) }, FMI2_ERROR);
    assert!(log.last_error().contains("unknown value reference"));
    // SAFETY: the instance is live and not used afterwards.
    unsafe { fmi2FreeInstance(c) };
}

#[test]
fn outputs_cannot_be_set_and_read_zero_before_the_first_step() {
    let log = Log::default();
    let c = instantiate_with(Some(&log), "out", &crate::guid(), FMI2_CO_SIMULATION);
    // In Instantiated (where parameters and inputs may be set) ...
    assert_eq!(set_reals(c, &["u.x"], &[7.0]), FMI2_ERROR);
    let msg = log.last_error();
    assert!(
        msg.contains("output `u.x`") && msg.contains("cannot be set"),
        "{msg}"
    );
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe { assert_eq!(fmi2Reset(c), FMI2_OK) };
    // ... in a batch with an input (nothing applied) ...
    assert_eq!(set_reals(c, &["robot.x", "phi"], &[1.0, 7.0]), FMI2_ERROR);
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe { assert_eq!(fmi2Reset(c), FMI2_OK) };
    assert_eq!(
        get_reals_after_init(c, &["robot.x"]),
        vec![-5.0],
        "the input kept its start value"
    );
    // ... in initialization mode and after a step; Integer and Boolean outputs too.
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe { assert_eq!(fmi2Reset(c), FMI2_OK) };
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe { assert_eq!(fmi2EnterInitializationMode(c), FMI2_OK) };
    assert_eq!(set_int(c, "interventions", 3), FMI2_ERROR);
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe { assert_eq!(fmi2Reset(c), FMI2_OK) };
    initialize(c);
    let r = vr("safety_active");
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    assert_eq!(unsafe { fmi2SetBoolean(c, &r, 1, &1) }, FMI2_ERROR);
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    unsafe { assert_eq!(fmi2Reset(c), FMI2_OK) };
    initialize(c);
    let (s, outputs) = get_reals(c, &REAL_OUTPUTS);
    assert_eq!(s, FMI2_OK);
    assert!(outputs.iter().all(|x| *x == 0.0), "{outputs:?}");
    assert_eq!(get_int(c, "interventions"), 0);
    // SAFETY: the instance is live and not used afterwards.
    unsafe { fmi2FreeInstance(c) };
}

/// Initializes `c` and reads `names`.
fn get_reals_after_init(c: Fmi2Component, names: &[&str]) -> Vec<f64> {
    initialize(c);
    let (s, v) = get_reals(c, names);
    assert_eq!(s, FMI2_OK);
    v
}

/// The double next to `x` towards +inf (`up`) or -inf.
fn next_double(x: f64, up: bool) -> f64 {
    if x == 0.0 {
        return if up { 5e-324 } else { -5e-324 };
    }
    let bits = x.to_bits();
    let away_from_zero = up == (x > 0.0);
    f64::from_bits(if away_from_zero { bits + 1 } else { bits - 1 })
}

#[test]
fn declared_bounds_are_exactly_what_the_fmu_accepts() {
    use safehri_fmu::variables::{Causality, Kind, Slot, VARIABLES};
    let mut probed = 0;
    for (k, v) in VARIABLES.iter().enumerate() {
        let r = k as Fmi2ValueReference;
        let try_set = |x: f64| -> Fmi2Status {
            let c = instantiate(None);
            // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts
            // given.
            let s = unsafe {
                match v.kind {
                    Kind::Real => fmi2SetReal(c, &r, 1, &x),
                    Kind::Integer => fmi2SetInteger(c, &r, 1, &(x as i32)),
                    Kind::Boolean | Kind::String => unreachable!(),
                }
            };
            // SAFETY: the instance is live and not used afterwards.
            unsafe { fmi2FreeInstance(c) };
            s
        };
        if v.causality == Causality::Output || matches!(v.kind, Kind::Boolean | Kind::String) {
            continue;
        }
        if v.kind == Kind::Real {
            assert!(
                v.bounds().0.is_some() && v.bounds().1.is_some(),
                "`{}`: every Real parameter and input declares both bounds",
                v.name
            );
        }
        let step = |x: f64, up: bool| match v.kind {
            Kind::Integer => x + if up { 1.0 } else { -1.0 },
            _ => next_double(x, up),
        };
        let (min, max) = v.bounds();
        if let Some(min) = min {
            assert_eq!(try_set(min), FMI2_OK, "`{}` = min {min:e}", v.name);
            assert_eq!(
                try_set(step(min, false)),
                FMI2_ERROR,
                "`{}` below min",
                v.name
            );
            probed += 1;
        }
        if let Some(max) = max {
            assert_eq!(try_set(max), FMI2_OK, "`{}` = max {max:e}", v.name);
            assert_eq!(
                try_set(step(max, true)),
                FMI2_ERROR,
                "`{}` above max",
                v.name
            );
            probed += 1;
        }
        if let Slot::Param(_) = v.slot {
            if v.kind == Kind::Integer && max.is_none() {
                assert_eq!(try_set(i32::MAX as f64), FMI2_OK, "`{}`", v.name);
            }
        }
    }
    assert!(probed > 40, "{probed} bounds probed");
}

/// A byte buffer of `len` values of `T` plus slack, and the offset in it at which a `T`
/// pointer is misaligned (the pointer stays inside the buffer).
fn misaligned_buffer<T>(len: usize) -> (Vec<u8>, usize) {
    let size = std::mem::size_of::<T>();
    let bytes = vec![0x5a_u8; size * (len + 1)];
    let base = bytes.as_ptr() as usize;
    let offset = (1..size)
        .find(|k| !(base + k).is_multiple_of(std::mem::align_of::<T>()))
        .unwrap();
    (bytes, offset)
}

/// A misaligned value or vr array is refused with fmi2Error (never read or written through,
/// no UB), and the instance stays usable: fmi2SetFMUstate leaves the Error state and the
/// values and steps are as before.
#[test]
fn misaligned_arrays_are_refused() {
    let log = Log::default();
    let c = instantiate_with(Some(&log), "align", &crate::guid(), FMI2_CO_SIMULATION);
    initialize(c);
    step(c, 0);
    let (status, want) = get_reals(c, &REAL_OUTPUTS);
    assert_eq!(status, FMI2_OK);
    let mut s: Fmi2FmuState = ptr::null_mut();
    // SAFETY: `c` is live and `s` a live local.
    assert_eq!(unsafe { fmi2GetFMUstate(c, &mut s) }, FMI2_OK);
    let vrs: Vec<Fmi2ValueReference> = REAL_OUTPUTS.iter().map(|n| vr(n)).collect();
    let n = vrs.len();

    // The value array misaligned, the vr array fine.
    let (mut out, k) = misaligned_buffer::<Fmi2Real>(n);
    let before = out.clone();
    let value = out[k..].as_mut_ptr().cast::<Fmi2Real>();
    // SAFETY: `c` is live; `vrs` holds `n` values; `value` is misaligned (what the test is
    // about) but inside `out`, which holds `n` doubles past it: refused, never written.
    let status = unsafe { fmi2GetReal(c, vrs.as_ptr(), n, value) };
    assert_eq!(status, FMI2_ERROR);
    assert!(
        log.last_error().contains("not aligned"),
        "{}",
        log.last_error()
    );
    assert_eq!(
        out, before,
        "nothing written through the misaligned pointer"
    );
    // SAFETY: `c` is live and `s` a state of it.
    assert_eq!(unsafe { fmi2SetFMUstate(c, s) }, FMI2_OK);
    assert_eq!(get_reals(c, &REAL_OUTPUTS), (FMI2_OK, want.clone()));

    // The vr array misaligned (holding the right references), the value array fine.
    let (mut refs, k) = misaligned_buffer::<Fmi2ValueReference>(n);
    for (i, r) in vrs.iter().enumerate() {
        refs[k + 4 * i..k + 4 * i + 4].copy_from_slice(&r.to_ne_bytes());
    }
    let vr_ptr = refs[k..].as_ptr().cast::<Fmi2ValueReference>();
    let mut values = vec![-1.0; n];
    // SAFETY: `c` is live; `values` holds `n` doubles; `vr_ptr` is misaligned (what the test
    // is about) but inside `refs`, which holds `n` references past it: refused, never read.
    let status = unsafe { fmi2GetReal(c, vr_ptr, n, values.as_mut_ptr()) };
    assert_eq!(status, FMI2_ERROR);
    assert!(
        log.last_error().contains("`vr` is not aligned"),
        "{}",
        log.last_error()
    );
    assert_eq!(values, vec![-1.0; n], "nothing written");

    // Usable again: back from the state, the same values, and it steps.
    // SAFETY: `c` is live and `s` a state of it.
    assert_eq!(unsafe { fmi2SetFMUstate(c, s) }, FMI2_OK);
    assert_eq!(get_reals(c, &REAL_OUTPUTS), (FMI2_OK, want));
    step(c, 1);
    // SAFETY: `c` is live and `s` a state of it; neither is used afterwards.
    unsafe {
        assert_eq!(fmi2FreeFMUstate(c, &mut s), FMI2_OK);
        fmi2FreeInstance(c);
    }
}
