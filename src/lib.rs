//! # safehri
//!
//! A co-simulation plugin that keeps a robot safe around a person while it learns how that
//! person moves: Pandya & Liu, "Safe and Efficient Exploration of Human Models During
//! Human-Robot Interaction". Simulators call [`Agent::step`] once per control period with
//! the robot's and the humans' states; the agent adapts its human model (RLS-PA with the
//! parameter-covariance propagation), picks a reference (risk-neutral, risk-seeking,
//! risk-averse or external) and projects it onto the safe controls of the safe set algorithm.
//!
//! Layers: `estimate`, `safety`, `explore`, `dynamics`, `human` are pure math; `agent` is the
//! per-step pipeline; `sim` runs the paper's experiments on the same agent.

pub mod agent;
pub mod bench;
#[cfg(feature = "capi")]
pub mod capi;
pub mod config;
pub mod dynamic;
pub mod dynamics;
pub mod error;
pub mod estimate;
pub mod explore;
pub mod human;
pub mod nn;
pub mod safety;
pub mod sim;

pub use agent::{
    Agent, HumanObservation, HumanReport, Observation, PlanarAgent, SpatialAgent, StepOutput,
};
pub use config::{Config, CovNorm, Strategy, Uncertainty};
pub use error::{Error, Result};
