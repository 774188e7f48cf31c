//! Reference controls (paper Section VI): risk-neutral feedback, and the risk-seeking /
//! risk-averse optimizers of J(u) = ||Sigma_theta(k+2)|| over the control box.
//!
//! The optimizer is a bounded, deterministic search: the risk-neutral reference (the anchor),
//! a grid of `grid`^D points, `samples` seeded random points, then `refine` rounds of pattern
//! search with halving steps around the best point. Ties in J (for example under intrinsic
//! uncertainty, where the estimated features do not depend on the robot and J is constant)
//! go to the candidate nearest the anchor, so exploration then falls back to the risk-neutral
//! reference instead of an arbitrary box corner.

use crate::config::ExploreConfig;
use nalgebra::SVector;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Relative difference in J under which two candidates count as tied.
pub const TIE_TOL: f64 = 1e-12;

/// Risk-neutral reference u = -K (x_R - x_G^R), K = [k_p I, k_v I].
pub fn risk_neutral<const D: usize, const N: usize>(
    x_r: &SVector<f64, N>,
    goal: &SVector<f64, D>,
    k_p: f64,
    k_v: f64,
) -> SVector<f64, D> {
    SVector::from_fn(|i, _| -k_p * (x_r[i] - goal[i]) - k_v * x_r[D + i])
}

/// Best candidate so far, with the tie rule.
struct Best<const D: usize> {
    u: SVector<f64, D>,
    j: f64,
    dist: f64,
    maximize: bool,
}

impl<const D: usize> Best<D> {
    fn offer(&mut self, u: SVector<f64, D>, j: f64, anchor: &SVector<f64, D>) -> bool {
        if !j.is_finite() {
            return false;
        }
        let tol = TIE_TOL * self.j.abs().max(j.abs()).max(f64::MIN_POSITIVE);
        let diff = if self.maximize {
            j - self.j
        } else {
            self.j - j
        };
        let dist = (u - anchor).norm_squared();
        let better = !self.j.is_finite() || diff > tol || (diff.abs() <= tol && dist < self.dist);
        if better {
            *self = Best {
                u,
                j,
                dist,
                maximize: self.maximize,
            };
        }
        better
    }
}

/// argmax (or argmin) of `objective` over the box [lo, hi]; returns the control and its J.
pub fn optimize<const D: usize>(
    cfg: &ExploreConfig,
    rng: &mut ChaCha8Rng,
    maximize: bool,
    lo: &SVector<f64, D>,
    hi: &SVector<f64, D>,
    anchor: &SVector<f64, D>,
    mut objective: impl FnMut(&SVector<f64, D>) -> f64,
) -> (SVector<f64, D>, f64) {
    let anchor = SVector::<f64, D>::from_fn(|i, _| anchor[i].clamp(lo[i], hi[i]));
    let mut best = Best {
        u: anchor,
        j: f64::NAN,
        dist: 0.0,
        maximize,
    };
    best.offer(anchor, objective(&anchor), &anchor);
    let g = cfg.grid;
    let total = g.pow(D as u32);
    for idx in 0..total {
        let mut rest = idx;
        let u = SVector::<f64, D>::from_fn(|i, _| {
            let k = rest % g;
            rest /= g;
            lo[i] + (hi[i] - lo[i]) * k as f64 / (g - 1) as f64
        });
        best.offer(u, objective(&u), &anchor);
    }
    for _ in 0..cfg.samples {
        let u = SVector::<f64, D>::from_fn(|i, _| lo[i] + (hi[i] - lo[i]) * rng.random::<f64>());
        best.offer(u, objective(&u), &anchor);
    }
    let mut step = (hi - lo) / (2.0 * (g - 1) as f64);
    for _ in 0..cfg.refine {
        let centre = best.u;
        for i in 0..D {
            for sign in [-1.0, 1.0] {
                let mut u = centre;
                u[i] = (u[i] + sign * step[i]).clamp(lo[i], hi[i]);
                best.offer(u, objective(&u), &anchor);
            }
        }
        step *= 0.5;
    }
    if !best.j.is_finite() {
        return (anchor, f64::NAN);
    }
    (best.u, best.j)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Vector2, Vector3};
    use rand::SeedableRng;

    #[test]
    fn finds_the_extremes_of_a_smooth_function() {
        let cfg = ExploreConfig::default();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let lo = Vector2::new(-10.0, -10.0);
        let hi = Vector2::new(10.0, 10.0);
        let target = Vector2::new(3.3, -7.1);
        let f = |u: &Vector2<f64>| -(u - target).norm_squared();
        let (u, _) = optimize(&cfg, &mut rng, true, &lo, &hi, &Vector2::zeros(), f);
        assert!((u - target).norm() < 0.7, "{u}");
        let (u, _) = optimize(&cfg, &mut rng, false, &lo, &hi, &Vector2::zeros(), f);
        // The minimum of -|u - t|^2 on the box is the corner farthest from t.
        assert!((u - Vector2::new(-10.0, 10.0)).norm() < 1e-12, "{u}");
    }

    #[test]
    fn ties_go_to_the_anchor_and_results_are_deterministic() {
        let cfg = ExploreConfig::default();
        let lo = Vector3::from_element(-1.0);
        let hi = Vector3::from_element(1.0);
        let anchor = Vector3::new(0.2, -0.4, 5.0); // clamped to (0.2, -0.4, 1)
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let (u, j) = optimize(&cfg, &mut rng, true, &lo, &hi, &anchor, |_| 4.0);
        assert_eq!(u, Vector3::new(0.2, -0.4, 1.0));
        assert_eq!(j, 4.0);
        let run = |seed| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            optimize(&cfg, &mut rng, true, &lo, &hi, &anchor, |u| {
                (3.0 * u[0]).sin() + u[1] * u[2]
            })
            .0
        };
        assert_eq!(run(3), run(3));
    }

    #[test]
    fn risk_neutral_by_hand() {
        let u = risk_neutral::<2, 4>(
            &nalgebra::Vector4::new(1.0, 2.0, 0.5, 0.0),
            &Vector2::new(0.0, 0.0),
            1.5,
            1.7,
        );
        assert!((u - Vector2::new(-1.5 - 0.85, -3.0)).norm() < 1e-12);
    }
}
