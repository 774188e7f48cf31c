//! Configuration: one struct, serde (TOML and JSON), defaults in one place (`Default`), and
//! `validate()` that names the offending field.
//!
//! Where the paper gives no number we start from its precursor code (t_s, d_min, eta, lambda_0,
//! K, forgetting, F(0), Sigma_theta(0), d_theta) and tune only what the README's "Design
//! decisions" section explains (time step, human gains, robot speed limit, k_phi, W).

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Which blocks of theta the robot estimates (paper Section V, "Types of uncertainties").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Uncertainty {
    /// Only the robot-independent block (terms in x_H and the goal).
    Intrinsic,
    /// Only the robot-dependent block (terms in x_R).
    Interactive,
    /// Both blocks.
    Full,
}

/// How the reference control is chosen (paper Section VI).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Strategy {
    /// u_ref = -K (x_R - x_G^R).
    RiskNeutral,
    /// u_ref = argmax_u ||Sigma_theta(k+2)|| (eq. risk_seeking).
    RiskSeeking,
    /// u_ref = argmin_u ||Sigma_theta(k+2)|| (eq. risk_averse).
    RiskAverse,
    /// u_ref given by the caller each step.
    External,
}

/// Matrix norm used in the exploration objective J(u) = ||Sigma_theta(k+2)||.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CovNorm {
    /// Frobenius norm.
    Frobenius,
    /// Trace (the nuclear norm of a PSD matrix).
    Trace,
}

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
}

/// Exploration optimizer for risk-seeking and risk-averse references.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExploreConfig {
    /// Reference strategy.
    pub strategy: Strategy,
    /// Norm in J(u).
    pub norm: CovNorm,
    /// Grid points per control axis (>= 2) of the coarse search.
    pub grid: usize,
    /// Seeded random candidates per step on top of the grid.
    pub samples: usize,
    /// Pattern-search refinement rounds around the best candidate.
    pub refine: usize,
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
        }
    }
}

impl Default for ExploreConfig {
    fn default() -> Self {
        ExploreConfig {
            strategy: Strategy::RiskNeutral,
            norm: CovNorm::Frobenius,
            grid: 5,
            samples: 8,
            refine: 3,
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
            robot: RobotConfig::default(),
            safety: SafetyConfig::default(),
            estimator: EstimatorConfig::default(),
            human: HumanParams::default(),
            explore: ExploreConfig::default(),
        }
    }
}

/// Largest number of humans one agent takes.
pub const MAX_HUMANS: usize = 16;

/// Largest magnitude of any numeric setting: beyond it products of settings could overflow.
pub const SETTING_LIMIT: f64 = 1e9;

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

fn positive(field: &str, v: f64) -> Result<()> {
    finite(field, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(Error::config(field, format!("must be > 0, got {v}")))
    }
}

fn non_negative(field: &str, v: f64) -> Result<()> {
    finite(field, v)?;
    if v >= 0.0 {
        Ok(())
    } else {
        Err(Error::config(field, format!("must be >= 0, got {v}")))
    }
}

impl Config {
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
        if !(e.f_trace_max >= 1.0 && e.f_trace_max.is_finite()) {
            return Err(Error::config(
                "estimator.f_trace_max",
                format!("must be a finite number >= 1, got {}", e.f_trace_max),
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
        if x.refine > 16 {
            return Err(Error::config(
                "explore.refine",
                format!("must be <= 16, got {}", x.refine),
            ));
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
            ("[explore]\ngrid = 1", "explore.grid"),
            ("humans = 0", "humans"),
        ];
        for (text, field) in cases {
            match Config::from_toml(text) {
                Err(Error::InvalidConfig { field: f, .. }) => assert_eq!(f, field, "{text}"),
                other => panic!("{text}: expected a config error, got {other:?}"),
            }
        }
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
