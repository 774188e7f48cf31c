//! Stepping: outputs equal the agent step; instances are independent.

use super::*;
use crate::ffi::*;
use crate::types::*;
use safehri::any_agent::{AnyAgent, FlatInput};
use safehri::config::Config;
use std::ptr;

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
                present: &[],
                goal_known: &[],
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
        let person = agent.human(0).unwrap();
        assert_eq!(out[6..10], person.predicted[0..4]);
        for i in 0..4 {
            assert_eq!(out[10 + i], person.covariance[i * 4 + i].sqrt());
        }
        assert_eq!(get_int(c, "interventions") as u64, want.interventions);
    }
    assert!(
        get_int(c, "interventions") > 0,
        "the scene makes the monitor act"
    );
    let mut t = 0.0;
    assert_eq!(
        // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
        unsafe { fmi2GetRealStatus(c, FMI2_LAST_SUCCESSFUL_TIME, &mut t) },
        FMI2_OK
    );
    assert!((t - 3.0).abs() < 1e-9);
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    // Nothing freed is used afterwards.
    unsafe {
        assert_eq!(fmi2Terminate(c), FMI2_OK);
        fmi2FreeInstance(c);
    }
}

#[test]
fn instances_in_threads_are_independent() {
    let solo = |strategy: i32| {
        let c = instantiate(None);
        assert_eq!(set_int(c, "strategy", strategy), FMI2_OK);
        initialize(c);
        let out = run_steps(c, 0, 20);
        // SAFETY: the instance is live and not used afterwards.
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
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    // Nothing freed is used afterwards.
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
fn derivative_functions_accept_empty_lists_and_refuse_others() {
    let c = instantiate(None);
    initialize(c);
    step(c, 0);
    let vrs = [vr("u.x")];
    let orders = [1];
    let mut values = [0.0];
    let known = [vr("robot.x")];
    let dv = [1.0];
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    // Nothing freed is used afterwards.
    unsafe {
        assert_eq!(
            fmi2GetDirectionalDerivative(
                c,
                ptr::null(),
                0,
                ptr::null(),
                0,
                ptr::null(),
                ptr::null_mut()
            ),
            FMI2_OK
        );
        assert_eq!(
            fmi2GetRealOutputDerivatives(c, ptr::null(), 0, ptr::null(), ptr::null_mut()),
            FMI2_OK
        );
        assert_eq!(
            fmi2SetRealInputDerivatives(c, ptr::null(), 0, ptr::null(), ptr::null()),
            FMI2_OK
        );
        assert_eq!(
            fmi2GetDirectionalDerivative(
                c,
                vrs.as_ptr(),
                1,
                known.as_ptr(),
                1,
                dv.as_ptr(),
                values.as_mut_ptr()
            ),
            FMI2_ERROR
        );
        assert_eq!(fmi2Reset(c), FMI2_OK);
        initialize(c);
        assert_eq!(
            fmi2SetRealInputDerivatives(c, known.as_ptr(), 1, orders.as_ptr(), dv.as_ptr()),
            FMI2_ERROR
        );
        assert_eq!(fmi2Reset(c), FMI2_OK);
        initialize(c);
        step(c, 0);
        assert_eq!(
            fmi2GetRealOutputDerivatives(c, vrs.as_ptr(), 1, orders.as_ptr(), values.as_mut_ptr()),
            FMI2_ERROR
        );
        fmi2FreeInstance(c);
    }
}

/// Runs `periods` control periods with `n` communication steps each (h = dt / n), setting the
/// scene's inputs at every communication point; returns the outputs after every step.
fn run_substeps(n: usize, periods: usize) -> Vec<Vec<f64>> {
    let c = instantiate(None);
    initialize(c);
    let h = 0.1 / n as f64;
    let mut out = Vec::new();
    for k in 0..periods {
        for j in 0..n {
            let t = k as f64 * 0.1 + j as f64 * h;
            // Between sample instants the inputs move on: they must not be read.
            let mut x = scene(k);
            x[0] += j as f64;
            assert_eq!(set_reals(c, &STATE_INPUTS, &x), FMI2_OK);
            // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts
            // given.
            assert_eq!(unsafe { fmi2DoStep(c, t, h, 1) }, FMI2_OK, "t = {t}");
            out.push(get_reals(c, &REAL_OUTPUTS).1);
        }
    }
    // SAFETY: the instance is live and not used afterwards.
    unsafe { fmi2FreeInstance(c) };
    out
}

#[test]
fn steps_that_divide_dt_sample_at_dt_and_hold_in_between() {
    let whole = run_substeps(1, 20);
    for n in [2, 3, 10] {
        let parts = run_substeps(n, 20);
        for (k, want) in whole.iter().enumerate() {
            for j in 0..n {
                assert_eq!(&parts[k * n + j], want, "h = dt/{n}, period {k}, part {j}");
            }
        }
    }
    assert_ne!(whole[0], whole[19], "the control changes between samples");
}

#[test]
fn steps_that_do_not_divide_dt_or_pass_a_sample_are_refused() {
    let log = Log::default();
    let c = instantiate_with(Some(&log), "h", &crate::guid(), FMI2_CO_SIMULATION);
    for (t0, h1, h2, why) in [
        (0.0, 0.03, 0.0, "must divide the control period dt = 0.1"),
        (0.0, 0.2, 0.0, "must divide the control period dt = 0.1"),
        (0.0, -0.1, 0.0, "must be > 0"),
        (0.0, 0.05, 0.1, "passes the sample instant t = 0.1"),
        (0.1, 0.1, 0.0, "does not match the FMU's time 0"),
    ] {
        initialize(c);
        // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
        unsafe {
            let first = fmi2DoStep(c, t0, h1, 1);
            if h2 > 0.0 {
                assert_eq!(first, FMI2_OK);
                assert_eq!(fmi2DoStep(c, h1, h2, 1), FMI2_ERROR);
            } else {
                assert_eq!(first, FMI2_ERROR);
            }
            assert!(log.last_error().contains(why), "{}", log.last_error());
            assert_eq!(fmi2Reset(c), FMI2_OK);
        }
    }
    // Within the tolerance: h = dt / 2 written with rounding error.
    initialize(c);
    // SAFETY: `c` is NULL or live; the pointers are NULL or live locals of the counts given.
    // Nothing freed is used afterwards.
    unsafe {
        assert_eq!(fmi2DoStep(c, 0.0, 0.05 + 1e-12, 1), FMI2_OK);
        assert_eq!(fmi2DoStep(c, 0.05 + 1e-12, 0.05 - 1e-12, 1), FMI2_OK);
        fmi2FreeInstance(c);
    }
}
