//! The simulated person of the experiments (the lab's ground truth, not the robot's model): a double integrator driven by the potential field
//! u_H = -K1 (x_H - x_G) + gamma / d^2 K2 (x_H - x_R) (eq. u_H_sim), with optional Gaussian
//! process noise of covariance W = w_var I.

use crate::config::HumanParams;
use crate::dynamics::DoubleIntegrator;
use crate::gaussian::standard_normal;
use crate::human::features::MIN_DIST_SQ;
use crate::human::nominal::nominal_theta;
use nalgebra::{SMatrix, SVector};
use rand::Rng;

/// The potential-field human, the ground truth of the experiments.
#[derive(Clone, Debug, PartialEq)]
pub struct PotentialFieldHuman<const D: usize, const N: usize> {
    /// Gains and influence.
    pub params: HumanParams,
    /// Its own dynamics.
    pub model: DoubleIntegrator<D, N>,
    /// Standard deviation of the per-step process noise on each state entry.
    pub noise_std: f64,
}

impl<const D: usize, const N: usize> PotentialFieldHuman<D, N> {
    /// A person with these gains, stepping every `dt`, with noise variance `w_var`.
    pub fn new(params: HumanParams, dt: f64, w_var: f64) -> Self {
        PotentialFieldHuman {
            params,
            model: DoubleIntegrator::new(dt),
            noise_std: w_var.max(0.0).sqrt(),
        }
    }

    /// The person's control, eq. u_H_sim.
    pub fn control(
        &self,
        x_h: &SVector<f64, N>,
        x_r: &SVector<f64, N>,
        goal: &SVector<f64, D>,
    ) -> SVector<f64, D> {
        let p = &self.params;
        let mut d2 = 0.0;
        for i in 0..D {
            d2 += (x_h[i] - x_r[i]).powi(2);
        }
        let push = p.gamma / d2.max(MIN_DIST_SQ);
        let mut u = SVector::<f64, D>::zeros();
        for i in 0..D {
            u[i] = -p.k1_p * (x_h[i] - goal[i]) - p.k1_v * x_h[D + i]
                + push * (p.k2_p * (x_h[i] - x_r[i]) + p.k2_v * (x_h[D + i] - x_r[D + i]));
        }
        u
    }

    /// Next state without noise.
    pub fn next_mean(
        &self,
        x_h: &SVector<f64, N>,
        x_r: &SVector<f64, N>,
        goal: &SVector<f64, D>,
    ) -> SVector<f64, N> {
        self.model.step(x_h, &self.control(x_h, x_r, goal))
    }

    /// Next state with noise drawn from `rng`.
    pub fn step<R: Rng>(
        &self,
        x_h: &SVector<f64, N>,
        x_r: &SVector<f64, N>,
        goal: &SVector<f64, D>,
        rng: &mut R,
    ) -> SVector<f64, N> {
        let mut x = self.next_mean(x_h, x_r, goal);
        if self.noise_std > 0.0 {
            for v in x.iter_mut() {
                *v += self.noise_std * standard_normal(rng);
            }
        }
        x
    }

    /// The true parameters C of x_H(k+1) = x_H(k) + C varphi (see `features`), N x P.
    pub fn true_theta<const P: usize>(&self) -> SMatrix<f64, N, P> {
        nominal_theta::<D, N, P>(&self.params, self.model.dt)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::human::features::feature_vector;
    use nalgebra::{Vector2, Vector4};

    #[test]
    fn the_simulated_human_is_inside_the_model_class() {
        let h = PotentialFieldHuman::<2, 4>::new(
            HumanParams {
                k2_v: 0.3,
                ..Default::default()
            },
            0.1,
            0.0,
        );
        let theta: SMatrix<f64, 4, 8> = h.true_theta();
        let xh = Vector4::new(1.0, -3.0, 0.4, 0.2);
        let xr = Vector4::new(2.5, -1.0, -1.0, 0.5);
        let g = Vector2::new(7.0, 4.0);
        let phi = feature_vector::<2, 4, 8>(&xh, &xr, &g);
        let model = xh + theta * phi;
        let truth = h.next_mean(&xh, &xr, &g);
        assert!((model - truth).norm() < 1e-14, "{model} vs {truth}");
    }

    #[test]
    fn repulsion_by_hand() {
        let h = PotentialFieldHuman::<2, 4>::new(HumanParams::default(), 0.1, 0.0);
        let xh = Vector4::new(0.0, 0.0, 0.0, 0.0);
        let xr = Vector4::new(2.0, 0.0, 0.0, 0.0);
        let u = h.control(&xh, &xr, &Vector2::zeros());
        // gamma k2_p / d^2 * (-2) = 30 * 0.05 / 4 * -2 = -0.75.
        assert!((u[0] + 0.75).abs() < 1e-12 && u[1].abs() < 1e-15);
    }
}
