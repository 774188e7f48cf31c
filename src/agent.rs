//! Agent: the per-step pipeline every front end calls (paper Sections III to VI):
//! 1. adapt each human model with the regressor of the previous step and the state it led to;
//! 2. predict x_H(k+1|k) and Sigma_H(k+1);
//! 3. choose the reference (risk-neutral, risk-seeking, risk-averse or external);
//! 4. project it onto the safe controls (SafetyMonitor).
//!
//! No I/O and, with one human, no allocation per step; the whole state saves to bytes.

use crate::config::{Config, HumanModelKind, Objective, Strategy};
use crate::dynamics::DoubleIntegrator;
use crate::error::{Error, Result};
use crate::estimate::model::ModelBackup;
use crate::estimate::network::default_weights;
use crate::estimate::plausible::bound_prediction_covariance;
use crate::estimate::{HumanModel, NextStep, ResidualCovariance};
use crate::explore::{optimize, risk_neutral};
use crate::finite::all_finite;
use crate::nn::MlpWeights;
use crate::safety::backstop::BackstopParams;
use crate::safety::index::{Halfspace, IndexParams, SafetyEval};
use crate::safety::monitor::{HumanBelief, SafetyMonitor};
use crate::safety::reachable::{reachable_set_size, volume_factor};
use nalgebra::{SMatrix, SVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Planar agent: positions in R^2, states in R^4, 8 features.
pub type PlanarAgent = Agent<2, 4, 8>;
/// Spatial agent: positions in R^3, states in R^6, 12 features.
pub type SpatialAgent = Agent<3, 6, 12>;
/// Planar agent with the network human model: 32 hidden activations and a bias as features.
pub type PlanarMlpAgent = Agent<2, 4, { crate::nn::LAST_HIDDEN + 1 }>;

/// One human as observed at step k.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HumanObservation<const D: usize, const N: usize> {
    /// x_H(k) = [position; velocity].
    pub state: SVector<f64, N>,
    /// The human's goal position x_G(k).
    pub goal: SVector<f64, D>,
}

/// Everything the agent reads at step k.
#[derive(Clone, Copy, Debug)]
pub struct Observation<'a, const D: usize, const N: usize> {
    /// x_R(k) = [position; velocity].
    pub robot: SVector<f64, N>,
    /// The robot's goal position x_G^R(k).
    pub robot_goal: SVector<f64, D>,
    /// One entry per configured human.
    pub humans: &'a [HumanObservation<D, N>],
    /// The caller's reference (required when the strategy is `external`, ignored otherwise).
    pub external_reference: Option<SVector<f64, D>>,
}

/// What one step produced. Human-specific fields refer to human 0 (see `Agent::human`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutput<const D: usize, const N: usize> {
    /// Safe control u*(k) to apply over [k, k+1).
    pub u: SVector<f64, D>,
    /// The reference before the monitor.
    pub reference: SVector<f64, D>,
    /// Largest phi over the humans.
    pub phi: f64,
    /// Smallest distance to a human.
    pub distance: f64,
    /// lambda_SEA of the most critical human.
    pub lambda_sea: f64,
    /// The monitor changed the reference this step (phi >= 0 and it acted).
    pub intervention: bool,
    /// No control satisfied every constraint; u violates them least.
    pub infeasible: bool,
    /// Interventions since the last reset.
    pub interventions: u64,
    /// Steps since the last reset, this one included.
    pub steps: u64,
    /// x_H(k+1|k) of human 0.
    pub predicted: SVector<f64, N>,
    /// Sigma_H(k+1) of human 0.
    pub covariance: SMatrix<f64, N, N>,
    /// |x_H(k) - x_H(k|k-1)| of human 0 (0 at the first step).
    pub prediction_error: f64,
    /// ||Sigma_theta|| of human 0.
    pub theta_uncertainty: f64,
    /// Volume of the safe 1-step reachable set (Section IX-B), under the 3-sigma constraints
    /// (the paper's metric: the backstop's constraints are not in it).
    pub reachable_set: f64,
    /// J(u_ref) for the exploring strategies, NaN otherwise.
    pub objective: f64,
    /// J at the risk-neutral reference for the exploring strategies (NaN otherwise): the J
    /// gained by exploring is `objective - objective_neutral`.
    pub objective_neutral: f64,
    /// Largest backstop index phi_B over the humans (m; -inf when the backstop is off).
    pub backstop_phi: f64,
}

/// Per-human result of the latest step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HumanReport<const N: usize> {
    /// x_H(k+1|k).
    pub predicted: SVector<f64, N>,
    /// Sigma_H(k+1).
    pub covariance: SMatrix<f64, N, N>,
    /// |x_H(k) - x_H(k|k-1)|.
    pub prediction_error: f64,
    /// Observed covariance of the prediction residuals (zero while not tracked).
    pub residual_covariance: SMatrix<f64, N, N>,
    /// phi with respect to this human.
    pub phi: f64,
    /// Distance to this human.
    pub distance: f64,
    /// lambda_SEA with respect to this human.
    pub lambda_sea: f64,
    /// ||Sigma_theta||.
    pub theta_uncertainty: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct HumanTrack<const D: usize, const N: usize, const P: usize> {
    model: HumanModel<D, N, P>,
    /// varphi(k-1) and x_H(k-1), once a step has run.
    previous: Option<(SVector<f64, P>, SVector<f64, N>)>,
    /// Running covariance of the prediction residuals.
    residual: ResidualCovariance<N>,
    report: HumanReport<N>,
}

/// What a step changes in one track, saved before the step so that a step that produced a
/// non-finite value can be undone without allocating.
#[derive(Clone, Debug)]
struct TrackBackup<const N: usize, const P: usize> {
    model: ModelBackup<N, P>,
    previous: Option<(SVector<f64, P>, SVector<f64, N>)>,
    residual: ResidualCovariance<N>,
    report: HumanReport<N>,
}

impl<const D: usize, const N: usize, const P: usize> HumanTrack<D, N, P> {
    fn backup(&self) -> TrackBackup<N, P> {
        TrackBackup {
            model: self.model.backup(),
            previous: self.previous,
            residual: self.residual.clone(),
            report: self.report,
        }
    }

    fn save_into(&self, b: &mut TrackBackup<N, P>) {
        self.model.save_into(&mut b.model);
        b.previous = self.previous;
        b.residual.clone_from(&self.residual);
        b.report = self.report;
    }

    fn restore(&mut self, b: &TrackBackup<N, P>) {
        self.model.restore(&b.model);
        self.previous = b.previous;
        self.residual.clone_from(&b.residual);
        self.report = b.report;
    }

    /// The first non-finite value of this track's model or report, by name.
    fn non_finite(&self) -> Option<&'static str> {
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

/// Buffers reused every step (rebuilt after a restore; not part of the state).
#[derive(Clone, Debug, Default)]
struct Scratch<const D: usize, const N: usize, const P: usize> {
    backups: Vec<TrackBackup<N, P>>,
    beliefs: Vec<HumanBelief<N>>,
    evals: Vec<SafetyEval<N>>,
    halfspaces: Vec<Halfspace<D>>,
    next_cov: Vec<NextStep<P>>,
    features: Vec<SVector<f64, P>>,
}

/// The safehri agent for position dimension D (N = 2D states, P = 4D features).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Agent<const D: usize, const N: usize, const P: usize> {
    config: Config,
    tracks: Vec<HumanTrack<D, N, P>>,
    /// Each human's track as created (what `reset` returns to).
    template: Box<HumanTrack<D, N, P>>,
    rng: ChaCha8Rng,
    steps: u64,
    interventions: u64,
    #[serde(skip)]
    scratch: Scratch<D, N, P>,
    /// sqrt(det(g^T g)) of the robot model, for the reachable-set size.
    #[serde(skip)]
    volume_factor: f64,
}

/// Magic bytes and version of the saved state.
const STATE_MAGIC: &[u8; 4] = b"SHRI";
/// Version of the saved-state layout; bumped on any change. 3: a CRC-32 of everything before
/// it closes the bytes.
pub const STATE_VERSION: u16 = 3;
/// Bytes before the payload: magic (4), version (2), D (1), P (1).
pub const STATE_HEADER: usize = 8;
/// Bytes after the payload: the CRC-32 (IEEE, little endian) of the header and the payload.
pub const STATE_CHECKSUM: usize = 4;

/// The header of a saved agent state: what `from_bytes` checks before the payload, and what
/// `AnyAgent` dispatches on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StateHeader {
    /// Layout version.
    pub version: u16,
    /// Position dimension D.
    pub dim: usize,
    /// Features per human P (the linear and the network model differ).
    pub features: usize,
}

impl StateHeader {
    /// Reads the header of `bytes` (magic, then version, D and P); errors on a short or
    /// foreign buffer or another version.
    pub fn peek(bytes: &[u8]) -> Result<StateHeader> {
        let Some(head) = bytes.get(..STATE_HEADER) else {
            return Err(Error::State(format!(
                "not a safehri state ({} bytes, shorter than its {STATE_HEADER}-byte header)",
                bytes.len()
            )));
        };
        if &head[..4] != STATE_MAGIC {
            return Err(Error::State("not a safehri state (bad magic)".into()));
        }
        let version = u16::from_le_bytes([head[4], head[5]]);
        if version != STATE_VERSION {
            return Err(Error::State(format!(
                "state version {version}, this build reads {STATE_VERSION} (states saved by \
                 another release cannot be restored: save them again with this one)"
            )));
        }
        Ok(StateHeader {
            version,
            dim: head[6] as usize,
            features: head[7] as usize,
        })
    }

    fn write(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(STATE_MAGIC);
        out.extend_from_slice(&self.version.to_le_bytes());
        out.push(self.dim as u8);
        out.push(self.features as u8);
    }
}

/// Largest magnitude accepted for any input coordinate (m, m/s, m/s^2): far beyond any scene,
/// small enough that every intermediate result stays finite.
pub const INPUT_LIMIT: f64 = 1e6;

/// Largest magnitude of an entry of theta a caller may set: with inputs within INPUT_LIMIT
/// a feature is at most about 2e12 (the 1/d^2 block, d^2 clamped at 1e-6), so predictions stay
/// below 1e20 and their squares far from overflow.
pub const THETA_LIMIT: f64 = 1e6;

/// Largest magnitude of an entry of Sigma_theta a caller may set or a restored state may hold
/// (the default prior is 0.01; the paper's drift reaches 1e6 only after 10^6 unexcited
/// steps): Sigma_H = Phi Sigma_theta Phi^T then stays below 1e40 and its norms finite.
pub const SIGMA_THETA_LIMIT: f64 = 1e9;

fn within(v: f64, limit: f64) -> bool {
    v.is_finite() && v.abs() <= limit
}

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
    /// A new agent; fails if the configuration is invalid or its `dim` is not D. The network
    /// model takes the built-in weights; a `network.weights` file is read by the front ends
    /// (`files::agent_for`), which then call `with_network`: the agent reads no files.
    pub fn new(config: Config) -> Result<Self> {
        match config.model {
            HumanModelKind::Linear => Self::build(config, None),
            HumanModelKind::Mlp => {
                config.validate()?;
                if !config.network.weights.is_empty() {
                    return Err(Error::Weights(format!(
                        "network.weights = `{}`: the agent reads no files; read it with \
                         safehri::files::read_weights and use Agent::with_network",
                        config.network.weights
                    )));
                }
                Self::build(config, Some(&default_weights()?))
            }
        }
    }

    /// A network-model agent with these weights (`config.model` must be `mlp`; its
    /// `network.weights` path is not read).
    pub fn with_network(config: Config, weights: &MlpWeights) -> Result<Self> {
        if config.model != HumanModelKind::Mlp {
            return Err(Error::config("model", "with_network needs model = \"mlp\""));
        }
        Self::build(config, Some(weights))
    }

    fn build(config: Config, weights: Option<&MlpWeights>) -> Result<Self> {
        config.validate()?;
        if config.dim != D {
            return Err(Error::config(
                "dim",
                format!("this agent is {D}-dimensional, config says {}", config.dim),
            ));
        }
        let model = match weights {
            None => HumanModel::<D, N, P>::new(&config.estimator, &config.human, config.dt)?,
            Some(w) => HumanModel::<D, N, P>::network(w, &config.estimator, &config.network)?,
        };
        let report = HumanReport {
            predicted: SVector::zeros(),
            covariance: SMatrix::zeros(),
            prediction_error: 0.0,
            residual_covariance: SMatrix::zeros(),
            phi: f64::NEG_INFINITY,
            distance: f64::INFINITY,
            lambda_sea: 0.0,
            theta_uncertainty: model.theta_uncertainty(config.explore.norm),
        };
        let template = HumanTrack {
            model,
            previous: None,
            residual: ResidualCovariance::default(),
            report,
        };
        let mut agent = Agent {
            tracks: vec![template.clone(); config.humans],
            template: Box::new(template),
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            steps: 0,
            interventions: 0,
            scratch: Scratch::default(),
            volume_factor: 0.0,
            config,
        };
        agent.build_scratch();
        Ok(agent)
    }

    fn build_scratch(&mut self) {
        let n = self.tracks.len();
        self.volume_factor =
            volume_factor(&DoubleIntegrator::<D, N>::new(self.config.dt).input_matrix());
        let zero_eval = SafetyEval {
            phi: f64::NEG_INFINITY,
            d: f64::INFINITY,
            d_dot: 0.0,
            lambda_sea: 0.0,
            rho: 0.0,
            grad_robot: SVector::zeros(),
            grad_human: SVector::zeros(),
        };
        let belief = HumanBelief {
            state: SVector::zeros(),
            predicted: SVector::zeros(),
            covariance: SMatrix::zeros(),
            residual: SMatrix::zeros(),
            w: 0.0,
        };
        let rows = n * if self.config.safety.backstop { 2 } else { 1 };
        self.scratch = Scratch {
            backups: self.tracks.iter().map(HumanTrack::backup).collect(),
            beliefs: vec![belief; n],
            evals: vec![zero_eval; n],
            halfspaces: vec![
                Halfspace {
                    l: SVector::zeros(),
                    s: f64::INFINITY
                };
                rows
            ],
            next_cov: self
                .tracks
                .iter()
                .map(|t| NextStep::new(t.model.cov.clone()))
                .collect(),
            features: vec![SVector::zeros(); n],
        };
    }

    /// The configuration in force.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// Back to the state right after `new` with the same configuration.
    pub fn reset(&mut self) {
        self.tracks = vec![(*self.template).clone(); self.config.humans];
        self.rng = ChaCha8Rng::seed_from_u64(self.config.seed);
        self.steps = 0;
        self.interventions = 0;
        self.build_scratch();
    }

    /// Restarts person `i`'s model from the prior (as right after `new`), for example when
    /// another person takes that slot in a crowd; the other people and the counters keep
    /// their state.
    pub fn reset_human(&mut self, i: usize) -> Result<()> {
        let n = self.tracks.len();
        let track = self
            .tracks
            .get_mut(i)
            .ok_or_else(|| Error::input("human", format!("index {i} out of range (0..{n})")))?;
        track.clone_from(&self.template);
        Ok(())
    }

    /// Switches the reference strategy from the next step on.
    pub fn set_strategy(&mut self, s: Strategy) {
        self.config.explore.strategy = s;
    }

    /// Turns the monitor on or off from the next step on.
    pub fn set_safety_enabled(&mut self, on: bool) {
        self.config.safety.enabled = on;
    }

    /// Replaces the tunable safety parameters (validated; nothing changes on error).
    pub fn set_safety(&mut self, safety: crate::config::SafetyConfig) -> Result<()> {
        let mut c = self.config.clone();
        c.safety = safety;
        c.validate()?;
        self.config = c;
        // The backstop changes the number of halfspaces per human.
        self.build_scratch();
        Ok(())
    }

    /// The linear model of human `i`.
    pub fn model(&self, i: usize) -> Option<&HumanModel<D, N, P>> {
        self.tracks.get(i).map(|t| &t.model)
    }

    /// Replaces theta (the N x P matrix C) of human `i`; every entry must be finite and
    /// within +-THETA_LIMIT.
    pub fn set_theta(&mut self, i: usize, theta: &SMatrix<f64, N, P>) -> Result<()> {
        let n = self.tracks.len();
        let track = self
            .tracks
            .get_mut(i)
            .ok_or_else(|| Error::input("human", format!("index {i} out of range (0..{n})")))?;
        // Column-major index: the caller's row-major one is checked by `AnyAgent` first.
        if let Some(bad) = theta.iter().position(|v| !within(*v, THETA_LIMIT)) {
            return Err(Error::input(
                format!("theta[{bad}]"),
                format!(
                    "must be finite and within +-{THETA_LIMIT:e}, got {}",
                    theta[bad]
                ),
            ));
        }
        track.model.theta = *theta;
        Ok(())
    }

    /// Replaces Sigma_theta of human `i` from its full (N P) x (N P) matrix (theta ordered row
    /// by row of C). It must be finite, symmetric, positive semi-definite, of the form
    /// I_N (x) A + 1 1^T (x) B that the recursion keeps, zero on known parameters, and every
    /// entry within +-SIGMA_THETA_LIMIT.
    pub fn set_sigma_theta(&mut self, i: usize, full: &nalgebra::DMatrix<f64>) -> Result<()> {
        let n = self.tracks.len();
        let track = self
            .tracks
            .get_mut(i)
            .ok_or_else(|| Error::input("human", format!("index {i} out of range (0..{n})")))?;
        if let Some(bad) = full
            .iter()
            .find(|v| v.is_finite() && v.abs() > SIGMA_THETA_LIMIT)
        {
            return Err(Error::input(
                "sigma_theta",
                format!("every entry must be within +-{SIGMA_THETA_LIMIT:e}, got {bad}"),
            ));
        }
        let mask = track.model.mask;
        track.model.cov.set_sigma_theta_full(full, N, &mask)
    }

    /// Number of humans guarded.
    pub fn humans(&self) -> usize {
        self.tracks.len()
    }

    /// The latest report for human `i`.
    pub fn human(&self, i: usize) -> Option<&HumanReport<N>> {
        self.tracks.get(i).map(|t| &t.report)
    }

    /// Steps since the last reset.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The monitor for the current configuration.
    pub fn monitor(&self) -> SafetyMonitor<D, N> {
        let c = &self.config;
        SafetyMonitor {
            params: IndexParams {
                d_min: c.safety.d_min,
                eta: c.safety.eta,
                lambda0: c.safety.lambda0,
                k_phi: c.safety.k_phi,
                sigma_bound: c.safety.sigma_bound,
                dt: c.dt,
                discrete_guard: c.safety.discrete_guard,
            },
            enabled: c.safety.enabled,
            robot: DoubleIntegrator::new(c.dt),
            u_max: c.robot.u_max,
            v_max: c.robot.v_max,
            backstop: c.safety.backstop.then_some(BackstopParams {
                d_min: c.safety.d_min,
                v_human: c.human.v_max,
                accel: c.safety.backstop_accel,
                dt: c.dt,
            }),
        }
    }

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
        for (i, h) in obs.humans.iter().enumerate() {
            check_finite(|| format!("human[{i}].state"), &h.state)?;
            check_finite(|| format!("human[{i}].goal"), &h.goal)?;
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
        let rng = self.rng.clone();
        let out = self.advance(obs);
        match self.non_finite(&out) {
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
                self.rng = rng;
                Err(Error::Numerical(format!(
                    "the step produced a non-finite {what}; the agent is as before the step \
                     (settings or parameters beyond what the model can represent)"
                )))
            }
        }
    }

    /// The first non-finite value of a step's result and the agent's state, by name.
    fn non_finite(&self, out: &StepOutput<D, N>) -> Option<&'static str> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        let exploring = matches!(
            self.config.explore.strategy,
            Strategy::RiskSeeking | Strategy::RiskAverse
        );
        if let Some(what) = self.tracks.iter().find_map(HumanTrack::non_finite) {
            Some(what)
        } else if !finite(out.u.as_slice()) || !finite(out.reference.as_slice()) {
            Some("control (u or reference)")
        } else if !(out.phi.is_finite() && out.distance.is_finite() && out.lambda_sea.is_finite()) {
            Some("phi, distance or lambda_sea")
        } else if !out.reachable_set.is_finite() {
            Some("reachable_set")
        } else if exploring && !(out.objective.is_finite() && out.objective_neutral.is_finite()) {
            Some("objective")
        } else if self.config.safety.backstop && !out.backstop_phi.is_finite() {
            Some("backstop_phi")
        } else {
            None
        }
    }

    /// The step's computation; `step` checks it and counts it.
    fn advance(&mut self, obs: &Observation<'_, D, N>) -> StepOutput<D, N> {
        let cfg = &self.config;
        let norm = cfg.explore.norm;
        let robot = DoubleIntegrator::<D, N>::new(cfg.dt);
        // 1-2: adapt with (varphi(k-1), x_H(k-1) -> x_H(k)), then predict.
        let est = &cfg.estimator;
        for (k, (track, h)) in self.tracks.iter_mut().zip(obs.humans).enumerate() {
            let mut error = 0.0;
            if let Some((phi_prev, x_prev)) = track.previous {
                let residual = track.model.update(&phi_prev, &x_prev, &h.state);
                error = residual.norm();
                if est.residual_window > 0.0 {
                    track.residual.update(&residual, est.residual_window);
                }
            }
            let phi = track.model.regressor(&h.state, &obs.robot, &h.goal);
            let predicted = track.model.predict(&h.state, &phi);
            let mut covariance = track.model.prediction_covariance(&phi);
            if est.bound_prediction {
                covariance = bound_prediction_covariance(
                    &covariance,
                    &h.state,
                    &predicted,
                    cfg.dt,
                    cfg.human.a_max,
                );
            }
            let residual = track.residual.covariance();
            track.report.prediction_error = error;
            track.report.predicted = predicted;
            track.report.covariance = covariance;
            track.report.residual_covariance = residual;
            track.report.theta_uncertainty = track.model.theta_uncertainty(norm);
            track.previous = Some((phi, h.state));
            self.scratch.features[k] = phi;
            self.scratch.beliefs[k] = HumanBelief {
                state: h.state,
                predicted,
                covariance,
                residual,
                w: est.w_var,
            };
        }
        // 3: reference.
        let monitor = self.monitor();
        let (lo, hi) = monitor.control_box(&obs.robot);
        let neutral =
            risk_neutral::<D, N>(&obs.robot, &obs.robot_goal, cfg.robot.k_p, cfg.robot.k_v);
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
                for (k, track) in self.tracks.iter().enumerate() {
                    self.scratch.next_cov[k] =
                        NextStep::new(track.model.covariance_after(&self.scratch.features[k]));
                }
                let tracks = &mut self.tracks;
                let scratch = &self.scratch;
                let objective_kind = cfg.explore.objective;
                let objective = |u: &SVector<f64, D>| {
                    let x_r_next = robot.step(&obs.robot, u);
                    let mut j = 0.0;
                    for (k, (track, h)) in tracks.iter_mut().zip(obs.humans).enumerate() {
                        let predicted = &scratch.beliefs[k].predicted;
                        let phi = track
                            .model
                            .candidate_regressor(predicted, &x_r_next, &h.goal);
                        j += match objective_kind {
                            Objective::SigmaNorm => {
                                scratch.next_cov[k].norm_after(&phi, &track.model.params, norm)
                            }
                            Objective::InformationGain => {
                                scratch.next_cov[k].information_after(&phi, &track.model.params)
                            }
                        };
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
        // 4: safety.
        let n = self.tracks.len();
        let report = monitor.filter(
            &reference,
            &obs.robot,
            &self.scratch.beliefs[..n],
            &mut self.scratch.evals[..n],
            &mut self.scratch.halfspaces[..n * monitor.rows_per_human()],
        );
        for (track, e) in self.tracks.iter_mut().zip(&self.scratch.evals) {
            track.report.phi = e.phi;
            track.report.distance = e.d;
            track.report.lambda_sea = e.lambda_sea;
        }
        let reachable = reachable_set_size(
            self.volume_factor,
            cfg.robot.u_max,
            &self.scratch.halfspaces[..n],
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

    /// Checks what a checksum cannot: that decoded bytes describe an agent its configuration
    /// could have reached (counters, models, covariances, reports within the step's limits),
    /// so that a state crafted or corrupted before it was checksummed cannot make a step
    /// non-finite or index out of bounds.
    fn check_restored(&mut self) -> std::result::Result<(), String> {
        if self.interventions > self.steps {
            return Err(format!(
                "{} interventions in {} steps",
                self.interventions, self.steps
            ));
        }
        let c = &self.config;
        let fresh = match c.model {
            HumanModelKind::Linear => {
                let fresh = HumanModel::<D, N, P>::new(&c.estimator, &c.human, c.dt)
                    .map_err(|e| e.to_string())?;
                if self.template.model != fresh {
                    return Err("the prior model disagrees with its configuration".into());
                }
                fresh
            }
            HumanModelKind::Mlp => self
                .template
                .model
                .network_reference(&c.estimator, &c.network),
        };
        let fin = |v: &[f64]| v.iter().all(|x| x.is_finite());
        for (i, t) in std::iter::once(&mut *self.template)
            .chain(&mut self.tracks)
            .enumerate()
        {
            let who = if i == 0 {
                "prior".to_string()
            } else {
                format!("person {}", i - 1)
            };
            t.model
                .check_restored(&fresh, THETA_LIMIT, SIGMA_THETA_LIMIT)
                .map_err(|e| format!("{who}: {e}"))?;
            if let Some((phi, x)) = &t.previous {
                t.model
                    .check_previous(phi, x, INPUT_LIMIT)
                    .map_err(|e| format!("{who}: {e}"))?;
            }
            if !t.residual.is_consistent() {
                return Err(format!("{who}: inconsistent residual covariance"));
            }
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
            if !values_ok {
                return Err(format!("{who}: report holds values no step produces"));
            }
        }
        Ok(())
    }

    /// The whole state as versioned bytes (no pointers): magic, version, dimension D, feature
    /// count P, payload, CRC-32.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(4096);
        StateHeader {
            version: STATE_VERSION,
            dim: D,
            features: P,
        }
        .write(&mut out);
        let payload = postcard::to_allocvec(self).expect("agent state always serializes");
        out.extend_from_slice(&payload);
        let crc = crc32fast::hash(&out);
        out.extend_from_slice(&crc.to_le_bytes());
        out
    }

    /// Restores an agent saved by `to_bytes`; continuing it is bit-identical to the original.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        let header = StateHeader::peek(bytes)?;
        if header.dim != D {
            return Err(Error::State(format!(
                "state is {}-dimensional, this agent is {D}-dimensional",
                header.dim
            )));
        }
        if header.features != P {
            return Err(Error::State(format!(
                "state has {} features per human, this agent has {P} (linear and network models differ)",
                header.features
            )));
        }
        // A CRC-32 detects every single-bit flip and burst of up to 32 bits: corrupted bytes
        // are refused before anything is decoded.
        let Some(body_len) = bytes.len().checked_sub(STATE_CHECKSUM) else {
            return Err(Error::State("truncated state (no checksum)".into()));
        };
        let (body, tail) = bytes.split_at(body_len);
        if body_len < STATE_HEADER {
            return Err(Error::State("truncated state (no payload)".into()));
        }
        let stored = u32::from_le_bytes([tail[0], tail[1], tail[2], tail[3]]);
        let actual = crc32fast::hash(body);
        if stored != actual {
            return Err(Error::State(format!(
                "corrupt state: checksum {stored:08x} does not match its contents ({actual:08x})"
            )));
        }
        let (mut agent, rest): (Self, &[u8]) = postcard::take_from_bytes(&body[STATE_HEADER..])
            .map_err(|e| Error::State(format!("corrupt payload: {e}")))?;
        if !rest.is_empty() {
            return Err(Error::State(format!("{} trailing bytes", rest.len())));
        }
        agent
            .config
            .validate()
            .map_err(|e| Error::State(format!("saved config invalid: {e}")))?;
        if agent.tracks.len() != agent.config.humans || agent.config.dim != D {
            return Err(Error::State(
                "saved humans or dimension disagree with its config".into(),
            ));
        }
        agent
            .check_restored()
            .map_err(|e| Error::State(format!("inconsistent state: {e}")))?;
        agent.build_scratch();
        Ok(agent)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Vector2, Vector4};

    fn scene() -> ([HumanObservation<2, 4>; 1], Vector4<f64>, Vector2<f64>) {
        (
            [HumanObservation {
                state: Vector4::new(1.0, 0.5, 0.0, 0.0),
                goal: Vector2::new(-4.0, 3.0),
            }],
            Vector4::new(-3.0, 0.0, 0.5, 0.0),
            Vector2::new(5.0, 0.0),
        )
    }

    /// The net under the limits: a model driven beyond what f64 holds (here by writing theta
    /// directly, which the setters refuse) makes the step an `Error::Numerical` and leaves
    /// every byte of the agent as it was; without the net the same step returned Ok with an
    /// infinite prediction error (issue 13).
    #[test]
    fn a_non_finite_step_is_an_error_and_changes_nothing() {
        for strategy in [Strategy::RiskNeutral, Strategy::RiskSeeking] {
            let mut c = Config::default();
            c.explore.strategy = strategy;
            let mut agent = PlanarAgent::new(c).unwrap();
            let (humans, robot, goal) = scene();
            let obs = Observation {
                robot,
                robot_goal: goal,
                humans: &humans,
                external_reference: None,
            };
            agent.step(&obs).unwrap();
            agent.tracks[0].model.theta = SMatrix::from_element(1e155);
            let before = agent.to_bytes();
            // The unchecked computation really is non-finite: the net has something to catch.
            let mut unchecked = agent.clone();
            let raw = unchecked.advance(&obs);
            assert!(
                !unchecked.tracks[0].report.prediction_error.is_finite() || !raw.phi.is_finite()
            );
            match agent.step(&obs) {
                Err(Error::Numerical(m)) => assert!(m.contains("non-finite"), "{m}"),
                other => panic!("{strategy:?}: expected a numerical error, got {other:?}"),
            }
            assert_eq!(agent.to_bytes(), before, "{strategy:?}: the agent changed");
            assert_eq!(agent.steps(), 1);
            // And it stays usable: back to a sane theta, the next step is Ok.
            agent.tracks[0].model.theta = SMatrix::zeros();
            assert!(agent.step(&obs).is_ok());
        }
    }

    /// The setters refuse what would overflow a step, naming the limit; nothing changes.
    #[test]
    fn setters_refuse_values_beyond_their_limits() {
        let mut agent = PlanarAgent::new(Config::default()).unwrap();
        let before = agent.to_bytes();
        let e = agent
            .set_theta(0, &SMatrix::from_element(1e155))
            .unwrap_err();
        assert!(e.to_string().contains("within"), "{e}");
        let sigma = agent.tracks[0].model.cov.sigma_theta_full(4) * 1e300;
        let e = agent.set_sigma_theta(0, &sigma).unwrap_err();
        assert!(e.to_string().contains("within"), "{e}");
        assert_eq!(agent.to_bytes(), before);
        // At the limits a step is finite.
        agent
            .set_theta(0, &SMatrix::from_element(THETA_LIMIT))
            .unwrap();
        let at_limit = nalgebra::DMatrix::<f64>::identity(32, 32) * SIGMA_THETA_LIMIT;
        agent.set_sigma_theta(0, &at_limit).unwrap();
        let (humans, robot, goal) = scene();
        let out = agent
            .step(&Observation {
                robot,
                robot_goal: goal,
                humans: &humans,
                external_reference: None,
            })
            .unwrap();
        assert!(out.prediction_error.is_finite() && out.theta_uncertainty.is_finite());
    }
}
