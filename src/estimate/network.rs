//! The built-in trained network (`assets/mlp_default.json`, made by
//! `safehri train-mlp --out assets/mlp_default.json` with the default seed), so that the
//! network model works in the CLI, the C ABI and the FMU without a training step.

use crate::config::Config;
use crate::error::{Error, Result};
use crate::nn::MlpWeights;

/// The built-in weights file, as text.
pub const DEFAULT_WEIGHTS_JSON: &str = include_str!("../../assets/mlp_default.json");

/// The built-in weights.
pub fn default_weights() -> Result<MlpWeights> {
    MlpWeights::from_json(DEFAULT_WEIGHTS_JSON)
}

/// The weights `config` asks for: `config.network.weights` (a path) or the built-in ones.
pub fn configured_weights(config: &Config) -> Result<MlpWeights> {
    let path = &config.network.weights;
    if path.is_empty() {
        return default_weights();
    }
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::Weights(format!("cannot read `{path}`: {e}")))?;
    MlpWeights::from_json(&text)
}
