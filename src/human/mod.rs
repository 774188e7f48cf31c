//! What the robot knows about people: the features g_H / varphi its human model is built on
//! and the nominal model (the potential field of eq. u_H_sim written in those features), and
//! the constant-velocity person (`constant_velocity`, a baseline and a model of its own). The
//! simulated people of the experiments are in the lab (`lab::potential_field`,
//! `lab::people`).

pub mod constant_velocity;
pub mod features;
pub mod nominal;

pub use features::{feature_vector, FeatureLayout};
pub use nominal::nominal_theta;
