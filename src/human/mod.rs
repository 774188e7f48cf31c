//! The person: the simulated potential-field human (the truth in experiments) and the
//! features g_H / varphi the robot's linear human model is built on.

pub mod features;
pub mod potential_field;

pub use features::{feature_vector, FeatureLayout};
pub use potential_field::PotentialFieldHuman;
