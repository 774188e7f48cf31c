//! The risk-neutral step timed through the C ABI for `safehri bench` (`step_ns_capi`). It
//! lives in the command line, above both the lab and the C ABI, because the lab never reaches
//! into the front ends' glue (`tests/layers.rs`).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use safehri::capi::{
    safehri_agent_free, safehri_agent_new, safehri_agent_step, safehri_config_free,
    safehri_config_new_default, SafeHriAgent, SafeHriObservation, SafeHriOutput, SafeHriStatus,
};
use safehri::config::Config;
use safehri::dynamics::DoubleIntegrator;
use safehri::lab::bench::median;
use safehri::lab::{PotentialFieldHuman, Scene, SceneSettings};
use std::time::Instant;

/// Median nanoseconds of one risk-neutral step through the C ABI (`safehri_agent_step`,
/// called through a function pointer as a C caller would), on the same scenes as
/// `safehri::lab::bench::step_ns`.
pub fn step_ns_capi(steps: usize) -> f64 {
    type StepFn = unsafe extern "C" fn(
        *mut SafeHriAgent,
        *const SafeHriObservation,
        *mut SafeHriOutput,
    ) -> SafeHriStatus;
    let step: StepFn = std::hint::black_box(safehri_agent_step);
    let config = Config::default();
    let mut handle = std::ptr::null_mut();
    // SAFETY: `handle` is a valid out-pointer.
    let s = unsafe { safehri_config_new_default(&mut handle) };
    assert_eq!(s, SafeHriStatus::SAFEHRI_STATUS_OK);
    let new_agent = || {
        let mut a = std::ptr::null_mut();
        // SAFETY: `handle` is a live config and `a` a valid out-pointer.
        let s = unsafe { safehri_agent_new(handle, &mut a) };
        assert_eq!(
            s,
            SafeHriStatus::SAFEHRI_STATUS_OK,
            "default config is valid"
        );
        a
    };
    let settings = SceneSettings::default();
    let robot = DoubleIntegrator::<2, 4>::new(config.dt);
    let human =
        PotentialFieldHuman::<2, 4>::new(config.human.clone(), config.dt, settings.human_noise_var);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut times = Vec::with_capacity(steps);
    let episode = 100;
    let mut agent = new_agent();
    let mut scene = Scene::<2, 4>::draw(&settings, &mut rng);
    // SAFETY: SafeHriOutput is plain old data.
    let mut out: SafeHriOutput = unsafe { std::mem::zeroed() };
    for k in 0..steps {
        if k % episode == 0 {
            // SAFETY: `agent` is live and not used afterwards.
            unsafe { safehri_agent_free(agent) };
            agent = new_agent();
            scene = Scene::<2, 4>::draw(&settings, &mut rng);
        }
        let human_flat = [
            scene.human[0],
            scene.human[1],
            scene.human[2],
            scene.human[3],
            scene.human_goal[0],
            scene.human_goal[1],
        ];
        let obs = SafeHriObservation {
            robot: scene.robot.as_ptr(),
            robot_len: 4,
            robot_goal: scene.robot_goal.as_ptr(),
            robot_goal_len: 2,
            humans: human_flat.as_ptr(),
            humans_len: 6,
            external_reference: std::ptr::null(),
            external_reference_len: 0,
        };
        let t = Instant::now();
        // SAFETY: every pointer is live for the call.
        let s = unsafe { step(agent, std::hint::black_box(&obs), &mut out) };
        times.push(t.elapsed().as_nanos() as f64);
        assert_eq!(s, SafeHriStatus::SAFEHRI_STATUS_OK, "valid observation");
        let u = safehri::nalgebra::Vector2::new(out.u[0], out.u[1]);
        scene.human = human.step(&scene.human, &scene.robot, &scene.human_goal, &mut rng);
        scene.robot = robot.step(&scene.robot, &u);
    }
    // SAFETY: `agent` and `handle` are live and not used afterwards.
    unsafe {
        safehri_agent_free(agent);
        safehri_config_free(handle);
    }
    median(&mut times)
}
