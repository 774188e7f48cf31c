//! One episode: the agent drives a double-integrator robot among one simulated human whose
//! goal switches when reached; every step is logged for the metrics and figures.

use crate::agent::{Agent, HumanObservation, Observation};
use crate::config::HumanParams;
use crate::dynamics::DoubleIntegrator;
use crate::error::Result;
use crate::lab::heldout::HeldOutSet;
use crate::lab::potential_field::PotentialFieldHuman;
use crate::lab::scene::{uniform_point, Scene, SceneSettings};
use nalgebra::SVector;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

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
    /// The robot's goals in order (the first, then each drawn when one was reached).
    pub robot_goals: Vec<[f64; 3]>,
    /// The human's goals in order.
    pub human_goals: Vec<[f64; 3]>,
}

fn pos3<const N: usize>(x: &SVector<f64, N>, d: usize) -> [f64; 3] {
    let mut p = [0.0; 3];
    p[..d].copy_from_slice(&x.as_slice()[..d]);
    p
}

/// Runs `steps` steps of `agent` against the potential-field person with gains `person` (the
/// simulator's truth, not the robot's nominal model `config().human`), from `scene`, with
/// scene randomness (noise, new goals) from `seed`.
pub fn run_episode<const D: usize, const N: usize, const P: usize>(
    mut agent: Agent<D, N, P>,
    person: &HumanParams,
    scene: &Scene<D, N>,
    settings: &SceneSettings,
    steps: usize,
    seed: u64,
    heldout: Option<&HeldOutSet<D, N, P>>,
) -> Result<EpisodeLog> {
    let config = agent.config().clone();
    let robot_model = DoubleIntegrator::<D, N>::new(config.dt);
    let human =
        PotentialFieldHuman::<D, N>::new(person.clone(), config.dt, settings.human_noise_var);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut x_r, mut x_h) = (scene.robot, scene.human);
    let (mut g_r, mut g_h) = (scene.robot_goal, scene.human_goal);
    let mut log = EpisodeLog::default();
    log.robot_path.push(pos3(&x_r, D));
    log.human_path.push(pos3(&x_h, D));
    log.robot_goals.push(pos3(&g_r, D));
    log.human_goals.push(pos3(&g_h, D));
    for _ in 0..steps {
        let humans = [HumanObservation::new(x_h, g_h)];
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
            log.human_goals.push(pos3(&g_h, D));
        }
        if (x_r.fixed_rows::<D>(0) - g_r).norm() < settings.goal_radius {
            g_r = uniform_point(&mut rng, settings.world);
            log.robot_goals.push(pos3(&g_r, D));
        }
    }
    Ok(log)
}
