//! The exploration objective J(u) (paper eqs. risk_seeking, risk_averse): for a candidate
//! control u(k), the robot state x_R(k+1) it leads to gives each person's regressor
//! varphi(k+1) at their predicted state, and with it Sigma_theta(k+2); J sums the configured
//! objective of that covariance over the people. Sigma_theta(k+1) does not depend on u(k), so
//! its statistics (`NextStep`) are computed once per step, before the search.

use crate::config::{CovNorm, Objective};
use crate::dynamics::DoubleIntegrator;
use crate::estimate::{HumanModel, NextStep};
use nalgebra::SVector;

/// One person as the objective sees them at step k.
pub struct PersonAhead<'a, const D: usize, const N: usize, const P: usize> {
    /// Their model (mutable: a network model evaluates its layers into its own buffers).
    pub model: &'a mut HumanModel<D, N, P>,
    /// Sigma_theta(k+1)'s statistics.
    pub next: &'a NextStep<P>,
    /// x_H(k+1|k).
    pub predicted: &'a SVector<f64, N>,
    /// Their goal, if known (unknown: the features see it where the person is predicted to
    /// be, as `HumanObservation::model_goal` does).
    pub goal: Option<&'a SVector<f64, D>>,
}

/// Evaluates J(u) of one step: what the objective needs besides the people.
#[derive(Clone, Copy, Debug)]
pub struct ObjectiveEvaluator<const D: usize, const N: usize> {
    /// Which objective.
    pub kind: Objective,
    /// The matrix norm of `Objective::SigmaNorm`.
    pub norm: CovNorm,
    /// The robot's dynamics.
    pub robot: DoubleIntegrator<D, N>,
    /// x_R(k).
    pub x_r: SVector<f64, N>,
}

impl<const D: usize, const N: usize> ObjectiveEvaluator<D, N> {
    /// x_R(k+1) under the candidate `u`.
    pub fn robot_next(&self, u: &SVector<f64, D>) -> SVector<f64, N> {
        self.robot.step(&self.x_r, u)
    }

    /// One person's term of J for the robot state `x_r_next` a candidate leads to.
    pub fn person<const P: usize>(
        &self,
        x_r_next: &SVector<f64, N>,
        p: PersonAhead<'_, D, N, P>,
    ) -> f64 {
        let goal = match p.goal {
            Some(g) => *g,
            None => p.predicted.fixed_rows::<D>(0).into_owned(),
        };
        let phi = p.model.candidate_regressor(p.predicted, x_r_next, &goal);
        match self.kind {
            Objective::SigmaNorm => p.next.norm_after(&phi, &p.model.params, self.norm),
            Objective::InformationGain => p.next.information_after(&phi, &p.model.params),
        }
    }
}
