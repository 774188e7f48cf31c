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
use crate::estimate::network::default_weights;
use crate::estimate::plausible::bound_prediction_covariance;
use crate::estimate::{HumanModel, NextStep, ResidualCovariance};
use crate::explore::{optimize, risk_neutral};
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

/// Buffers reused every step (rebuilt after a restore; not part of the state).
#[derive(Clone, Debug, Default)]
struct Scratch<const D: usize, const N: usize, const P: usize> {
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
/// Version of the saved-state layout; bumped on any change.
pub const STATE_VERSION: u16 = 2;
/// Bytes before the payload: magic (4), version (2), D (1), P (1).
pub const STATE_HEADER: usize = 8;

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
                "state version {version}, this build reads {STATE_VERSION}"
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

    /// Replaces theta (the N x P matrix C) of human `i`; every entry must be finite.
    pub fn set_theta(&mut self, i: usize, theta: &SMatrix<f64, N, P>) -> Result<()> {
        let n = self.tracks.len();
        let track = self
            .tracks
            .get_mut(i)
            .ok_or_else(|| Error::input("human", format!("index {i} out of range (0..{n})")))?;
        if let Some(bad) = theta.iter().position(|v| !v.is_finite()) {
            return Err(Error::input(format!("theta[{bad}]"), "must be finite"));
        }
        track.model.theta = *theta;
        Ok(())
    }

    /// Replaces Sigma_theta of human `i` from its full (N P) x (N P) matrix (theta ordered row
    /// by row of C). It must be finite, symmetric, positive semi-definite, of the form
    /// I_N (x) A + 1 1^T (x) B that the recursion keeps, and zero on known parameters.
    pub fn set_sigma_theta(&mut self, i: usize, full: &nalgebra::DMatrix<f64>) -> Result<()> {
        let n = self.tracks.len();
        let track = self
            .tracks
            .get_mut(i)
            .ok_or_else(|| Error::input("human", format!("index {i} out of range (0..{n})")))?;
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
    /// nothing has changed.
    pub fn step(&mut self, obs: &Observation<'_, D, N>) -> Result<StepOutput<D, N>> {
        self.validate(obs)?;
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
        self.steps += 1;
        if report.intervention {
            self.interventions += 1;
        }
        let h0 = &self.tracks[0].report;
        Ok(StepOutput {
            u: report.u,
            reference,
            phi: report.phi,
            distance: report.distance,
            lambda_sea: report.lambda_sea,
            intervention: report.intervention,
            infeasible: report.infeasible,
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
        })
    }

    /// The whole state as versioned bytes (no pointers): magic, version, dimension D, feature
    /// count P, payload.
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
        let (mut agent, rest): (Self, &[u8]) = postcard::take_from_bytes(&bytes[STATE_HEADER..])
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
        agent.build_scratch();
        Ok(agent)
    }
}
