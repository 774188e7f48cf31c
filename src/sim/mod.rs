//! The paper's experiments (Sections VII and IX), run on the same `Agent` the FFIs expose:
//! episodes against the simulated potential-field human, the metrics, the grid of
//! uncertainty x strategy x safety, the influence study, and the report files.

pub mod episode;
pub mod experiments;
pub mod long_run;
pub mod metrics;
pub mod people;
pub mod report;
pub mod svg;

pub use episode::{run_episode, EpisodeLog, Scene, SceneSettings};
pub use experiments::{reproduce, ExperimentSettings, Summary};
