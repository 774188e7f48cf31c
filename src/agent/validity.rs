//! The one rule of what an agent's state may hold: inputs, parameters and statistics within
//! limits that keep every later step finite. Construction applies it to the prior a
//! configuration builds, every step keeps the estimator inside it (the recursion's projection
//! onto the limits), and a restore refuses bytes outside it; so every state the agent saves
//! restores, and every state it restores steps finitely.

use super::HumanTrack;
use crate::error::{Error, Result};
use crate::estimate::HumanModel;

/// Largest magnitude accepted for any input coordinate (m, m/s, m/s^2): far beyond any scene,
/// small enough that every intermediate result stays finite.
pub const INPUT_LIMIT: f64 = 1e6;

/// Largest magnitude of an entry of theta (and of its bias estimate E\[theta_tilde\]) that a
/// caller may set, a prior may start at, a step may reach and a restored state may hold: with
/// inputs within INPUT_LIMIT a feature is at most about 2e12 (the 1/d^2 block, d^2 clamped at
/// 1e-6), so predictions stay below 1e20 and their squares far from overflow.
pub const THETA_LIMIT: f64 = 1e6;

/// Largest magnitude of an entry of Sigma_theta's blocks that a caller may set, a step may
/// reach and a restored state may hold (the default prior is 0.01; the paper's drift reaches
/// 1e6 only after 10^6 unexcited steps): Sigma_H = Phi Sigma_theta Phi^T then stays below 1e40
/// and its norms finite.
pub const SIGMA_THETA_LIMIT: f64 = 1e9;

/// `v` is finite and at most `limit` in magnitude.
pub(super) fn within(v: f64, limit: f64) -> bool {
    v.is_finite() && v.abs() <= limit
}

/// The prior a configuration builds obeys the rule; `field` names the setting that built it
/// (`estimator.initial` for the analytic models, `network.weights` for a network's last layer).
pub(super) fn check_prior<const D: usize, const N: usize, const P: usize>(
    model: &HumanModel<D, N, P>,
    field: &str,
) -> Result<()> {
    model
        .check_values(THETA_LIMIT, SIGMA_THETA_LIMIT)
        .map_err(|e| {
            Error::config(
                field,
                format!("the prior model it gives is outside what the agent can step: {e}"),
            )
        })
}

/// Keeps a model that a step has just updated inside the rule (no allocation): theta and its
/// bias estimate clamped to +-THETA_LIMIT, Sigma_theta scaled back to SIGMA_THETA_LIMIT.
/// Reached only at the limits' scale, far from any scene the model describes.
pub(super) fn keep_within<const D: usize, const N: usize, const P: usize>(
    model: &mut HumanModel<D, N, P>,
) {
    model.project_onto_limits(THETA_LIMIT, SIGMA_THETA_LIMIT);
}

/// A restored model agrees with `fresh` (what its configuration builds) and holds values
/// within the limits.
pub(super) fn check_model<const D: usize, const N: usize, const P: usize>(
    model: &mut HumanModel<D, N, P>,
    fresh: &HumanModel<D, N, P>,
) -> std::result::Result<(), String> {
    model.check_restored(fresh, THETA_LIMIT, SIGMA_THETA_LIMIT)
}

/// A restored track obeys the rule: its model agrees with `fresh` (what its configuration
/// builds) and its values are within the limits; its previous step is one a step records; its
/// residual statistics and report hold values a step produces.
pub(super) fn check_track<const D: usize, const N: usize, const P: usize>(
    t: &mut HumanTrack<D, N, P>,
    fresh: &HumanModel<D, N, P>,
) -> std::result::Result<(), String> {
    check_model(&mut t.model, fresh)?;
    if let Some((phi, x)) = &t.previous {
        t.model.check_previous(phi, x, INPUT_LIMIT)?;
    }
    if !t.residual.is_consistent() {
        return Err("inconsistent residual covariance".into());
    }
    let fin = |v: &[f64]| v.iter().all(|x| x.is_finite());
    let r = &t.report;
    let values_ok = fin(r.predicted.as_slice())
        && fin(r.covariance.as_slice())
        && fin(r.residual_covariance.as_slice())
        && r.prediction_error.is_finite()
        && r.prediction_error >= 0.0
        && r.theta_uncertainty.is_finite()
        && r.lambda_sea.is_finite()
        // Before the first step phi is -inf and the distance +inf.
        && !r.phi.is_nan()
        && !r.distance.is_nan()
        && r.distance >= 0.0;
    if values_ok {
        Ok(())
    } else {
        Err("report holds values no step produces".into())
    }
}
