//! The neural-network human model (paper Section VIII): a 4-layer ReLU network of the
//! person's displacement, its input window, normalization and weights file. Its training data
//! and training are in the lab (`lab::dataset`, `lab::train`).
//!
//! Pipeline: `lab::dataset::generate` (gamma = 50 person, mixed robot motions) ->
//! `lab::train::train` (normalized MSE, Adam, deterministic) -> [`weights::MlpWeights`] (JSON,
//! versioned) -> [`weights::MlpWeights::network`] (a raw-space [`mlp::Mlp`]: raw
//! [`input::History`] window in, raw displacement x_H(k+1) - x_H(k) out). The agent adapts
//! the last layer online: varphi = [`mlp::Mlp::last_hidden`] (32 values) plus a bias feature.

pub mod input;
pub mod local;
pub mod mlp;
pub mod normalize;
pub mod weights;

pub use input::{input_len, robot_columns, write_robot_part, History, DEFAULT_HISTORY};
pub use local::LocalAffine;
pub use mlp::{Layer, Mlp, MlpScratch, LAST_HIDDEN};
pub use normalize::Normalization;
pub use weights::{MlpWeights, TrainingInfo};
