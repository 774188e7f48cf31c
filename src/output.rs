//! The flat output contract: what one step produced, in fixed-size arrays, and the one table
//! of channels (name, unit, meaning, shape) that every front end reads. The C ABI's structs,
//! the FMU's output variables and the Python package's dictionaries are translations of this
//! table (each checked against it by a test), never definitions of their own.
//!
//! Adding an output: a field of `StepOutput` or `HumanReport` (src/agent/mod.rs) that the agent
//! fills, the field here with its `from_step` / `from_report` line, and its channel row. The
//! FMU and Python pick it up from the table; C reads it with `safehri_output_value`.

use crate::agent::{HumanReport, StepOutput};

/// Largest state dimension (spatial: 6).
pub const MAX_STATE: usize = 6;
/// Largest position dimension (spatial: 3).
pub const MAX_POS: usize = 3;

/// Step-level outputs; entries past the agent's dimension are zero.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlatOutput {
    /// Position dimension D of the agent.
    pub dim: usize,
    /// Number of people guarded.
    pub humans: usize,
    /// u*.
    pub u: [f64; MAX_POS],
    /// u_ref.
    pub reference: [f64; MAX_POS],
    /// Largest phi over the people.
    pub phi: f64,
    /// Smallest distance to a person.
    pub distance: f64,
    /// lambda_SEA of the most critical person.
    pub lambda_sea: f64,
    /// The monitor changed the reference.
    pub intervention: bool,
    /// No control satisfied every constraint.
    pub infeasible: bool,
    /// Interventions since reset.
    pub interventions: u64,
    /// Steps since reset.
    pub steps: u64,
    /// Safe reachable-set size.
    pub reachable_set: f64,
    /// J(u_ref) when exploring, NaN otherwise.
    pub objective: f64,
    /// J at the risk-neutral reference when exploring, NaN otherwise.
    pub objective_neutral: f64,
    /// Largest backstop index over the people (-inf without the backstop).
    pub backstop_phi: f64,
}

impl Default for FlatOutput {
    fn default() -> Self {
        FlatOutput {
            dim: 0,
            humans: 0,
            u: [0.0; MAX_POS],
            reference: [0.0; MAX_POS],
            phi: 0.0,
            distance: 0.0,
            lambda_sea: 0.0,
            intervention: false,
            infeasible: false,
            interventions: 0,
            steps: 0,
            reachable_set: 0.0,
            objective: f64::NAN,
            objective_neutral: f64::NAN,
            backstop_phi: f64::NEG_INFINITY,
        }
    }
}

fn padded<const M: usize>(src: &[f64]) -> [f64; M] {
    let mut out = [0.0; M];
    out[..src.len()].copy_from_slice(src);
    out
}

impl FlatOutput {
    /// The flat form of a typed step output of `humans` people.
    #[inline]
    pub fn from_step<const D: usize, const N: usize>(o: &StepOutput<D, N>, humans: usize) -> Self {
        FlatOutput {
            dim: D,
            humans,
            u: padded(o.u.as_slice()),
            reference: padded(o.reference.as_slice()),
            phi: o.phi,
            distance: o.distance,
            lambda_sea: o.lambda_sea,
            intervention: o.intervention,
            infeasible: o.infeasible,
            interventions: o.interventions,
            steps: o.steps,
            reachable_set: o.reachable_set,
            objective: o.objective,
            objective_neutral: o.objective_neutral,
            backstop_phi: o.backstop_phi,
        }
    }
}

/// Per-person outputs; entries past the state dimension are zero.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlatHuman {
    /// State dimension N = 2D.
    pub states: usize,
    /// x_H(k+1|k).
    pub predicted: [f64; MAX_STATE],
    /// Standard deviations of x_H(k+1|k): sqrt of the diagonal of Sigma_H(k+1).
    pub predicted_std: [f64; MAX_STATE],
    /// Sigma_H(k+1), row-major N x N.
    pub covariance: [f64; MAX_STATE * MAX_STATE],
    /// |x_H(k) - x_H(k|k-1)|.
    pub prediction_error: f64,
    /// ||Sigma_theta||.
    pub theta_uncertainty: f64,
    /// phi with respect to this person.
    pub phi: f64,
    /// Distance to this person.
    pub distance: f64,
    /// lambda_SEA of this person.
    pub lambda_sea: f64,
}

impl Default for FlatHuman {
    fn default() -> Self {
        FlatHuman {
            states: 0,
            predicted: [0.0; MAX_STATE],
            predicted_std: [0.0; MAX_STATE],
            covariance: [0.0; MAX_STATE * MAX_STATE],
            prediction_error: 0.0,
            theta_uncertainty: 0.0,
            phi: 0.0,
            distance: 0.0,
            lambda_sea: 0.0,
        }
    }
}

impl FlatHuman {
    /// The flat form of a person's report.
    #[inline]
    pub fn from_report<const N: usize>(r: &HumanReport<N>) -> Self {
        let mut h = FlatHuman {
            states: N,
            predicted: padded(r.predicted.as_slice()),
            prediction_error: r.prediction_error,
            theta_uncertainty: r.theta_uncertainty,
            phi: r.phi,
            distance: r.distance,
            lambda_sea: r.lambda_sea,
            ..FlatHuman::default()
        };
        for i in 0..N {
            h.predicted_std[i] = r.covariance[(i, i)].max(0.0).sqrt();
            for j in 0..N {
                h.covariance[i * N + j] = r.covariance[(i, j)];
            }
        }
        h
    }
}

/// How a channel's values are laid out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    /// One value.
    Scalar,
    /// D values, one per axis (x, y, z).
    Axes,
    /// N = 2D values, positions then velocities (x, y, z, vx, vy, vz).
    State,
    /// N x N values, row-major.
    Matrix,
}

impl Shape {
    /// Number of values for an agent of dimension `dim`.
    pub fn len(self, dim: usize) -> usize {
        match self {
            Shape::Scalar => 1,
            Shape::Axes => dim,
            Shape::State => 2 * dim,
            Shape::Matrix => 4 * dim * dim,
        }
    }

    /// Suffix of value `k` ("" for a scalar, ".x", ".vy", `"[2,3]"`), for an agent of `dim`.
    pub fn suffix(self, k: usize, dim: usize) -> String {
        const AXES: [&str; 3] = ["x", "y", "z"];
        match self {
            Shape::Scalar => String::new(),
            Shape::Axes => format!(".{}", AXES[k]),
            Shape::State if k < dim => format!(".{}", AXES[k]),
            Shape::State => format!(".v{}", AXES[k - dim]),
            Shape::Matrix => format!("[{},{}]", k / (2 * dim), k % (2 * dim)),
        }
    }
}

/// What kind of value a channel carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A real number.
    Real,
    /// A count (exact in f64 below 2^53).
    Integer,
    /// A flag (0 or 1).
    Boolean,
}

/// Units of a channel: one for every value, or one for positions and one for velocities.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unit {
    /// Dimensionless or mixed (the description says why).
    None,
    /// The same unit for every value.
    Same(&'static str),
    /// Positions, then velocities (Shape::State).
    PositionVelocity(&'static str, &'static str),
}

impl Unit {
    /// The unit of value `k` of a channel of `shape` for an agent of `dim`.
    pub fn of(self, shape: Shape, k: usize, dim: usize) -> Option<&'static str> {
        match self {
            Unit::None => None,
            Unit::Same(u) => Some(u),
            Unit::PositionVelocity(p, v) => match shape {
                Shape::State if k >= dim => Some(v),
                _ => Some(p),
            },
        }
    }
}

/// One output channel of the contract.
pub struct Channel<T: 'static> {
    /// Name (snake_case): the key in Python and the FMU's variable name (per-person channels
    /// get `[i]` there, i = 1, 2, ...); a step-level and a per-person channel may share a name
    /// (`distance` is the smallest, `distance[i]` person i's).
    pub name: &'static str,
    /// One line for the documentation of every front end.
    pub description: &'static str,
    /// Value kind.
    pub kind: Kind,
    /// Units.
    pub unit: Unit,
    /// Layout.
    pub shape: Shape,
    /// Value `k` of the channel.
    pub read: fn(&T, usize) -> f64,
}

/// Step-level channels.
#[rustfmt::skip]
pub static STEP_CHANNELS: &[Channel<FlatOutput>] = &[
    Channel { name: "u", description: "Safe acceleration u* to apply until the next step", kind: Kind::Real, unit: Unit::Same("m/s2"), shape: Shape::Axes, read: |o, k| o.u[k] },
    Channel { name: "reference", description: "Reference acceleration u_ref before the monitor", kind: Kind::Real, unit: Unit::Same("m/s2"), shape: Shape::Axes, read: |o, k| o.reference[k] },
    Channel { name: "phi", description: "Largest safety index phi over the people (> 0: unsafe side)", kind: Kind::Real, unit: Unit::Same("m2"), shape: Shape::Scalar, read: |o, _| o.phi },
    Channel { name: "distance", description: "Smallest robot-person distance", kind: Kind::Real, unit: Unit::Same("m"), shape: Shape::Scalar, read: |o, _| o.distance },
    Channel { name: "lambda_sea", description: "lambda_SEA (uncertainty margin) of the most critical person", kind: Kind::Real, unit: Unit::Same("m2/s"), shape: Shape::Scalar, read: |o, _| o.lambda_sea },
    Channel { name: "intervention", description: "The monitor changed the reference at this step", kind: Kind::Boolean, unit: Unit::None, shape: Shape::Scalar, read: |o, _| o.intervention as u8 as f64 },
    Channel { name: "infeasible", description: "No control satisfied every constraint (u is the fallback of safety.fallback)", kind: Kind::Boolean, unit: Unit::None, shape: Shape::Scalar, read: |o, _| o.infeasible as u8 as f64 },
    Channel { name: "interventions", description: "Safety interventions since the start or the last reset", kind: Kind::Integer, unit: Unit::None, shape: Shape::Scalar, read: |o, _| o.interventions as f64 },
    Channel { name: "steps", description: "Steps since the start or the last reset, this one included", kind: Kind::Integer, unit: Unit::None, shape: Shape::Scalar, read: |o, _| o.steps as f64 },
    Channel { name: "reachable_set", description: "Size of the safe one-step reachable set (paper Section IX-B): the D-dimensional volume of the states reachable in one period, positions (m) and velocities (m/s) in one state space, so no single unit", kind: Kind::Real, unit: Unit::None, shape: Shape::Scalar, read: |o, _| o.reachable_set },
    Channel { name: "objective", description: "Exploration objective at u_ref: ||Sigma_theta(k+2)|| or the information gain (explore.objective; NaN unless exploring)", kind: Kind::Real, unit: Unit::None, shape: Shape::Scalar, read: |o, _| o.objective },
    Channel { name: "objective_neutral", description: "J at the risk-neutral reference (NaN unless exploring): the gain of exploring is objective - objective_neutral", kind: Kind::Real, unit: Unit::None, shape: Shape::Scalar, read: |o, _| o.objective_neutral },
    Channel { name: "backstop_phi", description: "Largest backstop index over the people (> 0: inside the protective separation; -inf without the backstop)", kind: Kind::Real, unit: Unit::Same("m"), shape: Shape::Scalar, read: |o, _| o.backstop_phi },
];

/// Per-person channels.
#[rustfmt::skip]
pub static HUMAN_CHANNELS: &[Channel<FlatHuman>] = &[
    Channel { name: "human_pred", description: "Predicted state x_H(k+1|k) of the person", kind: Kind::Real, unit: Unit::PositionVelocity("m", "m/s"), shape: Shape::State, read: |h, k| h.predicted[k] },
    Channel { name: "human_pred_std", description: "Standard deviation of the prediction (sqrt of the diagonal of Sigma_H(k+1))", kind: Kind::Real, unit: Unit::PositionVelocity("m", "m/s"), shape: Shape::State, read: |h, k| h.predicted_std[k] },
    Channel { name: "human_cov", description: "Sigma_H(k+1), the covariance of the prediction (row-major; entries mix m and m/s)", kind: Kind::Real, unit: Unit::None, shape: Shape::Matrix, read: |h, k| h.covariance[k] },
    Channel { name: "prediction_error", description: "|x_H(k) - x_H(k|k-1)| over the whole state (positions and velocities together, so no single unit)", kind: Kind::Real, unit: Unit::None, shape: Shape::Scalar, read: |h, _| h.prediction_error },
    Channel { name: "theta_uncertainty", description: "||Sigma_theta||, the norm of the parameter covariance (theta mixes units)", kind: Kind::Real, unit: Unit::None, shape: Shape::Scalar, read: |h, _| h.theta_uncertainty },
    Channel { name: "phi", description: "Safety index phi with respect to this person", kind: Kind::Real, unit: Unit::Same("m2"), shape: Shape::Scalar, read: |h, _| h.phi },
    Channel { name: "distance", description: "Distance robot-person", kind: Kind::Real, unit: Unit::Same("m"), shape: Shape::Scalar, read: |h, _| h.distance },
    Channel { name: "lambda_sea", description: "lambda_SEA of this person", kind: Kind::Real, unit: Unit::Same("m2/s"), shape: Shape::Scalar, read: |h, _| h.lambda_sea },
];

/// The step-level channel called `name`.
pub fn step_channel(name: &str) -> Option<&'static Channel<FlatOutput>> {
    STEP_CHANNELS.iter().find(|c| c.name == name)
}

/// The per-person channel called `name`.
pub fn human_channel(name: &str) -> Option<&'static Channel<FlatHuman>> {
    HUMAN_CHANNELS.iter().find(|c| c.name == name)
}

/// The channel tables as Markdown (docs/outputs.md holds this; a test checks it is fresh).
pub fn markdown_tables() -> String {
    fn rows<T>(out: &mut String, channels: &[Channel<T>]) {
        out.push_str("| channel | values | kind | unit | meaning |\n|---|---|---|---|---|\n");
        for c in channels {
            let values = match c.shape {
                Shape::Scalar => "1".to_string(),
                Shape::Axes => "D (x, y[, z])".to_string(),
                Shape::State => "2D (x, y[, z], vx, vy[, vz])".to_string(),
                Shape::Matrix => "(2D)^2, row-major".to_string(),
            };
            let unit = match c.unit {
                Unit::None => String::new(),
                Unit::Same(u) => u.to_string(),
                Unit::PositionVelocity(p, v) => format!("{p}, {v}"),
            };
            let kind = match c.kind {
                Kind::Real => "real",
                Kind::Integer => "integer",
                Kind::Boolean => "boolean",
            };
            out.push_str(&format!(
                "| `{}` | {values} | {kind} | {unit} | {} |\n",
                c.name, c.description
            ));
        }
    }
    let mut out = String::from("Step-level channels:\n\n");
    rows(&mut out, STEP_CHANNELS);
    out.push_str("\nPer-person channels (one set per person guarded):\n\n");
    rows(&mut out, HUMAN_CHANNELS);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix4, Vector2, Vector4};

    #[test]
    fn channel_names_are_unique_per_table_and_every_value_is_read() {
        for names in [
            STEP_CHANNELS.iter().map(|c| c.name).collect::<Vec<_>>(),
            HUMAN_CHANNELS.iter().map(|c| c.name).collect::<Vec<_>>(),
        ] {
            let mut sorted = names.clone();
            sorted.sort();
            sorted.dedup();
            assert_eq!(sorted.len(), names.len());
        }
        // Distinct values in every field: each channel reads its own.
        let o = FlatOutput {
            dim: 2,
            humans: 1,
            u: [1.0, 2.0, 0.0],
            reference: [3.0, 4.0, 0.0],
            phi: 5.0,
            distance: 6.0,
            lambda_sea: 7.0,
            intervention: true,
            infeasible: false,
            interventions: 8,
            steps: 9,
            reachable_set: 10.0,
            objective: 11.0,
            objective_neutral: 12.0,
            backstop_phi: 13.0,
        };
        let mut seen = Vec::new();
        for c in STEP_CHANNELS {
            for k in 0..c.shape.len(2) {
                seen.push((c.read)(&o, k));
            }
        }
        assert_eq!(
            seen,
            [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 1.0, 0.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0]
        );
    }

    #[test]
    fn a_report_flattens_with_its_standard_deviations() {
        let r = HumanReport::<4> {
            predicted: Vector4::new(1.0, 2.0, 3.0, 4.0),
            covariance: Matrix4::from_diagonal(&Vector4::new(4.0, 9.0, 16.0, 25.0)),
            prediction_error: 0.5,
            residual_covariance: Matrix4::zeros(),
            phi: -3.0,
            distance: 7.0,
            lambda_sea: 2.0,
            theta_uncertainty: 0.1,
        };
        let h = FlatHuman::from_report(&r);
        assert_eq!(h.predicted_std[..4], [2.0, 3.0, 4.0, 5.0]);
        assert_eq!(h.covariance[5], 9.0);
        assert_eq!(h.covariance[15], 25.0);
        assert_eq!((h.states, h.distance, h.phi), (4, 7.0, -3.0));
        let c = human_channel("human_pred").unwrap();
        assert_eq!((c.read)(&h, 3), 4.0);
        assert_eq!(c.shape.suffix(3, 2), ".vy");
        assert_eq!(c.unit.of(c.shape, 3, 2), Some("m/s"));
        assert_eq!(Shape::Matrix.suffix(5, 2), "[1,1]");
        let _ = Vector2::<f64>::zeros();
    }
}
