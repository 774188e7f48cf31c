//! The exploration objective J(u) (paper eqs. risk_seeking, risk_averse): for a candidate
//! control u(k), the robot state x_R(k+1) it leads to gives each person's regressor
//! varphi(k+1) at their predicted state, and with it Sigma_theta(k+2); J sums the configured
//! objective of that covariance over the people. Sigma_theta(k+1) does not depend on u(k), so
//! its statistics (`NextStep`) are computed once per step, before the search.

use crate::config::{CovNorm, Objective};
use crate::dynamics::DoubleIntegrator;
use crate::estimate::{HumanModel, NextStep};
use nalgebra::SVector;

/// The goal the features see for a person at `x_h`: theirs if known, else where they are (as
/// `HumanObservation::model_goal` does).
fn features_goal<const D: usize, const N: usize>(
    goal: Option<&SVector<f64, D>>,
    x_h: &SVector<f64, N>,
) -> SVector<f64, D> {
    goal.copied()
        .unwrap_or_else(|| x_h.fixed_rows::<D>(0).into_owned())
}

/// The regressors psi_1 .. psi_H of `Objective::PredictiveVariance` for one person, written
/// into `out` (its length is H; returns how many were written): the person's states
/// x_H(k+2), x_H(k+3), ... predicted by their model from x_H(k+1|k), the robot following
/// its risk-neutral feedback (clamped to the control box) from x_R(k). These are the
/// regressors of the predictions Sigma_theta(k+2) will serve; the candidate u(k) changes only
/// the data varphi(k+1) that shapes Sigma_theta(k+2), not where the person is expected to
/// go. The network model's features need the person's history, which cannot be rolled
/// forward: it gets one regressor, varphi(k+1) with the robot on its risk-neutral step.
#[allow(clippy::too_many_arguments)]
pub fn future_regressors<const D: usize, const N: usize, const P: usize>(
    model: &mut HumanModel<D, N, P>,
    predicted: &SVector<f64, N>,
    goal: Option<&SVector<f64, D>>,
    robot: &DoubleIntegrator<D, N>,
    x_r: &SVector<f64, N>,
    robot_goal: &SVector<f64, D>,
    gains: (f64, f64),
    bounds: (&SVector<f64, D>, &SVector<f64, D>),
    out: &mut [SVector<f64, P>],
) -> usize {
    let (lo, hi) = bounds;
    let neutral_step = |x: &SVector<f64, N>| {
        let u = crate::explore::risk_neutral::<D, N>(x, robot_goal, gains.0, gains.1);
        robot.step(
            x,
            &SVector::<f64, D>::from_fn(|i, _| u[i].clamp(lo[i], hi[i])),
        )
    };
    let goal_at = |x_h: &SVector<f64, N>| features_goal(goal, x_h);
    let mut x_r_next = neutral_step(x_r);
    let phi = model.candidate_regressor(predicted, &x_r_next, &goal_at(predicted));
    if !model.rolls_forward() {
        if let Some(first) = out.first_mut() {
            *first = phi;
            return 1;
        }
        return 0;
    }
    let (mut x_h, mut phi) = (*predicted, phi);
    for slot in out.iter_mut() {
        x_h = model.predict(&x_h, &phi);
        x_r_next = neutral_step(&x_r_next);
        phi = model.candidate_regressor(&x_h, &x_r_next, &goal_at(&x_h));
        *slot = phi;
    }
    out.len()
}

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
    /// `Objective::PredictiveVariance`: the regressors of the states the person is predicted
    /// to visit (`future_regressors`); empty for the other objectives.
    pub future: &'a [SVector<f64, P>],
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
        let phi =
            p.model
                .candidate_regressor(p.predicted, x_r_next, &features_goal(p.goal, p.predicted));
        match self.kind {
            Objective::SigmaNorm => p.next.norm_after(&phi, &p.model.params, self.norm),
            Objective::InformationGain => p.next.information_after(&phi, &p.model.params),
            // In the person's units (m^2, (m/s)^2): the network model predicts scaled outputs.
            Objective::PredictiveVariance => {
                let s2 = p.model.out_scale * p.model.out_scale;
                s2 * p
                    .next
                    .variance_reduction_after(&phi, &p.model.params, p.future)
            }
        }
    }
}
