//! # safehri
//!
//! A co-simulation plugin that keeps a robot safe around a person while it learns how that
//! person moves: Pandya & Liu, "Safe and Efficient Exploration of Human Models During
//! Human-Robot Interaction". Simulators call [`Agent::step`] once per control period with
//! the robot's and the humans' states; the agent adapts its human model (RLS-PA with the
//! parameter-covariance propagation), picks a reference (risk-neutral, risk-seeking,
//! risk-averse or external) and projects it onto the safe controls of the safe set algorithm.
//!
//! Layers (data flows one way, each layer knows only the ones below it):
//! - **core**: `estimate`, `safety`, `explore`, `dynamics`, `human`, `nn` (inference) are pure
//!   math (`wide`: their kernels' AVX2 clones, the same bits); `agent` is the per-step pipeline over them and `any_agent` the same agent with the
//!   dimension chosen at run time; `config` and `error` are shared by all. No file I/O, no
//!   threads, no plotting (`tests/layers.rs` checks the sources).
//! - **front ends**: `capi` (the C ABI; the FMUs are the `safehri-fmu` crate, version-neutral,
//!   under its `safehri-fmi2` and `safehri-fmi3` glue) translate and validate, and hold no
//!   math; `ffi_support` is the pointer checks they share; `files` reads what the front ends
//!   are given (weights files).
//! - **lab** (`lab` feature): the simulated people, the paper's experiments, long runs,
//!   network training, figures and the bench, on top of the same agent.

pub mod agent;
pub mod any_agent;
pub mod budget;
#[cfg(feature = "capi")]
pub mod capi;
pub mod config;
pub mod dynamics;
pub mod error;
pub mod estimate;
pub mod explore;
pub mod ffi_support;
pub mod files;
pub mod finite;
pub mod gaussian;
pub mod human;
#[cfg(feature = "lab")]
pub mod lab;
pub mod nn;
pub mod output;
pub mod safety;
#[cfg(test)]
mod test_support;
pub mod wide;

pub use agent::{
    Agent, HumanObservation, HumanReport, Observation, PlanarAgent, SpatialAgent, StepOutput,
};
pub use config::{Config, CovNorm, Strategy, Uncertainty};
pub use error::{Error, Result};
/// The nalgebra the API's vectors and matrices come from (use this one: another version's
/// types do not mix).
pub use nalgebra;

/// This crate's version (the CLI's `--version`, the Python package's `__version__`).
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The README's Rust code, compiled and run as a doctest (so that it keeps building).
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
