//! The C ABI from Rust: a forced internal panic is caught and reported, poisons the agent until
//! reset or restore, and the ABI's step is bit-identical to the Rust agent's.
#![cfg(feature = "capi")]

use safehri::agent::{HumanObservation, Observation, PlanarAgent, PlanarMlpAgent, StepOutput};
use safehri::capi::*;
use safehri::config::{HumanModelKind, Strategy};
use safehri::Config;
use std::ffi::CStr;
use std::ptr;

fn last_error() -> String {
    unsafe { CStr::from_ptr(safehri_last_error()) }
        .to_str()
        .unwrap()
        .to_string()
}

#[cfg(feature = "test-hooks")]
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

/// Needs the `test-hooks` feature (scripts/test.sh turns it on).
#[cfg(feature = "test-hooks")]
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

/// The whole C output struct an ABI step must produce for a Rust step output, written field
/// by field from the Rust types (not through the crate's own translator): padding entries
/// zero, the covariance row-major 2D x 2D.
fn expected_output(r: &StepOutput<2, 4>) -> SafeHriOutput {
    let mut e = zero_output();
    e.dim = 2;
    e.intervention = r.intervention;
    e.infeasible = r.infeasible;
    e.u[..2].copy_from_slice(r.u.as_slice());
    e.reference[..2].copy_from_slice(r.reference.as_slice());
    e.phi = r.phi;
    e.distance = r.distance;
    e.lambda_sea = r.lambda_sea;
    e.interventions = r.interventions;
    e.steps = r.steps;
    e.predicted[..4].copy_from_slice(r.predicted.as_slice());
    for row in 0..4 {
        for col in 0..4 {
            e.covariance[row * 4 + col] = r.covariance[(row, col)];
        }
    }
    e.prediction_error = r.prediction_error;
    e.theta_uncertainty = r.theta_uncertainty;
    e.reachable_set = r.reachable_set;
    e.objective = r.objective;
    e
}

fn abi_agent(toml: &str, strategy: Strategy) -> *mut SafeHriAgent {
    let text = std::ffi::CString::new(toml).unwrap();
    let mut cfg = ptr::null_mut();
    let mut agent = ptr::null_mut();
    unsafe {
        assert_eq!(
            safehri_config_from_toml(text.as_ptr(), &mut cfg),
            SafeHriStatus::SAFEHRI_STATUS_OK,
            "{}",
            last_error()
        );
        assert_eq!(
            safehri_agent_new(cfg, &mut agent),
            SafeHriStatus::SAFEHRI_STATUS_OK,
            "{}",
            last_error()
        );
        safehri_config_free(cfg);
        assert_eq!(
            safehri_agent_set_strategy(agent, strategy.code()),
            SafeHriStatus::SAFEHRI_STATUS_OK
        );
    }
    agent
}

/// Runs the ABI agent and the Rust agent side by side for 60 steps; every byte of every
/// output must agree. Returns how many steps the monitor intervened and how many had a
/// finite objective (so that the comparison covered those fields with real values).
fn compare_abi_and_rust<const P: usize>(
    agent: *mut SafeHriAgent,
    rust: &mut safehri::agent::Agent<2, 4, P>,
) -> (u64, usize) {
    let mut scene = Scene::new();
    let mut out = zero_output();
    let mut objectives = 0;
    for k in 0..60 {
        let status = unsafe { safehri_agent_step(agent, &scene.obs(), &mut out) };
        assert_eq!(status, SafeHriStatus::SAFEHRI_STATUS_OK, "{}", last_error());
        let humans = [HumanObservation::new(
            nalgebra::Vector4::from_column_slice(&scene.human[..4]),
            nalgebra::Vector2::from_column_slice(&scene.human[4..]),
        )];
        let r = rust
            .step(&Observation {
                robot: nalgebra::Vector4::from_column_slice(&scene.robot),
                robot_goal: nalgebra::Vector2::from_column_slice(&scene.goal),
                humans: &humans,
                external_reference: None,
            })
            .unwrap();
        assert!(
            bits(&out) == bits(&expected_output(&r)),
            "step {k}: ABI {out:?}\nRust {r:?}"
        );
        // The covariance compared is a real one (positive variances), not zeros.
        assert!(
            (0..4).all(|i| r.covariance[(i, i)] > 0.0),
            "{}",
            r.covariance
        );
        objectives += r.objective.is_finite() as usize;
        scene.advance(&out.u, k);
    }
    unsafe { safehri_agent_free(agent) };
    (out.interventions, objectives)
}

#[test]
fn the_abi_step_is_the_rust_agent_step_bit_for_bit() {
    for strategy in [Strategy::RiskNeutral, Strategy::RiskSeeking] {
        let agent = abi_agent("", strategy);
        let mut c = Config::default();
        c.explore.strategy = strategy;
        let mut rust = PlanarAgent::new(c).unwrap();
        let (interventions, objectives) = compare_abi_and_rust(agent, &mut rust);
        assert!(interventions > 0, "the scene should make the monitor act");
        if strategy == Strategy::RiskSeeking {
            assert_eq!(objectives, 60, "the exploring objective is compared");
        }
    }
}

/// The network model through the C ABI (`model = "mlp"`, the built-in weights and a weights
/// file) is the Rust network agent, byte for byte.
#[test]
fn the_abi_network_model_step_is_the_rust_network_agent_step_bit_for_bit() {
    let weights = safehri::estimate::network::default_weights().unwrap();
    let file = std::env::temp_dir().join(format!("safehri-capi-{}.json", std::process::id()));
    std::fs::write(&file, weights.to_json_pretty()).unwrap();
    let mut c = Config {
        model: HumanModelKind::Mlp,
        ..Config::default()
    };
    c.explore.strategy = Strategy::RiskSeeking;
    let from_file = format!(
        "model = \"mlp\"\n[network]\nweights = {:?}\n",
        file.to_str().unwrap()
    );
    for toml in ["model = \"mlp\"\n", from_file.as_str()] {
        let agent = abi_agent(toml, Strategy::RiskSeeking);
        let mut rust = PlanarMlpAgent::with_network(c.clone(), &weights).unwrap();
        let (interventions, objectives) = compare_abi_and_rust(agent, &mut rust);
        assert!(interventions > 0, "{toml}: the monitor acts");
        assert_eq!(objectives, 60, "{toml}");
    }
    // The linear agent on the same scene differs: the comparison can tell the models apart.
    let linear = abi_agent("", Strategy::RiskSeeking);
    let mut scene = Scene::new();
    let mut a = zero_output();
    unsafe { safehri_agent_step(linear, &scene.obs(), &mut a) };
    scene.advance(&a.u, 0);
    unsafe { safehri_agent_step(linear, &scene.obs(), &mut a) };
    let mlp = abi_agent("model = \"mlp\"\n", Strategy::RiskSeeking);
    let mut scene = Scene::new();
    let mut b = zero_output();
    unsafe { safehri_agent_step(mlp, &scene.obs(), &mut b) };
    scene.advance(&b.u, 0);
    unsafe { safehri_agent_step(mlp, &scene.obs(), &mut b) };
    assert!(bits(&a) != bits(&b));
    unsafe {
        safehri_agent_free(linear);
        safehri_agent_free(mlp);
    }
    std::fs::remove_file(&file).unwrap();
}

/// A weights file that is missing or malformed is SAFEHRI_STATUS_WEIGHTS (7), named in the
/// last error; the same configuration with the built-in weights is fine.
#[test]
fn a_bad_weights_file_is_the_weights_status() {
    assert_eq!(SafeHriStatus::SAFEHRI_STATUS_WEIGHTS as i32, 7);
    assert_eq!(safehri::Error::Weights(String::new()).code(), 7);
    let name = unsafe { CStr::from_ptr(safehri_status_name(7)) };
    assert_eq!(name.to_str().unwrap(), "SAFEHRI_STATUS_WEIGHTS");
    let bad = std::env::temp_dir().join(format!("safehri-bad-{}.json", std::process::id()));
    std::fs::write(&bad, "{\"format\": \"safehri-mlp\", \"version\": 7}").unwrap();
    let missing = "/nonexistent/safehri-weights.json";
    for (path, says) in [(bad.to_str().unwrap(), "version"), (missing, "cannot read")] {
        let toml = format!("model = \"mlp\"\n[network]\nweights = {path:?}\n");
        let text = std::ffi::CString::new(toml).unwrap();
        let mut cfg = ptr::null_mut();
        let mut agent = ptr::null_mut();
        unsafe {
            assert_eq!(
                safehri_config_from_toml(text.as_ptr(), &mut cfg),
                SafeHriStatus::SAFEHRI_STATUS_OK
            );
            assert_eq!(
                safehri_agent_new(cfg, &mut agent),
                SafeHriStatus::SAFEHRI_STATUS_WEIGHTS
            );
            assert!(agent.is_null());
            let msg = last_error();
            assert!(
                msg.contains("network.weights") && msg.contains(says),
                "{msg}"
            );
            safehri_config_free(cfg);
        }
    }
    std::fs::remove_file(&bad).unwrap();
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

// ---------------------------------------------------------------------------------------------
// Presence per slot (ABI 4): `safehri_agent_set_present` / `safehri_agent_get_present`.

mod common;

/// An ABI agent guarding `humans` people (risk-neutral, the defaults otherwise).
fn crowd_agent(humans: usize) -> *mut SafeHriAgent {
    abi_agent(&format!("humans = {humans}\n"), Strategy::RiskNeutral)
}

fn obs_of(robot: &[f64; 4], goal: &[f64; 2], people: &[f64]) -> SafeHriObservation {
    SafeHriObservation {
        robot: robot.as_ptr(),
        robot_len: 4,
        robot_goal: goal.as_ptr(),
        robot_goal_len: 2,
        humans: people.as_ptr(),
        humans_len: people.len(),
        external_reference: ptr::null(),
        external_reference_len: 0,
    }
}

fn human_output(agent: *const SafeHriAgent, i: u32) -> SafeHriHumanOutput {
    // SAFETY: SafeHriHumanOutput is plain old data; all-zero bytes are a valid value.
    let mut h: SafeHriHumanOutput = unsafe { std::mem::zeroed() };
    let s = unsafe { safehri_agent_human_output(agent, i, &mut h) };
    assert_eq!(s, SafeHriStatus::SAFEHRI_STATUS_OK, "{}", last_error());
    h
}

fn theta_and_sigma(agent: *const SafeHriAgent, i: usize) -> (Vec<f64>, Vec<f64>) {
    let mut dims = SafeHriDims::default();
    unsafe {
        assert_eq!(
            safehri_agent_dims(agent, &mut dims),
            SafeHriStatus::SAFEHRI_STATUS_OK
        );
        let mut theta = vec![0.0; dims.theta_rows * dims.theta_cols];
        let mut sigma = vec![0.0; dims.sigma_theta_len];
        assert_eq!(
            safehri_agent_get_theta(agent, i, theta.as_mut_ptr(), theta.len()),
            SafeHriStatus::SAFEHRI_STATUS_OK
        );
        assert_eq!(
            safehri_agent_get_sigma_theta(agent, i, sigma.as_mut_ptr(), sigma.len()),
            SafeHriStatus::SAFEHRI_STATUS_OK
        );
        (theta, sigma)
    }
}

fn present(agent: *const SafeHriAgent, i: u32) -> bool {
    let mut p = false;
    let s = unsafe { safehri_agent_get_present(agent, i, &mut p) };
    assert_eq!(s, SafeHriStatus::SAFEHRI_STATUS_OK, "{}", last_error());
    p
}

fn set_present(agent: *mut SafeHriAgent, i: u32, on: bool) {
    let s = unsafe { safehri_agent_set_present(agent, i, on) };
    assert_eq!(s, SafeHriStatus::SAFEHRI_STATUS_OK, "{}", last_error());
}

/// Two slots with the second marked absent and holding NaN: every step is accepted, the
/// whole output is byte for byte a one-person agent's on the same scene, and the absent slot
/// reports phi = -inf, distance = +inf; with nobody present the step's phi is -inf and its
/// distance +inf.
#[test]
fn an_absent_slot_with_nan_inputs_is_skipped_and_reports_the_sentinels() {
    use SafeHriStatus::*;
    let two = crowd_agent(2);
    let one = crowd_agent(1);
    assert!(present(two, 0) && present(two, 1), "slots start present");
    set_present(two, 1, false);
    assert!(present(two, 0) && !present(two, 1));
    let mut scene = Scene::new();
    let (mut a, mut b) = (zero_output(), zero_output());
    for k in 0..60 {
        let mut people = [f64::NAN; 12];
        people[..6].copy_from_slice(&scene.human);
        people[6 + 2] = f64::INFINITY;
        unsafe {
            assert_eq!(
                safehri_agent_step(two, &obs_of(&scene.robot, &scene.goal, &people), &mut a),
                SAFEHRI_STATUS_OK,
                "step {k}: {}",
                last_error()
            );
            assert_eq!(
                safehri_agent_step(one, &scene.obs(), &mut b),
                SAFEHRI_STATUS_OK
            );
        }
        assert!(bits(&a) == bits(&b), "step {k}: {a:?}\n{b:?}");
        let h = human_output(two, 1);
        assert_eq!((h.phi, h.distance), (f64::NEG_INFINITY, f64::INFINITY));
        assert!(human_output(two, 0).distance.is_finite());
        scene.advance(&a.u, k);
    }
    assert!(a.interventions > 0, "the scene makes the monitor act");
    // The absent slot learned nothing.
    let fresh = crowd_agent(2);
    assert!(theta_and_sigma(two, 1) == theta_and_sigma(fresh, 1));
    // Nobody present.
    set_present(two, 0, false);
    let people = [f64::NAN; 12];
    unsafe {
        assert_eq!(
            safehri_agent_step(two, &obs_of(&scene.robot, &scene.goal, &people), &mut a),
            SAFEHRI_STATUS_OK,
            "{}",
            last_error()
        );
        assert_eq!((a.phi, a.distance), (f64::NEG_INFINITY, f64::INFINITY));
        assert!(!a.intervention && !a.infeasible);
        let mut v = 0.0;
        assert_eq!(
            safehri_output_value(two, c"distance".as_ptr(), SAFEHRI_ALL_HUMANS, 0, &mut v),
            SAFEHRI_STATUS_OK
        );
        assert_eq!(v, f64::INFINITY);
        for agent in [two, one, fresh] {
            safehri_agent_free(agent);
        }
    }
}

/// A slot that was absent for a step starts from the prior when it is taken again: its theta
/// and Sigma_theta equal a fresh agent's (and they differed before), while the other slot
/// keeps what it learned.
#[test]
fn taking_a_slot_again_starts_from_the_prior() {
    use SafeHriStatus::*;
    let agent = crowd_agent(2);
    let fresh = crowd_agent(2);
    let mut scene = Scene::new();
    let mut out = zero_output();
    let people = |scene: &Scene, k: usize| {
        let mut p = [0.0; 12];
        p[..6].copy_from_slice(&scene.human);
        // A second person walking up and down in front of the robot.
        p[6..].copy_from_slice(&[1.0, 2.0 - 0.05 * k as f64, 0.1, -0.5, 1.0, -6.0]);
        p
    };
    for k in 0..30 {
        let p = people(&scene, k);
        let s =
            unsafe { safehri_agent_step(agent, &obs_of(&scene.robot, &scene.goal, &p), &mut out) };
        assert_eq!(s, SAFEHRI_STATUS_OK, "{}", last_error());
        scene.advance(&out.u, k);
    }
    let learned_0 = theta_and_sigma(agent, 0);
    assert!(
        theta_and_sigma(agent, 1) != theta_and_sigma(fresh, 1),
        "slot 1 adapted while present"
    );
    // Absent for one step (NaN in its row), then someone else takes it.
    set_present(agent, 1, false);
    let mut p = people(&scene, 30);
    p[6..].fill(f64::NAN);
    let s = unsafe { safehri_agent_step(agent, &obs_of(&scene.robot, &scene.goal, &p), &mut out) };
    assert_eq!(s, SAFEHRI_STATUS_OK, "{}", last_error());
    assert!(theta_and_sigma(agent, 1) == theta_and_sigma(fresh, 1));
    assert!(theta_and_sigma(agent, 0) != learned_0, "slot 0 stepped on");
    set_present(agent, 1, true);
    let mut p = people(&scene, 31);
    p[6..].copy_from_slice(&[-1.0, 3.0, 0.0, -0.4, -1.0, -6.0]);
    let s = unsafe { safehri_agent_step(agent, &obs_of(&scene.robot, &scene.goal, &p), &mut out) };
    assert_eq!(s, SAFEHRI_STATUS_OK, "{}", last_error());
    let h = human_output(agent, 1);
    assert!(h.phi.is_finite() && h.distance.is_finite(), "{h:?}");
    // Its first step back has no previous state to adapt on: still the prior.
    assert!(theta_and_sigma(agent, 1) == theta_and_sigma(fresh, 1));
    // Reset makes every slot present again; presence is not in the saved state.
    set_present(agent, 0, false);
    let mut len = 0usize;
    unsafe {
        assert_eq!(safehri_agent_state_size(agent, &mut len), SAFEHRI_STATUS_OK);
        let mut saved = vec![0u8; len];
        assert_eq!(
            safehri_agent_save(agent, saved.as_mut_ptr(), len, &mut len),
            SAFEHRI_STATUS_OK
        );
        let mut twin = ptr::null_mut();
        assert_eq!(
            safehri_agent_new_from_state(saved.as_ptr(), len, &mut twin),
            SAFEHRI_STATUS_OK
        );
        assert!(present(twin, 0) && present(twin, 1));
        assert_eq!(
            safehri_agent_restore(agent, saved.as_ptr(), len),
            SAFEHRI_STATUS_OK
        );
        assert!(present(agent, 0) && present(agent, 1));
        set_present(agent, 1, false);
        assert_eq!(safehri_agent_reset(agent), SAFEHRI_STATUS_OK);
        assert!(present(agent, 0) && present(agent, 1));
        for a in [agent, fresh, twin] {
            safehri_agent_free(a);
        }
    }
}

/// Bad calls are refused with their status and a message, change nothing, and leave the
/// agent usable: an index out of range, NULL handles and pointers, and a NaN in a slot that
/// is present (named in the message; the agent then steps as a twin that never saw it).
#[test]
fn bad_presence_calls_and_present_nan_are_refused_and_the_agent_stays_usable() {
    use SafeHriStatus::*;
    let agent = crowd_agent(2);
    let twin = crowd_agent(2);
    set_present(agent, 0, false);
    let mut p = false;
    unsafe {
        assert_eq!(
            safehri_agent_set_present(agent, 2, false),
            SAFEHRI_STATUS_INVALID_ARGUMENT
        );
        let msg = last_error();
        assert!(
            msg.contains("safehri_agent_set_present") && msg.contains("person 2 out of range"),
            "{msg}"
        );
        assert_eq!(
            safehri_agent_set_present(agent, u32::MAX, true),
            SAFEHRI_STATUS_INVALID_ARGUMENT
        );
        assert_eq!(
            safehri_agent_get_present(agent, 2, &mut p),
            SAFEHRI_STATUS_INVALID_ARGUMENT
        );
        assert!(last_error().contains("safehri_agent_get_present"));
        assert_eq!(
            safehri_agent_set_present(ptr::null_mut(), 0, true),
            SAFEHRI_STATUS_NULL_POINTER
        );
        assert_eq!(
            safehri_agent_get_present(ptr::null(), 0, &mut p),
            SAFEHRI_STATUS_NULL_POINTER
        );
        assert_eq!(
            safehri_agent_get_present(agent, 0, ptr::null_mut()),
            SAFEHRI_STATUS_NULL_POINTER
        );
    }
    // Nothing changed.
    assert!(!present(agent, 0) && present(agent, 1));
    set_present(agent, 0, true);
    let mut scene = Scene::new();
    let (mut a, mut b) = (zero_output(), zero_output());
    for k in 0..20 {
        let mut people = [0.0; 12];
        people[..6].copy_from_slice(&scene.human);
        people[6..].copy_from_slice(&[0.0, 3.0, 0.0, -0.3, 0.0, -6.0]);
        if k == 10 {
            // A present person's NaN is refused, naming the person.
            let mut bad = people;
            bad[6 + 1] = f64::NAN;
            let s = unsafe {
                safehri_agent_step(agent, &obs_of(&scene.robot, &scene.goal, &bad), &mut a)
            };
            assert_eq!(s, SAFEHRI_STATUS_INVALID_INPUT);
            let msg = last_error();
            assert!(msg.contains("human[1]"), "{msg}");
        }
        unsafe {
            let o = obs_of(&scene.robot, &scene.goal, &people);
            assert_eq!(safehri_agent_step(agent, &o, &mut a), SAFEHRI_STATUS_OK);
            assert_eq!(safehri_agent_step(twin, &o, &mut b), SAFEHRI_STATUS_OK);
        }
        assert!(bits(&a) == bits(&b), "step {k}");
        scene.advance(&a.u, k);
    }
    unsafe {
        safehri_agent_free(agent);
        safehri_agent_free(twin);
    }
}

/// SAFEHRI_MAX_HUMANS is the core's limit (128): that many people construct and step through
/// the ABI, one more is refused naming the limit.
#[test]
fn max_humans_people_step_and_one_more_is_refused() {
    use SafeHriStatus::*;
    assert_eq!(SAFEHRI_MAX_HUMANS, 128);
    assert_eq!(SAFEHRI_MAX_HUMANS, safehri::config::MAX_HUMANS);
    let agent = crowd_agent(SAFEHRI_MAX_HUMANS);
    let mut people = vec![f64::NAN; 6 * SAFEHRI_MAX_HUMANS];
    for k in (0..SAFEHRI_MAX_HUMANS).step_by(2) {
        let x = (k as f64) * 0.3 - 19.0;
        people[6 * k..6 * k + 6].copy_from_slice(&[x, 4.0, 0.0, -0.2, x, -6.0]);
    }
    for k in (1..SAFEHRI_MAX_HUMANS).step_by(2) {
        set_present(agent, k as u32, false);
    }
    let robot = [-5.0, 0.0, 1.0, 0.0];
    let mut out = zero_output();
    for _ in 0..3 {
        let s =
            unsafe { safehri_agent_step(agent, &obs_of(&robot, &[5.0, 0.0], &people), &mut out) };
        assert_eq!(s, SAFEHRI_STATUS_OK, "{}", last_error());
    }
    assert_eq!(human_output(agent, 127).distance, f64::INFINITY);
    assert!(human_output(agent, 126).distance.is_finite());
    unsafe { safehri_agent_free(agent) };
    let mut cfg = ptr::null_mut();
    unsafe {
        assert_eq!(safehri_config_new_default(&mut cfg), SAFEHRI_STATUS_OK);
        assert_eq!(
            safehri_config_set_number(cfg, c"humans".as_ptr(), 129.0),
            SAFEHRI_STATUS_INVALID_CONFIG
        );
        let msg = last_error();
        assert!(msg.contains("humans") && msg.contains("128"), "{msg}");
        safehri_config_free(cfg);
    }
    let text = std::ffi::CString::new("humans = 129\n").unwrap();
    let mut cfg = ptr::null_mut();
    unsafe {
        let s = safehri_config_from_toml(text.as_ptr(), &mut cfg);
        assert_eq!(s, SAFEHRI_STATUS_INVALID_CONFIG);
        assert!(cfg.is_null());
        assert!(last_error().contains("128"), "{}", last_error());
    }
}

/// A step through the ABI with slots marked absent allocates nothing (the handle holds the
/// flags; the counting allocator of tests/common watches this thread), and neither does
/// changing presence.
#[test]
fn steps_with_absent_slots_allocate_nothing() {
    let agent = crowd_agent(3);
    let mut scene = Scene::new();
    let mut out = zero_output();
    let mut people = [f64::NAN; 18];
    // A first step (all present) outside the count: it sets up what stays for the handle.
    people[..6].copy_from_slice(&scene.human);
    people[6..].copy_from_slice(&[0.0, 3.0, 0.0, -0.3, 0.0, -6.0, 4.0, 4.0, 0.0, 0.0, 4.0, 4.0]);
    let s =
        unsafe { safehri_agent_step(agent, &obs_of(&scene.robot, &scene.goal, &people), &mut out) };
    assert_eq!(s, SafeHriStatus::SAFEHRI_STATUS_OK, "{}", last_error());
    people[12..].fill(f64::NAN);
    let before = common::allocations();
    for k in 0..50 {
        set_present(agent, 1, k % 10 < 5);
        set_present(agent, 2, false);
        people[..6].copy_from_slice(&scene.human);
        people[6..12].copy_from_slice(&[0.0, 3.0, 0.0, -0.3, 0.0, -6.0]);
        let s = unsafe {
            safehri_agent_step(agent, &obs_of(&scene.robot, &scene.goal, &people), &mut out)
        };
        assert_eq!(s, SafeHriStatus::SAFEHRI_STATUS_OK);
        scene.advance(&out.u, k);
    }
    assert_eq!(common::allocations() - before, 0);
    assert!(out.steps == 51);
    unsafe { safehri_agent_free(agent) };
}

// ---------------------------------------------------------------------------------------------
// Unknown goals (ABI 5): `safehri_agent_set_goal_known` / `safehri_agent_get_goal_known`.

fn goal_known(agent: *const SafeHriAgent, i: u32) -> bool {
    let mut k = false;
    let s = unsafe { safehri_agent_get_goal_known(agent, i, &mut k) };
    assert_eq!(s, SafeHriStatus::SAFEHRI_STATUS_OK, "{}", last_error());
    k
}

fn set_goal_known(agent: *mut SafeHriAgent, i: u32, on: bool) {
    let s = unsafe { safehri_agent_set_goal_known(agent, i, on) };
    assert_eq!(s, SafeHriStatus::SAFEHRI_STATUS_OK, "{}", last_error());
}

/// Two people, the nominal model as the prior (so that the goal term pulls from the first
/// step on).
const NOMINAL_PAIR: &str = "humans = 2\n[estimator]\ninitial = { scaled = 1.0 }\n";

/// Slot 1's goal marked unknown with NaN in its goal values: every step is accepted and is
/// byte for byte the step of an agent told that person's goal is where the person stands (what
/// "unknown" means in the model), the models learned are the same, and an agent told a goal
/// far away predicts otherwise (so the comparison can tell).
#[test]
fn an_unknown_goal_is_not_read_and_predicts_as_the_goal_at_the_person() {
    use SafeHriStatus::*;
    let unknown = abi_agent(NOMINAL_PAIR, Strategy::RiskNeutral);
    let here = abi_agent(NOMINAL_PAIR, Strategy::RiskNeutral);
    let far = abi_agent(NOMINAL_PAIR, Strategy::RiskNeutral);
    assert!(
        goal_known(unknown, 0) && goal_known(unknown, 1),
        "goals start known"
    );
    set_goal_known(unknown, 1, false);
    assert!(goal_known(unknown, 0) && !goal_known(unknown, 1));
    let mut scene = Scene::new();
    let (mut a, mut b, mut c) = (zero_output(), zero_output(), zero_output());
    let mut differs = 0;
    for k in 0..50 {
        let t = k as f64 * 0.1;
        // Person 2 walks across in front of the robot, slowing down.
        let p2 = [1.5 - 0.4 * t, 3.0 - 0.6 * t, -0.4, -0.6];
        let mut people = [0.0; 12];
        people[..6].copy_from_slice(&scene.human);
        people[6..10].copy_from_slice(&p2);
        let mut with_nan = people;
        with_nan[10] = f64::NAN;
        with_nan[11] = f64::INFINITY;
        let mut at_person = people;
        at_person[10..].copy_from_slice(&p2[..2]);
        let mut far_goal = people;
        far_goal[10..].copy_from_slice(&[-9.0, -9.0]);
        unsafe {
            let o = obs_of(&scene.robot, &scene.goal, &with_nan);
            assert_eq!(
                safehri_agent_step(unknown, &o, &mut a),
                SAFEHRI_STATUS_OK,
                "step {k}: {}",
                last_error()
            );
            let o = obs_of(&scene.robot, &scene.goal, &at_person);
            assert_eq!(safehri_agent_step(here, &o, &mut b), SAFEHRI_STATUS_OK);
            let o = obs_of(&scene.robot, &scene.goal, &far_goal);
            assert_eq!(safehri_agent_step(far, &o, &mut c), SAFEHRI_STATUS_OK);
        }
        assert!(bits(&a) == bits(&b), "step {k}: {a:?}\n{b:?}");
        let (hu, hh, hf) = (
            human_output(unknown, 1),
            human_output(here, 1),
            human_output(far, 1),
        );
        assert_eq!(hu.predicted, hh.predicted, "step {k}");
        assert_eq!(hu.covariance, hh.covariance, "step {k}");
        differs += (hu.predicted != hf.predicted) as usize;
        scene.advance(&a.u, k);
    }
    assert!(
        differs > 40,
        "a far goal pulls the prediction ({differs} of 50 steps)"
    );
    assert!(theta_and_sigma(unknown, 1) == theta_and_sigma(here, 1));
    assert!(theta_and_sigma(unknown, 1) != theta_and_sigma(far, 1));
    // Known again: its NaN goal is refused, naming it; the agent is unchanged and usable.
    set_goal_known(unknown, 1, true);
    let mut people = [0.0; 12];
    people[..6].copy_from_slice(&scene.human);
    people[6..].copy_from_slice(&[0.0, 3.0, 0.0, -0.3, f64::NAN, 0.0]);
    let s =
        unsafe { safehri_agent_step(unknown, &obs_of(&scene.robot, &scene.goal, &people), &mut a) };
    assert_eq!(s, SAFEHRI_STATUS_INVALID_INPUT);
    let msg = last_error();
    assert!(msg.contains("human[1].goal[0]"), "{msg}");
    // An unknown goal does not excuse a NaN in the state.
    set_goal_known(unknown, 1, false);
    people[6 + 1] = f64::NAN;
    let s =
        unsafe { safehri_agent_step(unknown, &obs_of(&scene.robot, &scene.goal, &people), &mut a) };
    assert_eq!(s, SAFEHRI_STATUS_INVALID_INPUT);
    let msg = last_error();
    assert!(msg.contains("human[1].state[1]"), "{msg}");
    assert!(theta_and_sigma(unknown, 1) == theta_and_sigma(here, 1));
    unsafe {
        for agent in [unknown, here, far] {
            safehri_agent_free(agent);
        }
    }
}

/// Bad calls are refused with the presence calls' statuses and change nothing; the flags are
/// the handle's: reset, restore and creation from saved bytes make every goal known, absence
/// and `reset_human` leave them as set, and steps that toggle them allocate nothing.
#[test]
fn bad_goal_known_calls_are_refused_and_the_flags_are_the_handles() {
    use SafeHriStatus::*;
    let agent = abi_agent(NOMINAL_PAIR, Strategy::RiskNeutral);
    let mut k = true;
    unsafe {
        assert_eq!(
            safehri_agent_set_goal_known(agent, 2, false),
            SAFEHRI_STATUS_INVALID_ARGUMENT
        );
        let msg = last_error();
        assert!(
            msg.contains("safehri_agent_set_goal_known") && msg.contains("person 2 out of range"),
            "{msg}"
        );
        assert_eq!(
            safehri_agent_set_goal_known(agent, u32::MAX, false),
            SAFEHRI_STATUS_INVALID_ARGUMENT
        );
        assert_eq!(
            safehri_agent_get_goal_known(agent, 2, &mut k),
            SAFEHRI_STATUS_INVALID_ARGUMENT
        );
        assert!(last_error().contains("safehri_agent_get_goal_known"));
        assert_eq!(
            safehri_agent_set_goal_known(ptr::null_mut(), 0, false),
            SAFEHRI_STATUS_NULL_POINTER
        );
        assert_eq!(
            safehri_agent_get_goal_known(ptr::null(), 0, &mut k),
            SAFEHRI_STATUS_NULL_POINTER
        );
        assert_eq!(
            safehri_agent_get_goal_known(agent, 0, ptr::null_mut()),
            SAFEHRI_STATUS_NULL_POINTER
        );
        assert!(last_error().contains("out"));
    }
    assert!(
        goal_known(agent, 0) && goal_known(agent, 1),
        "nothing changed"
    );
    // The flag is the slot's: absence and reset_human leave it as set.
    set_goal_known(agent, 1, false);
    set_present(agent, 1, false);
    let scene = Scene::new();
    let mut out = zero_output();
    let mut people = [f64::NAN; 12];
    people[..6].copy_from_slice(&scene.human);
    let step = |agent, people: &[f64; 12], out: &mut SafeHriOutput| unsafe {
        safehri_agent_step(agent, &obs_of(&scene.robot, &scene.goal, people), out)
    };
    assert_eq!(
        step(agent, &people, &mut out),
        SAFEHRI_STATUS_OK,
        "{}",
        last_error()
    );
    assert_eq!(
        unsafe { safehri_agent_reset_human(agent, 1) },
        SAFEHRI_STATUS_OK
    );
    assert!(!goal_known(agent, 1));
    set_present(agent, 1, true);
    people[6..10].copy_from_slice(&[0.0, 3.0, 0.0, -0.3]);
    assert_eq!(
        step(agent, &people, &mut out),
        SAFEHRI_STATUS_OK,
        "{}",
        last_error()
    );
    // Toggling the flags and stepping allocate nothing.
    let before = common::allocations();
    for k in 0..20 {
        set_goal_known(agent, 0, k % 4 < 2);
        people[4..6].copy_from_slice(if k % 4 < 2 {
            &scene.human[4..6]
        } else {
            &[f64::NAN, f64::NAN]
        });
        assert_eq!(step(agent, &people, &mut out), SAFEHRI_STATUS_OK, "{k}");
    }
    assert_eq!(common::allocations() - before, 0);
    // Not in the saved state; reset, restore and creation from bytes make every goal known.
    set_goal_known(agent, 0, false);
    let mut len = 0usize;
    unsafe {
        assert_eq!(safehri_agent_state_size(agent, &mut len), SAFEHRI_STATUS_OK);
        let mut saved = vec![0u8; len];
        assert_eq!(
            safehri_agent_save(agent, saved.as_mut_ptr(), len, &mut len),
            SAFEHRI_STATUS_OK
        );
        let mut twin = ptr::null_mut();
        assert_eq!(
            safehri_agent_new_from_state(saved.as_ptr(), len, &mut twin),
            SAFEHRI_STATUS_OK
        );
        assert!(goal_known(twin, 0) && goal_known(twin, 1));
        assert_eq!(
            safehri_agent_restore(agent, saved.as_ptr(), len),
            SAFEHRI_STATUS_OK
        );
        assert!(goal_known(agent, 0) && goal_known(agent, 1));
        set_goal_known(agent, 1, false);
        assert_eq!(safehri_agent_reset(agent), SAFEHRI_STATUS_OK);
        assert!(goal_known(agent, 0) && goal_known(agent, 1));
        safehri_agent_free(agent);
        safehri_agent_free(twin);
    }
}
