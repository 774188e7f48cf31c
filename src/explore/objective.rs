//! The exploration objective J(u) (paper eqs. risk_seeking, risk_averse): for a candidate
//! control u(k), the robot state x_R(k+1) it leads to gives each person's regressor
//! varphi(k+1) at their predicted state, and with it Sigma_theta(k+2); J sums the configured
//! objective of that covariance over the people. Sigma_theta(k+1) does not depend on u(k), so
//! its statistics (`NextStep`) are computed once per step, before the search.

use crate::config::{CovNorm, Objective};
use crate::dynamics::DoubleIntegrator;
use crate::estimate::{AffineCandidates, CandidateMap, EvaluationPoint, HumanModel, NextStep};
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

/// The robot's states x_R(k+1) .. x_R(k+1+H) under its risk-neutral feedback from x_R(k),
/// each control clamped to the box [lo, hi] of this step: where `future_regressors` puts the
/// robot. The same for every person, so computed once per step; `out` holds H + 1 states.
#[allow(clippy::too_many_arguments)]
pub fn risk_neutral_path<const D: usize, const N: usize>(
    robot: &DoubleIntegrator<D, N>,
    x_r: &SVector<f64, N>,
    robot_goal: &SVector<f64, D>,
    gains: (f64, f64),
    bounds: (&SVector<f64, D>, &SVector<f64, D>),
    out: &mut [SVector<f64, N>],
) {
    let (lo, hi) = bounds;
    let mut x = *x_r;
    for slot in out.iter_mut() {
        let u = crate::explore::risk_neutral::<D, N>(&x, robot_goal, gains.0, gains.1);
        x = robot.step(
            &x,
            &SVector::<f64, D>::from_fn(|i, _| u[i].clamp(lo[i], hi[i])),
        );
        *slot = x;
    }
}

/// The regressors psi_1 .. psi_H of `Objective::PredictiveVariance` for one person, written
/// into `out` (its length is H; returns how many were written): the person's states
/// x_H(k+2), x_H(k+3), ... predicted by their model from x_H(k+1|k), the robot at
/// `robot_path` (x_R(k+1) .. x_R(k+1+H), `risk_neutral_path`). These are the regressors of
/// the predictions Sigma_theta(k+2) will serve; the candidate u(k) changes only the data
/// varphi(k+1) that shapes Sigma_theta(k+2), not where the person is expected to go. The
/// network model's features need the person's history, which cannot be rolled forward: it
/// gets one regressor, varphi(k+1) with the robot at x_R(k+1).
pub fn future_regressors<const D: usize, const N: usize, const P: usize>(
    model: &mut HumanModel<D, N, P>,
    predicted: &SVector<f64, N>,
    goal: Option<&SVector<f64, D>>,
    robot_path: &[SVector<f64, N>],
    out: &mut [SVector<f64, P>],
) -> usize {
    let Some((first, ahead)) = robot_path.split_first() else {
        return 0;
    };
    let mut phi = model.candidate_regressor(predicted, first, &features_goal(goal, predicted));
    if !model.rolls_forward() {
        return match out.first_mut() {
            Some(slot) => {
                *slot = phi;
                1
            }
            None => 0,
        };
    }
    let mut x_h = *predicted;
    let mut written = 0;
    for (slot, x_r) in out.iter_mut().zip(ahead) {
        x_h = model.predict(&x_h, &phi);
        phi = model.candidate_regressor(&x_h, x_r, &features_goal(goal, &x_h));
        *slot = phi;
        written += 1;
    }
    written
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
    /// to visit (`future_regressors`, made `next.evaluation_point`s); empty for the other
    /// objectives.
    pub future: &'a [EvaluationPoint<P>],
    /// The products of the candidates' affine map (the network model's fast path,
    /// `estimate::candidates`), when built this step.
    pub candidates: Option<&'a AffineCandidates<N, P>>,
}

/// The map of a step's candidate regressors for one person (`HumanModel::candidate_map`),
/// anchored at the robot's next state `x_r_next` (the search's anchor), with the goal the
/// features see.
pub fn candidate_map<const D: usize, const N: usize, const P: usize>(
    model: &mut HumanModel<D, N, P>,
    predicted: &SVector<f64, N>,
    goal: Option<&SVector<f64, D>>,
    x_r_next: &SVector<f64, N>,
) -> Option<CandidateMap<N, P>> {
    model.candidate_map(predicted, x_r_next, &features_goal(goal, predicted))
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
        let goal = features_goal(p.goal, p.predicted);
        // In the person's units (m^2, (m/s)^2): the network model predicts scaled outputs.
        let s2 = p.model.out_scale * p.model.out_scale;
        if let Some(map) = p.candidates.filter(|m| m.is_live()) {
            // The network model's fast path: the candidate's products from the map.
            let (phi, offset) = p
                .model
                .candidate_regressor_on_map(p.predicted, x_r_next, &goal);
            let params = &p.model.params;
            let c = map.products(p.next, &phi, offset);
            return match self.kind {
                Objective::SigmaNorm if self.norm == CovNorm::Frobenius => {
                    p.next.frobenius_after_expanded(&c, map.sums(), params)
                }
                Objective::SigmaNorm => p.next.norm_after(&phi, params, self.norm),
                Objective::InformationGain => p.next.information_after_products(&c, params),
                Objective::PredictiveVariance => {
                    s2 * p.next.variance_reduction_products(&c, params, p.future)
                }
            };
        }
        let phi = p.model.candidate_regressor(p.predicted, x_r_next, &goal);
        let params = &p.model.params;
        match self.kind {
            Objective::SigmaNorm => p.next.norm_after(&phi, params, self.norm),
            Objective::InformationGain => p.next.information_after(&phi, params),
            Objective::PredictiveVariance => {
                s2 * p.next.variance_reduction_after(&phi, params, p.future)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;
    use crate::human::features::feature_vector;
    use nalgebra::{Vector2, Vector4};

    /// The evaluation regressors are the analytic features along the model's own predicted
    /// path, the robot at the risk-neutral path's states; without a goal the features see the
    /// person's predicted position.
    #[test]
    fn future_regressors_follow_the_models_predicted_path() {
        let c = Config::default();
        let mut model = HumanModel::<2, 4, 8>::new(&c.estimator, &c.human, c.dt).expect("valid");
        let robot = DoubleIntegrator::<2, 4>::new(c.dt);
        let x_r = Vector4::new(-3.0, 0.5, 0.4, 0.0);
        let robot_goal = Vector2::new(4.0, 2.0);
        let (lo, hi) = (Vector2::from_element(-2.0), Vector2::from_element(2.0));
        let mut path = [Vector4::zeros(); 4];
        risk_neutral_path(
            &robot,
            &x_r,
            &robot_goal,
            (c.robot.k_p, c.robot.k_v),
            (&lo, &hi),
            &mut path,
        );
        let mut x = x_r;
        for p in &path {
            let u = crate::explore::risk_neutral::<2, 4>(&x, &robot_goal, c.robot.k_p, c.robot.k_v);
            x = robot.step(&x, &u.map(|v| v.clamp(-2.0, 2.0)));
            assert_eq!(*p, x);
        }
        let predicted = Vector4::new(1.0, -0.5, 0.3, 0.2);
        for goal in [Some(Vector2::new(5.0, 5.0)), None] {
            let mut out = [SVector::<f64, 8>::zeros(); 3];
            let n = future_regressors(&mut model, &predicted, goal.as_ref(), &path, &mut out);
            assert_eq!(n, 3);
            let at = |x_h: &Vector4<f64>, x_r: &Vector4<f64>| {
                let g = goal.unwrap_or_else(|| x_h.fixed_rows::<2>(0).into_owned());
                feature_vector::<2, 4, 8>(x_h, x_r, &g)
            };
            let (mut x_h, mut phi) = (predicted, at(&predicted, &path[0]));
            for (j, psi) in out.iter().enumerate() {
                x_h = model.predict(&x_h, &phi);
                phi = at(&x_h, &path[j + 1]);
                assert_eq!(*psi, phi, "psi_{}", j + 1);
            }
        }
    }
}
