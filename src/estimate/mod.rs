//! Human-model estimation: RLS parameter adaptation with forgetting and the propagation of the
//! parameter-error covariance (paper Section V), and the linear human model built on it.

pub mod calibration;
pub mod candidates;
pub mod model;
pub mod network;
pub mod plausible;
pub mod residual;
pub mod rls;

pub use calibration::CoverageCalibration;
pub use candidates::{AffineCandidates, CandidateMap};
pub use model::HumanModel;
pub use residual::ResidualCovariance;
pub use rls::{CandidateProducts, Covariance, EvaluationPoint, NextStep, RlsParams};
