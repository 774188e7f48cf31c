//! Timing of the per-step pipeline for `safehri bench`: medians of `Agent::step` on the
//! paper's scene (full uncertainty, safety on, one human), the robot and person moving.

use crate::agent::{Agent, HumanObservation, Observation};
use crate::config::{Config, HumanModelKind, Strategy};
use crate::dynamics::DoubleIntegrator;
use crate::estimate::network::default_weights;
use crate::human::PotentialFieldHuman;
use crate::nn::{MlpWeights, LAST_HIDDEN};
use crate::sim::episode::{Scene, SceneSettings};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

/// Median nanoseconds of one `Agent::step` with `strategy` over `steps` timed steps.
pub fn step_ns(strategy: Strategy, steps: usize) -> f64 {
    let mut config = Config::default();
    config.explore.strategy = strategy;
    step_ns_with::<2, 4, 8>(&config, None, steps)
}

/// Median nanoseconds of one step of the network-model agent with `strategy`.
pub fn step_ns_mlp(strategy: Strategy, steps: usize) -> f64 {
    let mut config = Config {
        model: HumanModelKind::Mlp,
        ..Config::default()
    };
    config.explore.strategy = strategy;
    let weights = default_weights().expect("the built-in weights are valid");
    step_ns_with::<2, 4, { LAST_HIDDEN + 1 }>(&config, Some(&weights), steps)
}

fn step_ns_with<const D: usize, const N: usize, const P: usize>(
    config: &Config,
    weights: Option<&MlpWeights>,
    steps: usize,
) -> f64 {
    let make = || {
        match weights {
            Some(w) => Agent::<D, N, P>::with_network(config.clone(), w),
            None => Agent::<D, N, P>::new(config.clone()),
        }
        .expect("bench configs are valid")
    };
    let settings = SceneSettings::default();
    let robot = DoubleIntegrator::<D, N>::new(config.dt);
    let human =
        PotentialFieldHuman::<D, N>::new(config.human.clone(), config.dt, settings.human_noise_var);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut times = Vec::with_capacity(steps);
    let episode = 100;
    let mut agent = make();
    let mut scene = Scene::<D, N>::draw(&settings, &mut rng);
    for k in 0..steps {
        if k % episode == 0 {
            agent = make();
            scene = Scene::<D, N>::draw(&settings, &mut rng);
        }
        let humans = [HumanObservation {
            state: scene.human,
            goal: scene.human_goal,
        }];
        let obs = Observation {
            robot: scene.robot,
            robot_goal: scene.robot_goal,
            humans: &humans,
            external_reference: None,
        };
        let t = Instant::now();
        let out = agent
            .step(std::hint::black_box(&obs))
            .expect("valid observation");
        times.push(t.elapsed().as_nanos() as f64);
        scene.human = human.step(&scene.human, &scene.robot, &scene.human_goal, &mut rng);
        scene.robot = robot.step(&scene.robot, &out.u);
    }
    median(&mut times)
}

/// Median of a slice (sorted in place).
pub fn median(x: &mut [f64]) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    x.sort_by(f64::total_cmp);
    let n = x.len();
    if n % 2 == 1 {
        x[n / 2]
    } else {
        0.5 * (x[n / 2 - 1] + x[n / 2])
    }
}
