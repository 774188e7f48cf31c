//! The observed error of the model: a running covariance of the one-step prediction residuals
//! x_tilde(k) = x_H(k) - x_H(k|k-1), an exponentially weighted mean of their outer products
//! with time constant `window` steps, bias-corrected at the start (after one residual it is
//! that residual's outer product).
//!
//! Why: Sigma_H = Phi Sigma_theta Phi^T + W is what the model believes. A person the model
//! does not describe (or a block the estimator treats as known) makes the real error larger
//! than that, and the 3-sigma margin built on Sigma_H alone then breaks. The monitor uses the
//! larger of W and this covariance along the direction that matters (see
//! `safety::index::evaluate_with_residual`), so a wrong model widens the margin.

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

/// Exponentially weighted covariance of the prediction residuals.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResidualCovariance<const N: usize> {
    /// Weighted sum of x_tilde x_tilde^T (not yet bias-corrected).
    sum: SMatrix<f64, N, N>,
    /// Total weight 1 - (1 - alpha)^k of the k residuals seen.
    weight: f64,
}

impl<const N: usize> Default for ResidualCovariance<N> {
    fn default() -> Self {
        ResidualCovariance {
            sum: SMatrix::zeros(),
            weight: 0.0,
        }
    }
}

impl<const N: usize> ResidualCovariance<N> {
    /// Whether this could be a running covariance: finite, symmetric PSD sum (up to
    /// rounding) and a weight in [0, 1].
    pub fn is_consistent(&self) -> bool {
        self.sum.iter().all(|v| v.is_finite())
            && (0.0..=1.0).contains(&self.weight)
            && crate::estimate::model::psd(&self.sum)
    }

    /// Adds a residual with weight alpha = 1 / window (window >= 1 step).
    pub fn update(&mut self, residual: &SVector<f64, N>, window: f64) {
        let alpha = 1.0 / window.max(1.0);
        self.sum = self.sum * (1.0 - alpha) + residual * residual.transpose() * alpha;
        self.weight = self.weight * (1.0 - alpha) + alpha;
    }

    /// The covariance estimate (zero before the first residual).
    pub fn covariance(&self) -> SMatrix<f64, N, N> {
        if self.weight > 0.0 {
            self.sum / self.weight
        } else {
            SMatrix::zeros()
        }
    }

    /// Whether every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.weight.is_finite() && self.sum.iter().all(|v| v.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    #[test]
    fn one_residual_is_its_own_outer_product_and_constant_ones_converge() {
        let mut r = ResidualCovariance::<2>::default();
        assert_eq!(r.covariance(), SMatrix::<f64, 2, 2>::zeros());
        let e = Vector2::new(0.3, -0.1);
        r.update(&e, 10.0);
        assert!((r.covariance() - e * e.transpose()).norm() < 1e-15);
        for _ in 0..200 {
            r.update(&e, 10.0);
        }
        assert!((r.covariance() - e * e.transpose()).norm() < 1e-14);
    }

    #[test]
    fn it_forgets_with_the_window_and_averages_alternating_residuals() {
        // Residuals +-e alternate: the covariance is e e^T whatever the signs.
        let mut r = ResidualCovariance::<2>::default();
        let e = Vector2::new(0.0, 2.0);
        for k in 0..100 {
            r.update(&(e * if k % 2 == 0 { 1.0 } else { -1.0 }), 5.0);
        }
        assert!((r.covariance()[(1, 1)] - 4.0).abs() < 1e-12);
        // After a burst, zero residuals decay it by (1 - 1/5) per step.
        let before = r.covariance()[(1, 1)];
        r.update(&Vector2::zeros(), 5.0);
        assert!((r.covariance()[(1, 1)] - 0.8 * before).abs() < 1e-9 * before);
    }

    /// A restored running covariance must be one: finite, weight in [0, 1], PSD sum; each
    /// condition alone refuses it.
    #[test]
    fn consistency_needs_a_finite_psd_sum_and_a_weight_in_zero_one() {
        let mut r = ResidualCovariance::<2>::default();
        assert!(r.is_consistent());
        r.update(&Vector2::new(0.3, -0.1), 10.0);
        assert!(r.is_consistent() && r.is_finite());
        let edit = |f: &dyn Fn(&mut ResidualCovariance<2>)| {
            let mut bad = r.clone();
            f(&mut bad);
            bad
        };
        assert!(!edit(&|b| b.sum[(0, 0)] = f64::NAN).is_consistent());
        assert!(!edit(&|b| b.sum[(0, 0)] = f64::NAN).is_finite());
        assert!(!edit(&|b| b.weight = 1.5).is_consistent());
        assert!(!edit(&|b| b.weight = -0.1).is_consistent());
        assert!(!edit(&|b| b.weight = f64::INFINITY).is_finite());
        assert!(!edit(&|b| b.sum[(1, 1)] = -1.0).is_consistent());
        assert!(edit(&|b| b.weight = 1.0).is_consistent());
    }
}
