//! `AnyAgent`: the agent with its dimension and human model chosen at run time from the
//! configuration (one table, `agent_types!`): a facade over the typed agents, with flat `f64` slices in
//! and fixed-size arrays out, for the C ABI and the FMU (which know the dimension only from
//! the configuration). No allocation per step.

use crate::agent::{
    Agent, HumanObservation, Observation, PlanarAgent, PlanarCvAgent, PlanarMlpAgent, SpatialAgent,
    SpatialCvAgent, StateHeader, StepOutput,
};
use crate::config::{Config, HumanModelKind, SafetyConfig, Strategy};
use crate::error::{Error, Result};
use crate::nn::MlpWeights;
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
    /// Which slots hold a person (`HumanObservation::present`): one flag per human, or empty
    /// when every slot does.
    pub present: &'a [bool],
    /// Whose goal is known (`HumanObservation::goal`): one flag per human, or empty when
    /// everyone's is. The goal values of a person whose goal is unknown are not read.
    pub goal_known: &'a [bool],
}

/// The agent types, one row each: the `AnyAgent` variant and its typed agent, then the human
/// model and the dimension it serves. Everything that must choose a type is generated from
/// here: the variants, construction from a configuration, restore from bytes, theta's shape
/// and `with_agent!`; a human model without a row does not compile (`_every_model_has_a_row`),
/// and two rows whose saved states could not be told apart do not either.
macro_rules! agent_types {
    ($d:tt $( $(#[$doc:meta])* $variant:ident($agent:ty) = $model:ident, $dim:literal; )+) => {
        /// A typed agent chosen at run time by `config.model` and `config.dim`.
        #[derive(Clone, Debug)]
        pub enum AnyAgent {
            $( $(#[$doc])* $variant(Box<$agent>), )+
        }

        /// Calls `$body` with `$a` bound to the concrete (boxed) agent of an `AnyAgent`.
        macro_rules! with_agent {
            ($d any:expr, $d a:ident => $d body:expr) => {
                match $d any {
                    $( AnyAgent::$variant($d a) => $d body, )+
                }
            };
        }

        #[allow(unreachable_patterns, dead_code)]
        fn _every_model_has_a_row(m: HumanModelKind) {
            match m {
                $( HumanModelKind::$model => {} )+
            }
        }

        // Each row's agent has the row's dimension, and no two rows share the (D, P) that a
        // saved state's header records.
        const _: () = {
            $( assert!(<$agent>::DIM == $dim, "an agent row names another dimension"); )+
            let rows: &[(usize, usize)] = &[$( ($dim, <$agent>::FEATURES) ),+];
            let mut i = 0;
            while i < rows.len() {
                let mut j = i + 1;
                while j < rows.len() {
                    assert!(
                        rows[i].0 != rows[j].0 || rows[i].1 != rows[j].1,
                        "two agent types share a state header"
                    );
                    j += 1;
                }
                i += 1;
            }
        };

        impl AnyAgent {
            /// The agent of `config.model` and `config.dim`; a network model with `weights`
            /// (or, without, the built-in ones).
            fn build(config: Config, weights: Option<&MlpWeights>) -> Result<Self> {
                config.validate()?;
                $(
                    if config.model == HumanModelKind::$model && config.dim == $dim {
                        let agent = match weights {
                            Some(w) => <$agent>::with_network(config, w)?,
                            None => <$agent>::new(config)?,
                        };
                        return Ok(AnyAgent::$variant(Box::new(agent)));
                    }
                )+
                Err(Error::config(
                    "model",
                    format!("the {} model has no {}-dimensional agent", config.model, config.dim),
                ))
            }

            /// Restores from `to_bytes` output of any agent type (chosen by the header's D and P).
            pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
                let h = StateHeader::peek(bytes)?;
                $(
                    if h.dim == $dim && h.features == <$agent>::FEATURES {
                        return Ok(AnyAgent::$variant(Box::new(<$agent>::from_bytes(bytes)?)));
                    }
                )+
                Err(Error::State(format!(
                    "no agent with dimension {} and {} features per human",
                    h.dim, h.features
                )))
            }

            /// (rows N, columns P) of theta.
            pub fn theta_shape(&self) -> (usize, usize) {
                match self {
                    $( AnyAgent::$variant(_) => (<$agent>::STATES, <$agent>::FEATURES), )+
                }
            }
        }
    };
}

agent_types! {$
    /// dim = 2, the linear (analytic-feature) model.
    Planar(PlanarAgent) = Linear, 2;
    /// dim = 2 with the network human model.
    PlanarMlp(PlanarMlpAgent) = Mlp, 2;
    /// dim = 3, the linear model.
    Spatial(SpatialAgent) = Linear, 3;
    /// dim = 2, the constant-velocity model.
    PlanarCv(PlanarCvAgent) = ConstantVelocity, 2;
    /// dim = 3, the constant-velocity model.
    SpatialCv(SpatialCvAgent) = ConstantVelocity, 3;
}

/// For the layer above that runs typed code on any agent (the lab's long runs).
#[cfg(feature = "lab")]
pub(crate) use with_agent;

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
    agent: &mut Agent<D, N, P>,
    input: &FlatInput<'_>,
) -> Result<StepOutput<D, N>> {
    let humans = agent.config().humans;
    check_len("robot", input.robot.len(), N)?;
    check_len("robot_goal", input.robot_goal.len(), D)?;
    check_len("humans", input.humans.len(), humans * (N + D))?;
    if !input.present.is_empty() {
        check_len("present", input.present.len(), humans)?;
    }
    if !input.goal_known.is_empty() {
        check_len("goal_known", input.goal_known.len(), humans)?;
    }
    if let Some(r) = input.external_reference {
        check_len("u_ref", r.len(), D)?;
    }
    let human = |k: usize| {
        let chunk = &input.humans[k * (N + D)..(k + 1) * (N + D)];
        if input.present.get(k) == Some(&false) {
            return HumanObservation::absent();
        }
        let state = SVector::<f64, N>::from_column_slice(&chunk[..N]);
        if input.goal_known.get(k) == Some(&false) {
            return HumanObservation::without_goal(state);
        }
        HumanObservation::new(state, SVector::<f64, D>::from_column_slice(&chunk[N..]))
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

/// Sets theta of human `i` of a typed agent from row-major N x P values (length checked).
fn set_theta_rows<const D: usize, const N: usize, const P: usize>(
    agent: &mut Agent<D, N, P>,
    i: usize,
    values: &[f64],
) -> Result<()> {
    agent.set_theta(i, &SMatrix::<f64, N, P>::from_row_slice(values))
}

fn step_generic<const D: usize, const N: usize, const P: usize>(
    agent: &mut Agent<D, N, P>,
    input: &FlatInput<'_>,
) -> Result<FlatOutput> {
    let o = step_flat(agent, input)?;
    Ok(FlatOutput::from_step(&o, agent.humans()))
}

impl AnyAgent {
    /// The agent `config` describes (`config.model`, `config.dim`); the network model takes the
    /// built-in weights (a `network.weights` file is read by `files::agent_for`).
    pub fn new(config: Config) -> Result<Self> {
        Self::build(config, None)
    }

    /// A network-model agent (`config.model = "mlp"`) with these weights.
    pub fn with_network(config: Config, weights: &MlpWeights) -> Result<Self> {
        Self::build(config, Some(weights))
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
        with_agent!(self, a => step_generic(a.as_mut(), input))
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
        with_agent!(self, a => set_theta_rows(a.as_mut(), i, values))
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
            present: &[],
            goal_known: &[],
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
        let hs = [HumanObservation::new(
            SVector::from_column_slice(&human[..4]),
            SVector::from_column_slice(&human[4..]),
        )];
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
