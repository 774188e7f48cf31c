//! One episode: the agent drives a double-integrator robot among one simulated human whose
//! goal switches when reached; every step is logged for the metrics and figures.

use crate::agent::{Agent, HumanObservation, Observation};
use crate::dynamics::DoubleIntegrator;
use crate::error::Result;
use crate::human::PotentialFieldHuman;
use crate::sim::metrics::HeldOutSet;
use nalgebra::SVector;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// How scenes are drawn.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneSettings {
    /// Positions and goals are drawn uniformly in [-world, world]^D.
    pub world: f64,
    /// A goal within this distance is reached and redrawn.
    pub goal_radius: f64,
    /// Robot and human start at least this far apart (inside the safe set).
    pub min_start_distance: f64,
    /// Variance of the simulated human's process noise per state entry (W of the truth).
    pub human_noise_var: f64,
}

impl Default for SceneSettings {
    fn default() -> Self {
        SceneSettings {
            world: 10.0,
            goal_radius: 0.5,
            min_start_distance: 5.0,
            human_noise_var: 1e-4,
        }
    }
}

/// Initial condition of an episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scene<const D: usize, const N: usize> {
    /// x_R(0).
    pub robot: SVector<f64, N>,
    /// x_H(0).
    pub human: SVector<f64, N>,
    /// x_G^R(0).
    pub robot_goal: SVector<f64, D>,
    /// x_G(0).
    pub human_goal: SVector<f64, D>,
}

fn uniform_point<const D: usize, R: Rng>(rng: &mut R, world: f64) -> SVector<f64, D> {
    SVector::from_fn(|_, _| rng.random_range(-world..=world))
}

impl<const D: usize, const N: usize> Scene<D, N> {
    /// Draws a scene (both agents at rest, far enough apart) from `rng`.
    pub fn draw<R: Rng>(s: &SceneSettings, rng: &mut R) -> Self {
        let place =
            |p: SVector<f64, D>| SVector::<f64, N>::from_fn(|i, _| if i < D { p[i] } else { 0.0 });
        loop {
            let robot = place(uniform_point::<D, _>(rng, s.world));
            let human = place(uniform_point::<D, _>(rng, s.world));
            let robot_goal = uniform_point(rng, s.world);
            let human_goal = uniform_point(rng, s.world);
            if (robot.fixed_rows::<D>(0) - human.fixed_rows::<D>(0)).norm() >= s.min_start_distance
            {
                return Scene {
                    robot,
                    human,
                    robot_goal,
                    human_goal,
                };
            }
        }
    }
}

/// Everything an episode produced, per step k = 0..steps.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EpisodeLog {
    /// |x_H(k+1) - x_H(k+1|k)|.
    pub runtime_error: Vec<f64>,
    /// Mean 1-step error of the model after step k on the held-out set.
    pub heldout_error: Vec<f64>,
    /// Cumulative interventions after step k.
    pub interventions: Vec<u64>,
    /// Distance between robot and human at the state after step k.
    pub distance: Vec<f64>,
    /// Reachable-set size at step k.
    pub reachable_set: Vec<f64>,
    /// phi at step k.
    pub phi: Vec<f64>,
    /// Steps where the monitor had no feasible control.
    pub infeasible_steps: u64,
    /// Robot positions, k = 0..=steps.
    pub robot_path: Vec<[f64; 3]>,
    /// Human positions, k = 0..=steps.
    pub human_path: Vec<[f64; 3]>,
    /// Goal switches of the human.
    pub human_goal_switches: u64,
}

fn pos3<const N: usize>(x: &SVector<f64, N>, d: usize) -> [f64; 3] {
    let mut p = [0.0; 3];
    p[..d].copy_from_slice(&x.as_slice()[..d]);
    p
}

/// Runs `steps` steps of `agent` against the potential-field human with its
/// `config().human` as the truth, from `scene`, with scene randomness (noise, new goals) from
/// `seed`.
pub fn run_episode<const D: usize, const N: usize, const P: usize>(
    mut agent: Agent<D, N, P>,
    scene: &Scene<D, N>,
    settings: &SceneSettings,
    steps: usize,
    seed: u64,
    heldout: Option<&HeldOutSet<D, N, P>>,
) -> Result<EpisodeLog> {
    let config = agent.config().clone();
    let robot_model = DoubleIntegrator::<D, N>::new(config.dt);
    let human =
        PotentialFieldHuman::<D, N>::new(config.human.clone(), config.dt, settings.human_noise_var);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut x_r, mut x_h) = (scene.robot, scene.human);
    let (mut g_r, mut g_h) = (scene.robot_goal, scene.human_goal);
    let mut log = EpisodeLog::default();
    log.robot_path.push(pos3(&x_r, D));
    log.human_path.push(pos3(&x_h, D));
    for _ in 0..steps {
        let humans = [HumanObservation {
            state: x_h,
            goal: g_h,
        }];
        let obs = Observation {
            robot: x_r,
            robot_goal: g_r,
            humans: &humans,
            external_reference: None,
        };
        let out = agent.step(&obs)?;
        let next_h = human.step(&x_h, &x_r, &g_h, &mut rng);
        x_r = robot_model.step(&x_r, &out.u);
        x_h = next_h;
        log.runtime_error.push((x_h - out.predicted).norm());
        log.interventions.push(out.interventions);
        log.reachable_set.push(out.reachable_set);
        log.phi.push(out.phi);
        log.infeasible_steps += out.infeasible as u64;
        let d = (x_r.fixed_rows::<D>(0) - x_h.fixed_rows::<D>(0)).norm();
        log.distance.push(d);
        if let (Some(set), Some(model)) = (heldout, agent.model(0)) {
            log.heldout_error.push(set.error(model));
        }
        log.robot_path.push(pos3(&x_r, D));
        log.human_path.push(pos3(&x_h, D));
        if (x_h.fixed_rows::<D>(0) - g_h).norm() < settings.goal_radius {
            g_h = uniform_point(&mut rng, settings.world);
            log.human_goal_switches += 1;
        }
        if (x_r.fixed_rows::<D>(0) - g_r).norm() < settings.goal_radius {
            g_r = uniform_point(&mut rng, settings.world);
        }
    }
    Ok(log)
}
