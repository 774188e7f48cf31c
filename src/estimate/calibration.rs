//! Calibration of the prediction covariance (`estimator.coverage`): a scale kappa >= 1 on
//! Sigma_H such that the next position lies within the 3-sigma ellipse of Sigma_H's position
//! block with the configured probability, adapted online by adaptive conformal inference
//! (Gibbs & Candes, NeurIPS 2021): after every residual,
//!
//!   log kappa <- log kappa + eta (miss - (1 - coverage)),  miss = [r^T Sigma^-1 r > 9],
//!
//! with Sigma the position block of the Sigma_H that predicted r. Whatever the people do, the
//! long-run fraction of misses then approaches 1 - coverage (the update is a stochastic
//! gradient step on the pinball loss of the miss indicator), except where the floor kappa = 1
//! holds it lower: the scale never narrows the model's own Sigma_H.
//!
//! Why: real people's errors are heavy-tailed. A Gaussian with their covariance holds the next
//! position within 3 sigma in about 94% of the steps on the ETH/UCY recordings, against the
//! 98.9% the 3-sigma margin assumes (docs/real-people.md).

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

/// Step of log kappa per residual: 0.05 brings kappa from 1 to 1.5 in about 40 misses and
/// keeps its steady wobble within a few percent.
pub const CALIBRATION_RATE: f64 = 0.05;

/// Largest kappa (a Sigma_H scaled by 10^6 says nothing any more).
pub const KAPPA_MAX: f64 = 1e3;

/// The squared Mahalanobis radius of the 3-sigma ellipse.
const THREE_SIGMA_SQ: f64 = 9.0;

/// The online scale kappa of Sigma_H.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CoverageCalibration {
    log_kappa: f64,
}

impl Default for CoverageCalibration {
    fn default() -> Self {
        CoverageCalibration { log_kappa: 0.0 }
    }
}

impl CoverageCalibration {
    /// kappa: Sigma_H is scaled by kappa^2.
    pub fn kappa(&self) -> f64 {
        self.log_kappa.exp()
    }

    /// Whether this is a kappa an update can reach.
    pub fn is_consistent(&self) -> bool {
        self.log_kappa.is_finite() && (0.0..=KAPPA_MAX.ln() + 1e-12).contains(&self.log_kappa)
    }

    /// One residual `r` of a position predicted with the (already scaled) position block
    /// `sigma`; `coverage` in (0, 1) is the target. Returns whether `r` fell outside the
    /// 3-sigma ellipse. A singular `sigma` misses unless `r` is zero.
    pub fn update<const D: usize>(
        &mut self,
        r: &SVector<f64, D>,
        sigma: &SMatrix<f64, D, D>,
        coverage: f64,
    ) -> bool {
        let miss = match sigma.cholesky() {
            Some(c) => r.dot(&c.solve(r)) > THREE_SIGMA_SQ,
            None => r.norm_squared() > 0.0,
        };
        let step = CALIBRATION_RATE * (f64::from(u8::from(miss)) - (1.0 - coverage));
        self.log_kappa = (self.log_kappa + step).clamp(0.0, KAPPA_MAX.ln());
        miss
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Vector2};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A residual inside the ellipse is no miss, one outside is, by the Mahalanobis distance
    /// computed by hand: diag(1, 4) has r^T S^-1 r = x^2 + y^2 / 4.
    #[test]
    fn a_miss_is_a_residual_outside_the_3_sigma_ellipse() {
        let s = Matrix2::new(1.0, 0.0, 0.0, 4.0);
        let mut c = CoverageCalibration::default();
        // 2.9^2 + 0 = 8.41 < 9: inside; 0 + 6.1^2 / 4 = 9.3 > 9: outside.
        assert!(!c.update(&Vector2::new(2.9, 0.0), &s, 0.989));
        assert!(c.update(&Vector2::new(0.0, 6.1), &s, 0.989));
        // A singular covariance misses any non-zero residual.
        assert!(c.update(&Vector2::new(0.0, 1e-9), &Matrix2::zeros(), 0.989));
        assert!(!c.update(&Vector2::zeros(), &Matrix2::zeros(), 0.989));
    }

    /// Against heavy-tailed residuals (Student t, 3 degrees of freedom, scale 1) under a unit
    /// covariance, the scaled ellipse holds the residuals with the target probability over a
    /// long run, and kappa settles (its mean over the second half) where the t distribution's own 98.9% radius is: the radius r
    /// with P(|t|^2 + |t'|^2 <= r^2) = 0.989, found here by sorting the draws.
    #[test]
    fn the_long_run_coverage_is_the_target_for_heavy_tails() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let t3 = |rng: &mut ChaCha8Rng| {
            // t = z / sqrt(chi2_3 / 3).
            let z = |rng: &mut ChaCha8Rng| {
                let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
                (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
            };
            let chi2 = (0..3).map(|_| z(rng).powi(2)).sum::<f64>();
            z(rng) / (chi2 / 3.0).sqrt()
        };
        let mut c = CoverageCalibration::default();
        let (n, mut inside) = (200_000, 0);
        let mut radii = Vec::with_capacity(n);
        let mut settled = 0.0;
        for i in 0..n {
            let r = Vector2::new(t3(&mut rng), t3(&mut rng));
            let k = c.kappa();
            if !c.update(&r, &(Matrix2::identity() * (k * k)), 0.989) {
                inside += 1;
            }
            radii.push(r.norm());
            if i >= n / 2 {
                settled += 3.0 * k / (n - n / 2) as f64;
            }
        }
        let rate = inside as f64 / n as f64;
        assert!((rate - 0.989).abs() < 0.002, "coverage {rate}");
        radii.sort_by(f64::total_cmp);
        let r989 = radii[(0.989 * n as f64) as usize];
        assert!(
            (settled / r989 - 1.0).abs() < 0.1,
            "3 kappa = {settled}, the t's radius {r989}"
        );
        // An unscaled Gaussian ellipse would have held far fewer.
        let unscaled = radii.iter().filter(|r| **r <= 3.0).count() as f64 / n as f64;
        assert!(unscaled < 0.97, "{unscaled}");
    }

    /// The floor: residuals far inside the ellipse never shrink Sigma_H below the model's.
    #[test]
    fn kappa_never_narrows_the_model() {
        let mut c = CoverageCalibration::default();
        for _ in 0..1000 {
            c.update(&Vector2::new(0.01, 0.0), &Matrix2::identity(), 0.989);
        }
        assert_eq!(c.kappa(), 1.0);
        assert!(c.is_consistent());
    }
}
