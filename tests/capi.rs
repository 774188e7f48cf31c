//! The C ABI from Rust: a forced internal panic is caught and reported, poisons the agent until
//! reset or restore, and the ABI's step is bit-identical to the Rust agent's.
#![cfg(feature = "capi")]

use safehri::agent::{HumanObservation, Observation, PlanarAgent};
use safehri::capi::*;
use safehri::Config;
use std::ffi::CStr;
use std::ptr;

fn last_error() -> String {
    unsafe { CStr::from_ptr(safehri_last_error()) }
        .to_str()
        .unwrap()
        .to_string()
}

fn new_agent() -> *mut SafeHriAgent {
    let mut cfg = ptr::null_mut();
    let mut agent = ptr::null_mut();
    unsafe {
        assert_eq!(
            safehri_config_new_default(&mut cfg),
            SafeHriStatus::SAFEHRI_STATUS_OK
        );
        assert_eq!(
            safehri_agent_new(cfg, &mut agent),
            SafeHriStatus::SAFEHRI_STATUS_OK
        );
        safehri_config_free(cfg);
    }
    agent
}

struct Scene {
    robot: [f64; 4],
    goal: [f64; 2],
    human: [f64; 6],
}

impl Scene {
    fn new() -> Self {
        Scene {
            robot: [-5.0, 0.2, 0.0, 0.0],
            goal: [5.0, 0.0],
            human: [3.0, -2.0, 0.0, 0.7, 3.0, 6.0],
        }
    }

    fn obs(&self) -> SafeHriObservation {
        SafeHriObservation {
            robot: self.robot.as_ptr(),
            robot_len: 4,
            robot_goal: self.goal.as_ptr(),
            robot_goal_len: 2,
            humans: self.human.as_ptr(),
            humans_len: 6,
            external_reference: ptr::null(),
            external_reference_len: 0,
        }
    }

    #[allow(clippy::needless_range_loop)] // the indices mirror the state layout
    fn advance(&mut self, u: &[f64], k: usize) {
        let dt = 0.1;
        for i in 0..2 {
            self.robot[i] += dt * self.robot[2 + i] + 0.5 * dt * dt * u[i];
            self.robot[2 + i] += dt * u[i];
            self.human[i] += dt * self.human[2 + i];
        }
        self.human[2] = 0.2 * (0.3 * k as f64).sin();
    }
}

/// The bytes of an output (NaN-safe, bit-exact comparison).
fn bits(o: &SafeHriOutput) -> Vec<u8> {
    // SAFETY: a SafeHriOutput is plain old data without implicit padding (its `reserved`
    // field fills the gap), so every byte is initialised.
    unsafe {
        std::slice::from_raw_parts(
            (o as *const SafeHriOutput).cast::<u8>(),
            std::mem::size_of::<SafeHriOutput>(),
        )
    }
    .to_vec()
}

fn zero_output() -> SafeHriOutput {
    // SAFETY: SafeHriOutput is plain old data; all-zero bytes are a valid value.
    unsafe { std::mem::zeroed() }
}

#[test]
fn a_forced_panic_is_caught_poisons_the_agent_and_reset_or_restore_heal_it() {
    use SafeHriStatus::*;
    let agent = new_agent();
    let mut scene = Scene::new();
    let mut out = zero_output();
    unsafe {
        for k in 0..5 {
            assert_eq!(
                safehri_agent_step(agent, &scene.obs(), &mut out),
                SAFEHRI_STATUS_OK
            );
            scene.advance(&out.u, k);
        }
        let mut len = 0usize;
        assert_eq!(safehri_agent_state_size(agent, &mut len), SAFEHRI_STATUS_OK);
        let mut saved = vec![0u8; len];
        assert_eq!(
            safehri_agent_save(agent, saved.as_mut_ptr(), len, &mut len),
            SAFEHRI_STATUS_OK
        );

        debug_arm_panic(agent);
        assert_eq!(
            safehri_agent_step(agent, &scene.obs(), &mut out),
            SAFEHRI_STATUS_PANIC
        );
        let msg = last_error();
        assert!(
            msg.contains("safehri_agent_step")
                && msg.contains("panic")
                && msg.contains("test hook"),
            "{msg}"
        );
        // Poisoned: everything but reset, restore and free is refused.
        assert_eq!(
            safehri_agent_step(agent, &scene.obs(), &mut out),
            SAFEHRI_STATUS_WRONG_ORDER
        );
        assert!(last_error().contains("safehri_agent_reset"));
        assert_eq!(
            safehri_agent_state_size(agent, &mut len),
            SAFEHRI_STATUS_WRONG_ORDER
        );
        assert_eq!(
            safehri_agent_save(agent, saved.as_mut_ptr(), saved.len(), &mut len),
            SAFEHRI_STATUS_WRONG_ORDER
        );
        assert_eq!(
            safehri_agent_set_strategy(agent, 0),
            SAFEHRI_STATUS_WRONG_ORDER
        );

        // Restore heals it, and the continuation matches a twin restored from the same bytes.
        assert_eq!(
            safehri_agent_restore(agent, saved.as_ptr(), saved.len()),
            SAFEHRI_STATUS_OK
        );
        let mut twin = ptr::null_mut();
        assert_eq!(
            safehri_agent_new_from_state(saved.as_ptr(), saved.len(), &mut twin),
            SAFEHRI_STATUS_OK
        );
        let mut twin_out = zero_output();
        assert_eq!(
            safehri_agent_step(agent, &scene.obs(), &mut out),
            SAFEHRI_STATUS_OK
        );
        assert_eq!(
            safehri_agent_step(twin, &scene.obs(), &mut twin_out),
            SAFEHRI_STATUS_OK
        );
        assert_eq!(bits(&out), bits(&twin_out));
        assert_eq!(out.steps, 6);

        // Reset heals it too.
        debug_arm_panic(agent);
        assert_eq!(
            safehri_agent_step(agent, &scene.obs(), &mut out),
            SAFEHRI_STATUS_PANIC
        );
        assert_eq!(safehri_agent_reset(agent), SAFEHRI_STATUS_OK);
        assert_eq!(
            safehri_agent_step(agent, &scene.obs(), &mut out),
            SAFEHRI_STATUS_OK
        );
        assert_eq!(out.steps, 1);
        safehri_agent_free(agent);
        safehri_agent_free(twin);
    }
}

#[test]
fn the_abi_step_is_the_rust_agent_step_bit_for_bit() {
    let agent = new_agent();
    let mut rust = PlanarAgent::new(Config::default()).unwrap();
    let mut scene = Scene::new();
    let mut out = zero_output();
    for k in 0..60 {
        let status = unsafe { safehri_agent_step(agent, &scene.obs(), &mut out) };
        assert_eq!(status, SafeHriStatus::SAFEHRI_STATUS_OK);
        let humans = [HumanObservation {
            state: nalgebra::Vector4::from_column_slice(&scene.human[..4]),
            goal: nalgebra::Vector2::from_column_slice(&scene.human[4..]),
        }];
        let r = rust
            .step(&Observation {
                robot: nalgebra::Vector4::from_column_slice(&scene.robot),
                robot_goal: nalgebra::Vector2::from_column_slice(&scene.goal),
                humans: &humans,
                external_reference: None,
            })
            .unwrap();
        assert_eq!(&out.u[..2], r.u.as_slice(), "step {k}");
        assert_eq!(&out.predicted[..4], r.predicted.as_slice());
        assert_eq!(out.covariance[4 + 1], r.covariance[(1, 1)]);
        assert_eq!(out.phi.to_bits(), r.phi.to_bits());
        assert_eq!(out.intervention, r.intervention);
        assert_eq!(out.interventions, r.interventions);
        assert_eq!(out.prediction_error.to_bits(), r.prediction_error.to_bits());
        scene.advance(&out.u, k);
    }
    assert!(
        out.interventions > 0,
        "the scene should make the monitor act"
    );
    unsafe { safehri_agent_free(agent) };
}

#[test]
fn handles_on_several_threads_match_a_sequential_run() {
    fn run(seed: u64) -> Vec<Vec<u8>> {
        let mut cfg = ptr::null_mut();
        let mut agent = ptr::null_mut();
        let mut outs = Vec::new();
        unsafe {
            safehri_config_new_default(&mut cfg);
            assert_eq!(
                safehri_config_set_number(cfg, c"seed".as_ptr(), seed as f64),
                SafeHriStatus::SAFEHRI_STATUS_OK
            );
            safehri_agent_new(cfg, &mut agent);
            safehri_agent_set_strategy(
                agent,
                SafeHriStrategy::SAFEHRI_STRATEGY_RISK_SEEKING as i32,
            );
            let mut scene = Scene::new();
            scene.robot[1] += seed as f64 * 0.1;
            for k in 0..80 {
                let mut out = zero_output();
                assert_eq!(
                    safehri_agent_step(agent, &scene.obs(), &mut out),
                    SafeHriStatus::SAFEHRI_STATUS_OK
                );
                scene.advance(&out.u, k);
                outs.push(bits(&out));
            }
            safehri_agent_free(agent);
            safehri_config_free(cfg);
        }
        outs
    }
    let sequential: Vec<_> = (0..4).map(run).collect();
    let threads: Vec<_> = (0..4).map(|s| std::thread::spawn(move || run(s))).collect();
    for (s, t) in threads.into_iter().enumerate() {
        let got = t.join().unwrap();
        assert!(got == sequential[s], "thread {s} diverged");
    }
    assert!(sequential[0] != sequential[1]);
}
