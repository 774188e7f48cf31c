//! One control period (paper Sections III to VI): adapt each human model, predict, choose
//! the reference, filter it through the monitor; inputs are checked first and the result by
//! the quarantine, so a failed step changes nothing.

use super::validity::{keep_within, INPUT_LIMIT};
use super::{Agent, Observation, StepOutput};
use crate::config::{Neutral, Objective, Strategy, MAX_HORIZON};
use crate::dynamics::DoubleIntegrator;
use crate::error::{Error, Result};
use crate::estimate::plausible::bound_prediction_covariance;
use crate::explore::detour::Detour;
use crate::explore::objective::{
    candidate_map, future_regressors, risk_neutral_path, ObjectiveEvaluator, PersonAhead,
};
use crate::explore::{optimize, risk_neutral};
use crate::safety::monitor::{HumanBelief, SafetyMonitor};
use crate::safety::reachable::reachable_set_size;
use nalgebra::SVector;

/// Checks every entry is finite and within +-INPUT_LIMIT; `what` names the input (built only on
/// error: no allocation).
fn check_finite<const R: usize>(what: impl Fn() -> String, v: &SVector<f64, R>) -> Result<()> {
    for (i, x) in v.iter().enumerate() {
        if !x.is_finite() {
            return Err(Error::input(
                format!("{}[{i}]", what()),
                format!("must be finite, got {x}"),
            ));
        }
        if x.abs() > INPUT_LIMIT {
            return Err(Error::input(
                format!("{}[{i}]", what()),
                format!("must be within +-{INPUT_LIMIT:e}, got {x}"),
            ));
        }
    }
    Ok(())
}

impl<const D: usize, const N: usize, const P: usize> Agent<D, N, P> {
    fn validate(&self, obs: &Observation<'_, D, N>) -> Result<()> {
        check_finite(|| "robot".into(), &obs.robot)?;
        check_finite(|| "robot_goal".into(), &obs.robot_goal)?;
        if obs.humans.len() != self.tracks.len() {
            return Err(Error::input(
                "humans",
                format!(
                    "expected {} humans, got {}",
                    self.tracks.len(),
                    obs.humans.len()
                ),
            ));
        }
        // An absent slot's state and goal are not read: whatever they hold is fine.
        for (i, h) in obs.humans.iter().enumerate().filter(|(_, h)| h.present) {
            check_finite(|| format!("human[{i}].state"), &h.state)?;
            if let Some(goal) = &h.goal {
                check_finite(|| format!("human[{i}].goal"), goal)?;
            }
        }
        match (self.config.explore.strategy, obs.external_reference) {
            (Strategy::External, None) => Err(Error::input(
                "u_ref",
                "the external strategy needs a reference every step",
            )),
            (Strategy::External, Some(r)) => check_finite(|| "u_ref".into(), &r),
            _ => Ok(()),
        }
    }

    /// One control period: observe, adapt, predict, choose the reference, filter. On error
    /// nothing has changed: bad inputs are refused before anything runs, and a step that
    /// produced a non-finite value anywhere (`Error::Numerical`) is undone, so an `Ok` step
    /// has finite outputs (except the documented sentinels: the objectives are NaN when not
    /// exploring, `backstop_phi` is -inf when the backstop is off).
    pub fn step(&mut self, obs: &Observation<'_, D, N>) -> Result<StepOutput<D, N>> {
        self.validate(obs)?;
        for (track, b) in self.tracks.iter().zip(self.scratch.backups.iter_mut()) {
            track.save_into(b);
        }
        self.save_crowd();
        let calibration = self.calibration;
        let rng = self.rng.clone();
        let out = self.advance(obs);
        match self.non_finite(&out, obs) {
            None => {
                // Saturating: a restored counter may sit at the top of its range.
                self.steps = self.steps.saturating_add(1);
                if out.intervention {
                    self.interventions = self.interventions.saturating_add(1);
                }
                Ok(StepOutput {
                    interventions: self.interventions,
                    steps: self.steps,
                    ..out
                })
            }
            Some(what) => {
                for (track, b) in self.tracks.iter_mut().zip(&self.scratch.backups) {
                    track.restore(b);
                }
                self.restore_crowd();
                self.calibration = calibration;
                self.rng = rng;
                Err(Error::Numerical(format!(
                    "the step produced a non-finite {what}; the agent is as before the step \
                     (settings or parameters beyond what the model can represent)"
                )))
            }
        }
    }

    /// The step's computation; `step` checks it and counts it.
    pub(super) fn advance(&mut self, obs: &Observation<'_, D, N>) -> StepOutput<D, N> {
        let cfg = &self.config;
        let norm = cfg.explore.norm;
        let robot = DoubleIntegrator::<D, N>::new(cfg.dt);
        // 1-2: adapt with (varphi(k-1), x_H(k-1) -> x_H(k)), then predict. Beliefs are packed:
        // belief j is slot `slots[j]`, present people only.
        let est = &cfg.estimator;
        let (template, prior) = (&*self.template, self.scratch.prior.as_ref());
        let calibration = &mut self.calibration;
        // With crowd pooling everyone's model is the crowd's; otherwise each person's own.
        let mut crowd = self.crowd.as_deref_mut();
        // 1: adapt, everyone first (a crowd model then predicts everyone with all of this
        // step's data).
        for (track, h) in self.tracks.iter_mut().zip(obs.humans) {
            if !h.present {
                // The slot forgets its person (once: a track never stepped is the prior).
                if track.previous.is_some() {
                    track.restart(prior, template);
                }
                continue;
            }
            if let Some((_, x_prev)) = &track.previous {
                if est.jump_distance > 0.0
                    && (h.state.fixed_rows::<D>(0) - x_prev.fixed_rows::<D>(0)).norm()
                        > est.jump_distance
                {
                    // A tracker's identity swap: someone else is in this slot now.
                    track.restart(prior, template);
                }
            }
            track.report.prediction_error = 0.0;
            let Some((phi_prev, x_prev)) = track.previous else {
                continue;
            };
            if est.coverage > 0.0 {
                // Was x_H(k) within the 3-sigma ellipse of the Sigma_H that predicted it?
                let r = (h.state - track.report.predicted)
                    .fixed_rows::<D>(0)
                    .into_owned();
                let sigma = track
                    .report
                    .covariance
                    .fixed_view::<D, D>(0, 0)
                    .into_owned();
                calibration.update(&r, &sigma, est.coverage);
            }
            let (model, residuals) = match crowd.as_deref_mut() {
                Some(c) => (&mut c.model, &mut c.residual),
                None => (&mut track.model, &mut track.residual),
            };
            let residual = model.update(&phi_prev, &x_prev, &h.state);
            keep_within(model);
            track.report.prediction_error = residual.norm();
            if est.residual_window > 0.0 {
                residuals.update(&residual, est.residual_window);
            }
        }
        // 2: predict. Beliefs are packed: belief j is slot `slots[j]`, present people only.
        let kappa2 = calibration.kappa().powi(2);
        let mut present = 0;
        for (k, (track, h)) in self.tracks.iter_mut().zip(obs.humans).enumerate() {
            if !h.present {
                continue;
            }
            let (model, residuals) = match crowd.as_deref_mut() {
                Some(c) => (&mut c.model, &c.residual),
                None => (&mut track.model, &track.residual),
            };
            let phi = model.regressor(&h.state, &obs.robot, &h.model_goal());
            let predicted = model.predict(&h.state, &phi);
            let mut covariance = model.prediction_covariance(&phi);
            let residual = residuals.covariance();
            let theta_uncertainty = model.theta_uncertainty(norm);
            if est.bound_prediction {
                covariance = bound_prediction_covariance(
                    &covariance,
                    &h.state,
                    &predicted,
                    cfg.dt,
                    cfg.human.a_max,
                );
            }
            let mut belief_residual = residual;
            if est.coverage > 0.0 {
                // Calibrated: the residuals are in Sigma_H, scaled so that its 3-sigma
                // ellipse holds the next position as often as `coverage` says (after the
                // a_max bound, which limits what the model claims, not what was observed).
                covariance = (covariance + residual) * kappa2;
                belief_residual = nalgebra::SMatrix::zeros();
            }
            track.report.predicted = predicted;
            track.report.covariance = covariance;
            track.report.residual_covariance = residual;
            track.report.theta_uncertainty = theta_uncertainty;
            track.previous = Some((phi, h.state));
            self.scratch.features[k] = phi;
            self.scratch.slots[present] = k;
            self.scratch.beliefs[present] = HumanBelief {
                state: h.state,
                predicted,
                covariance,
                residual: belief_residual,
                w: est.w_var,
            };
            present += 1;
        }
        // 3: reference.
        let monitor = SafetyMonitor::<D, N>::from_config(cfg);
        let (lo, hi) = monitor.control_box(&obs.robot);
        let neutral = match cfg.explore.neutral {
            Neutral::Feedback => {
                risk_neutral::<D, N>(&obs.robot, &obs.robot_goal, cfg.robot.k_p, cfg.robot.k_v)
            }
            Neutral::Detour => {
                Detour::from_config(cfg)
                    .choose(
                        &obs.robot,
                        &obs.robot_goal,
                        &self.scratch.beliefs[..present],
                    )
                    .u
            }
        };
        let strategy = cfg.explore.strategy;
        let (reference, objective, objective_neutral) = match strategy {
            Strategy::RiskNeutral => (neutral, f64::NAN, f64::NAN),
            Strategy::External => (
                obs.external_reference.unwrap_or(neutral),
                f64::NAN,
                f64::NAN,
            ),
            Strategy::RiskSeeking | Strategy::RiskAverse => {
                // Sigma_theta(k+1) does not depend on u(k); Sigma_theta(k+2) does, through
                // varphi(k+1) at the predicted human state and the robot state u(k) leads to.
                // The search's anchor: its first candidate, where the candidates' map is
                // anchored (the network model's fast path).
                let anchor = SVector::<f64, D>::from_fn(|i, _| neutral[i].clamp(lo[i], hi[i]));
                let x_r_anchor = robot.step(&obs.robot, &anchor);
                for &k in &self.scratch.slots[..present] {
                    let track = &mut self.tracks[k];
                    let model = match crowd.as_deref_mut() {
                        Some(c) => &mut c.model,
                        None => &mut track.model,
                    };
                    let next = &mut self.scratch.next_cov[k];
                    next.set_after(&model.cov, &self.scratch.features[k], &model.params);
                    if let Some(products) = self.scratch.candidates.get_mut(k) {
                        match candidate_map(
                            model,
                            &track.report.predicted,
                            obs.humans[k].goal.as_ref(),
                            &x_r_anchor,
                        ) {
                            Some(map) => products.build(next, &map, &model.params),
                            None => products.clear(),
                        }
                    }
                }
                if cfg.explore.objective == Objective::PredictiveVariance {
                    // Where the robot and each person are expected to go does not depend on
                    // u(k): once per step, not per candidate.
                    let horizon = cfg.explore.horizon;
                    let mut path = [SVector::<f64, N>::zeros(); MAX_HORIZON + 1];
                    let path = &mut path[..=horizon];
                    risk_neutral_path(
                        &robot,
                        &obs.robot,
                        &obs.robot_goal,
                        (cfg.robot.k_p, cfg.robot.k_v),
                        (&lo, &hi),
                        path,
                    );
                    for i in 0..present {
                        let k = self.scratch.slots[i];
                        let track = &mut self.tracks[k];
                        let model = match crowd.as_deref_mut() {
                            Some(c) => &mut c.model,
                            None => &mut track.model,
                        };
                        let mut psi = [SVector::<f64, P>::zeros(); MAX_HORIZON];
                        let written = future_regressors(
                            model,
                            &track.report.predicted,
                            obs.humans[k].goal.as_ref(),
                            path,
                            &mut psi[..horizon],
                        );
                        let (next, future, len) = self.scratch.future_mut(k);
                        for (point, psi) in future.iter_mut().zip(&psi[..written]) {
                            *point = next.evaluation_point(psi);
                        }
                        *len = written;
                    }
                }
                let evaluator = ObjectiveEvaluator {
                    kind: cfg.explore.objective,
                    norm,
                    robot,
                    x_r: obs.robot,
                };
                let tracks = &mut self.tracks;
                let scratch = &self.scratch;
                let objective = |u: &SVector<f64, D>| {
                    let x_r_next = evaluator.robot_next(u);
                    let mut j = 0.0;
                    for (k, (track, h)) in tracks.iter_mut().zip(obs.humans).enumerate() {
                        if !h.present {
                            continue;
                        }
                        // With crowd pooling each person's term is the crowd model's after
                        // that person's data alone.
                        let model = match crowd.as_deref_mut() {
                            Some(c) => &mut c.model,
                            None => &mut track.model,
                        };
                        j += evaluator.person(
                            &x_r_next,
                            PersonAhead {
                                model,
                                next: &scratch.next_cov[k],
                                // Slot k's prediction (the beliefs are packed by presence).
                                predicted: &track.report.predicted,
                                goal: h.goal.as_ref(),
                                future: scratch.future_of(k),
                                candidates: scratch.candidates.get(k),
                            },
                        );
                    }
                    j
                };
                let maximize = strategy == Strategy::RiskSeeking;
                let radius = if cfg.explore.goal_aware {
                    let clamped = SVector::<f64, D>::from_fn(|i, _| neutral[i].clamp(lo[i], hi[i]));
                    cfg.explore.trust * clamped.norm()
                } else {
                    f64::INFINITY
                };
                let e = optimize(
                    &cfg.explore,
                    &mut self.rng,
                    maximize,
                    &lo,
                    &hi,
                    &neutral,
                    radius,
                    objective,
                );
                (e.u, e.objective, e.objective_anchor)
            }
        };
        // 4: safety, against the people present.
        let rows = present * monitor.rows_per_human();
        let report = monitor.filter(
            &reference,
            &obs.robot,
            &self.scratch.beliefs[..present],
            &mut self.scratch.evals[..present],
            &mut self.scratch.halfspaces[..rows],
        );
        for (&k, e) in self.scratch.slots[..present]
            .iter()
            .zip(&self.scratch.evals)
        {
            let r = &mut self.tracks[k].report;
            r.phi = e.phi;
            r.distance = e.d;
            r.lambda_sea = e.lambda_sea;
        }
        let reachable = reachable_set_size(
            self.volume_factor,
            cfg.robot.u_max,
            &self.scratch.halfspaces[..present],
        );
        let h0 = &self.tracks[0].report;
        StepOutput {
            u: report.u,
            reference,
            phi: report.phi,
            distance: report.distance,
            lambda_sea: report.lambda_sea,
            intervention: report.intervention,
            infeasible: report.infeasible,
            // Counted by `step` once the result is known to be finite.
            interventions: self.interventions,
            steps: self.steps,
            predicted: h0.predicted,
            covariance: h0.covariance,
            prediction_error: h0.prediction_error,
            theta_uncertainty: h0.theta_uncertainty,
            reachable_set: reachable,
            objective,
            objective_neutral,
            backstop_phi: report.backstop_phi,
        }
    }
}
