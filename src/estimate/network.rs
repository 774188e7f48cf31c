//! The built-in trained network (`assets/mlp_default.json`, made by
//! `safehri train-mlp --out assets/mlp_default.json` with the default seed), so that the
//! network model works in the CLI, the C ABI and the FMU without a training step. Other
//! weights come in as values (`files::read_weights` reads a file for the front ends).

use crate::error::Result;
use crate::nn::MlpWeights;

/// The built-in weights file, as text.
pub const DEFAULT_WEIGHTS_JSON: &str = include_str!("../../assets/mlp_default.json");

/// The built-in weights.
pub fn default_weights() -> Result<MlpWeights> {
    MlpWeights::from_json(DEFAULT_WEIGHTS_JSON)
}
