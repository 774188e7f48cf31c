//! What a person can do in one period: a bound on Sigma_H from the person's acceleration
//! limit `a_max`, whatever the model claims.
//!
//! With x_H(k) observed, a person of acceleration |a_i| <= a_max (per axis) reaches
//! p(k+1) = p + v t_s + a t_s^2 / 2 and v(k+1) = v + a t_s: each entry lies within r of the
//! centre c = [p + v t_s; v], with r = a_max t_s^2 / 2 for positions and a_max t_s for
//! velocities. The error of a prediction x_hat is then at most r + |x_hat - c| per entry, so
//! its mean square is at most (r + |x_hat - c|)^2. Sigma_H is capped entry by entry by the
//! congruence Sigma <- S Sigma S, S = diag(min(1, sqrt(cap_i / Sigma_ii))), which keeps it
//! symmetric PSD. Why: the prior Sigma_theta(0) = sigma0 I seen through features of metres
//! claims metres of error per period, so a fresh agent intervened on its first step.

use nalgebra::{SMatrix, SVector};

/// Sigma_H capped by what a person within `a_max` can do in `dt`, for the observed state `x`
/// and the prediction `predicted` (D positions then D velocities, N = 2D).
pub fn bound_prediction_covariance<const N: usize>(
    sigma: &SMatrix<f64, N, N>,
    x: &SVector<f64, N>,
    predicted: &SVector<f64, N>,
    dt: f64,
    a_max: f64,
) -> SMatrix<f64, N, N> {
    let d = N / 2;
    let scale = SVector::<f64, N>::from_fn(|i, _| {
        let (centre, reach) = if i < d {
            (x[i] + x[d + i] * dt, 0.5 * a_max * dt * dt)
        } else {
            (x[i], a_max * dt)
        };
        let worst = reach + (predicted[i] - centre).abs();
        let cap = worst * worst;
        if sigma[(i, i)] > cap {
            (cap / sigma[(i, i)]).sqrt()
        } else {
            1.0
        }
    });
    SMatrix::from_fn(|i, j| sigma[(i, j)] * scale[i] * scale[j])
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix4, Vector4};

    #[test]
    fn caps_by_hand_and_leaves_small_covariances_alone() {
        // At rest, predicted to stay: caps (a t^2 / 2)^2 = (0.04)^2 and (a t)^2 = 0.8^2.
        let x = Vector4::zeros();
        let big = Matrix4::from_element(0.5) + Matrix4::identity() * 0.5;
        let c = bound_prediction_covariance(&big, &x, &x, 0.1, 8.0);
        assert!((c[(0, 0)] - 0.0016).abs() < 1e-15 && (c[(2, 2)] - 0.64).abs() < 1e-12);
        // Off-diagonals scale with both factors: 0.5 * sqrt(0.0016) * sqrt(0.64) = 0.016.
        assert!((c[(0, 2)] - 0.016).abs() < 1e-12);
        assert!(c.symmetric_eigenvalues().min() > -1e-15);
        let small = Matrix4::identity() * 1e-6;
        assert_eq!(bound_prediction_covariance(&small, &x, &x, 0.1, 8.0), small);
        // A walking person predicted to stop dead: the position cap grows by |v| t_s.
        let walking = Vector4::new(0.0, 0.0, 1.5, 0.0);
        let hold = Vector4::new(0.0, 0.0, 1.5, 0.0);
        let c = bound_prediction_covariance(&big, &walking, &hold, 0.1, 8.0);
        assert!((c[(0, 0)] - (0.04f64 + 0.15).powi(2)).abs() < 1e-12);
        assert!((c[(1, 1)] - 0.0016).abs() < 1e-15);
    }

    /// The centre of the reachable states is x + v t_s per axis (each position with its own
    /// velocity), and a prediction at that centre gets the reach alone; the cap divides
    /// the variance (here 2, not 1).
    #[test]
    fn the_centre_moves_each_axis_with_its_own_velocity() {
        let dt = 0.1;
        let x = Vector4::new(1.0, -2.0, 1.5, -0.5);
        let centre = Vector4::new(1.15, -2.05, 1.5, -0.5);
        let sigma = Matrix4::identity() * 2.0;
        let c = bound_prediction_covariance(&sigma, &x, &centre, dt, 8.0);
        let (rp, rv) = (0.04f64, 0.8f64);
        for i in 0..2 {
            assert!((c[(i, i)] - rp * rp).abs() < 1e-15, "{i}: {}", c[(i, i)]);
            assert!((c[(i + 2, i + 2)] - rv * rv).abs() < 1e-12);
        }
        // Off the centre by 0.1 m in y: that axis's cap grows to (0.04 + 0.1)^2.
        let off = centre + Vector4::new(0.0, 0.1, 0.0, 0.0);
        let c = bound_prediction_covariance(&sigma, &x, &off, dt, 8.0);
        assert!((c[(1, 1)] - 0.14f64.powi(2)).abs() < 1e-12 && (c[(0, 0)] - rp * rp).abs() < 1e-15);
    }
}
