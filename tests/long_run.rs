//! Long co-simulations on the defaults: bounded uncertainty over 10^5 periods in every cell,
//! exploring robots that still reach their goals, a calm first step. Each property comes with
//! its twin that shows it can fail (the paper's recursion, pure exploration, the paper's
//! Sigma_H).

use nalgebra::{DMatrix, Vector2, Vector4};
use rand::Rng;
use safehri::agent::{HumanObservation, Observation, PlanarAgent};
use safehri::config::{Config, Strategy, Uncertainty};
use safehri::lab::long_run::{episode_rng, run, RunReport, RunSettings};

const CELLS: [(Uncertainty, Strategy); 9] = [
    (Uncertainty::Intrinsic, Strategy::RiskNeutral),
    (Uncertainty::Intrinsic, Strategy::RiskSeeking),
    (Uncertainty::Intrinsic, Strategy::RiskAverse),
    (Uncertainty::Interactive, Strategy::RiskNeutral),
    (Uncertainty::Interactive, Strategy::RiskSeeking),
    (Uncertainty::Interactive, Strategy::RiskAverse),
    (Uncertainty::Full, Strategy::RiskNeutral),
    (Uncertainty::Full, Strategy::RiskSeeking),
    (Uncertainty::Full, Strategy::RiskAverse),
];

fn long_run(config: Config, steps: usize, seed: u64) -> (RunReport, PlanarAgent) {
    let mut rng = episode_rng(seed, 0);
    let mut c = config;
    c.seed = rng.random();
    let mut agent = PlanarAgent::new(c).unwrap();
    let settings = RunSettings {
        steps,
        heldout_rollouts: 0,
        ..RunSettings::default()
    };
    let report = run(&mut agent, &settings, &mut rng, &mut |_| {}).unwrap();
    (report, agent)
}

fn cell(u: Uncertainty, s: Strategy) -> Config {
    let mut c = Config::default();
    c.estimator.uncertainty = u;
    c.explore.strategy = s;
    c
}

/// Smallest eigenvalue of a symmetric matrix, relative to its largest magnitude.
fn min_eig_rel(m: DMatrix<f64>) -> f64 {
    let scale = m.amax().max(f64::MIN_POSITIVE);
    m.symmetric_eigenvalues().min() / scale
}

#[test]
fn uncertainty_stays_bounded_and_the_robot_safe_over_100k_periods_in_every_cell() {
    let results: Vec<(Uncertainty, Strategy, RunReport, PlanarAgent)> = std::thread::scope(|s| {
        let handles: Vec<_> = CELLS
            .iter()
            .map(|&(u, st)| {
                s.spawn(move || {
                    let (r, a) = long_run(cell(u, st), 100_000, 11);
                    (u, st, r, a)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (u, st, r, agent) in results {
        let what = format!("{u:?} {st:?}");
        let sig = r.sigma_theta_norm;
        let lam = r.lambda_sea;
        assert!(
            sig.max <= 3.0 * sig.early_max && sig.last <= 3.0 * sig.early_max,
            "{what}: ||Sigma_theta|| {sig:?}"
        );
        assert!(
            lam.last <= 3.0 * lam.early_max && lam.max <= 3.0 * lam.early_max,
            "{what}: lambda_SEA {lam:?}"
        );
        assert!(
            (r.infeasible_steps as f64) < 0.01 * r.steps as f64,
            "{what}: {} infeasible",
            r.infeasible_steps
        );
        assert_eq!(
            r.steps_below_d_min, 0,
            "{what}: min distance {}",
            r.min_distance
        );
        assert!(r.goals_reached > 1000, "{what}: {} goals", r.goals_reached);
        let cov = &agent.model(0).unwrap().cov;
        assert!(cov.is_finite(), "{what}");
        let n = 4.0;
        let sym = |m: &nalgebra::SMatrix<f64, 8, 8>| (m - m.transpose()).amax();
        assert!(
            sym(&cov.f) == 0.0 && sym(&cov.a) == 0.0 && sym(&cov.b) == 0.0,
            "{what}"
        );
        let dense =
            |m: nalgebra::SMatrix<f64, 8, 8>| DMatrix::from_iterator(8, 8, m.iter().copied());
        // Sigma_theta = I (x) A + 1 1^T (x) B has the eigenvalues of A and of A + N B.
        assert!(min_eig_rel(dense(cov.f)) > -1e-12, "{what}: F not PSD");
        assert!(min_eig_rel(dense(cov.a)) > -1e-9, "{what}: A not PSD");
        assert!(
            min_eig_rel(dense(cov.a + cov.b * n)) > -1e-9,
            "{what}: A + N B not PSD"
        );
        // The cap: no parameter more uncertain than its prior.
        let prior = Config::default().estimator.sigma0;
        for i in 0..8 {
            assert!(
                cov.a[(i, i)] + cov.b[(i, i)] <= prior * (1.0 + 1e-12),
                "{what}"
            );
        }
    }
}

#[test]
fn the_papers_recursion_on_the_same_run_grows_without_bound() {
    // Only the drift changed: Sigma_theta grows (lambda_SEA is held by the bound on Sigma_H).
    let mut c = cell(Uncertainty::Full, Strategy::RiskNeutral);
    c.estimator.drift = safehri::config::Drift::Paper;
    let (r, _) = long_run(c, 10_000, 11);
    assert!(
        r.sigma_theta_norm.last > 50.0 * r.sigma_theta_norm.early_max,
        "{:?}",
        r.sigma_theta_norm
    );
    // The whole paper algorithm against the defaults on the same run: lambda_SEA grows with
    // Sigma_theta and the monitor runs out of feasible controls.
    let mut c = Config::paper();
    c.estimator.uncertainty = Uncertainty::Full;
    let (paper, _) = long_run(c, 10_000, 11);
    let (ours, _) = long_run(cell(Uncertainty::Full, Strategy::RiskNeutral), 10_000, 11);
    assert!(paper.sigma_theta_norm.max > 1000.0 * ours.sigma_theta_norm.max);
    assert!(paper.lambda_sea.max > 20.0 * ours.lambda_sea.max);
    assert!(
        paper.infeasible_steps > 500 && ours.infeasible_steps < 10,
        "{} vs {}",
        paper.infeasible_steps,
        ours.infeasible_steps
    );
}

/// Seeking and averse on the same scenes as risk-neutral: at least 70% of its goals, and J
/// moved in their direction; the paper's pure argmax / argmin abandons the task.
#[test]
fn exploring_robots_still_reach_their_goals_and_move_j_their_way() {
    let goals = |c: Config| -> (u64, f64) {
        let mut total = 0;
        let mut gain = 0.0;
        for seed in 0..3 {
            let (r, _) = long_run(c.clone(), 4000, 100 + seed);
            total += r.goals_reached;
            gain += r.j_gain / 3.0;
        }
        (total, gain)
    };
    let (neutral, _) = goals(cell(Uncertainty::Full, Strategy::RiskNeutral));
    let (seeking, seek_gain) = goals(cell(Uncertainty::Full, Strategy::RiskSeeking));
    let (averse, averse_gain) = goals(cell(Uncertainty::Full, Strategy::RiskAverse));
    assert!(neutral > 100, "{neutral}");
    assert!(
        seeking as f64 >= 0.7 * neutral as f64,
        "{seeking} of {neutral}"
    );
    assert!(
        averse as f64 >= 0.7 * neutral as f64,
        "{averse} of {neutral}"
    );
    assert!(
        seek_gain > 0.0 && averse_gain < 0.0,
        "{seek_gain} {averse_gain}"
    );
    let mut pure = cell(Uncertainty::Full, Strategy::RiskSeeking);
    pure.explore.goal_aware = false;
    let (pure_goals, _) = goals(pure);
    assert!(
        (pure_goals as f64) < 0.5 * neutral as f64,
        "pure seeking: {pure_goals} goals of {neutral}"
    );
}

fn first_step(
    config: Config,
    robot: Vector4<f64>,
    person: Vector4<f64>,
    goal: Vector2<f64>,
) -> bool {
    let mut a = PlanarAgent::new(config).unwrap();
    let humans = [HumanObservation::new(person, goal)];
    a.step(&Observation {
        robot,
        robot_goal: Vector2::new(10.0, 0.0),
        humans: &humans,
        external_reference: None,
    })
    .unwrap()
    .intervention
}

/// A person 8 m away walking past (not approaching): no intervention from the prior alone;
/// with the paper's Sigma_H (prior seen through features of metres) the monitor does act.
#[test]
fn a_fresh_agent_lets_a_person_walk_past_eight_metres_away() {
    let cases = [
        (Vector4::new(-4.0, 8.0, 1.4, 0.0), Vector2::new(8.0, 8.0)),
        (Vector4::new(5.0, 6.3, -1.2, 0.4), Vector2::new(-7.0, 9.0)),
        (Vector4::new(2.0, -7.8, 1.0, -0.3), Vector2::new(9.0, -9.0)),
    ];
    for robot in [Vector4::zeros(), Vector4::new(0.0, 0.0, 1.5, 0.0)] {
        for (person, goal) in cases {
            let d = (Vector2::new(person[0], person[1]) - Vector2::new(robot[0], robot[1])).norm();
            assert!(d >= 7.9, "{d}");
            assert!(
                !first_step(Config::default(), robot, person, goal),
                "{person}"
            );
            let mut paper_sigma_h = Config::default();
            paper_sigma_h.estimator.bound_prediction = false;
            assert!(first_step(paper_sigma_h, robot, person, goal), "{person}");
        }
    }
}
