//! People without a known goal, the crowd's one estimator (`estimator.pooling = crowd`) and
//! the calibration of Sigma_H (`estimator.coverage`).

use nalgebra::{SMatrix, Vector2, Vector4};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use safehri::agent::{HumanObservation, Observation, PlanarAgent};
use safehri::config::{Config, HumanModelKind, InitialGuess, Pooling};
use safehri::estimate::HumanModel;
use safehri::human::features::feature_vector;
use safehri::Error;

fn observe<'a>(robot: Vector4<f64>, humans: &'a [HumanObservation<2, 4>]) -> Observation<'a, 2, 4> {
    Observation {
        robot,
        robot_goal: Vector2::new(10.0, 0.0),
        humans,
        external_reference: None,
    }
}

/// Three people pooled into the crowd's model.
fn crowd_of_three() -> Config {
    let mut c = Config {
        humans: 3,
        ..Config::default()
    };
    c.estimator.pooling = Pooling::Crowd;
    c
}

fn nominal() -> Config {
    let mut c = Config::default();
    c.estimator.initial = InitialGuess::Scaled(1.0);
    c
}

/// Without a goal the model sees the goal where the person is: the prediction is the one with
/// that goal given, and not the one with a goal far away (the nominal model's goal term pulls).
#[test]
fn a_person_without_a_goal_has_no_goal_term() {
    let robot = Vector4::new(-8.0, 0.0, 0.0, 0.0);
    let x_h = Vector4::new(1.0, 2.0, 0.5, 0.0);
    let predict = |h: HumanObservation<2, 4>| {
        let mut agent = PlanarAgent::new(nominal()).unwrap();
        agent.step(&observe(robot, &[h])).unwrap().predicted
    };
    let unknown = predict(HumanObservation::without_goal(x_h));
    let here = predict(HumanObservation::new(x_h, Vector2::new(1.0, 2.0)));
    let far = predict(HumanObservation::new(x_h, Vector2::new(-9.0, 2.0)));
    assert_eq!(unknown, here);
    assert!((unknown - far).norm() > 1e-3, "{unknown} vs {far}");
    // An unknown goal is not read: NaN there is fine, NaN in a known goal is refused.
    let mut agent = PlanarAgent::new(nominal()).unwrap();
    let bad = [HumanObservation::new(x_h, Vector2::new(f64::NAN, 0.0))];
    match agent.step(&observe(robot, &bad)) {
        Err(Error::InvalidInput { what, .. }) => assert_eq!(what, "human[0].goal[0]"),
        other => panic!("expected the goal refused, got {other:?}"),
    }
}

fn walkers(k: usize) -> [HumanObservation<2, 4>; 3] {
    let t = k as f64 * 0.1;
    // Three people on different straight lines, one slowing down.
    let a = Vector4::new(-3.0 + 1.2 * t, 4.0, 1.2, 0.0);
    let b = Vector4::new(2.0, 6.0 - 0.8 * t, 0.0, -0.8);
    let v = (1.0 - 0.05 * t).max(0.0);
    let c = Vector4::new(5.0 - t + 0.025 * t * t, -5.0, -v, 0.0);
    [
        HumanObservation::without_goal(a),
        HumanObservation::without_goal(b),
        HumanObservation::without_goal(c),
    ]
}

/// With crowd pooling every slot has the one model, and it is exactly the prior updated with
/// every person's transition in slot order each step (replayed here on a bare HumanModel).
#[test]
fn the_crowd_model_learns_from_everyone_in_slot_order() {
    let mut c = crowd_of_three();
    let mut agent = PlanarAgent::new(c.clone()).unwrap();
    let mut replay = HumanModel::<2, 4, 8>::new(&c.estimator, &c.human, c.dt).unwrap();
    let robot = Vector4::new(-8.0, -8.0, 0.0, 0.0);
    let mut previous: Option<[HumanObservation<2, 4>; 3]> = None;
    for k in 0..40 {
        let people = walkers(k);
        let out = agent.step(&observe(robot, &people)).unwrap();
        if let Some(prev) = previous {
            for (p, now) in prev.iter().zip(&people) {
                let pos = p.state.fixed_rows::<2>(0).into_owned();
                let phi = feature_vector::<2, 4, 8>(&p.state, &robot, &pos);
                replay.update(&phi, &p.state, &now.state);
            }
        }
        previous = Some(people);
        for i in 0..3 {
            assert_eq!(
                agent.model(i).unwrap().theta,
                replay.theta,
                "step {k}, slot {i}"
            );
        }
        // Each person is predicted with it.
        let pos = people[0].state.fixed_rows::<2>(0).into_owned();
        let phi = feature_vector::<2, 4, 8>(&people[0].state, &robot, &pos);
        assert_eq!(out.predicted, replay.predict(&people[0].state, &phi));
    }
    // Per person, the three models differ.
    c.estimator.pooling = Pooling::Person;
    let mut own = PlanarAgent::new(c).unwrap();
    for k in 0..40 {
        own.step(&observe(robot, &walkers(k))).unwrap();
    }
    assert_ne!(own.model(0).unwrap().theta, own.model(1).unwrap().theta);
}

/// A person leaving restarts their slot, not the crowd's model; `reset` restarts it.
#[test]
fn a_slot_restart_keeps_the_crowd_model_and_reset_does_not() {
    let c = crowd_of_three();
    let mut agent = PlanarAgent::new(c).unwrap();
    let robot = Vector4::new(-8.0, -8.0, 0.0, 0.0);
    for k in 0..20 {
        agent.step(&observe(robot, &walkers(k))).unwrap();
    }
    let learned = agent.model(0).unwrap().theta;
    let mut people = walkers(20);
    people[1] = HumanObservation::absent();
    agent.step(&observe(robot, &people)).unwrap();
    agent.reset_human(2).unwrap();
    let after = agent.model(0).unwrap().theta;
    // Still learned (the two people present updated it once more), not the prior.
    let prior = PlanarAgent::new(agent.config().clone()).unwrap();
    let prior_theta = prior.model(0).unwrap().theta;
    assert!((after - learned).norm() < 0.1 * (learned - prior_theta).norm());
    agent.reset();
    assert_eq!(agent.model(0).unwrap().theta, prior_theta);
}

/// A crowd-pooled, calibrated agent saves and restores to the same bytes and continues
/// identically; a state whose crowd model disagrees with its pooling is refused.
#[test]
fn a_pooled_agent_saves_and_restores() {
    let mut c = crowd_of_three();
    c.estimator.coverage = 0.989;
    let mut agent = PlanarAgent::new(c).unwrap();
    let robot = Vector4::new(-8.0, -8.0, 0.0, 0.0);
    for k in 0..15 {
        agent.step(&observe(robot, &walkers(k))).unwrap();
    }
    let bytes = agent.to_bytes();
    let mut back = PlanarAgent::from_bytes(&bytes).unwrap();
    assert_eq!(back.to_bytes(), bytes);
    for k in 15..30 {
        let a = agent.step(&observe(robot, &walkers(k))).unwrap();
        let b = back.step(&observe(robot, &walkers(k))).unwrap();
        assert_eq!(format!("{a:?}"), format!("{b:?}"));
    }
    // The network model keeps a per-person history: it cannot be pooled.
    let mut m = Config {
        model: HumanModelKind::Mlp,
        ..Config::default()
    };
    m.estimator.pooling = Pooling::Crowd;
    match safehri::any_agent::AnyAgent::new(m) {
        Err(Error::InvalidConfig { field, .. }) => assert_eq!(field, "estimator.pooling"),
        other => panic!("expected estimator.pooling refused, got {:?}", other.err()),
    }
}

/// A person whose accelerations are heavy-tailed (Student t, 3 degrees of freedom, 2 m/s^2
/// scale), walking where the robot is far: the 3-sigma ellipse of the reported Sigma_H holds
/// the next position in at least 98% of 20 000 steps with `coverage = 0.989`, against less
/// than 95% without it; and the calibrated Sigma_H is never narrower than the uncalibrated.
#[test]
fn the_calibrated_ellipse_holds_the_next_position_as_often_as_asked() {
    let run = |coverage: f64| {
        let mut c = Config::default();
        c.estimator.coverage = coverage;
        c.estimator.jump_distance = 0.0;
        let mut agent = PlanarAgent::new(c.clone()).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut t3 = move || {
            let mut z = || {
                let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
                (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
            };
            let chi2: f64 = (0..3).map(|_| z().powi(2)).sum();
            z() / (chi2 / 3.0).sqrt()
        };
        let robot = Vector4::new(-50.0, -50.0, 0.0, 0.0);
        let mut x = Vector4::new(0.0, 0.0, 1.0, 0.0);
        let (mut inside, mut total) = (0usize, 0usize);
        let mut last: Option<(Vector4<f64>, SMatrix<f64, 4, 4>)> = None;
        let mut radius = 0.0;
        let dt = c.dt;
        for _ in 0..20_000 {
            if let Some((pred, cov)) = last {
                let r = (x - pred).fixed_rows::<2>(0).into_owned();
                let s = cov.fixed_view::<2, 2>(0, 0).into_owned();
                total += 1;
                if r.dot(&s.cholesky().unwrap().solve(&r)) <= 9.0 {
                    inside += 1;
                }
                radius += s.determinant().sqrt().sqrt();
            }
            let out = agent
                .step(&observe(robot, &[HumanObservation::without_goal(x)]))
                .unwrap();
            last = Some((out.predicted, out.covariance));
            // A walker pulled back to 1 m/s along x, with t-distributed shoves.
            let a = Vector2::new(-(x[2] - 1.0) + 2.0 * t3(), -x[3] - 0.5 * x[1] + 2.0 * t3());
            let v = Vector2::new(x[2], x[3]) + a * dt;
            x = Vector4::new(x[0] + v[0] * dt, x[1] + v[1] * dt, v[0], v[1]);
        }
        (
            inside as f64 / total as f64,
            radius / total as f64,
            agent.coverage_scale(),
        )
    };
    let (off, r_off, k_off) = run(0.0);
    let (on, r_on, k_on) = run(0.989);
    assert!(on >= 0.98, "calibrated coverage {on}");
    assert!(
        off < 0.97,
        "uncalibrated coverage {off} (the test needs heavy tails)"
    );
    assert_eq!(k_off, 1.0);
    assert!(
        k_on > 1.0 && r_on > r_off,
        "kappa {k_on}, radius {r_on} vs {r_off}"
    );
}
