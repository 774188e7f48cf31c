//! What the monitor knows of one person at a step (shared by the monitor and its fallback).

use nalgebra::{SMatrix, SVector};

/// The robot's belief about one human at this step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HumanBelief<const N: usize> {
    /// x_H(k), observed.
    pub state: SVector<f64, N>,
    /// x_H(k+1|k).
    pub predicted: SVector<f64, N>,
    /// Sigma_H(k+1).
    pub covariance: SMatrix<f64, N, N>,
    /// Observed covariance of the prediction residuals (zero when not tracked).
    pub residual: SMatrix<f64, N, N>,
    /// W = w I, the process noise the model assumes.
    pub w: f64,
}

impl<const N: usize> HumanBelief<N> {
    /// A belief of all zeros (the scratch a step overwrites).
    pub fn none() -> Self {
        HumanBelief {
            state: SVector::zeros(),
            predicted: SVector::zeros(),
            covariance: SMatrix::zeros(),
            residual: SMatrix::zeros(),
            w: 0.0,
        }
    }
}
