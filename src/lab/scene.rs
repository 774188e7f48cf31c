//! Scenes of the experiments: where robot and person start and what their goals are.

use nalgebra::SVector;
use rand::Rng;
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

/// A point drawn uniformly in [-world, world]^D.
pub fn uniform_point<const D: usize, R: Rng>(rng: &mut R, world: f64) -> SVector<f64, D> {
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
