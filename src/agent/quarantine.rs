//! The guard around a step (the quarantine): what a step changes is saved before it runs, and
//! a step that produced a non-finite value anywhere is undone, so that an `Ok` step has finite
//! outputs and an `Error::Numerical` one leaves the agent exactly as it was. No allocation:
//! the backups live in the agent's scratch.

use super::{Agent, HumanReport, HumanTrack, Observation, StepOutput};
use crate::config::Strategy;
use crate::estimate::model::ModelBackup;
use crate::estimate::ResidualCovariance;
use crate::finite::all_finite;
use nalgebra::SVector;

/// What a step changes in one track, saved before the step so that a step that produced a
/// non-finite value can be undone without allocating.
#[derive(Clone, Debug)]
pub(super) struct TrackBackup<const N: usize, const P: usize> {
    model: ModelBackup<N, P>,
    previous: Option<(SVector<f64, P>, SVector<f64, N>)>,
    residual: ResidualCovariance<N>,
    report: HumanReport<N>,
}

impl<const D: usize, const N: usize, const P: usize> HumanTrack<D, N, P> {
    pub(super) fn backup(&self) -> TrackBackup<N, P> {
        TrackBackup {
            model: self.model.backup(),
            previous: self.previous,
            residual: self.residual.clone(),
            report: self.report,
        }
    }

    pub(super) fn save_into(&self, b: &mut TrackBackup<N, P>) {
        self.model.save_into(&mut b.model);
        b.previous = self.previous;
        b.residual.clone_from(&self.residual);
        b.report = self.report;
    }

    /// Back to the prior `template` (what a slot restarts from): from its backup `prior`
    /// without allocating, or by a copy before the scratch exists.
    pub(super) fn restart(&mut self, prior: Option<&TrackBackup<N, P>>, template: &Self) {
        match prior {
            Some(p) => self.restore(p),
            None => self.clone_from(template),
        }
    }

    pub(super) fn restore(&mut self, b: &TrackBackup<N, P>) {
        self.model.restore(&b.model);
        self.previous = b.previous;
        self.residual.clone_from(&b.residual);
        self.report = b.report;
    }

    /// The first non-finite value of this track's model or report, by name.
    pub(super) fn non_finite(&self) -> Option<&'static str> {
        let r = &self.report;
        if !self.model.is_finite() {
            Some("model (theta or its statistics)")
        } else if !all_finite(r.predicted.as_slice()) {
            Some("predicted")
        } else if !all_finite(r.covariance.as_slice()) {
            Some("covariance")
        } else if !all_finite(r.residual_covariance.as_slice()) {
            Some("residual_covariance")
        } else if !r.prediction_error.is_finite() {
            Some("prediction_error")
        } else if !r.theta_uncertainty.is_finite() {
            Some("theta_uncertainty")
        } else if !(r.phi.is_finite() && r.distance.is_finite() && r.lambda_sea.is_finite()) {
            Some("phi, distance or lambda_sea")
        } else {
            None
        }
    }
}

impl<const D: usize, const N: usize, const P: usize> Agent<D, N, P> {
    /// Saves the crowd model (crowd pooling) into the scratch before a step.
    pub(super) fn save_crowd(&mut self) {
        if let (Some(c), Some((m, r))) = (&self.crowd, &mut self.scratch.crowd_backup) {
            c.model.save_into(m);
            r.clone_from(&c.residual);
        }
    }

    /// Undoes a step's change of the crowd model.
    pub(super) fn restore_crowd(&mut self) {
        if let (Some(c), Some((m, r))) = (&mut self.crowd, &self.scratch.crowd_backup) {
            c.model.restore(m);
            c.residual.clone_from(r);
        }
    }

    /// The first non-finite value of a step's result and the agent's state, by name.
    /// Absent slots hold the prior's report (phi = -inf, distance = +inf) and are not checked;
    /// with nobody present the step's phi and distance are those sentinels too.
    pub(super) fn non_finite(
        &self,
        out: &StepOutput<D, N>,
        obs: &Observation<'_, D, N>,
    ) -> Option<&'static str> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        let exploring = matches!(
            self.config.explore.strategy,
            Strategy::RiskSeeking | Strategy::RiskAverse
        );
        let anyone = obs.humans.iter().any(|h| h.present);
        if let Some(what) = self
            .tracks
            .iter()
            .zip(obs.humans)
            .filter(|(_, h)| h.present)
            .find_map(|(t, _)| t.non_finite())
        {
            Some(what)
        } else if self
            .crowd
            .as_ref()
            .is_some_and(|c| !c.model.is_finite() || !c.residual.is_finite())
        {
            Some("crowd model (theta or its statistics)")
        } else if !finite(out.u.as_slice()) || !finite(out.reference.as_slice()) {
            Some("control (u or reference)")
        } else if anyone
            && !(out.phi.is_finite() && out.distance.is_finite() && out.lambda_sea.is_finite())
        {
            Some("phi, distance or lambda_sea")
        } else if !out.reachable_set.is_finite() {
            Some("reachable_set")
        } else if exploring && !(out.objective.is_finite() && out.objective_neutral.is_finite()) {
            Some("objective")
        } else if anyone && self.config.safety.backstop && !out.backstop_phi.is_finite() {
            Some("backstop_phi")
        } else {
            None
        }
    }
}
