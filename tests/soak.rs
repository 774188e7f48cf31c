//! 10^6 steps of the estimator on the simulated person: F and Sigma_theta stay symmetric,
//! positive semi-definite and finite (a textbook RLS without re-symmetrisation diverges).

use nalgebra::{DMatrix, SMatrix, Vector2, Vector4};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use safehri::config::{EstimatorConfig, HumanParams, Uncertainty};
use safehri::estimate::HumanModel;
use safehri::gaussian::standard_normal;
use safehri::lab::PotentialFieldHuman;

fn min_eig_ratio(m: &SMatrix<f64, 8, 8>) -> f64 {
    let e = m.symmetric_eigenvalues();
    let max = e.iter().copied().fold(0.0f64, |a, b| a.max(b.abs()));
    if max == 0.0 {
        return 0.0;
    }
    e.iter().copied().fold(f64::INFINITY, f64::min) / max
}

fn check(model: &HumanModel<2, 4, 8>, step: usize) {
    let c = &model.cov;
    assert!(c.is_finite(), "non-finite at step {step}");
    assert!(model.theta.iter().all(|v| v.is_finite()));
    for m in [&c.f, &c.a, &c.b] {
        assert_eq!(*m, m.transpose(), "asymmetric at step {step}");
    }
    assert!(
        min_eig_ratio(&c.f) > -1e-9,
        "F not PSD at {step}: {}",
        min_eig_ratio(&c.f)
    );
    // Sigma_theta = I (x) A + 1 1^T (x) B has the eigenvalues of A and of A + N B.
    let full = c.sigma_theta_full(4);
    let dm = DMatrix::from(full);
    let e = dm.symmetric_eigenvalues();
    let max = e.iter().copied().fold(0.0f64, |a, b| a.max(b.abs()));
    let min = e.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(
        min >= -1e-9 * max,
        "Sigma_theta not PSD at step {step}: {min} (max {max})"
    );
}

#[test]
fn a_million_steps_stay_symmetric_psd_and_finite() {
    for uncertainty in [Uncertainty::Full, Uncertainty::Interactive] {
        let est = EstimatorConfig {
            uncertainty,
            ..Default::default()
        };
        let human = HumanParams::default();
        let mut model = HumanModel::<2, 4, 8>::new(&est, &human, 0.1).unwrap();
        let sim = PotentialFieldHuman::<2, 4>::new(human, 0.1, 1e-4);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut xh = Vector4::new(0.0, 0.0, 0.0, 0.0);
        let mut xr = Vector4::new(4.0, 0.0, 0.0, 0.0);
        let mut goal = Vector2::new(5.0, 5.0);
        let steps = 1_000_000;
        for k in 0..steps {
            // A wandering robot (random accelerations, kept in the world) and goal switches.
            let u = Vector2::new(standard_normal(&mut rng), standard_normal(&mut rng)) * 2.0
                - xr.fixed_rows::<2>(0) * 0.05
                - xr.fixed_rows::<2>(2) * 0.3;
            let next_r = Vector4::new(
                xr[0] + 0.1 * xr[2],
                xr[1] + 0.1 * xr[3],
                xr[2] + 0.1 * u[0],
                xr[3] + 0.1 * u[1],
            );
            let phi = model.regressor(&xh, &xr, &goal);
            let next_h = sim.step(&xh, &xr, &goal, &mut rng);
            model.update(&phi, &xh, &next_h);
            xh = next_h;
            xr = next_r;
            if (xh.fixed_rows::<2>(0) - goal).norm() < 0.5 || k % 400 == 399 {
                goal = Vector2::new(rng.random_range(-10.0..10.0), rng.random_range(-10.0..10.0));
            }
            if k % 100_000 == 0 || k == steps - 1 {
                check(&model, k);
            }
        }
    }
}
