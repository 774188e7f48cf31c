//! Metrics of Section VII-C: the held-out set and its error, and summary statistics.

use crate::config::Config;
use crate::dynamics::DoubleIntegrator;
use crate::estimate::LinearHumanModel;
use crate::human::PotentialFieldHuman;
use crate::sim::episode::{Scene, SceneSettings};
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
    /// without the monitor and the person is the potential field of `config.human`; the
    /// regressors are those of `model` (its features do not change while it adapts: only theta).
    pub fn generate(
        config: &Config,
        settings: &SceneSettings,
        rollouts: usize,
        steps: usize,
        seed: u64,
        model: &LinearHumanModel<D, N, P>,
    ) -> Self {
        let robot = DoubleIntegrator::<D, N>::new(config.dt);
        let human = PotentialFieldHuman::<D, N>::new(
            config.human.clone(),
            config.dt,
            settings.human_noise_var,
        );
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut samples = Vec::with_capacity(rollouts * steps);
        for _ in 0..rollouts {
            let s = Scene::<D, N>::draw(settings, &mut rng);
            let (mut x_r, mut x_h) = (s.robot, s.human);
            let mut features = model.clone();
            for _ in 0..steps {
                let u = crate::explore::risk_neutral::<D, N>(
                    &x_r,
                    &s.robot_goal,
                    config.robot.k_p,
                    config.robot.k_v,
                );
                let (lo, hi) = crate::dynamics::control_box::<D, N>(
                    &x_r,
                    config.dt,
                    config.robot.u_max,
                    config.robot.v_max,
                );
                let u = SVector::<f64, D>::from_fn(|i, _| u[i].clamp(lo[i], hi[i]));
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
    pub fn error(&self, model: &LinearHumanModel<D, N, P>) -> f64 {
        if self.samples.is_empty() {
            return f64::NAN;
        }
        let sum: f64 = self
            .samples
            .iter()
            .map(|(phi, dx)| (dx - model.out_mean - model.theta * phi * model.out_scale).norm())
            .sum();
        sum / self.samples.len() as f64
    }
}

/// Mean of a slice (NaN when empty).
pub fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    x.iter().sum::<f64>() / x.len() as f64
}

/// Sample standard deviation (0 for fewer than two values).
pub fn sd(x: &[f64]) -> f64 {
    if x.len() < 2 {
        return 0.0;
    }
    let m = mean(x);
    (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (x.len() - 1) as f64).sqrt()
}

/// Standard error of the mean.
pub fn se(x: &[f64]) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    sd(x) / (x.len() as f64).sqrt()
}

/// Per-step mean and standard error across episodes of equally long series.
pub fn per_step(series: &[Vec<f64>]) -> (Vec<f64>, Vec<f64>) {
    let len = series.iter().map(|s| s.len()).min().unwrap_or(0);
    let mut m = Vec::with_capacity(len);
    let mut e = Vec::with_capacity(len);
    for k in 0..len {
        let col: Vec<f64> = series.iter().map(|s| s[k]).collect();
        m.push(mean(&col));
        e.push(se(&col));
    }
    (m, e)
}

/// How far the person would move at the next step because of a robot at rest at `robot`,
/// the person at rest at the origin with its goal there: |x_H(k+1) - x_H(k+1 | no robot)|.
pub fn influence(config: &Config, robot: [f64; 2]) -> f64 {
    let human = PotentialFieldHuman::<2, 4>::new(config.human.clone(), config.dt, 0.0);
    let xh = SVector::<f64, 4>::zeros();
    let xr = SVector::<f64, 4>::new(robot[0], robot[1], 0.0, 0.0);
    let mut no_robot = config.human.clone();
    no_robot.gamma = 0.0;
    let free = PotentialFieldHuman::<2, 4>::new(no_robot, config.dt, 0.0);
    let g = SVector::<f64, 2>::zeros();
    (human.next_mean(&xh, &xr, &g) - free.next_mean(&xh, &xr, &g)).norm()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statistics_by_hand() {
        let x = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(mean(&x), 2.5);
        assert!((sd(&x) - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert!((se(&x) - (5.0f64 / 3.0).sqrt() / 2.0).abs() < 1e-15);
        let (m, e) = per_step(&[vec![1.0, 2.0], vec![3.0, 2.0]]);
        assert_eq!(m, vec![2.0, 2.0]);
        assert!((e[0] - 1.0).abs() < 1e-15 && e[1] == 0.0);
    }

    #[test]
    fn the_true_model_has_zero_held_out_error_even_with_noisy_rollouts() {
        let c = Config::default();
        let s = SceneSettings::default();
        assert!(s.human_noise_var > 0.0);
        let mut model = LinearHumanModel::<2, 4, 8>::new(&c.estimator, &c.human, c.dt).unwrap();
        let set = HeldOutSet::generate(&c, &s, 2, 50, 1, &model);
        assert_eq!(set.samples.len(), 100);
        assert!(set.error(&model) > 1e-3, "the hold guess is wrong");
        model.theta = PotentialFieldHuman::<2, 4>::new(c.human.clone(), c.dt, 0.0).true_theta();
        assert!(set.error(&model) < 1e-12);
    }

    #[test]
    fn influence_by_hand() {
        let c = Config::default();
        // Robot 2 m away on x: acceleration gamma k2_p / d = 0.75 m/s^2 away from the robot;
        // state change [dt^2/2; dt] * 0.75 on the x axis.
        let v = influence(&c, [2.0, 0.0]);
        let expect = 0.75 * ((0.5 * 0.01f64).powi(2) + 0.01).sqrt();
        assert!((v - expect).abs() < 1e-12, "{v} vs {expect}");
    }
}
