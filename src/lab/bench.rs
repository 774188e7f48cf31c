//! Timing of the per-step pipeline for `safehri bench`: medians of `Agent::step` on the
//! paper's scene (full uncertainty, safety on, one human), the robot and person moving.

use crate::agent::{Agent, HumanObservation, Observation, StepOutput};
use crate::config::{Config, HumanModelKind, Objective, Strategy};
use crate::dynamics::DoubleIntegrator;
use crate::estimate::network::default_weights;
use crate::lab::potential_field::PotentialFieldHuman;
use crate::lab::scene::{Scene, SceneSettings};
use crate::nn::{MlpWeights, LAST_HIDDEN};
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

/// Median nanoseconds of one risk-seeking step with `objective`, of the linear model's agent
/// or (`network`) the network model's.
pub fn step_ns_objective(objective: Objective, network: bool, steps: usize) -> f64 {
    let mut config = Config::default();
    config.explore.strategy = Strategy::RiskSeeking;
    config.explore.objective = objective;
    if network {
        config.model = HumanModelKind::Mlp;
        let weights = default_weights().expect("the built-in weights are valid");
        step_ns_with::<2, 4, { LAST_HIDDEN + 1 }>(&config, Some(&weights), steps)
    } else {
        step_ns_with::<2, 4, 8>(&config, None, steps)
    }
}

fn step_ns_with<const D: usize, const N: usize, const P: usize>(
    config: &Config,
    weights: Option<&MlpWeights>,
    steps: usize,
) -> f64 {
    let mut times = Vec::with_capacity(steps);
    bench_scene::<D, N, P>(config, weights, steps, |_, ns| times.push(ns));
    median(&mut times)
}

/// The bench's scene: `steps` steps of the agent of `config` (and `weights`) with one
/// potential-field person, a new agent and scene every 100 steps (seeded); `on_step` sees
/// every step's output and its wall time in nanoseconds.
fn bench_scene<const D: usize, const N: usize, const P: usize>(
    config: &Config,
    weights: Option<&MlpWeights>,
    steps: usize,
    mut on_step: impl FnMut(&StepOutput<D, N>, f64),
) {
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
    let episode = 100;
    let mut agent = make();
    let mut scene = Scene::<D, N>::draw(&settings, &mut rng);
    for k in 0..steps {
        if k % episode == 0 {
            agent = make();
            scene = Scene::<D, N>::draw(&settings, &mut rng);
        }
        let humans = [HumanObservation::new(scene.human, scene.human_goal)];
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
        on_step(&out, t.elapsed().as_nanos() as f64);
        scene.human = human.step(&scene.human, &scene.robot, &scene.human_goal, &mut rng);
        scene.robot = robot.step(&scene.robot, &out.u);
    }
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

/// Median nanoseconds of one step of a planar agent guarding `humans` people who walk across
/// the robot's path (the people of the suite's `erratic` kind, placed around the robot so
/// that several are near it at once), with `strategy`, safety on.
pub fn step_ns_humans(humans: usize, strategy: Strategy, steps: usize) -> f64 {
    use crate::lab::people::{Person, PersonKind};
    let mut config = Config {
        humans,
        ..Config::default()
    };
    config.explore.strategy = strategy;
    let dt = config.dt;
    let robot = DoubleIntegrator::<2, 4>::new(dt);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut times = Vec::with_capacity(steps);
    let episode = 200;
    let mut agent = Agent::<2, 4, 8>::new(config.clone()).expect("bench configs are valid");
    let mut people: Vec<Person<2, 4>> = Vec::new();
    let mut states = Vec::new();
    let mut goals = Vec::new();
    let mut x_r = nalgebra::Vector4::zeros();
    let robot_goal = nalgebra::Vector2::new(8.0, 0.0);
    let mut obs =
        vec![HumanObservation::new(nalgebra::Vector4::zeros(), nalgebra::Vector2::zeros()); humans];
    for k in 0..steps {
        if k % episode == 0 {
            agent = Agent::<2, 4, 8>::new(config.clone()).expect("bench configs are valid");
            x_r = nalgebra::Vector4::new(-8.0, 0.0, 0.0, 0.0);
            people = (0..humans)
                .map(|_| Person::new(PersonKind::Erratic, &config.human, dt))
                .collect();
            // On a ring of radius 6 around the robot's path, walking across it.
            states = (0..humans)
                .map(|i| {
                    let a = std::f64::consts::TAU * i as f64 / humans as f64;
                    nalgebra::Vector4::new(6.0 * a.cos(), 6.0 * a.sin(), 0.0, 0.0)
                })
                .collect();
            goals = states
                .iter()
                .map(|s| nalgebra::Vector2::new(-s[0], -s[1]))
                .collect();
        }
        for i in 0..humans {
            obs[i] = HumanObservation::new(states[i], goals[i]);
        }
        let o = Observation {
            robot: x_r,
            robot_goal,
            humans: &obs,
            external_reference: None,
        };
        let t = Instant::now();
        let out = agent
            .step(std::hint::black_box(&o))
            .expect("valid observation");
        times.push(t.elapsed().as_nanos() as f64);
        for i in 0..humans {
            states[i] = people[i].step(&states[i], &x_r, &goals[i], &mut rng).1;
        }
        x_r = robot.step(&x_r, &out.u);
    }
    median(&mut times)
}

/// Median and largest nanoseconds of one exploring (risk-seeking) step of `config` (any
/// dimension and model), its people on a ring around the robot walking across its path, so
/// that several are near it at once. For the compute budget (`budget`).
pub fn step_ns_config(config: &Config, steps: usize) -> (f64, f64) {
    use crate::any_agent::{AnyAgent, FlatInput};
    let mut config = config.clone();
    config.explore.strategy = Strategy::RiskSeeking;
    let (d, n) = (config.dim, config.humans);
    let mut agent = AnyAgent::new(config.clone()).expect("bench configs are valid");
    let mut robot = vec![0.0; 2 * d];
    robot[0] = -6.0;
    let goal = {
        let mut g = vec![0.0; d];
        g[0] = 6.0;
        g
    };
    let mut times = Vec::with_capacity(steps);
    for k in 0..steps {
        let t = k as f64 * config.dt;
        let mut humans = Vec::with_capacity(n * 3 * d);
        for p in 0..n {
            let a = std::f64::consts::TAU * p as f64 / n as f64 + 0.3 * t;
            let mut s = vec![0.0; 3 * d];
            s[0] = 5.0 * a.cos();
            s[1] = 5.0 * a.sin();
            s[d] = -1.5 * a.sin();
            s[d + 1] = 1.5 * a.cos();
            s[2 * d] = -s[0];
            s[2 * d + 1] = -s[1];
            humans.extend(s);
        }
        let input = FlatInput {
            present: &[],
            goal_known: &[],
            robot: &robot,
            robot_goal: &goal,
            humans: &humans,
            external_reference: None,
        };
        let start = Instant::now();
        let out = agent
            .step(std::hint::black_box(&input))
            .expect("valid observation");
        times.push(start.elapsed().as_nanos() as f64);
        for i in 0..d {
            robot[d + i] = (robot[d + i] + out.u[i] * config.dt).clamp(-2.0, 2.0);
            robot[i] += robot[d + i] * config.dt;
        }
    }
    let max = times.iter().copied().fold(0.0, f64::max);
    (median(&mut times), max)
}

/// The allowed configuration with the largest predicted step for a model and dimension: the
/// most refine rounds and samples, then the largest grid and the most people the budget
/// takes.
pub fn largest_allowed(model: HumanModelKind, dim: usize) -> Config {
    let mut best: Option<(f64, Config)> = None;
    for humans in 1..=crate::config::MAX_HUMANS {
        for grid in 2..=21 {
            let mut c = Config {
                dim,
                humans,
                model,
                ..Config::default()
            };
            c.explore.grid = grid;
            c.explore.samples = 256;
            c.explore.refine = 16;
            if c.validate().is_err() {
                continue;
            }
            let ns = c.step_shape().predicted_ns();
            if !matches!(&best, Some((b, _)) if *b >= ns) {
                best = Some((ns, c));
            }
        }
    }
    best.expect("the defaults are allowed").1
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every bit a step reports (the control, the reference, the prediction and its
    /// covariance, phi, the uncertainty) over `steps` steps of the bench's scene.
    fn bits_of_run<const P: usize>(
        config: &Config,
        weights: Option<&MlpWeights>,
        steps: usize,
    ) -> Vec<u64> {
        let mut bits = Vec::new();
        bench_scene::<2, 4, P>(config, weights, steps, |out, _| {
            let values = out.u.iter().chain(&out.reference).chain(&out.predicted);
            bits.extend(values.chain(out.covariance.iter()).map(|x| x.to_bits()));
            bits.extend([out.phi, out.theta_uncertainty, out.lambda_sea].map(f64::to_bits));
        });
        bits
    }

    /// The kernels' wide clones (`crate::wide`) change no bit of a run: exploring agents with
    /// each objective, the network model's and the linear one's, with and without them (on a
    /// CPU without AVX2 both runs are portable and this compares nothing new). The runs explore:
    /// the risk-seeking reference differs from the risk-neutral one, so the candidates' search
    /// and every kernel under it decided the controls.
    #[test]
    fn runs_with_the_wide_kernels_have_the_portable_bits() {
        let weights = default_weights().unwrap();
        for objective in [
            Objective::SigmaNorm,
            Objective::InformationGain,
            Objective::PredictiveVariance,
        ] {
            let mut config = Config::default();
            config.explore.strategy = Strategy::RiskSeeking;
            config.explore.objective = objective;
            let linear = bits_of_run::<8>(&config, None, 200);
            let portable =
                crate::wide::tests::portable_only(|| bits_of_run::<8>(&config, None, 200));
            assert_eq!(linear, portable, "linear model, {objective:?}");
            config.model = HumanModelKind::Mlp;
            let network = bits_of_run::<{ LAST_HIDDEN + 1 }>(&config, Some(&weights), 200);
            let portable = crate::wide::tests::portable_only(|| {
                bits_of_run::<{ LAST_HIDDEN + 1 }>(&config, Some(&weights), 200)
            });
            assert_eq!(network, portable, "network model, {objective:?}");
            config.explore.strategy = Strategy::RiskNeutral;
            let neutral = bits_of_run::<{ LAST_HIDDEN + 1 }>(&config, Some(&weights), 200);
            assert_ne!(network, neutral, "the run explored ({objective:?})");
        }
    }
}
