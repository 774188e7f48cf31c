//! 10^6 steps of the estimator on the simulated person: F and Sigma_theta stay symmetric,
//! positive semi-definite and finite (a textbook RLS without re-symmetrisation diverges), and
//! trace(F) stays under the anti-windup bound. Then whole agents (monitor, exploration, the
//! network model) over 2 x 10^4 co-simulated periods: finite, bounded, safe.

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

/// trace(f) <= f_trace_max x trace(F(0)) (the bound in the recursion's own units).
fn check_trace_bound<const P: usize>(
    cov: &safehri::estimate::Covariance<P>,
    bound: f64,
    step: usize,
) {
    assert!(
        cov.f.trace() <= bound * (1.0 + 1e-12),
        "trace(f) {} above the anti-windup bound {bound} at step {step}",
        cov.f.trace()
    );
}

fn check(model: &HumanModel<2, 4, 8>, step: usize) {
    let c = &model.cov;
    check_trace_bound(c, model.params.f_trace_max, step);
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
        // The bound in F(0) units: f_trace_max (1) x f0 x the number of estimated features.
        let estimated = model.mask.sum();
        assert_eq!(
            model.params.f_trace_max,
            est.f_trace_max * est.f0 * estimated
        );
        assert_eq!(model.cov.f.trace(), est.f0 * estimated);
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

/// The bound is what keeps F in check on this run: the same run without it (the largest
/// bound the configuration accepts is finite; the recursion's own is lifted here) winds F up
/// in the directions the wandering robot and the goal switches leave unexcited.
#[test]
fn without_the_trace_bound_the_same_run_winds_f_up() {
    let est = EstimatorConfig {
        uncertainty: Uncertainty::Full,
        ..Default::default()
    };
    let human = HumanParams::default();
    let mut model = HumanModel::<2, 4, 8>::new(&est, &human, 0.1).unwrap();
    let bound = model.params.f_trace_max;
    model.params.f_trace_max = f64::INFINITY;
    let sim = PotentialFieldHuman::<2, 4>::new(human, 0.1, 1e-4);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut xh = Vector4::new(0.0, 0.0, 0.0, 0.0);
    let xr = Vector4::new(4.0, 0.0, 0.0, 0.0);
    let goal = Vector2::new(5.0, 5.0);
    let mut max_trace = 0.0f64;
    for _ in 0..20_000 {
        let phi = model.regressor(&xh, &xr, &goal);
        let next_h = sim.step(&xh, &xr, &goal, &mut rng);
        model.update(&phi, &xh, &next_h);
        xh = next_h;
        max_trace = max_trace.max(model.cov.f.trace());
    }
    assert!(
        max_trace > 10.0 * bound,
        "trace(f) {max_trace}, bound {bound}"
    );
}

/// Whole agents over 2 x 10^4 periods against the simulated person (scenes and goals redrawn
/// as the long runs do): the linear model exploring with the information-gain objective and
/// the network model exploring both ways, every output finite, Sigma_theta and lambda_SEA
/// bounded by a small multiple of their early values, no step below d_min, fewer than 1%
/// infeasible steps, F and Sigma_theta symmetric PSD and F under its bound.
#[test]
fn agents_with_monitor_exploration_and_the_network_model_stay_bounded() {
    use safehri::agent::{Agent, PlanarAgent, PlanarMlpAgent};
    use safehri::config::{Config, HumanModelKind, Objective, Strategy};
    use safehri::lab::long_run::{episode_rng, run_traced, RunReport, RunSettings};

    fn soak<const P: usize>(agent: &mut Agent<2, 4, P>, seed: u64) -> RunReport {
        let settings = RunSettings {
            steps: 20_000,
            heldout_rollouts: 0,
            ..RunSettings::default()
        };
        let mut rng = episode_rng(seed, 0);
        let mut finite = true;
        let report = run_traced(agent, &settings, &mut rng, &mut |_| {}, &mut |rec| {
            let o = rec.output;
            finite &= o.u.iter().all(|v| v.is_finite())
                && o.phi.is_finite()
                && o.lambda_sea.is_finite()
                && o.covariance.iter().all(|v| v.is_finite())
                && o.predicted.iter().all(|v| v.is_finite())
                && o.theta_uncertainty.is_finite()
                && o.reachable_set.is_finite()
                && o.objective.is_finite();
        })
        .unwrap();
        assert!(finite, "a non-finite output");
        report
    }

    fn check_agent<const P: usize>(what: &str, agent: &Agent<2, 4, P>, r: &RunReport) {
        let (sig, lam) = (&r.sigma_theta_norm, &r.lambda_sea);
        assert!(
            sig.max <= 3.0 * sig.early_max,
            "{what}: ||Sigma_theta|| {sig:?}"
        );
        assert!(lam.max <= 3.0 * lam.early_max, "{what}: lambda_SEA {lam:?}");
        assert_eq!(
            r.steps_below_d_min, 0,
            "{what}: min distance {}",
            r.min_distance
        );
        assert!(
            (r.infeasible_steps as f64) < 0.01 * r.steps as f64,
            "{what}: {r:?}"
        );
        assert!(r.interventions > 0, "{what}: the monitor never acted");
        let m = agent.model(0).unwrap();
        assert!(
            m.cov.is_finite() && m.theta.iter().all(|v| v.is_finite()),
            "{what}"
        );
        check_trace_bound(&m.cov, m.params.f_trace_max, r.steps);
        for x in [&m.cov.f, &m.cov.a, &m.cov.b] {
            assert_eq!(*x, x.transpose(), "{what}: asymmetric");
        }
        let f = DMatrix::from_iterator(P, P, m.cov.f.iter().copied());
        let e = f.symmetric_eigenvalues();
        assert!(e.min() >= -1e-9 * e.amax(), "{what}: F not PSD");
        let full = m.cov.sigma_theta_full(4);
        let e = full.symmetric_eigenvalues();
        assert!(e.min() >= -1e-9 * e.amax(), "{what}: Sigma_theta not PSD");
    }

    let weights = safehri::estimate::network::default_weights().unwrap();
    std::thread::scope(|s| {
        let linear = s.spawn(|| {
            let mut c = Config::default();
            c.explore.strategy = Strategy::RiskSeeking;
            c.explore.objective = Objective::InformationGain;
            let mut a = PlanarAgent::new(c).unwrap();
            let r = soak(&mut a, 31);
            check_agent("linear, information gain", &a, &r);
        });
        for strategy in [Strategy::RiskSeeking, Strategy::RiskAverse] {
            let mut c = Config {
                model: HumanModelKind::Mlp,
                ..Config::default()
            };
            c.explore.strategy = strategy;
            let mut a = PlanarMlpAgent::with_network(c, &weights).unwrap();
            let r = soak(&mut a, 32);
            check_agent(&format!("network {strategy:?}"), &a, &r);
        }
        linear.join().unwrap();
    });
}
