//! The variable contract of the FMUs: one table of scalars that both standards' model
//! descriptions, the documentation and the get/set functions all read. FMI 2.0 exposes it as
//! it is: its value references are the table positions (0-based), its ModelStructure indices
//! the positions plus one. FMI 3.0 groups the per-person scalars into arrays by their `stem`
//! and leaves out the first release's aliases (`Var::legacy_alias`).
//!
//! The outputs are the core's output contract (`safehri::output`): every step-level channel
//! under its name (`u.x`, `lambda_sea`, ...) and every per-person channel with the person's
//! number (`human_pred[2].vx`, `distance[3]`, ...), matrix channels left out (`human_pred_std`
//! carries the diagonal). The variables of the first release keep their names and value
//! references: `human.*`, `human_goal.*`, `human_pred.*`, `human_pred_std.*`,
//! `prediction_error` and `theta_uncertainty` are person 1's, `safety_active` is
//! `intervention`. Inputs of person slots beyond `humans` are ignored and their outputs are 0.
//! Every slot has a Boolean input `human[i].present` (start true): an absent slot's Real
//! inputs are not read (NaN and infinities are accepted there) and it reports what the core
//! reports for nobody, `phi[i]` = -inf and `distance[i]` = +inf. Every slot has a Boolean
//! input `human_goal[i].known` (start true): a person whose goal is unknown has no goal term
//! in the model (as if the goal were where they stand) and their goal inputs are not read.
//! The goal flags were added after every other variable, at the end of the table, so that no
//! value reference of the release before them changed.

pub use crate::parameters::FMU_MAX_HUMANS;
use crate::parameters::{Param, Params};
pub use crate::types::{Kind, Value};
use safehri::agent::INPUT_LIMIT;
use safehri::config::HumanModelKind;
use safehri::output::{self, Shape, Unit, HUMAN_CHANNELS, STEP_CHANNELS};
use std::sync::LazyLock;

/// The FMI type of an output channel of the contract.
fn kind_of(k: output::Kind) -> Kind {
    match k {
        output::Kind::Real => Kind::Real,
        output::Kind::Integer => Kind::Integer,
        output::Kind::Boolean => Kind::Boolean,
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
    /// The `config` String parameter (TOML text).
    ConfigText,
    /// Index into the input array.
    Input(usize),
    /// Index into the output array.
    Output(usize),
    /// Person slot i's id input (`human_id[i+1]`).
    PersonId(usize),
    /// Person slot i's presence input (`human[i+1].present`).
    Present(usize),
    /// Person slot i's goal-known input (`human_goal[i+1].known`).
    GoalKnown(usize),
}

/// One scalar variable.
#[derive(Clone, Debug)]
pub struct Var {
    /// Structured name.
    pub name: String,
    /// One-line description.
    pub description: String,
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
    /// The person slot (0-based) of a per-person variable (`human[3].x`: 2).
    pub person: Option<usize>,
    /// The name without the person's index (`human[3].x`: `human.x`): what groups the slots
    /// into one array (FMI 3.0).
    pub stem: String,
    /// An alias of the first release (`human.x` for `human[1].x`, `safety_active` for
    /// `intervention`): FMI 2.0 keeps it, FMI 3.0's arrays replace it.
    pub legacy_alias: bool,
}

impl Var {
    /// This variable as person slot `p`'s element of the array `stem`.
    fn of_person(mut self, p: usize, stem: String) -> Var {
        self.person = Some(p);
        self.stem = stem;
        self
    }

    /// This variable as an alias of the first release.
    fn alias(mut self) -> Var {
        self.legacy_alias = true;
        self
    }
}

/// Inputs robot.x, robot.y, robot.vx, robot.vy.
pub const IN_ROBOT: usize = 0;
/// Inputs robot_goal.x, robot_goal.y.
pub const IN_ROBOT_GOAL: usize = 4;
/// Inputs u_ref.x, u_ref.y.
pub const IN_U_REF: usize = 6;
/// Person i (0-based) occupies [x, y, vx, vy, goal x, goal y] from IN_HUMANS + 6 i: the
/// layout of the agent's flat input, so that the first `humans` people are one slice.
pub const IN_HUMANS: usize = 8;
/// Values per person slot.
pub const HUMAN_INPUTS: usize = 6;
/// Number of Real inputs.
pub const N_INPUTS: usize = IN_HUMANS + HUMAN_INPUTS * FMU_MAX_HUMANS;

/// The person slot (0-based) that Real input `i` belongs to, if any.
pub fn person_of_input(i: usize) -> Option<usize> {
    (IN_HUMANS..N_INPUTS)
        .contains(&i)
        .then(|| (i - IN_HUMANS) / HUMAN_INPUTS)
}

/// The planar agent's dimension: the FMU's inputs are x, y.
pub const DIM: usize = 2;

/// Where each output channel's values are stored.
pub struct OutputLayout {
    /// Offset of each step-level channel (None for channels the FMU leaves out).
    pub step: Vec<Option<usize>>,
    /// Offset of each per-person channel for person 0 (None: left out).
    pub human: Vec<Option<usize>>,
    /// Values per person.
    pub per_human: usize,
    /// Offset of person 0's block.
    pub humans_start: usize,
    /// Total number of outputs.
    pub len: usize,
}

impl OutputLayout {
    fn new() -> Self {
        // Consecutive offsets for the channels' values; matrices are left out.
        fn place(at: &mut usize, shape: Shape) -> Option<usize> {
            if shape == Shape::Matrix {
                return None;
            }
            let here = *at;
            *at += shape.len(DIM);
            Some(here)
        }
        let mut at = 0;
        let step: Vec<Option<usize>> = STEP_CHANNELS
            .iter()
            .map(|c| place(&mut at, c.shape))
            .collect();
        let humans_start = at;
        let mut rel = 0;
        let human: Vec<Option<usize>> = HUMAN_CHANNELS
            .iter()
            .map(|c| place(&mut rel, c.shape))
            .collect();
        let per_human = rel;
        OutputLayout {
            step,
            human,
            per_human,
            humans_start,
            len: humans_start + per_human * FMU_MAX_HUMANS,
        }
    }

    /// Offset of value `k` of step channel `name`.
    pub fn step_at(&self, name: &str, k: usize) -> usize {
        let i = STEP_CHANNELS
            .iter()
            .position(|c| c.name == name)
            .expect("a channel");
        self.step[i].expect("an FMU channel") + k
    }

    /// Offset of value `k` of person `p`'s (0-based) channel `name`.
    pub fn human_at(&self, name: &str, p: usize, k: usize) -> usize {
        let i = HUMAN_CHANNELS
            .iter()
            .position(|c| c.name == name)
            .expect("a channel");
        self.humans_start + p * self.per_human + self.human[i].expect("an FMU channel") + k
    }
}

/// The output layout.
pub static LAYOUT: LazyLock<OutputLayout> = LazyLock::new(OutputLayout::new);

/// The largest integer code of a settings enum (the upper bound of its parameter).
fn max_code<T: Copy>(all: &[T], code: fn(T) -> i32) -> f64 {
    all.iter().map(|v| code(*v)).max().unwrap_or(0) as f64
}

fn param(
    name: &str,
    description: impl Into<String>,
    kind: Kind,
    variability: Variability,
    unit: Option<&'static str>,
    bounds: (Option<f64>, Option<f64>),
    p: Param,
) -> Var {
    Var {
        stem: name.into(),
        person: None,
        legacy_alias: false,
        name: name.into(),
        description: description.into(),
        kind,
        causality: Causality::Parameter,
        variability,
        unit,
        min: bounds.0,
        max: bounds.1,
        start: None,
        slot: Slot::Param(p),
    }
}

fn input(name: String, description: String, unit: &'static str, start: f64, i: usize) -> Var {
    Var {
        stem: name.clone(),
        person: None,
        legacy_alias: false,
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
fn output(
    name: String,
    description: String,
    kind: Kind,
    unit: Option<&'static str>,
    i: usize,
) -> Var {
    Var {
        stem: name.clone(),
        person: None,
        legacy_alias: false,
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
const VALIDATED: (Option<f64>, Option<f64>) = (None, None);

/// The inputs' start values make a scene: the robot at rest at (-5, 0) heading for (5, 0),
/// person 1 at rest at (0, 3) walking to (0, -3); the other slots (used when `humans` > 1)
/// stand at (3 i, 6) and walk to (3 i, -6).
fn person_start(p: usize, k: usize) -> f64 {
    match (p, k) {
        (0, 1) => 3.0,
        (0, 5) => -3.0,
        (_, 0) | (_, 4) => 3.0 * p as f64,
        (_, 1) => 6.0,
        (_, 5) => -6.0,
        _ => 0.0,
    }
}

const PERSON_INPUTS: [(&str, &str, &str); HUMAN_INPUTS] = [
    ("human", ".x", "position x"),
    ("human", ".y", "position y"),
    ("human", ".vx", "velocity x"),
    ("human", ".vy", "velocity y"),
    ("human_goal", ".x", "goal x"),
    ("human_goal", ".y", "goal y"),
];

fn build() -> Vec<Var> {
    let layout = &*LAYOUT;
    #[rustfmt::skip]
    let mut v = vec![
        param("strategy", "Reference strategy: 0 risk_neutral, 1 risk_seeking, 2 risk_averse, 3 external (use the input u_ref)", Integer, Fixed, None, (Some(0.0), Some(3.0)), Param::Strategy),
        param("uncertainty", "Estimated blocks of theta: 0 intrinsic, 1 interactive, 2 full", Integer, Fixed, None, (Some(0.0), Some(2.0)), Param::Uncertainty),
        param("human_model", "Human model: 0 linear (RLS-PA); 1 neural network with last-layer adaptation (needs uncertainty = 2); 2 constant velocity", Integer, Fixed, None, (Some(0.0), Some(max_code(HumanModelKind::ALL, HumanModelKind::code))), Param::HumanModel),
        param("seed", "Seed of every random draw of the agent", Integer, Fixed, None, (Some(0.0), None), Param::Seed),
        param("safety_enabled", "The safety monitor filters the reference (phi is reported either way)", Boolean, Tunable, None, (None, None), Param::SafetyEnabled),
        param("dt", "Control period t_s: the agent steps every dt (the communication step of DoStep must divide dt)", Real, Fixed, Some("s"), VALIDATED, Param::Dt),
        param("d_min", "Minimum distance d_min", Real, Tunable, Some("m"), VALIDATED, Param::DMin),
        param("eta", "Safety margin eta_R: where phi >= 0, phi must fall at least this fast", Real, Tunable, Some("m2/s"), VALIDATED, Param::Eta),
        param("lambda0", "lambda_0 of lambda_SEA", Real, Tunable, Some("m2/s"), VALIDATED, Param::Lambda0),
        param("k_phi", "k_phi of the safety index phi = d_min^2 + rho - d^2 - k_phi d_dot", Real, Tunable, Some("m.s"), VALIDATED, Param::KPhi),
        param("u_max", "Control bound |u_i| <= u_max", Real, Fixed, Some("m/s2"), VALIDATED, Param::UMax),
        param("k_p", "Risk-neutral position gain (K = [k_p I, k_v I])", Real, Fixed, Some("1/s2"), VALIDATED, Param::Kp),
        param("k_v", "Risk-neutral velocity gain", Real, Fixed, Some("1/s"), VALIDATED, Param::Kv),
        param("forgetting", "RLS-PA forgetting factor lambda in (0, 1]", Real, Fixed, None, VALIDATED, Param::Forgetting),
        param("w_var", "Process-noise variance, W = w_var I over the person's state [x, y, vx, vy]: one number for the positions (m2) and the velocities (m2/s2), so no single unit", Real, Fixed, None, VALIDATED, Param::WVar),
    ];
    // The first release's inputs, person 1 under its old names.
    let axes = ["x", "y", "vx", "vy"];
    for (k, a) in axes.iter().enumerate() {
        let what = if k < 2 { "position" } else { "velocity" };
        let unit = if k < 2 { "m" } else { "m/s" };
        let start = [-5.0, 0.0, 0.0, 0.0][k];
        v.push(input(
            format!("robot.{a}"),
            format!("Robot {what} {} at the step's time t", &a[a.len() - 1..]),
            unit,
            start,
            IN_ROBOT + k,
        ));
    }
    for (k, (prefix, suffix, what)) in PERSON_INPUTS.iter().enumerate() {
        let unit = if k == 2 || k == 3 { "m/s" } else { "m" };
        v.push(
            input(
                format!("{prefix}{suffix}"),
                format!("Person 1 {what} (the same input as {prefix}[1]{suffix})"),
                unit,
                person_start(0, k),
                IN_HUMANS + k,
            )
            .alias(),
        );
    }
    v.push(input(
        "robot_goal.x".into(),
        "Robot goal x".into(),
        "m",
        5.0,
        IN_ROBOT_GOAL,
    ));
    v.push(input(
        "robot_goal.y".into(),
        "Robot goal y".into(),
        "m",
        0.0,
        IN_ROBOT_GOAL + 1,
    ));
    v.push(input(
        "u_ref.x".into(),
        "External reference acceleration x (used when strategy = 3)".into(),
        "m/s2",
        0.0,
        IN_U_REF,
    ));
    v.push(input(
        "u_ref.y".into(),
        "External reference acceleration y (used when strategy = 3)".into(),
        "m/s2",
        0.0,
        IN_U_REF + 1,
    ));
    // The first release's outputs.
    let step = |name: &str, k: usize| layout.step_at(name, k);
    let first = |name: &str, k: usize| layout.human_at(name, 0, k);
    #[rustfmt::skip]
    let legacy: [(&str, &str, Kind, Option<&'static str>, usize); 19] = [
        ("u.x", "Safe acceleration x to apply until the next sample instant", Real, Some("m/s2"), step("u", 0)),
        ("u.y", "Safe acceleration y to apply until the next sample instant", Real, Some("m/s2"), step("u", 1)),
        ("reference.x", "Reference acceleration x before the monitor", Real, Some("m/s2"), step("reference", 0)),
        ("reference.y", "Reference acceleration y before the monitor", Real, Some("m/s2"), step("reference", 1)),
        ("phi", "Largest safety index phi over the people (> 0: unsafe side)", Real, Some("m2"), step("phi", 0)),
        ("distance", "Smallest robot-person distance", Real, Some("m"), step("distance", 0)),
        ("human_pred.x", "Predicted position x of person 1, x_H(k+1|k) (as human_pred[1].x)", Real, Some("m"), first("human_pred", 0)),
        ("human_pred.y", "Predicted position y of person 1", Real, Some("m"), first("human_pred", 1)),
        ("human_pred.vx", "Predicted velocity x of person 1", Real, Some("m/s"), first("human_pred", 2)),
        ("human_pred.vy", "Predicted velocity y of person 1", Real, Some("m/s"), first("human_pred", 3)),
        ("human_pred_std.x", "Standard deviation of human_pred.x (sqrt of Sigma_H(k+1) diagonal)", Real, Some("m"), first("human_pred_std", 0)),
        ("human_pred_std.y", "Standard deviation of human_pred.y", Real, Some("m"), first("human_pred_std", 1)),
        ("human_pred_std.vx", "Standard deviation of human_pred.vx", Real, Some("m/s"), first("human_pred_std", 2)),
        ("human_pred_std.vy", "Standard deviation of human_pred.vy", Real, Some("m/s"), first("human_pred_std", 3)),
        ("prediction_error", "|x_H(k) - x_H(k|k-1)| of person 1 over the whole state [x, y, vx, vy] (positions in m and velocities in m/s together, so no single unit)", Real, None, first("prediction_error", 0)),
        ("theta_uncertainty", "||Sigma_theta|| of person 1, the norm of the parameter covariance (theta mixes units)", Real, None, first("theta_uncertainty", 0)),
        ("safety_active", "The monitor changed the reference at the latest sample (as intervention)", Boolean, None, step("intervention", 0)),
        ("infeasible", "No control satisfied every constraint at the latest sample (u is the fallback of safety.fallback)", Boolean, None, step("infeasible", 0)),
        ("interventions", "Safety interventions since initialization (cumulative)", Integer, None, step("interventions", 0)),
    ];
    for (name, description, kind, unit, at) in legacy.iter() {
        let o = output(name.to_string(), description.to_string(), *kind, *unit, *at);
        // Person 1's outputs and `safety_active` (= `intervention`) are aliases.
        let step_channel = STEP_CHANNELS
            .iter()
            .any(|c| name.split('.').next() == Some(c.name));
        v.push(if step_channel { o } else { o.alias() });
    }
    // Parameters added later.
    #[rustfmt::skip]
    v.extend([
        param("humans", format!("Number of people the agent guards: person slots 1 to humans are read (1 to {FMU_MAX_HUMANS})"), Integer, Fixed, None, (Some(1.0), Some(FMU_MAX_HUMANS as f64)), Param::Humans),
        param("goal_aware", "Goal-aware exploration: the exploring reference stays within trust |u_neutral| of the risk-neutral one (false: the paper's pure argmax / argmin)", Boolean, Fixed, None, (None, None), Param::GoalAware),
        param("trust", "Trust-region radius of goal-aware exploration, relative to |u_neutral|", Real, Fixed, None, VALIDATED, Param::Trust),
        param("backstop", "Model-free backstop: keep a separation defendable against anyone slower than human_v_max", Boolean, Tunable, None, (None, None), Param::Backstop),
        param("human_v_max", "Largest speed of any person (the backstop's assumption; below the robot's speed limit)", Real, Fixed, Some("m/s"), VALIDATED, Param::HumanVMax),
    ]);
    v.push(Var {
        name: "config".into(),
        description: format!("Configuration text (TOML, the keys of `safehri config`) applied before the other parameters: the parameters set explicitly win over it; dim must be 2 and humans at most {FMU_MAX_HUMANS}"),
        kind: Kind::String,
        causality: Causality::Parameter,
        variability: Fixed,
        unit: None,
        min: None,
        max: None,
        start: None,
        slot: Slot::ConfigText,
        person: None,
        stem: "config".into(),
        legacy_alias: false,
    });
    // Person slots.
    for p in 0..FMU_MAX_HUMANS {
        for (k, (prefix, suffix, what)) in PERSON_INPUTS.iter().enumerate() {
            let unit = if k == 2 || k == 3 { "m/s" } else { "m" };
            v.push(
                input(
                    format!("{prefix}[{}]{suffix}", p + 1),
                    format!("Person {} {what}", p + 1),
                    unit,
                    person_start(p, k),
                    IN_HUMANS + HUMAN_INPUTS * p + k,
                )
                .of_person(p, format!("{prefix}{suffix}")),
            );
        }
    }
    // Person ids: a new id in a slot restarts that slot's model (another person stands there).
    for p in 0..FMU_MAX_HUMANS {
        v.push(Var {
            name: format!("human_id[{}]", p + 1),
            description: format!(
                "Id of the person in slot {}: when it changes, the slot's model restarts from its prior (another person took the slot)",
                p + 1
            ),
            kind: Kind::Integer,
            causality: Causality::Input,
            variability: Variability::Discrete,
            unit: None,
            min: None,
            max: None,
            start: Some(p as f64 + 1.0),
            slot: Slot::PersonId(p),
            person: Some(p),
            stem: "human_id".into(),
            legacy_alias: false,
        });
    }
    // Presence: an absent slot is neither guarded nor adapted on and forgets its person.
    for p in 0..FMU_MAX_HUMANS {
        v.push(Var {
            name: format!("human[{}].present", p + 1),
            description: format!(
                "Someone is in slot {}: false, the slot's Real inputs are not read (NaN is fine), it is neither guarded nor adapted on, reports phi[{0}] = -inf and distance[{0}] = +inf, and whoever takes it next starts from the prior",
                p + 1
            ),
            kind: Kind::Boolean,
            causality: Causality::Input,
            variability: Variability::Discrete,
            unit: None,
            min: None,
            max: None,
            start: Some(1.0),
            slot: Slot::Present(p),
            person: Some(p),
            stem: "human.present".into(),
            legacy_alias: false,
        });
    }
    // Every channel of the output contract not named above.
    for (c, at) in STEP_CHANNELS.iter().zip(&layout.step) {
        let Some(at) = at else { continue };
        for k in 0..c.shape.len(DIM) {
            let name = format!("{}{}", c.name, c.shape.suffix(k, DIM));
            if !v.iter().any(|x| x.name == name) {
                v.push(output(
                    name,
                    c.description.into(),
                    kind_of(c.kind),
                    unit_of(c.unit, c.shape, k),
                    at + k,
                ));
            }
        }
    }
    for p in 0..FMU_MAX_HUMANS {
        for c in HUMAN_CHANNELS {
            if c.shape == Shape::Matrix {
                continue;
            }
            for k in 0..c.shape.len(DIM) {
                let suffix = c.shape.suffix(k, DIM);
                v.push(
                    output(
                        format!("{}[{}]{suffix}", c.name, p + 1),
                        format!("{} (person {})", c.description, p + 1),
                        kind_of(c.kind),
                        unit_of(c.unit, c.shape, k),
                        layout.human_at(c.name, p, k),
                    )
                    .of_person(p, format!("{}{suffix}", c.name)),
                );
            }
        }
    }
    // Added after everything above (value references from `GOAL_KNOWN_START` on): whose goal
    // is known. Without a goal the features see the goal where the person is.
    for p in 0..FMU_MAX_HUMANS {
        v.push(Var {
            name: format!("human_goal[{}].known", p + 1),
            description: format!(
                "The goal of the person in slot {} is known: false, `human_goal[{0}].x` and `.y` are not read (NaN is fine) and the person is predicted as if their goal were where they stand (no goal term; the goal block of theta is neither used nor learned)",
                p + 1
            ),
            kind: Kind::Boolean,
            causality: Causality::Input,
            variability: Variability::Discrete,
            unit: None,
            min: None,
            max: None,
            start: Some(1.0),
            slot: Slot::GoalKnown(p),
            person: Some(p),
            stem: "human_goal.known".into(),
            legacy_alias: false,
        });
    }
    debug_assert_eq!(v.len(), GOAL_KNOWN_START + FMU_MAX_HUMANS);
    v
}

/// Value reference of `human_goal[1].known`: the number of variables of the release before
/// the goal flags (733), whose value references are unchanged.
pub const GOAL_KNOWN_START: usize = 733;

fn unit_of(u: Unit, shape: Shape, k: usize) -> Option<&'static str> {
    u.of(shape, k, DIM)
}

/// Every variable, in value-reference order (the first release's 48 first, at their old
/// value references). Bounds (`Var::bounds`) are inclusive and exactly what the FMU accepts
/// (a test probes each one and its neighbouring doubles).
pub static VARIABLES: LazyLock<Vec<Var>> = LazyLock::new(build);

/// Number of outputs (all stored as f64: Booleans as 0/1, Integers exactly).
pub fn n_outputs() -> usize {
    LAYOUT.len
}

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

/// The name of Real input `i` (a person's input by its indexed name, `human[1].x`).
pub fn input_name(i: usize) -> &'static str {
    VARIABLES
        .iter()
        .rev()
        .find(|v| v.slot == Slot::Input(i))
        .map_or("?", |v| v.name.as_str())
}

/// The value reference of the variable named `name`.
pub fn vr_of(name: &str) -> Option<u32> {
    VARIABLES
        .iter()
        .position(|v| v.name == name)
        .map(|i| i as u32)
}

/// The start value of a variable: parameters from `Config::default()`, inputs from the
/// table; outputs and the String parameter have none here (`config` starts empty).
pub fn start_value(v: &Var) -> Option<Value> {
    match v.slot {
        Slot::Param(p) => Some(p.get(&Params::default())),
        Slot::Input(_) => v.start.map(Value::Real),
        Slot::PersonId(_) => v.start.map(|x| Value::Integer(x as i32)),
        Slot::Present(_) | Slot::GoalKnown(_) => v.start.map(|x| Value::Boolean(x != 0.0)),
        Slot::Output(_) | Slot::ConfigText => None,
    }
}

/// The person ids' start values (slot i: i + 1).
pub fn id_starts() -> Vec<i32> {
    (1..=FMU_MAX_HUMANS as i32).collect()
}

/// The presence inputs' start values (every slot present).
pub fn present_starts() -> Vec<bool> {
    vec![true; FMU_MAX_HUMANS]
}

/// The goal-known inputs' start values (every goal known).
pub fn goal_known_starts() -> Vec<bool> {
    vec![true; FMU_MAX_HUMANS]
}

/// The inputs' start values, in input order.
pub fn input_starts() -> Vec<f64> {
    let mut out = vec![0.0; N_INPUTS];
    for v in VARIABLES.iter() {
        if let (Slot::Input(i), Some(x)) = (v.slot, v.start) {
            out[i] = x;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_settings_reference_names_every_fmu_parameter_under_its_key() {
        use crate::parameters::ALL;
        use safehri::config::reference::{setting, SETTINGS};
        for p in ALL {
            let name = &VARIABLES
                .iter()
                .find(|v| v.slot == Slot::Param(p))
                .expect("every parameter is a variable")
                .name;
            let row = setting(p.key()).unwrap_or_else(|| panic!("no settings row {}", p.key()));
            assert_eq!(row.fmu, Some(name.as_str()), "{}", p.key());
            // The key is the field the parameter really sets: a value set through the
            // parameter reads back under the key.
            let mut params = Params::default();
            let before = safehri::config::reference::flatten(&params.config);
            // Another accepted value: half (or 0.25 for 0), the next or the previous code, not.
            let candidates = match p.get(&params) {
                Value::Real(x) => vec![Value::Real(if x == 0.0 { 0.25 } else { x * 0.5 })],
                Value::Integer(i) => vec![Value::Integer(i + 1), Value::Integer(i - 1)],
                Value::Boolean(b) => vec![Value::Boolean(!b)],
            };
            let ok = candidates
                .into_iter()
                .any(|v| p.set(&mut params, v).is_ok());
            assert!(ok, "{name}: no other value accepted");
            let after = safehri::config::reference::flatten(&params.config);
            let changed: Vec<&str> = before
                .iter()
                .zip(&after)
                .filter(|(a, b)| a != b)
                .map(|(a, _)| a.0.as_str())
                .collect();
            assert_eq!(changed, [p.key()], "{name}");
        }
        let named = SETTINGS.iter().filter(|s| s.fmu.is_some()).count();
        assert_eq!(
            named,
            ALL.len(),
            "a row names an FMU parameter that does not exist"
        );
    }
    use safehri::config::Config;

    #[test]
    fn names_are_unique_and_the_contract_is_complete() {
        let mut names: Vec<&str> = VARIABLES.iter().map(|v| v.name.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), VARIABLES.len());
        let mut inputs = [false; N_INPUTS];
        let mut outputs = vec![false; n_outputs()];
        for v in VARIABLES.iter() {
            match v.slot {
                Slot::Input(i) => inputs[i] = true,
                Slot::Output(i) => outputs[i] = true,
                Slot::Param(_) | Slot::ConfigText => assert_eq!(v.causality, Causality::Parameter),
                Slot::PersonId(_) | Slot::Present(_) | Slot::GoalKnown(_) => {
                    assert_eq!(v.causality, Causality::Input)
                }
            }
        }
        assert!(inputs.iter().all(|x| *x) && outputs.iter().all(|x| *x));
        for name in [
            "u.x",
            "human_pred_std.vy",
            "interventions",
            "k_phi",
            "u_ref.y",
            "human[8].vy",
            "human_goal[3].x",
            "human_pred[8].vx",
            "distance[5]",
            "backstop_phi",
            "objective_neutral",
            "config",
            "humans",
        ] {
            assert!(vr_of(name).is_some(), "{name}");
        }
    }

    /// The first release's variables keep their value references and storage.
    #[test]
    fn the_first_release_keeps_its_value_references() {
        let old = [
            "strategy",
            "uncertainty",
            "human_model",
            "seed",
            "safety_enabled",
            "dt",
            "d_min",
            "eta",
            "lambda0",
            "k_phi",
            "u_max",
            "k_p",
            "k_v",
            "forgetting",
            "w_var",
            "robot.x",
            "robot.y",
            "robot.vx",
            "robot.vy",
            "human.x",
            "human.y",
            "human.vx",
            "human.vy",
            "human_goal.x",
            "human_goal.y",
            "robot_goal.x",
            "robot_goal.y",
            "u_ref.x",
            "u_ref.y",
            "u.x",
            "u.y",
            "reference.x",
            "reference.y",
            "phi",
            "distance",
            "human_pred.x",
            "human_pred.y",
            "human_pred.vx",
            "human_pred.vy",
            "human_pred_std.x",
            "human_pred_std.y",
            "human_pred_std.vx",
            "human_pred_std.vy",
            "prediction_error",
            "theta_uncertainty",
            "safety_active",
            "infeasible",
            "interventions",
        ];
        for (vr, name) in old.iter().enumerate() {
            assert_eq!(vr_of(name), Some(vr as u32), "{name}");
        }
        // Aliases share storage with the indexed names.
        let slot = |n: &str| by_vr(vr_of(n).unwrap()).unwrap().slot;
        assert_eq!(slot("human.vx"), slot("human[1].vx"));
        assert_eq!(slot("human_goal.y"), slot("human_goal[1].y"));
        assert_eq!(slot("human_pred.y"), slot("human_pred[1].y"));
        assert_eq!(slot("prediction_error"), slot("prediction_error[1]"));
        assert_eq!(slot("safety_active"), slot("intervention"));
        assert_ne!(slot("distance"), slot("distance[1]"));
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
        assert_eq!(get("humans"), Value::Integer(1));
        assert_eq!(get("trust"), Value::Real(c.explore.trust));
        let mut p = Params::default();
        for v in VARIABLES.iter() {
            if let Slot::Param(param) = v.slot {
                let before = param.get(&p);
                param.set(&mut p, before).unwrap();
                assert_eq!(param.get(&p), before, "{}", v.name);
            }
        }
        assert_eq!(p.config, Params::default().config);
    }
}
