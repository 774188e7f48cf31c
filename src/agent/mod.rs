//! Agent: the per-step pipeline every front end calls (paper Sections III to VI):
//! 1. adapt each human model with the regressor of the previous step and the state it led to;
//! 2. predict x_H(k+1|k) and Sigma_H(k+1);
//! 3. choose the reference (risk-neutral, risk-seeking, risk-averse or external);
//! 4. project it onto the safe controls (SafetyMonitor).
//!
//! No I/O and, with one human, no allocation per step; the whole state saves to bytes.
//!
//! The rooms: this file holds the public types, construction and the setters; `step` the
//! pipeline; `quarantine` the guard that undoes a step which produced a non-finite value;
//! `state` the byte format; `validity` the one rule of what an agent's state may hold, which
//! construction, every step and every restore apply.

mod quarantine;
mod state;
mod step;
mod validity;

pub use state::{StateHeader, STATE_CHECKSUM, STATE_HEADER, STATE_VERSION};
pub use validity::{INPUT_LIMIT, SIGMA_THETA_LIMIT, THETA_LIMIT};

use crate::config::{Config, HumanModelKind, Pooling, Strategy, MAX_HORIZON};
use crate::dynamics::DoubleIntegrator;
use crate::error::{Error, Result};
use crate::estimate::model::ModelBackup;
use crate::estimate::network::default_weights;
use crate::estimate::{
    AffineCandidates, CoverageCalibration, EvaluationPoint, HumanModel, NextStep,
    ResidualCovariance,
};
use crate::nn::MlpWeights;
use crate::safety::index::{Halfspace, SafetyEval};
use crate::safety::monitor::{HumanBelief, SafetyMonitor};
use crate::safety::reachable::volume_factor;
use nalgebra::{SMatrix, SVector};
use quarantine::TrackBackup;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use validity::within;

/// Planar agent: positions in R^2, states in R^4, 8 features.
pub type PlanarAgent = Agent<2, 4, 8>;
/// Spatial agent: positions in R^3, states in R^6, 12 features.
pub type SpatialAgent = Agent<3, 6, 12>;
/// Planar agent with the network human model: 32 hidden activations and a bias as features.
pub type PlanarMlpAgent = Agent<2, 4, { crate::nn::LAST_HIDDEN + 1 }>;
/// Planar agent with the constant-velocity model: the velocity as features.
pub type PlanarCvAgent = Agent<2, 4, 2>;
/// Spatial agent with the constant-velocity model: the velocity as features.
pub type SpatialCvAgent = Agent<3, 6, 3>;

/// One person's slot as observed at step k.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HumanObservation<const D: usize, const N: usize> {
    /// x_H(k) = [position; velocity].
    pub state: SVector<f64, N>,
    /// The human's goal position x_G(k), if known. A person whose goal nobody knows (a
    /// passer-by, a recorded pedestrian) has no goal term in the model: the features see
    /// the goal where the person is (p_H - g = 0), so the goal block of theta is neither used
    /// for their prediction nor learned from them.
    pub goal: Option<SVector<f64, D>>,
    /// Someone is in this slot. An absent slot is neither guarded nor adapted on (its state
    /// and goal are not read) and its estimator starts afresh: whoever takes the slot next
    /// starts from the prior, never from the previous person's model.
    pub present: bool,
}

impl<const D: usize, const N: usize> HumanObservation<D, N> {
    /// A person in the slot at state x_H(k) heading for `goal`.
    pub fn new(state: SVector<f64, N>, goal: SVector<f64, D>) -> Self {
        HumanObservation {
            state,
            goal: Some(goal),
            present: true,
        }
    }

    /// A person in the slot at state x_H(k) whose goal nobody knows.
    pub fn without_goal(state: SVector<f64, N>) -> Self {
        HumanObservation {
            state,
            goal: None,
            present: true,
        }
    }

    /// The goal the model's features see: the known goal, or the person's own position when
    /// nobody knows it (the goal term vanishes).
    pub fn model_goal(&self) -> SVector<f64, D> {
        self.goal
            .unwrap_or_else(|| self.state.fixed_rows::<D>(0).into_owned())
    }

    /// Nobody in the slot.
    pub fn absent() -> Self {
        HumanObservation {
            state: SVector::zeros(),
            goal: None,
            present: false,
        }
    }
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
    /// No control satisfied every constraint; u is the fallback of `safety.fallback` (the least
    /// violation for one person).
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

/// The one estimator of everyone guarded (`estimator.pooling = crowd`): every present person's
/// transition updates it, every person is predicted with it. A person's own track then keeps
/// only what is theirs (the previous step, the report); a slot's restart leaves this alone.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct CrowdModel<const D: usize, const N: usize, const P: usize> {
    model: HumanModel<D, N, P>,
    /// Running covariance of everyone's prediction residuals (`residual_window` counts
    /// residuals of anyone).
    residual: ResidualCovariance<N>,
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
    /// `explore.objective = "predictive_variance"`: slot k's evaluation regressors are
    /// `future[k * MAX_HORIZON ..][.. future_len[k]]`.
    future: Vec<EvaluationPoint<P>>,
    future_len: Vec<usize>,
    /// Slot k's products of the candidates' affine map (the network model's exploring fast
    /// path, `estimate::candidates`); empty for the other models.
    candidates: Vec<AffineCandidates<N, P>>,
    /// The slot of each packed belief (the people present this step).
    slots: Vec<usize>,
    /// The prior's track, to restart a slot without allocating (set by `build_scratch`).
    prior: Option<TrackBackup<N, P>>,
    /// The crowd model and its residuals before the step (crowd pooling).
    crowd_backup: Option<(ModelBackup<N, P>, ResidualCovariance<N>)>,
}

impl<const D: usize, const N: usize, const P: usize> Scratch<D, N, P> {
    /// Slot k's evaluation regressors (`explore.objective = "predictive_variance"`).
    fn future_of(&self, k: usize) -> &[EvaluationPoint<P>] {
        &self.future[k * MAX_HORIZON..][..self.future_len[k]]
    }

    /// Slot k's statistics of the next step, and room for its evaluation regressors and
    /// their count.
    fn future_mut(&mut self, k: usize) -> (&NextStep<P>, &mut [EvaluationPoint<P>], &mut usize) {
        (
            &self.next_cov[k],
            &mut self.future[k * MAX_HORIZON..][..MAX_HORIZON],
            &mut self.future_len[k],
        )
    }
}

/// The safehri agent for position dimension D (N = 2D states, P features per person).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Agent<const D: usize, const N: usize, const P: usize> {
    config: Config,
    tracks: Vec<HumanTrack<D, N, P>>,
    /// Each human's track as created (what `reset` returns to).
    template: Box<HumanTrack<D, N, P>>,
    /// The crowd's estimator (`estimator.pooling = crowd`; None for `person`).
    crowd: Option<Box<CrowdModel<D, N, P>>>,
    /// The scale of Sigma_H (`estimator.coverage`; kappa = 1 while off).
    calibration: CoverageCalibration,
    rng: ChaCha8Rng,
    steps: u64,
    interventions: u64,
    #[serde(skip)]
    scratch: Scratch<D, N, P>,
    /// sqrt(det(g^T g)) of the robot model, for the reachable-set size.
    #[serde(skip)]
    volume_factor: f64,
}

impl<const D: usize, const N: usize, const P: usize> Agent<D, N, P> {
    /// Position dimension D.
    pub const DIM: usize = D;
    /// State dimension N = 2D (rows of theta).
    pub const STATES: usize = N;
    /// Features per person P (columns of theta): 4D for the linear model, D for the
    /// constant-velocity one, the network's last hidden layer and a bias for the network.
    pub const FEATURES: usize = P;

    /// A new agent; fails if the configuration is invalid or its `dim` is not D. The network
    /// model takes the built-in weights; a `network.weights` file is read by the front ends
    /// (`files::agent_for`), which then call `with_network`: the agent reads no files.
    pub fn new(config: Config) -> Result<Self> {
        match config.model {
            HumanModelKind::Linear | HumanModelKind::ConstantVelocity => Self::build(config, None),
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
        let model = HumanModel::<D, N, P>::prior(&config, weights)?;
        let prior_field = match config.model {
            HumanModelKind::Mlp => "network.weights",
            HumanModelKind::Linear | HumanModelKind::ConstantVelocity => "estimator.initial",
        };
        validity::check_prior(&model, prior_field)?;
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
        let crowd = Self::fresh_crowd(&config, &template.model);
        let mut agent = Agent {
            tracks: vec![template.clone(); config.humans],
            crowd,
            calibration: CoverageCalibration::default(),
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

    /// The crowd model as created: the prior, before anyone's data.
    fn fresh_crowd(
        config: &Config,
        prior: &HumanModel<D, N, P>,
    ) -> Option<Box<CrowdModel<D, N, P>>> {
        (config.estimator.pooling == Pooling::Crowd).then(|| {
            Box::new(CrowdModel {
                model: prior.clone(),
                residual: ResidualCovariance::default(),
            })
        })
    }

    fn build_scratch(&mut self) {
        let n = self.tracks.len();
        self.volume_factor =
            volume_factor(&DoubleIntegrator::<D, N>::new(self.config.dt).input_matrix());
        let rows = n * self.monitor().rows_per_human();
        self.scratch = Scratch {
            backups: self.tracks.iter().map(HumanTrack::backup).collect(),
            beliefs: vec![HumanBelief::none(); n],
            evals: vec![SafetyEval::none(); n],
            halfspaces: vec![Halfspace::unconstrained(); rows],
            next_cov: self
                .tracks
                .iter()
                .map(|t| NextStep::new(t.model.cov.clone()))
                .collect(),
            features: vec![SVector::zeros(); n],
            future: vec![EvaluationPoint::default(); n * MAX_HORIZON],
            future_len: vec![0; n],
            candidates: if self.template.model.rolls_forward() {
                Vec::new()
            } else {
                vec![AffineCandidates::new(); n]
            },
            slots: vec![0; n],
            prior: Some(self.template.backup()),
            crowd_backup: self
                .crowd
                .as_ref()
                .map(|c| (c.model.backup(), c.residual.clone())),
        };
    }

    /// The configuration in force.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// Back to the state right after `new` with the same configuration.
    pub fn reset(&mut self) {
        self.tracks = vec![(*self.template).clone(); self.config.humans];
        self.crowd = Self::fresh_crowd(&self.config, &self.template.model);
        self.calibration = CoverageCalibration::default();
        self.rng = ChaCha8Rng::seed_from_u64(self.config.seed);
        self.steps = 0;
        self.interventions = 0;
        self.build_scratch();
    }

    /// Restarts person `i`'s model from the prior (as right after `new`), for example when
    /// another person takes that slot in a crowd; the other people and the counters keep
    /// their state. With crowd pooling the crowd's model stays: only what was the person's
    /// own (their previous step, their report) restarts.
    pub fn reset_human(&mut self, i: usize) -> Result<()> {
        let n = self.tracks.len();
        let track = self
            .tracks
            .get_mut(i)
            .ok_or_else(|| Error::input("human", format!("index {i} out of range (0..{n})")))?;
        track.restart(self.scratch.prior.as_ref(), &self.template);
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

    /// The model of human `i` (whichever `config.model` is): with crowd pooling, the one
    /// model of everyone for every `i`.
    pub fn model(&self, i: usize) -> Option<&HumanModel<D, N, P>> {
        self.tracks
            .get(i)
            .map(|t| self.crowd.as_ref().map_or(&t.model, |c| &c.model))
    }

    /// The scale kappa of Sigma_H (1 while `estimator.coverage` is off or nothing missed).
    pub fn coverage_scale(&self) -> f64 {
        self.calibration.kappa()
    }

    /// Replaces theta (the N x P matrix C) of human `i` (with crowd pooling: of everyone's one
    /// model, whichever `i` in range); every entry must be finite and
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
        match self.crowd.as_mut() {
            Some(c) => c.model.theta = *theta,
            None => track.model.theta = *theta,
        }
        Ok(())
    }

    /// Replaces Sigma_theta of human `i` (crowd pooling: of everyone's one model) from its full (N P) x (N P) matrix (theta ordered row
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
        let model = match self.crowd.as_mut() {
            Some(c) => &mut c.model,
            None => &mut track.model,
        };
        let mask = model.mask;
        model.cov.set_sigma_theta_full(full, N, &mask)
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
        SafetyMonitor::from_config(&self.config)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Vector2, Vector4};

    fn scene() -> ([HumanObservation<2, 4>; 1], Vector4<f64>, Vector2<f64>) {
        (
            [HumanObservation::new(
                Vector4::new(1.0, 0.5, 0.0, 0.0),
                Vector2::new(-4.0, 3.0),
            )],
            Vector4::new(-3.0, 0.0, 0.5, 0.0),
            Vector2::new(5.0, 0.0),
        )
    }

    /// The net under the limits: a model driven beyond what f64 holds (here by writing theta
    /// directly, which the setters refuse) makes the step an `Error::Numerical` and leaves
    /// every byte of the agent as it was; without the net the same step returned Ok with an
    /// infinite prediction error.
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
