//! `safehri._native`: the Python binding of safehri. Glue only: it turns Python values
//! (configs, numpy arrays) into the core's inputs and the core's flat output contract
//! (`safehri::output`: FlatOutput, FlatHuman and their channel tables) into Python values.
//! No math and no channel names of its own: every output is read through the tables.

// Its own workspace, so the root's workspace lints are repeated here (plus the FFI rule: every
// unsafe block says why it holds).
#![warn(
    clippy::undocumented_unsafe_blocks,
    unsafe_op_in_unsafe_fn,
    missing_docs
)]

mod agent;
mod campaign;
mod config;
mod errors;
mod recording;

use pyo3::prelude::*;

/// The core crate's version (what `safehri.__version__` reports).
const CORE_VERSION: &str = safehri::VERSION;

/// One row of a channel table as a Python tuple: (name, kind, unit, shape, description).
fn channel_rows<T>(
    channels: &[safehri::output::Channel<T>],
) -> Vec<(String, String, String, String, String)> {
    use safehri::output::{Kind, Shape, Unit};
    channels
        .iter()
        .map(|c| {
            let kind = match c.kind {
                Kind::Real => "real",
                Kind::Integer => "integer",
                Kind::Boolean => "boolean",
            };
            let unit = match c.unit {
                Unit::None => String::new(),
                Unit::Same(u) => u.to_string(),
                Unit::PositionVelocity(p, v) => format!("{p}, {v}"),
            };
            let shape = match c.shape {
                Shape::Scalar => "scalar",
                Shape::Axes => "axes",
                Shape::State => "state",
                Shape::Matrix => "matrix",
            };
            (
                c.name.to_string(),
                kind.to_string(),
                unit,
                shape.to_string(),
                c.description.to_string(),
            )
        })
        .collect()
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", CORE_VERSION)?;
    m.add(
        "STEP_CHANNELS",
        channel_rows(safehri::output::STEP_CHANNELS),
    )?;
    m.add(
        "HUMAN_CHANNELS",
        channel_rows(safehri::output::HUMAN_CHANNELS),
    )?;
    m.add("MAX_HUMANS", safehri::config::MAX_HUMANS)?;
    m.add_class::<agent::Agent>()?;
    m.add_class::<agent::StepResult>()?;
    m.add_function(wrap_pyfunction!(config::default_config, m)?)?;
    m.add_function(wrap_pyfunction!(config::check_config, m)?)?;
    m.add_function(wrap_pyfunction!(campaign::run_episodes, m)?)?;
    m.add_function(wrap_pyfunction!(campaign::clopper_pearson, m)?)?;
    m.add_class::<recording::Recording>()?;
    m.add_function(wrap_pyfunction!(recording::read_recording, m)?)?;
    m.add("PERSON_KINDS", campaign::person_kinds())?;
    m.add("EPISODE_STRATEGIES", campaign::episode_strategies())?;
    Ok(())
}
