//! The variable contract of SafeHri.fmu (issue 5): one table that the model description, the
//! documentation and the get/set functions all read. Value references are the table positions
//! (0-based); ModelStructure indices are the positions plus one.

use crate::parameters::{Param, Params};
use safehri::agent::INPUT_LIMIT;

/// FMI base type of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// fmi2Real.
    Real,
    /// fmi2Integer.
    Integer,
    /// fmi2Boolean.
    Boolean,
}

impl Kind {
    /// The type's name in the model description.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Real => "Real",
            Kind::Integer => "Integer",
            Kind::Boolean => "Boolean",
        }
    }
}

/// FMI causality.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    /// Set by the importer before initialization (tunable ones also between steps).
    Parameter,
    /// Set by the importer before each step.
    Input,
    /// Computed by the FMU at each step.
    Output,
}

/// FMI variability.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    /// Fixed after initialization.
    Fixed,
    /// May change between steps.
    Tunable,
    /// Changes only at communication points (Integer and Boolean outputs).
    Discrete,
    /// Real inputs and outputs.
    Continuous,
}

/// Where a variable's value lives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slot {
    /// A parameter.
    Param(Param),
    /// Index into the input array.
    Input(usize),
    /// Index into the output array.
    Output(usize),
}

/// One scalar variable.
#[derive(Clone, Copy, Debug)]
pub struct Var {
    /// Structured name, exactly as in the contract.
    pub name: &'static str,
    /// One-line description.
    pub description: &'static str,
    /// Base type.
    pub kind: Kind,
    /// Causality.
    pub causality: Causality,
    /// Variability.
    pub variability: Variability,
    /// Unit (declared in UnitDefinitions).
    pub unit: Option<&'static str>,
    /// Smallest allowed value (inclusive; for Real parameters see `Var::bounds`).
    pub min: Option<f64>,
    /// Largest allowed value (inclusive; for Real parameters see `Var::bounds`).
    pub max: Option<f64>,
    /// Start value of an input (parameters take theirs from `Config::default()`; outputs
    /// have none: they are calculated).
    pub start: Option<f64>,
    /// Storage.
    pub slot: Slot,
}

/// A typed value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    /// fmi2Real.
    Real(f64),
    /// fmi2Integer.
    Integer(i32),
    /// fmi2Boolean.
    Boolean(bool),
}

impl Value {
    /// The value's type.
    pub fn kind(self) -> Kind {
        match self {
            Value::Real(_) => Kind::Real,
            Value::Integer(_) => Kind::Integer,
            Value::Boolean(_) => Kind::Boolean,
        }
    }
}

/// Number of Real inputs.
pub const N_INPUTS: usize = 14;
/// Inputs robot.x, robot.y, robot.vx, robot.vy.
pub const IN_ROBOT: usize = 0;
/// Inputs human.x, human.y, human.vx, human.vy.
pub const IN_HUMAN: usize = 4;
/// Inputs human_goal.x, human_goal.y.
pub const IN_HUMAN_GOAL: usize = 8;
/// Inputs robot_goal.x, robot_goal.y.
pub const IN_ROBOT_GOAL: usize = 10;
/// Inputs u_ref.x, u_ref.y.
pub const IN_U_REF: usize = 12;

/// Number of outputs (all stored as f64: Booleans as 0/1, the Integer exactly).
pub const N_OUTPUTS: usize = 19;
/// Outputs u.x, u.y.
pub const OUT_U: usize = 0;
/// Outputs reference.x, reference.y.
pub const OUT_REFERENCE: usize = 2;
/// Output phi.
pub const OUT_PHI: usize = 4;
/// Output distance.
pub const OUT_DISTANCE: usize = 5;
/// Outputs human_pred.x, .y, .vx, .vy.
pub const OUT_PRED: usize = 6;
/// Outputs human_pred_std.x, .y, .vx, .vy.
pub const OUT_PRED_STD: usize = 10;
/// Output prediction_error.
pub const OUT_PREDICTION_ERROR: usize = 14;
/// Output theta_uncertainty.
pub const OUT_THETA_UNCERTAINTY: usize = 15;
/// Output safety_active.
pub const OUT_SAFETY_ACTIVE: usize = 16;
/// Output infeasible.
pub const OUT_INFEASIBLE: usize = 17;
/// Output interventions.
pub const OUT_INTERVENTIONS: usize = 18;

#[allow(clippy::too_many_arguments)]
const fn param(
    name: &'static str,
    description: &'static str,
    kind: Kind,
    variability: Variability,
    unit: Option<&'static str>,
    min: Option<f64>,
    max: Option<f64>,
    p: Param,
) -> Var {
    Var {
        name,
        description,
        kind,
        causality: Causality::Parameter,
        variability,
        unit,
        min,
        max,
        start: None,
        slot: Slot::Param(p),
    }
}

const fn input(
    name: &'static str,
    description: &'static str,
    unit: &'static str,
    start: f64,
    i: usize,
) -> Var {
    Var {
        name,
        description,
        kind: Kind::Real,
        causality: Causality::Input,
        variability: Variability::Continuous,
        unit: Some(unit),
        min: Some(-INPUT_LIMIT),
        max: Some(INPUT_LIMIT),
        start: Some(start),
        slot: Slot::Input(i),
    }
}

/// Every output is sampled: it changes only at the sample instants (every dt), so it is
/// declared discrete whatever its type.
const fn output(
    name: &'static str,
    description: &'static str,
    kind: Kind,
    unit: Option<&'static str>,
    i: usize,
) -> Var {
    Var {
        name,
        description,
        kind,
        causality: Causality::Output,
        variability: Variability::Discrete,
        unit,
        min: None,
        max: None,
        start: None,
        slot: Slot::Output(i),
    }
}

use Kind::{Boolean, Integer, Real};
use Variability::{Fixed, Tunable};

/// The bounds of a Real parameter: those of `Config::validate()` (`Param::accepted_range`).
const VALIDATED: Option<f64> = None;

/// Every variable, in value-reference order. Bounds (`Var::bounds`) are inclusive and exactly
/// what the FMU accepts (a test probes each one and its neighbouring doubles): the codes of
/// the Integer parameters, the core's validation for the Real parameters, +-INPUT_LIMIT for
/// the inputs. The inputs' start values
/// are a scene: the robot at rest at (-5, 0) heading for (5, 0), the person at rest at (0, 3)
/// walking to (0, -3).
#[rustfmt::skip]
pub const VARIABLES: &[Var] = &[
    param("strategy", "Reference strategy: 0 risk_neutral, 1 risk_seeking, 2 risk_averse, 3 external (use the input u_ref)", Integer, Fixed, None, Some(0.0), Some(3.0), Param::Strategy),
    param("uncertainty", "Estimated blocks of theta: 0 intrinsic, 1 interactive, 2 full", Integer, Fixed, None, Some(0.0), Some(2.0), Param::Uncertainty),
    param("human_model", "Human model: 0 linear (RLS-PA); 1 neural network with last-layer adaptation (needs uncertainty = 2)", Integer, Fixed, None, Some(0.0), Some(1.0), Param::HumanModel),
    param("seed", "Seed of every random draw of the agent", Integer, Fixed, None, Some(0.0), None, Param::Seed),
    param("safety_enabled", "The safety monitor filters the reference (phi is reported either way)", Boolean, Tunable, None, None, None, Param::SafetyEnabled),
    param("dt", "Control period t_s: the agent steps every dt (fmi2DoStep's h must divide dt)", Real, Fixed, Some("s"), VALIDATED, VALIDATED, Param::Dt),
    param("d_min", "Minimum distance d_min", Real, Tunable, Some("m"), VALIDATED, VALIDATED, Param::DMin),
    param("eta", "Safety margin eta_R: where phi >= 0, phi must fall at least this fast", Real, Tunable, Some("m2/s"), VALIDATED, VALIDATED, Param::Eta),
    param("lambda0", "lambda_0 of lambda_SEA", Real, Tunable, Some("m2/s"), VALIDATED, VALIDATED, Param::Lambda0),
    param("k_phi", "k_phi of the safety index phi = d_min^2 + rho - d^2 - k_phi d_dot", Real, Tunable, Some("m.s"), VALIDATED, VALIDATED, Param::KPhi),
    param("u_max", "Control bound |u_i| <= u_max", Real, Fixed, Some("m/s2"), VALIDATED, VALIDATED, Param::UMax),
    param("k_p", "Risk-neutral position gain (K = [k_p I, k_v I])", Real, Fixed, Some("1/s2"), VALIDATED, VALIDATED, Param::Kp),
    param("k_v", "Risk-neutral velocity gain", Real, Fixed, Some("1/s"), VALIDATED, VALIDATED, Param::Kv),
    param("forgetting", "RLS-PA forgetting factor lambda in (0, 1]", Real, Fixed, None, VALIDATED, VALIDATED, Param::Forgetting),
    param("w_var", "Process-noise variance, W = w_var I over the person's state [x, y, vx, vy]: one number for the positions (m2) and the velocities (m2/s2), so no single unit", Real, Fixed, None, VALIDATED, VALIDATED, Param::WVar),
    input("robot.x", "Robot position x at the step's time t", "m", -5.0, IN_ROBOT),
    input("robot.y", "Robot position y", "m", 0.0, IN_ROBOT + 1),
    input("robot.vx", "Robot velocity x", "m/s", 0.0, IN_ROBOT + 2),
    input("robot.vy", "Robot velocity y", "m/s", 0.0, IN_ROBOT + 3),
    input("human.x", "Person position x at the step's time t", "m", 0.0, IN_HUMAN),
    input("human.y", "Person position y", "m", 3.0, IN_HUMAN + 1),
    input("human.vx", "Person velocity x", "m/s", 0.0, IN_HUMAN + 2),
    input("human.vy", "Person velocity y", "m/s", 0.0, IN_HUMAN + 3),
    input("human_goal.x", "Person goal x", "m", 0.0, IN_HUMAN_GOAL),
    input("human_goal.y", "Person goal y", "m", -3.0, IN_HUMAN_GOAL + 1),
    input("robot_goal.x", "Robot goal x", "m", 5.0, IN_ROBOT_GOAL),
    input("robot_goal.y", "Robot goal y", "m", 0.0, IN_ROBOT_GOAL + 1),
    input("u_ref.x", "External reference acceleration x (used when strategy = 3)", "m/s2", 0.0, IN_U_REF),
    input("u_ref.y", "External reference acceleration y (used when strategy = 3)", "m/s2", 0.0, IN_U_REF + 1),
    output("u.x", "Safe acceleration x to apply until the next sample instant", Real, Some("m/s2"), OUT_U),
    output("u.y", "Safe acceleration y to apply until the next sample instant", Real, Some("m/s2"), OUT_U + 1),
    output("reference.x", "Reference acceleration x before the monitor", Real, Some("m/s2"), OUT_REFERENCE),
    output("reference.y", "Reference acceleration y before the monitor", Real, Some("m/s2"), OUT_REFERENCE + 1),
    output("phi", "Safety index phi (> 0: unsafe side)", Real, Some("m2"), OUT_PHI),
    output("distance", "Distance robot-person", Real, Some("m"), OUT_DISTANCE),
    output("human_pred.x", "Predicted person position x, x_H(k+1|k)", Real, Some("m"), OUT_PRED),
    output("human_pred.y", "Predicted person position y", Real, Some("m"), OUT_PRED + 1),
    output("human_pred.vx", "Predicted person velocity x", Real, Some("m/s"), OUT_PRED + 2),
    output("human_pred.vy", "Predicted person velocity y", Real, Some("m/s"), OUT_PRED + 3),
    output("human_pred_std.x", "Standard deviation of human_pred.x (sqrt of Sigma_H(k+1) diagonal)", Real, Some("m"), OUT_PRED_STD),
    output("human_pred_std.y", "Standard deviation of human_pred.y", Real, Some("m"), OUT_PRED_STD + 1),
    output("human_pred_std.vx", "Standard deviation of human_pred.vx", Real, Some("m/s"), OUT_PRED_STD + 2),
    output("human_pred_std.vy", "Standard deviation of human_pred.vy", Real, Some("m/s"), OUT_PRED_STD + 3),
    output("prediction_error", "|x_H(k) - x_H(k|k-1)| over the whole state [x, y, vx, vy] (positions in m and velocities in m/s together, so no single unit)", Real, None, OUT_PREDICTION_ERROR),
    output("theta_uncertainty", "||Sigma_theta||, the norm of the parameter covariance (theta mixes units)", Real, None, OUT_THETA_UNCERTAINTY),
    output("safety_active", "The monitor changed the reference at the latest sample", Boolean, None, OUT_SAFETY_ACTIVE),
    output("infeasible", "No control satisfied every constraint at the latest sample (u violates them least)", Boolean, None, OUT_INFEASIBLE),
    output("interventions", "Safety interventions since initialization (cumulative)", Integer, None, OUT_INTERVENTIONS),
];

/// The units of the variables and their SI base units, as UnitDefinitions declares them.
pub const UNITS: &[(&str, &[(&str, i32)])] = &[
    ("m", &[("m", 1)]),
    ("m/s", &[("m", 1), ("s", -1)]),
    ("m/s2", &[("m", 1), ("s", -2)]),
    ("m2", &[("m", 2)]),
    ("m2/s", &[("m", 2), ("s", -1)]),
    ("m.s", &[("m", 1), ("s", 1)]),
    ("s", &[("s", 1)]),
    ("1/s", &[("s", -1)]),
    ("1/s2", &[("s", -2)]),
];

impl Var {
    /// (min, max), inclusive; None where there is no bound.
    pub fn bounds(&self) -> (Option<f64>, Option<f64>) {
        match (self.slot, self.kind) {
            (Slot::Param(p), Kind::Real) => p.accepted_range().unwrap_or((None, None)),
            _ => (self.min, self.max),
        }
    }
}

/// The variable with value reference `vr`.
pub fn by_vr(vr: u32) -> Option<&'static Var> {
    VARIABLES.get(vr as usize)
}

/// The value reference of the variable named `name`.
pub fn vr_of(name: &str) -> Option<u32> {
    VARIABLES
        .iter()
        .position(|v| v.name == name)
        .map(|i| i as u32)
}

/// The start value of a variable: parameters from `Config::default()`, inputs from the
/// table; outputs have none (they are zero until the first step).
pub fn start_value(v: &Var) -> Option<Value> {
    match v.slot {
        Slot::Param(p) => Some(p.get(&Params::default())),
        Slot::Input(_) => v.start.map(Value::Real),
        Slot::Output(_) => None,
    }
}

/// The inputs' start values, in input order.
pub fn input_starts() -> [f64; N_INPUTS] {
    let mut out = [0.0; N_INPUTS];
    for v in VARIABLES {
        if let (Slot::Input(i), Some(x)) = (v.slot, v.start) {
            out[i] = x;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use safehri::config::Config;

    #[test]
    fn names_are_unique_and_the_contract_is_complete() {
        let mut names: Vec<_> = VARIABLES.iter().map(|v| v.name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), VARIABLES.len());
        assert_eq!(VARIABLES.len(), 15 + N_INPUTS + N_OUTPUTS);
        let mut inputs = [false; N_INPUTS];
        let mut outputs = [false; N_OUTPUTS];
        for v in VARIABLES {
            match v.slot {
                Slot::Input(i) => inputs[i] = true,
                Slot::Output(i) => outputs[i] = true,
                Slot::Param(_) => assert_eq!(v.causality, Causality::Parameter),
            }
        }
        assert!(inputs.iter().all(|x| *x) && outputs.iter().all(|x| *x));
        for name in [
            "u.x",
            "human_pred_std.vy",
            "interventions",
            "k_phi",
            "u_ref.y",
        ] {
            assert!(vr_of(name).is_some(), "{name}");
        }
    }

    #[test]
    fn start_values_are_the_config_defaults_and_round_trip() {
        let c = Config::default();
        let get = |n: &str| start_value(by_vr(vr_of(n).unwrap()).unwrap()).unwrap();
        assert_eq!(get("dt"), Value::Real(c.dt));
        assert_eq!(get("k_phi"), Value::Real(c.safety.k_phi));
        assert_eq!(get("forgetting"), Value::Real(c.estimator.forgetting));
        assert_eq!(get("uncertainty"), Value::Integer(2));
        assert_eq!(get("safety_enabled"), Value::Boolean(true));
        let mut p = Params::default();
        for v in VARIABLES {
            if let Slot::Param(param) = v.slot {
                let before = param.get(&p);
                param.set(&mut p, before).unwrap();
                assert_eq!(param.get(&p), before, "{}", v.name);
            }
        }
        assert_eq!(p, Params::default());
    }
}
