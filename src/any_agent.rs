//! `AnyAgent`: the agent with its dimension (and human model) chosen at run time from the
//! configuration: a facade over the planar and spatial agents, with flat `f64` slices in
//! and fixed-size arrays out, for the C ABI and the FMU (which know the dimension only from
//! the configuration). No allocation per step.

use crate::agent::{
    HumanObservation, Observation, PlanarAgent, PlanarMlpAgent, SpatialAgent, StepOutput,
};
use crate::config::HumanModelKind;
use crate::config::{Config, SafetyConfig, Strategy};
use crate::error::{Error, Result};
use crate::nn::{MlpWeights, LAST_HIDDEN};
pub use crate::output::{FlatHuman, FlatOutput, MAX_POS, MAX_STATE};
use nalgebra::{DMatrix, SMatrix, SVector};

/// Flat inputs of one step; lengths are checked against the dimension D of the agent.
#[derive(Clone, Copy, Debug)]
pub struct FlatInput<'a> {
    /// x_R: 2D values (position, then velocity).
    pub robot: &'a [f64],
    /// x_G^R: D values.
    pub robot_goal: &'a [f64],
    /// Per human, 2D state values then D goal values (3D values per human).
    pub humans: &'a [f64],
    /// u_ref: D values, for the external strategy.
    pub external_reference: Option<&'a [f64]>,
}

/// A planar or spatial agent, chosen by `config.dim`.
#[derive(Clone, Debug)]
pub enum AnyAgent {
    /// dim = 2.
    Planar(Box<PlanarAgent>),
    /// dim = 2 with the network human model.
    PlanarMlp(Box<PlanarMlpAgent>),
    /// dim = 3.
    Spatial(Box<SpatialAgent>),
}

/// Calls `$body` with `$a` bound to the concrete agent.
macro_rules! with_agent {
    ($self:expr, $a:ident => $body:expr) => {
        match $self {
            AnyAgent::Planar($a) => $body,
            AnyAgent::PlanarMlp($a) => $body,
            AnyAgent::Spatial($a) => $body,
        }
    };
}

fn check_len(what: &str, got: usize, want: usize) -> Result<()> {
    if got == want {
        Ok(())
    } else {
        Err(Error::input(
            what,
            format!("expected {want} values, got {got}"),
        ))
    }
}

/// One step of a typed agent from flat inputs: lengths checked against D, N and the number of
/// humans, then `Agent::step`. Shared by `AnyAgent::step` and the C ABI. No allocation.
#[inline(always)]
pub fn step_flat<const D: usize, const N: usize, const P: usize>(
    agent: &mut crate::agent::Agent<D, N, P>,
    input: &FlatInput<'_>,
) -> Result<StepOutput<D, N>> {
    let humans = agent.config().humans;
    check_len("robot", input.robot.len(), N)?;
    check_len("robot_goal", input.robot_goal.len(), D)?;
    check_len("humans", input.humans.len(), humans * (N + D))?;
    if let Some(r) = input.external_reference {
        check_len("u_ref", r.len(), D)?;
    }
    let human = |k: usize| {
        let chunk = &input.humans[k * (N + D)..(k + 1) * (N + D)];
        HumanObservation {
            state: SVector::<f64, N>::from_column_slice(&chunk[..N]),
            goal: SVector::<f64, D>::from_column_slice(&chunk[N..]),
        }
    };
    // One human (the usual case) without filling a MAX_HUMANS buffer.
    let one;
    let mut many;
    let observed: &[HumanObservation<D, N>] = if humans == 1 {
        one = [human(0)];
        &one
    } else {
        many = [human(0); crate::config::MAX_HUMANS];
        for (k, h) in many.iter_mut().enumerate().take(humans).skip(1) {
            *h = human(k);
        }
        &many[..humans]
    };
    let obs = Observation {
        robot: SVector::from_column_slice(input.robot),
        robot_goal: SVector::from_column_slice(input.robot_goal),
        humans: observed,
        external_reference: input.external_reference.map(SVector::from_column_slice),
    };
    agent.step(&obs)
}

fn step_generic<const D: usize, const N: usize, const P: usize>(
    agent: &mut crate::agent::Agent<D, N, P>,
    input: &FlatInput<'_>,
) -> Result<FlatOutput> {
    let o = step_flat(agent, input)?;
    Ok(FlatOutput::from_step(&o, agent.humans()))
}

impl AnyAgent {
    /// An agent of dimension `config.dim`.
    pub fn new(config: Config) -> Result<Self> {
        config.validate()?;
        Ok(match config.dim {
            2 if config.model == HumanModelKind::Mlp => {
                AnyAgent::PlanarMlp(Box::new(PlanarMlpAgent::new(config)?))
            }
            2 => AnyAgent::Planar(Box::new(PlanarAgent::new(config)?)),
            _ => AnyAgent::Spatial(Box::new(SpatialAgent::new(config)?)),
        })
    }

    /// A network-model agent (`config.model = "mlp"`, planar) with these weights.
    pub fn with_network(config: Config, weights: &MlpWeights) -> Result<Self> {
        Ok(AnyAgent::PlanarMlp(Box::new(PlanarMlpAgent::with_network(
            config, weights,
        )?)))
    }

    /// Position dimension D.
    pub fn dim(&self) -> usize {
        self.config().dim
    }

    /// The configuration in force.
    pub fn config(&self) -> &Config {
        with_agent!(self, a => a.config())
    }

    /// One step from flat inputs. On error nothing has changed.
    pub fn step(&mut self, input: &FlatInput<'_>) -> Result<FlatOutput> {
        match self {
            AnyAgent::Planar(a) => step_generic(a.as_mut(), input),
            AnyAgent::PlanarMlp(a) => step_generic(a.as_mut(), input),
            AnyAgent::Spatial(a) => step_generic(a.as_mut(), input),
        }
    }

    /// The latest report of person `i` (after a step), flat.
    pub fn human(&self, i: usize) -> Option<FlatHuman> {
        with_agent!(self, a => a.human(i).map(FlatHuman::from_report))
    }

    /// Steps since the last reset.
    pub fn steps(&self) -> u64 {
        with_agent!(self, a => a.steps())
    }

    /// Number of people guarded.
    pub fn humans(&self) -> usize {
        self.config().humans
    }

    /// Back to the state right after construction.
    pub fn reset(&mut self) {
        with_agent!(self, a => a.reset())
    }

    /// Restarts person `i`'s model from the prior (`Agent::reset_human`).
    pub fn reset_human(&mut self, i: usize) -> Result<()> {
        with_agent!(self, a => a.reset_human(i))
    }

    /// Switches the strategy from the next step on.
    pub fn set_strategy(&mut self, s: Strategy) {
        with_agent!(self, a => a.set_strategy(s))
    }

    /// Turns the monitor on or off.
    pub fn set_safety_enabled(&mut self, on: bool) {
        with_agent!(self, a => a.set_safety_enabled(on))
    }

    /// Replaces the safety parameters (validated).
    pub fn set_safety(&mut self, s: SafetyConfig) -> Result<()> {
        with_agent!(self, a => a.set_safety(s))
    }

    /// The whole state as versioned bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        with_agent!(self, a => a.to_bytes())
    }

    /// Restores from `to_bytes` output of either dimension.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        let h = crate::agent::StateHeader::peek(bytes)?;
        match (h.dim, h.features) {
            (2, 8) => Ok(AnyAgent::Planar(Box::new(PlanarAgent::from_bytes(bytes)?))),
            (2, p) if p == LAST_HIDDEN + 1 => Ok(AnyAgent::PlanarMlp(Box::new(
                PlanarMlpAgent::from_bytes(bytes)?,
            ))),
            (3, _) => Ok(AnyAgent::Spatial(Box::new(SpatialAgent::from_bytes(
                bytes,
            )?))),
            (d, p) => Err(Error::State(format!(
                "no agent with dimension {d} and {p} features per human"
            ))),
        }
    }

    /// (rows N, columns P) of theta.
    pub fn theta_shape(&self) -> (usize, usize) {
        match self {
            AnyAgent::Planar(_) => (4, 8),
            AnyAgent::PlanarMlp(_) => (4, LAST_HIDDEN + 1),
            AnyAgent::Spatial(_) => (6, 12),
        }
    }

    /// theta of human `i`, row-major N x P (row k is theta block k).
    pub fn theta(&self, i: usize) -> Result<Vec<f64>> {
        with_agent!(self, a => {
            let m = a.model(i).ok_or_else(|| Error::input("human", format!("index {i} out of range")))?;
            Ok(m.theta.transpose().as_slice().to_vec())
        })
    }

    /// Sets theta of human `i` from row-major N x P values.
    pub fn set_theta(&mut self, i: usize, values: &[f64]) -> Result<()> {
        let (n, p) = self.theta_shape();
        check_len("theta", values.len(), n * p)?;
        // Name a bad entry by its row-major index, the caller's layout.
        let limit = crate::agent::THETA_LIMIT;
        if let Some(bad) = values
            .iter()
            .position(|v| !(v.is_finite() && v.abs() <= limit))
        {
            return Err(Error::input(
                format!("theta[{bad}]"),
                format!("must be finite and within +-{limit:e}, got {}", values[bad]),
            ));
        }
        match self {
            AnyAgent::Planar(a) => a.set_theta(i, &SMatrix::<f64, 4, 8>::from_row_slice(values)),
            AnyAgent::PlanarMlp(a) => a.set_theta(
                i,
                &SMatrix::<f64, 4, { LAST_HIDDEN + 1 }>::from_row_slice(values),
            ),
            AnyAgent::Spatial(a) => a.set_theta(i, &SMatrix::<f64, 6, 12>::from_row_slice(values)),
        }
    }

    /// Sigma_theta of human `i`, row-major (N P) x (N P).
    pub fn sigma_theta(&self, i: usize) -> Result<Vec<f64>> {
        let (n, _) = self.theta_shape();
        with_agent!(self, a => {
            let m = a.model(i).ok_or_else(|| Error::input("human", format!("index {i} out of range")))?;
            Ok(m.cov.sigma_theta_full(n).transpose().as_slice().to_vec())
        })
    }

    /// Sets Sigma_theta of human `i` from row-major (N P) x (N P) values (see
    /// `Agent::set_sigma_theta` for the accepted form).
    pub fn set_sigma_theta(&mut self, i: usize, values: &[f64]) -> Result<()> {
        let (n, p) = self.theta_shape();
        check_len("sigma_theta", values.len(), (n * p) * (n * p))?;
        let m = DMatrix::from_row_slice(n * p, n * p, values);
        with_agent!(self, a => a.set_sigma_theta(i, &m))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input<'a>(robot: &'a [f64], goal: &'a [f64], humans: &'a [f64]) -> FlatInput<'a> {
        FlatInput {
            robot,
            robot_goal: goal,
            humans,
            external_reference: None,
        }
    }

    #[test]
    fn flat_steps_match_the_typed_agent() {
        let c = Config::default();
        let mut any = AnyAgent::new(c.clone()).unwrap();
        let mut typed = PlanarAgent::new(c).unwrap();
        let robot = [-3.0, 0.5, 1.0, 0.0];
        let human = [2.0, 0.0, 0.0, 0.0, -5.0, 1.0];
        let out = any.step(&input(&robot, &[6.0, 0.0], &human)).unwrap();
        let hs = [HumanObservation {
            state: SVector::from_column_slice(&human[..4]),
            goal: SVector::from_column_slice(&human[4..]),
        }];
        let t = typed
            .step(&Observation {
                robot: SVector::from_column_slice(&robot),
                robot_goal: nalgebra::Vector2::new(6.0, 0.0),
                humans: &hs,
                external_reference: None,
            })
            .unwrap();
        assert_eq!(out.u[..2], *t.u.as_slice());
        assert_eq!(out.u[2], 0.0);
        // (NaN objectives: compare the printed forms.)
        assert_eq!(
            format!("{out:?}"),
            format!("{:?}", FlatOutput::from_step(&t, 1))
        );
        let h = any.human(0).unwrap();
        assert_eq!(h.covariance[5], t.covariance[(1, 1)]);
        assert_eq!(h.predicted[..4], *t.predicted.as_slice());
        assert_eq!(out.dim, 2);
    }

    #[test]
    fn wrong_lengths_are_errors_and_state_round_trips() {
        let mut any = AnyAgent::new(Config {
            dim: 3,
            ..Config::default()
        })
        .unwrap();
        let e = any
            .step(&input(&[0.0; 4], &[0.0; 3], &[0.0; 9]))
            .unwrap_err();
        assert!(matches!(e, Error::InvalidInput { what, .. } if what == "robot"));
        let out = any
            .step(&input(
                &[0.0; 6],
                &[1.0; 3],
                &[5.0, 5.0, 5.0, 0.0, 0.0, 0.0, 5.0, 5.0, 5.0],
            ))
            .unwrap();
        assert_eq!(out.dim, 3);
        let restored = AnyAgent::from_bytes(&any.to_bytes()).unwrap();
        assert_eq!(restored.to_bytes(), any.to_bytes());
        assert!(AnyAgent::from_bytes(b"nope").is_err());
    }

    #[test]
    fn theta_and_sigma_theta_round_trip_and_reject_bad_values() {
        let mut any = AnyAgent::new(Config::default()).unwrap();
        let mut theta = any.theta(0).unwrap();
        assert_eq!(theta.len(), 32);
        theta[3] = 0.25;
        any.set_theta(0, &theta).unwrap();
        assert_eq!(any.theta(0).unwrap(), theta);
        theta[0] = f64::NAN;
        assert!(any.set_theta(0, &theta).is_err());
        assert!(any.set_theta(0, &theta[..5]).is_err());
        let mut sigma = any.sigma_theta(0).unwrap();
        assert_eq!(sigma.len(), 32 * 32);
        for v in sigma.iter_mut() {
            *v *= 2.0;
        }
        any.set_sigma_theta(0, &sigma).unwrap();
        assert_eq!(any.sigma_theta(0).unwrap(), sigma);
        // Breaking the block structure, symmetry or PSD is refused; nothing changes.
        let mut broken = sigma.clone();
        broken[1] = 0.3;
        assert!(any.set_sigma_theta(0, &broken).is_err());
        let mut negative = sigma.clone();
        for k in 0..32 {
            negative[k * 32 + k] = -1.0;
        }
        assert!(any.set_sigma_theta(0, &negative).is_err());
        assert_eq!(any.sigma_theta(0).unwrap(), sigma);
        // Known parameters (interactive uncertainty: the intrinsic block) must have zero covariance.
        let mut c = Config::default();
        c.estimator.uncertainty = crate::config::Uncertainty::Interactive;
        let mut inter = AnyAgent::new(c).unwrap();
        let ident: Vec<f64> = (0..32 * 32)
            .map(|k| if k / 32 == k % 32 { 0.01 } else { 0.0 })
            .collect();
        assert!(
            matches!(inter.set_sigma_theta(0, &ident), Err(Error::InvalidInput { reason, .. }) if reason.contains("known"))
        );
    }
}
