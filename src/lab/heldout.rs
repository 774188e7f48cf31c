//! The held-out set of Section VII-C: 1-step samples of goal-directed rollouts from other
//! initial conditions, on which the model is scored without further adaptation.

// Matrix products take the matrix by reference: by value a fixed-size P x P matrix is copied
// first (26 kB for the network model's P = 33, measured as 45% of an exploring step).
#![allow(clippy::op_ref)]

use crate::config::{Config, HumanParams};
use crate::dynamics::DoubleIntegrator;
use crate::estimate::HumanModel;
use crate::lab::potential_field::PotentialFieldHuman;
use crate::lab::scene::{Scene, SceneSettings};
use nalgebra::SVector;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// 1-step samples (varphi, x_H(k) -> x_H(k+1)) of goal-directed rollouts from other initial
/// conditions, for the held-out error: the model is evaluated without further adaptation.
/// The rollouts are noisy; the targets are the noise-free next states.
#[derive(Clone, Debug, PartialEq)]
pub struct HeldOutSet<const D: usize, const N: usize, const P: usize> {
    /// (varphi(k), x_H(k+1) - x_H(k)).
    pub samples: Vec<(SVector<f64, P>, SVector<f64, N>)>,
}

impl<const D: usize, const N: usize, const P: usize> HeldOutSet<D, N, P> {
    /// `rollouts` rollouts of `steps` steps where the robot runs the risk-neutral controller
    /// without the monitor and the person is the potential field with gains `person`; the
    /// regressors are those of `model` (its features do not change while it adapts: only theta).
    pub fn generate(
        config: &Config,
        person: &HumanParams,
        settings: &SceneSettings,
        rollouts: usize,
        steps: usize,
        seed: u64,
        model: &HumanModel<D, N, P>,
    ) -> Self {
        let robot = DoubleIntegrator::<D, N>::new(config.dt);
        let human =
            PotentialFieldHuman::<D, N>::new(person.clone(), config.dt, settings.human_noise_var);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut samples = Vec::with_capacity(rollouts * steps);
        for _ in 0..rollouts {
            let s = Scene::<D, N>::draw(settings, &mut rng);
            let (mut x_r, mut x_h) = (s.robot, s.human);
            let mut features = model.clone();
            for _ in 0..steps {
                let u = crate::explore::risk_neutral_in_box::<D, N>(
                    &x_r,
                    &s.robot_goal,
                    &config.robot,
                    config.dt,
                );
                let phi = features.regressor(&x_h, &x_r, &s.human_goal);
                // Target: the noise-free next state, so that the error measures the model
                // (the irreducible noise would add the same floor to every strategy).
                samples.push((phi, human.next_mean(&x_h, &x_r, &s.human_goal) - x_h));
                let next = human.step(&x_h, &x_r, &s.human_goal, &mut rng);
                x_r = robot.step(&x_r, &u);
                x_h = next;
            }
        }
        HeldOutSet { samples }
    }

    /// Mean |x_H(k+1) - x_H(k+1|k)| of `model` over the set.
    pub fn error(&self, model: &HumanModel<D, N, P>) -> f64 {
        if self.samples.is_empty() {
            return f64::NAN;
        }
        let sum: f64 = self
            .samples
            .iter()
            .map(|(phi, dx)| (dx - model.out_mean - (&model.theta * phi) * model.out_scale).norm())
            .sum();
        sum / self.samples.len() as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_true_model_has_zero_held_out_error_even_with_noisy_rollouts() {
        let c = Config::default();
        let s = SceneSettings::default();
        assert!(s.human_noise_var > 0.0);
        let mut model = HumanModel::<2, 4, 8>::new(&c.estimator, &c.human, c.dt).unwrap();
        let set = HeldOutSet::generate(&c, &c.human, &s, 2, 50, 1, &model);
        assert_eq!(set.samples.len(), 100);
        assert!(set.error(&model) > 1e-3, "the hold guess is wrong");
        model.theta = PotentialFieldHuman::<2, 4>::new(c.human.clone(), c.dt, 0.0).true_theta();
        assert!(set.error(&model) < 1e-12);
    }
}
