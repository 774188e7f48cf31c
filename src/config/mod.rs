//! Configuration: one struct, serde (TOML and JSON), defaults in one place (`Default`), and
//! `validate()` that names the offending field.
//!
//! Where the paper gives no number we start from its precursor code (t_s, d_min, eta, lambda_0,
//! K, forgetting, F(0), Sigma_theta(0), d_theta) and tune only what the README's "Design
//! decisions" section explains (time step, human gains, robot speed limit, k_phi, W).

pub mod codes;
pub mod reference;

pub use codes::{
    CovNorm, Drift, Fallback, HumanModelKind, Neutral, Objective, Pooling, Strategy, Uncertainty,
};

use crate::budget::StepShape;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Initial guess of the estimated blocks of theta (the known blocks take the nominal model).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InitialGuess {
    /// The person is predicted to hold their state (A_H = I, B_H = 0, as in the precursor code).
    Hold,
    /// The estimated blocks start at `scale` times the nominal model.
    Scaled(f64),
}

/// Robot: double integrator with a control box and a per-axis speed limit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotConfig {
    /// Control bound |u_i| <= u_max (m/s^2).
    pub u_max: f64,
    /// Per-axis speed limit |v_i| <= v_max (m/s), enforced as a per-step control box.
    pub v_max: f64,
    /// Risk-neutral position gain (K = [k_p I, k_v I]).
    pub k_p: f64,
    /// Risk-neutral velocity gain.
    pub k_v: f64,
}

/// Safety monitor: safe set algorithm with the 3-sigma robust constraint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SafetyConfig {
    /// Whether the monitor filters the reference (phi is reported either way).
    pub enabled: bool,
    /// Minimum distance d_min (m).
    pub d_min: f64,
    /// Safety margin eta_R.
    pub eta: f64,
    /// lambda_0 of eq. lambda_SEA.
    pub lambda0: f64,
    /// k_phi of eq. safety_index.
    pub k_phi: f64,
    /// Number of standard deviations in lambda_SEA (3 in the paper).
    pub sigma_bound: f64,
    /// Where phi < 0, also require the robust linearised phi(k+1) <= 0 (the paper sets no
    /// constraint there; without this guard a sampled robot can jump from phi < 0 to phi > 0
    /// and below d_min between two samples).
    pub discrete_guard: bool,
    /// Model-free backstop: whatever the model predicts, keep the separation d_min that the
    /// robot can defend against any person moving at up to `human.v_max` (speed and
    /// separation monitoring in the spirit of ISO/TS 15066; docs/design.md, "Backstop").
    pub backstop: bool,
    /// Deceleration (m/s^2) the backstop plans its escape with; below `robot.u_max` so that
    /// the escape always has margin.
    pub backstop_accel: f64,
    /// What the monitor applies when no control satisfies every constraint of several people
    /// (`max_min_margin`, `imminent_first`, `drop_receding`, `least_violation`; docs/safety.md,
    /// "Crowds").
    pub fallback: Fallback,
}

/// Human-model estimator: RLS-PA with forgetting and the Sigma_theta propagation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EstimatorConfig {
    /// Which blocks are estimated.
    pub uncertainty: Uncertainty,
    /// Forgetting factor lambda in (0, 1].
    pub forgetting: f64,
    /// F(0) = f0 I on the estimated features.
    pub f0: f64,
    /// Sigma_theta(0) = sigma0 I on the estimated parameters.
    pub sigma0: f64,
    /// d_theta, the assumed drift of each estimated parameter per step.
    pub d_theta: f64,
    /// Process-noise variance: W = w_var I.
    pub w_var: f64,
    /// Anti-windup: forgetting is suspended while trace(F) would exceed this many times trace(F(0)).
    pub f_trace_max: f64,
    /// Initial guess of the estimated blocks.
    pub initial: InitialGuess,
    /// How the parameter drift enters Sigma_theta (`bounded`, or the paper's `paper`).
    pub drift: Drift,
    /// With bounded drift, the variance of every estimated parameter stays at most
    /// `sigma_cap` times its prior variance (sigma0).
    pub sigma_cap: f64,
    /// Time constant (steps) of the running covariance of the prediction residuals that
    /// widens the safety margin when the model's own Sigma_H is too small; 0 turns it off.
    pub residual_window: f64,
    /// Sigma_H never claims more uncertainty than a person within `human.a_max` can produce
    /// in one period (keeps the prior from forcing interventions at the first step).
    pub bound_prediction: bool,
    /// A person whose observed position moves more than this (m) in one period has been
    /// swapped by the tracker for someone else: their estimator starts afresh (the previous
    /// person's model must not guard the next). 0 turns the check off.
    pub jump_distance: f64,
    /// Whose data the estimator learns from: `person` (each person's own estimator, the
    /// paper) or `crowd` (one estimator for everyone guarded; docs/real-people.md).
    pub pooling: Pooling,
    /// Calibration of Sigma_H: the probability (in (0, 1), 0 = off) that the next position
    /// lies within the 3-sigma ellipse of Sigma_H's position block. When on, Sigma_H is
    /// Phi Sigma_theta Phi^T + W plus the residual covariance, scaled by kappa^2 >= 1 with
    /// kappa adapted online from everyone's residuals (adaptive conformal inference;
    /// docs/real-people.md). 0.989 is what a calibrated Gaussian gives.
    pub coverage: f64,
}

/// Potential-field human (eq. u_H_sim): the nominal model of the robot and the simulated truth.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HumanParams {
    /// Goal attraction, position gain (K1 = [k1_p I, k1_v I]).
    pub k1_p: f64,
    /// Goal attraction, velocity gain.
    pub k1_v: f64,
    /// Robot repulsion on relative position (K2 = [k2_p I, k2_v I]).
    pub k2_p: f64,
    /// Robot repulsion on relative velocity.
    pub k2_v: f64,
    /// Influence gamma of the robot on the person.
    pub gamma: f64,
    /// Largest speed (m/s) of any person the robot meets: the backstop's assumption.
    pub v_max: f64,
    /// Largest acceleration (m/s^2) of any person: Sigma_H never claims more uncertainty
    /// than such a person can produce in one period.
    pub a_max: f64,
}

/// Exploration optimizer for risk-seeking and risk-averse references.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExploreConfig {
    /// Reference strategy.
    pub strategy: Strategy,
    /// What the exploring strategies optimize.
    pub objective: Objective,
    /// Norm in J(u) (for `objective = "sigma_norm"`).
    pub norm: CovNorm,
    /// Grid points per control axis (>= 2) of the coarse search.
    pub grid: usize,
    /// Seeded random candidates per step on top of the grid.
    pub samples: usize,
    /// Pattern-search refinement rounds around the best candidate.
    pub refine: usize,
    /// Goal-aware exploration: the exploring reference stays within `trust` times
    /// |u_neutral| of the risk-neutral reference, so the robot still does its task. False:
    /// the paper's pure argmax / argmin over the whole control box.
    pub goal_aware: bool,
    /// Radius of the trust region relative to |u_neutral| (0: risk-neutral; below 1 the
    /// reference always keeps a component towards the goal).
    pub trust: f64,
    /// `objective = "predictive_variance"`: how many predicted states ahead of the next one
    /// the variance is evaluated at (1 ..= `MAX_HORIZON`; the network model uses the next
    /// state's regressor alone, its history cannot be rolled forward without the person).
    pub horizon: usize,
    /// The risk-neutral reference: the paper's `feedback` or a `detour` around the people's
    /// predicted paths (also the anchor the exploring strategies search around).
    pub neutral: Neutral,
    /// `neutral = "detour"`: how far ahead the paths are compared (s).
    pub detour_horizon: f64,
    /// `neutral = "detour"`: the clearance kept over the horizon beyond d_min (m).
    pub detour_margin: f64,
}

/// The largest `explore.horizon`.
pub const MAX_HORIZON: usize = 10;

/// The network human model (paper Section VIII). Its last layer is trained, so its prior is
/// much tighter than the analytic model's `hold` guess: with F(0) = I a single sample would
/// overwrite the trained layer along varphi (|varphi|^2 is tens to hundreds).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NetworkConfig {
    /// Weights file (JSON, from `safehri train-mlp`); empty: the built-in one.
    pub weights: String,
    /// F(0) = f0 I on the last layer (normalized output units).
    pub f0: f64,
    /// Sigma_theta(0) = sigma0 I on the last layer (normalized output units).
    pub sigma0: f64,
}

impl Default for NetworkConfig {
    fn default() -> Self {
        NetworkConfig {
            weights: String::new(),
            f0: 0.01,
            sigma0: 0.01,
        }
    }
}

/// The whole configuration of an agent.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// Position dimension: 2 (planar) or 3 (spatial).
    pub dim: usize,
    /// Number of humans the agent guards against (each adds a constraint).
    pub humans: usize,
    /// Control period t_s (s).
    pub dt: f64,
    /// Seed of every random draw the agent makes.
    pub seed: u64,
    /// The robot's model of the person.
    pub model: HumanModelKind,
    /// The network model's weights and prior (used when `model = "mlp"`).
    pub network: NetworkConfig,
    /// Robot model and limits.
    pub robot: RobotConfig,
    /// Safety monitor.
    pub safety: SafetyConfig,
    /// Estimator.
    pub estimator: EstimatorConfig,
    /// Nominal human model (known blocks and the simulated truth in experiments).
    pub human: HumanParams,
    /// Reference strategy and its optimizer.
    pub explore: ExploreConfig,
}

impl Default for RobotConfig {
    fn default() -> Self {
        RobotConfig {
            u_max: 10.0,
            v_max: 2.0,
            k_p: 1.5,
            k_v: 1.7,
        }
    }
}

impl Default for SafetyConfig {
    fn default() -> Self {
        SafetyConfig {
            enabled: true,
            d_min: 2.0,
            eta: 1.0,
            lambda0: 1.0,
            k_phi: 3.0,
            sigma_bound: 3.0,
            discrete_guard: true,
            backstop: true,
            backstop_accel: 5.0,
            fallback: Fallback::MaxMinMargin,
        }
    }
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        EstimatorConfig {
            uncertainty: Uncertainty::Full,
            forgetting: 0.997,
            f0: 1.0,
            sigma0: 0.01,
            d_theta: 1e-3,
            w_var: 1e-4,
            f_trace_max: 1.0,
            initial: InitialGuess::Hold,
            drift: Drift::Bounded,
            sigma_cap: 1.0,
            residual_window: 20.0,
            bound_prediction: true,
            jump_distance: 1.0,
            pooling: Pooling::Person,
            coverage: 0.0,
        }
    }
}

impl Default for HumanParams {
    fn default() -> Self {
        HumanParams {
            k1_p: 0.25,
            k1_v: 1.0,
            k2_p: 0.05,
            k2_v: 0.0,
            gamma: 30.0,
            v_max: 1.8,
            a_max: 8.0,
        }
    }
}

impl Default for ExploreConfig {
    fn default() -> Self {
        ExploreConfig {
            strategy: Strategy::RiskNeutral,
            objective: Objective::SigmaNorm,
            norm: CovNorm::Frobenius,
            grid: 5,
            samples: 8,
            refine: 3,
            goal_aware: true,
            trust: 0.5,
            horizon: 5,
            neutral: Neutral::Detour,
            detour_horizon: 3.0,
            detour_margin: 0.5,
        }
    }
}

impl Default for Config {
    fn default() -> Self {
        Config {
            dim: 2,
            humans: 1,
            dt: 0.1,
            seed: 0,
            model: HumanModelKind::Linear,
            network: NetworkConfig::default(),
            robot: RobotConfig::default(),
            safety: SafetyConfig::default(),
            estimator: EstimatorConfig::default(),
            human: HumanParams::default(),
            explore: ExploreConfig::default(),
        }
    }
}

impl Config {
    /// The paper's algorithm as `safehri reproduce` runs it: the deterministic-drift recursion
    /// (eq. msee_theta), Sigma_H = Phi Sigma_theta Phi^T + W only, the 3-sigma constraint as
    /// the only guard, and pure argmax / argmin exploration. The co-simulation defaults
    /// (`Config::default()`) differ in exactly these settings.
    pub fn paper() -> Config {
        let mut c = Config::default();
        c.estimator.drift = Drift::Paper;
        c.estimator.residual_window = 0.0;
        c.estimator.bound_prediction = false;
        c.estimator.jump_distance = 0.0;
        c.safety.backstop = false;
        c.explore.goal_aware = false;
        c.explore.neutral = Neutral::Feedback;
        c
    }

    /// A wheeled service robot among pedestrians whose goals nobody knows, as
    /// `safehri predict` and `safehri replay` run it: configs/crowd.toml (its comments say why
    /// each value), embedded so that there is one definition.
    pub fn crowd() -> Config {
        Config::from_toml(include_str!("../../configs/crowd.toml"))
            .expect("configs/crowd.toml is a valid configuration (tested)")
    }
}

/// Largest number of humans one agent takes (two monitor rows each: `safety::active_set`
/// checks that its MAX_ROWS holds them).
pub const MAX_HUMANS: usize = 128;

/// Accepted control periods (s): a subnormal or tiny period would make every rate infinite.
pub const DT_RANGE: (f64, f64) = (1e-4, 60.0);

/// Largest magnitude of any real setting: beyond it products of settings could overflow.
pub const SETTING_LIMIT: f64 = 1e9;

/// Smallest value of a setting that must be > 0: below it (subnormal or tiny values)
/// quotients of settings overflow, for example a speed over a backstop deceleration of 1e-320.
pub const SETTING_MIN: f64 = 1e-12;

/// A finite setting within +-SETTING_LIMIT.
fn finite(field: &str, v: f64) -> Result<()> {
    if !v.is_finite() {
        Err(Error::config(field, format!("must be finite, got {v}")))
    } else if v.abs() > SETTING_LIMIT {
        Err(Error::config(
            field,
            format!("must be within +-{SETTING_LIMIT:e}, got {v}"),
        ))
    } else {
        Ok(())
    }
}

/// A setting in [SETTING_MIN, SETTING_LIMIT].
fn positive(field: &str, v: f64) -> Result<()> {
    finite(field, v)?;
    if v >= SETTING_MIN {
        Ok(())
    } else {
        Err(Error::config(
            field,
            format!("must be > 0 (at least {SETTING_MIN:e}), got {v:e}"),
        ))
    }
}

/// A setting in [0, SETTING_LIMIT].
fn non_negative(field: &str, v: f64) -> Result<()> {
    finite(field, v)?;
    if v >= 0.0 {
        Ok(())
    } else {
        Err(Error::config(field, format!("must be >= 0, got {v}")))
    }
}

impl Config {
    /// What the cost of a step of this configuration depends on (`budget`).
    pub fn step_shape(&self) -> StepShape {
        StepShape {
            humans: self.humans,
            dim: self.dim,
            grid: self.explore.grid,
            samples: self.explore.samples,
            refine: self.explore.refine,
            model: self.model,
        }
    }

    /// Parses TOML text (missing fields take their defaults) and validates it.
    pub fn from_toml(text: &str) -> Result<Config> {
        let c: Config = toml::from_str(text).map_err(|e| Error::Parse(e.to_string()))?;
        c.validate()?;
        Ok(c)
    }

    /// Parses JSON text (missing fields take their defaults) and validates it.
    pub fn from_json(text: &str) -> Result<Config> {
        let c: Config = serde_json::from_str(text).map_err(|e| Error::Parse(e.to_string()))?;
        c.validate()?;
        Ok(c)
    }

    /// This configuration as TOML text.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("Config always serializes to TOML")
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        if self.dim != 2 && self.dim != 3 {
            return Err(Error::config(
                "dim",
                format!("must be 2 or 3, got {}", self.dim),
            ));
        }
        if self.humans == 0 || self.humans > MAX_HUMANS {
            return Err(Error::config(
                "humans",
                format!("must be in 1..={MAX_HUMANS}, got {}", self.humans),
            ));
        }
        positive("dt", self.dt)?;
        if !(DT_RANGE.0..=DT_RANGE.1).contains(&self.dt) {
            return Err(Error::config(
                "dt",
                format!(
                    "must be in [{:e}, {}] s, got {:e}",
                    DT_RANGE.0, DT_RANGE.1, self.dt
                ),
            ));
        }
        positive("network.f0", self.network.f0)?;
        non_negative("network.sigma0", self.network.sigma0)?;
        if self.model == HumanModelKind::Mlp {
            if self.dim != 2 {
                return Err(Error::config(
                    "model",
                    "the network model is planar: it needs dim = 2",
                ));
            }
            if self.estimator.uncertainty != Uncertainty::Full {
                return Err(Error::config(
                    "estimator.uncertainty",
                    "the network model adapts its whole last layer: it needs uncertainty = full",
                ));
            }
        }
        let r = &self.robot;
        positive("robot.u_max", r.u_max)?;
        positive("robot.v_max", r.v_max)?;
        non_negative("robot.k_p", r.k_p)?;
        non_negative("robot.k_v", r.k_v)?;
        let s = &self.safety;
        positive("safety.d_min", s.d_min)?;
        non_negative("safety.eta", s.eta)?;
        non_negative("safety.lambda0", s.lambda0)?;
        positive("safety.k_phi", s.k_phi)?;
        non_negative("safety.sigma_bound", s.sigma_bound)?;
        positive("safety.backstop_accel", s.backstop_accel)?;
        if s.backstop_accel > r.u_max {
            return Err(Error::config(
                "safety.backstop_accel",
                format!(
                    "must be at most robot.u_max = {}, got {}",
                    r.u_max, s.backstop_accel
                ),
            ));
        }
        let e = &self.estimator;
        positive("estimator.forgetting", e.forgetting)?;
        if e.forgetting > 1.0 {
            return Err(Error::config(
                "estimator.forgetting",
                format!("must be in (0, 1], got {}", e.forgetting),
            ));
        }
        positive("estimator.f0", e.f0)?;
        non_negative("estimator.sigma0", e.sigma0)?;
        non_negative("estimator.d_theta", e.d_theta)?;
        non_negative("estimator.w_var", e.w_var)?;
        finite("estimator.f_trace_max", e.f_trace_max)?;
        if e.f_trace_max < 1.0 {
            return Err(Error::config(
                "estimator.f_trace_max",
                format!("must be a finite number >= 1, got {}", e.f_trace_max),
            ));
        }
        positive("estimator.sigma_cap", e.sigma_cap)?;
        non_negative("estimator.residual_window", e.residual_window)?;
        non_negative("estimator.jump_distance", e.jump_distance)?;
        if !(e.coverage == 0.0 || (e.coverage > 0.0 && e.coverage < 1.0)) {
            return Err(Error::config(
                "estimator.coverage",
                format!("must be 0 (off) or in (0, 1), got {}", e.coverage),
            ));
        }
        if e.pooling == Pooling::Crowd && self.model == HumanModelKind::Mlp {
            return Err(Error::config(
                "estimator.pooling",
                "the network model keeps each person's input history in their own model: \
                 pooling = \"crowd\" needs model = \"linear\" or \"constant_velocity\"",
            ));
        }
        if let InitialGuess::Scaled(k) = e.initial {
            finite("estimator.initial.scaled", k)?;
        }
        let h = &self.human;
        finite("human.k1_p", h.k1_p)?;
        finite("human.k1_v", h.k1_v)?;
        finite("human.k2_p", h.k2_p)?;
        finite("human.k2_v", h.k2_v)?;
        finite("human.gamma", h.gamma)?;
        positive("human.v_max", h.v_max)?;
        positive("human.a_max", h.a_max)?;
        if s.enabled && s.backstop && h.v_max >= r.v_max {
            return Err(Error::config(
                "human.v_max",
                format!(
                    "the backstop keeps the robot out of reach only of people slower than the robot: \
                     needs human.v_max < robot.v_max = {}, got {} (or set safety.backstop = false)",
                    r.v_max, h.v_max
                ),
            ));
        }
        let x = &self.explore;
        if !(2..=21).contains(&x.grid) {
            return Err(Error::config(
                "explore.grid",
                format!("must be in 2..=21, got {}", x.grid),
            ));
        }
        if x.samples > 256 {
            return Err(Error::config(
                "explore.samples",
                format!("must be <= 256, got {}", x.samples),
            ));
        }
        non_negative("explore.trust", x.trust)?;
        // The gain divides by w_var: a tiny one makes it infinite.
        if x.objective == Objective::InformationGain && e.w_var < SETTING_MIN {
            return Err(Error::config(
                "explore.objective",
                format!(
                    "the information gain needs a process noise: estimator.w_var >= {SETTING_MIN:e}"
                ),
            ));
        }
        if !(1..=MAX_HORIZON).contains(&x.horizon) {
            return Err(Error::config(
                "explore.horizon",
                format!("must be in 1..={MAX_HORIZON}, got {}", x.horizon),
            ));
        }
        if !(x.detour_horizon > 0.0 && x.detour_horizon <= 30.0) {
            return Err(Error::config(
                "explore.detour_horizon",
                format!("must be in (0, 30] s, got {}", x.detour_horizon),
            ));
        }
        non_negative("explore.detour_margin", x.detour_margin)?;
        if x.refine > 16 {
            return Err(Error::config(
                "explore.refine",
                format!("must be <= 16, got {}", x.refine),
            ));
        }
        if let Some(why) = self.step_shape().over_budget() {
            return Err(Error::config("explore", why));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_round_trip_through_toml_and_json() {
        let c = Config::default();
        c.validate().unwrap();
        assert_eq!(Config::from_toml(&c.to_toml()).unwrap(), c);
        let json = serde_json::to_string(&c).unwrap();
        assert_eq!(Config::from_json(&json).unwrap(), c);
    }

    /// configs/crowd.toml is valid, is what `Config::crowd()` gives, and differs from the
    /// defaults where its comments say (people without goals, one crowd estimator, calibrated).
    #[test]
    fn the_crowd_preset_is_its_file() {
        let c = Config::crowd();
        c.validate().unwrap();
        assert_eq!(c.estimator.pooling, Pooling::Crowd);
        assert_eq!(c.estimator.coverage, 0.989);
        assert_eq!(c.safety.d_min, 1.0);
        assert!(c.human.v_max < c.robot.v_max);
        assert_eq!(c.human.k1_v, 0.0);
        let d = Config::default();
        assert_eq!(
            (d.estimator.pooling, d.estimator.coverage),
            (Pooling::Person, 0.0)
        );
        assert_eq!(Config::from_toml(&c.to_toml()).unwrap(), c);
    }

    #[test]
    fn partial_text_takes_defaults() {
        let c = Config::from_toml("dt = 0.05\n[safety]\nd_min = 1.5\n").unwrap();
        assert_eq!(c.dt, 0.05);
        assert_eq!(c.safety.d_min, 1.5);
        assert_eq!(c.safety.k_phi, SafetyConfig::default().k_phi);
    }

    #[test]
    fn bad_values_name_their_field() {
        let cases = [
            ("dim = 4", "dim"),
            ("dt = -1.0", "dt"),
            ("[estimator]\nforgetting = 1.5", "estimator.forgetting"),
            ("[safety]\nd_min = 0.0", "safety.d_min"),
            ("[robot]\nu_max = nan", "robot.u_max"),
            ("[robot]\nv_max = 1e300", "robot.v_max"),
            ("dt = 1e-320", "dt"),
            ("[safety]\nbackstop_accel = 1e-320", "safety.backstop_accel"),
            (
                "[estimator]\nw_var = 1e-320\n[explore]\nobjective = \"information_gain\"",
                "explore.objective",
            ),
            ("[estimator]\nf_trace_max = 1e300", "estimator.f_trace_max"),
            ("[explore]\ngrid = 1", "explore.grid"),
            ("[estimator]\ncoverage = 1.0", "estimator.coverage"),
            ("[estimator]\ncoverage = -0.5", "estimator.coverage"),
            ("[estimator]\ncoverage = nan", "estimator.coverage"),
            ("humans = 0", "humans"),
            ("model = \"mlp\"\ndim = 3", "model"),
            (
                "model = \"mlp\"\n[estimator]\nuncertainty = \"interactive\"",
                "estimator.uncertainty",
            ),
        ];
        for (text, field) in cases {
            match Config::from_toml(text) {
                Err(Error::InvalidConfig { field: f, .. }) => assert_eq!(f, field, "{text}"),
                other => panic!("{text}: expected a config error, got {other:?}"),
            }
        }
    }

    /// The code table's spellings are the serde spellings, and codes round-trip.
    #[test]
    fn enum_names_are_the_config_spellings_and_codes_round_trip() {
        fn check<T: Serialize + Copy + PartialEq + std::fmt::Debug>(
            all: &[T],
            code: fn(T) -> i32,
            from: fn(i32) -> Option<T>,
            name: fn(T) -> &'static str,
        ) {
            for (i, &v) in all.iter().enumerate() {
                assert_eq!(code(v), i as i32);
                assert_eq!(from(code(v)), Some(v));
                assert_eq!(serde_json::to_value(v).unwrap(), name(v));
            }
            assert_eq!(from(all.len() as i32), None);
            assert_eq!(from(-1), None);
        }
        check(
            Strategy::ALL,
            Strategy::code,
            Strategy::from_code,
            Strategy::name,
        );
        check(
            Uncertainty::ALL,
            Uncertainty::code,
            Uncertainty::from_code,
            Uncertainty::name,
        );
        check(
            HumanModelKind::ALL,
            HumanModelKind::code,
            HumanModelKind::from_code,
            HumanModelKind::name,
        );
        check(
            Pooling::ALL,
            Pooling::code,
            Pooling::from_code,
            Pooling::name,
        );
        check(
            Neutral::ALL,
            Neutral::code,
            Neutral::from_code,
            Neutral::name,
        );
        assert_eq!(
            "risk_averse".parse::<Strategy>().unwrap(),
            Strategy::RiskAverse
        );
        assert!("brave".parse::<Strategy>().is_err());
    }

    #[test]
    fn unknown_fields_and_syntax_errors_are_parse_errors() {
        assert!(matches!(
            Config::from_toml("bogus = 1"),
            Err(Error::Parse(_))
        ));
        assert!(matches!(
            Config::from_json("{\"dt\": }"),
            Err(Error::Parse(_))
        ));
        assert!(matches!(
            Config::from_toml("[explore]\nstrategy = \"brave\""),
            Err(Error::Parse(_))
        ));
    }
}
