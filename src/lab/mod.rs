//! The lab: everything that runs *on top of* the agent and is not part of what a simulator
//! links: the simulated people, scenes and episodes, the paper's experiments and their
//! report files and figures, long runs and safety campaigns, network training, and the
//! benchmark timings. The core (`agent`, `estimate`, `safety`, `explore`, `dynamics`, `human`,
//! `nn`) never imports the lab; the lab never reaches into the front ends' glue. Built with the
//! `lab` feature (on by default; the FMU builds the library without it).

pub mod bench;
pub mod claims;
pub mod crowd;
pub mod dataset;
pub mod episode;
pub mod experiments;
pub mod exploration;
pub mod heldout;
pub mod long_run;
pub mod metrics;
pub mod people;
pub mod potential_field;
pub mod predict;
pub mod recording;
pub mod replay;
pub mod report;
pub mod reproduction;
pub mod scene;
pub mod slots;
pub mod stats;
pub mod svg;
pub mod train;

pub use dataset::{generate, Dataset, DatasetConfig};
pub use episode::{run_episode, EpisodeLog};
pub use experiments::{ExperimentSettings, Summary};
pub use potential_field::PotentialFieldHuman;
pub use reproduction::{confirm, reproduce};
pub use scene::{Scene, SceneSettings};
pub use train::{displacement_mse, hold_mse, train, train_on, TrainConfig};
