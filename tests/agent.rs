//! End-to-end properties of the Agent: determinism, save/restore, input validation, several
//! humans, the spatial variant.

use nalgebra::{SVector, Vector2, Vector3, Vector4, Vector6};
use safehri::agent::{HumanObservation, Observation, PlanarAgent, SpatialAgent, StepOutput};
use safehri::config::{Config, InitialGuess, Strategy, Uncertainty};
use safehri::dynamics::DoubleIntegrator;
use safehri::lab::PotentialFieldHuman;
use safehri::Error;

#[path = "agent/pooling.rs"]
mod pooling;

fn scene_step(
    agent: &mut PlanarAgent,
    robot: &mut Vector4<f64>,
    human: &mut Vector4<f64>,
    goal_r: &Vector2<f64>,
    goal_h: &Vector2<f64>,
) -> StepOutput<2, 4> {
    let c = agent.config().clone();
    let humans = [HumanObservation::new(*human, *goal_h)];
    let obs = Observation {
        robot: *robot,
        robot_goal: *goal_r,
        humans: &humans,
        external_reference: None,
    };
    let out = agent.step(&obs).unwrap();
    let sim = PotentialFieldHuman::<2, 4>::new(c.human.clone(), c.dt, 0.0);
    *human = sim.next_mean(human, robot, goal_h);
    *robot = DoubleIntegrator::<2, 4>::new(c.dt).step(robot, &out.u);
    out
}

/// Bitwise comparison that treats NaN (the objective of non-exploring steps) as equal.
fn same<T: std::fmt::Debug>(a: &T, b: &T) -> bool {
    format!("{a:?}") == format!("{b:?}")
}

fn config(strategy: Strategy, uncertainty: Uncertainty) -> Config {
    let mut c = Config::default();
    c.explore.strategy = strategy;
    c.estimator.uncertainty = uncertainty;
    c
}

fn trajectory(c: &Config, steps: usize) -> Vec<StepOutput<2, 4>> {
    let mut agent = PlanarAgent::new(c.clone()).unwrap();
    let (mut r, mut h) = (
        Vector4::new(-6.0, 0.0, 0.0, 0.0),
        Vector4::new(3.0, 1.0, 0.0, 0.0),
    );
    let (gr, gh) = (Vector2::new(8.0, 0.5), Vector2::new(-8.0, -1.0));
    (0..steps)
        .map(|_| scene_step(&mut agent, &mut r, &mut h, &gr, &gh))
        .collect()
}

#[test]
fn same_seed_same_outputs_different_seed_can_differ() {
    for st in [
        Strategy::RiskNeutral,
        Strategy::RiskSeeking,
        Strategy::RiskAverse,
    ] {
        let c = config(st, Uncertainty::Full);
        assert!(same(&trajectory(&c, 60), &trajectory(&c, 60)), "{st:?}");
    }
    // Exploration draws seeded random candidates: another seed gives another search.
    let mut a = config(Strategy::RiskSeeking, Uncertainty::Full);
    let mut b = a.clone();
    a.explore.grid = 2;
    b.explore.grid = 2;
    b.seed = 99;
    assert!(!same(&trajectory(&a, 60), &trajectory(&b, 60)));
}

#[test]
fn save_and_restore_continue_bit_identically() {
    for st in [Strategy::RiskNeutral, Strategy::RiskSeeking] {
        let c = config(st, Uncertainty::Full);
        let mut agent = PlanarAgent::new(c.clone()).unwrap();
        let (mut r, mut h) = (
            Vector4::new(-6.0, 0.0, 0.0, 0.0),
            Vector4::new(3.0, 1.0, 0.0, 0.0),
        );
        let (gr, gh) = (Vector2::new(8.0, 0.5), Vector2::new(-8.0, -1.0));
        for _ in 0..30 {
            scene_step(&mut agent, &mut r, &mut h, &gr, &gh);
        }
        let bytes = agent.to_bytes();
        let mut restored = PlanarAgent::from_bytes(&bytes).unwrap();
        let (mut r2, mut h2) = (r, h);
        for _ in 0..40 {
            let a = scene_step(&mut agent, &mut r, &mut h, &gr, &gh);
            let b = scene_step(&mut restored, &mut r2, &mut h2, &gr, &gh);
            assert!(same(&a, &b), "{a:?} vs {b:?}");
        }
        assert_eq!(agent.to_bytes(), restored.to_bytes());
    }
}

#[test]
fn bad_state_bytes_are_clear_errors() {
    let agent = PlanarAgent::new(Config::default()).unwrap();
    let bytes = agent.to_bytes();
    assert!(matches!(
        PlanarAgent::from_bytes(&bytes[..3]),
        Err(Error::State(_))
    ));
    assert!(matches!(
        PlanarAgent::from_bytes(&bytes[..bytes.len() - 5]),
        Err(Error::State(_))
    ));
    let mut wrong_version = bytes.clone();
    wrong_version[4] = 99;
    assert!(
        matches!(PlanarAgent::from_bytes(&wrong_version), Err(Error::State(m)) if m.contains("version"))
    );
    assert!(
        matches!(SpatialAgent::from_bytes(&bytes), Err(Error::State(m)) if m.contains("dimensional"))
    );
    let mut longer = bytes.clone();
    longer.push(0);
    assert!(matches!(
        PlanarAgent::from_bytes(&longer),
        Err(Error::State(_))
    ));
}

#[test]
fn bad_input_is_rejected_and_changes_nothing() {
    let c = config(Strategy::RiskSeeking, Uncertainty::Full);
    let mut agent = PlanarAgent::new(c.clone()).unwrap();
    let mut twin = PlanarAgent::new(c).unwrap();
    let (mut r, mut h) = (
        Vector4::new(-6.0, 0.0, 0.0, 0.0),
        Vector4::new(3.0, 1.0, 0.0, 0.0),
    );
    let (gr, gh) = (Vector2::new(8.0, 0.5), Vector2::new(-8.0, -1.0));
    let (mut r2, mut h2) = (r, h);
    for k in 0..20 {
        if k == 10 {
            let bad = [HumanObservation::new(
                Vector4::new(f64::NAN, 0.0, 0.0, 0.0),
                gh,
            )];
            let obs = Observation {
                robot: r,
                robot_goal: gr,
                humans: &bad,
                external_reference: None,
            };
            match agent.step(&obs) {
                Err(Error::InvalidInput { what, .. }) => assert_eq!(what, "human[0].state[0]"),
                other => panic!("expected invalid input, got {other:?}"),
            }
            let inf_robot = Observation {
                robot: Vector4::new(0.0, f64::INFINITY, 0.0, 0.0),
                robot_goal: gr,
                humans: &[],
                external_reference: None,
            };
            assert!(matches!(
                agent.step(&inf_robot),
                Err(Error::InvalidInput { .. })
            ));
            let far = [HumanObservation::new(Vector4::new(0.0, 2e6, 0.0, 0.0), gh)];
            let obs = Observation {
                robot: r,
                robot_goal: gr,
                humans: &far,
                external_reference: None,
            };
            assert!(matches!(agent.step(&obs),
                Err(Error::InvalidInput { what, reason }) if what == "human[0].state[1]" && reason.contains("within")));
            let two = [HumanObservation::new(h, gh); 2];
            let obs = Observation {
                robot: r,
                robot_goal: gr,
                humans: &two,
                external_reference: None,
            };
            assert!(
                matches!(agent.step(&obs), Err(Error::InvalidInput { what, .. }) if what == "humans")
            );
        }
        let a = scene_step(&mut agent, &mut r, &mut h, &gr, &gh);
        let b = scene_step(&mut twin, &mut r2, &mut h2, &gr, &gh);
        assert!(same(&a, &b));
    }
}

#[test]
fn external_strategy_needs_and_uses_the_reference() {
    let mut c = Config::default();
    c.explore.strategy = Strategy::External;
    let mut agent = PlanarAgent::new(c).unwrap();
    let humans = [HumanObservation::new(
        Vector4::new(9.0, 9.0, 0.0, 0.0),
        Vector2::new(9.0, 9.0),
    )];
    let mut obs = Observation {
        robot: Vector4::zeros(),
        robot_goal: Vector2::zeros(),
        humans: &humans,
        external_reference: None,
    };
    assert!(matches!(agent.step(&obs), Err(Error::InvalidInput { what, .. }) if what == "u_ref"));
    obs.external_reference = Some(Vector2::new(1.5, -2.5));
    let out = agent.step(&obs).unwrap();
    assert_eq!(out.reference, Vector2::new(1.5, -2.5));
    assert_eq!(out.u, Vector2::new(1.5, -2.5));
    assert!(!out.intervention);
}

#[test]
fn config_errors_name_the_field() {
    let mut c = Config::default();
    c.safety.k_phi = -1.0;
    assert!(
        matches!(PlanarAgent::new(c), Err(Error::InvalidConfig { field, .. }) if field == "safety.k_phi")
    );
    let c = Config {
        dim: 3,
        ..Config::default()
    };
    assert!(
        matches!(PlanarAgent::new(c), Err(Error::InvalidConfig { field, .. }) if field == "dim")
    );
}

#[test]
fn several_humans_each_constrain_the_robot() {
    let mut c = Config {
        humans: 2,
        ..Config::default()
    };
    // The paper's reference, as the one-person agent below uses: with two people near, the
    // default's would go around them, and the two answers would differ by the reference.
    c.explore.neutral = safehri::config::Neutral::Feedback;
    let mut agent = PlanarAgent::new(c.clone()).unwrap();
    // Robot between two people, moving fast toward the second one.
    let robot = Vector4::new(0.0, 0.0, 2.0, 0.0);
    let humans = [
        HumanObservation::new(Vector4::new(-3.0, 0.0, 0.0, 0.0), Vector2::new(-3.0, 0.0)),
        HumanObservation::new(Vector4::new(2.5, 0.0, 0.0, 0.0), Vector2::new(2.5, 0.0)),
    ];
    let obs = Observation {
        robot,
        robot_goal: Vector2::new(10.0, 0.0),
        humans: &humans,
        external_reference: None,
    };
    let out = agent.step(&obs).unwrap();
    assert!(out.intervention, "{out:?}");
    assert!(
        out.u[0] < 0.0,
        "must brake away from the second person: {}",
        out.u
    );
    assert_eq!(agent.human(1).unwrap().distance, 2.5);
    assert!(agent.human(1).unwrap().phi > agent.human(0).unwrap().phi);
    // The same answer as a single-human agent facing only the critical person.
    let mut one = c.clone();
    one.humans = 1;
    let mut single = PlanarAgent::new(one).unwrap();
    let obs1 = Observation {
        robot,
        robot_goal: Vector2::new(10.0, 0.0),
        humans: &humans[1..],
        external_reference: None,
    };
    let out1 = single.step(&obs1).unwrap();
    assert!((out.u - out1.u).norm() < 1e-5, "{} vs {}", out.u, out1.u);
}

/// A spatial head-on scene: robot and person at the same height, each with its goal behind
/// the other. Returns the smallest distance over 100 steps and the agent.
fn spatial_head_on(strategy: Strategy, monitor: bool) -> (f64, SpatialAgent) {
    let mut c = Config {
        dim: 3,
        ..Config::default()
    };
    c.explore.strategy = strategy;
    c.safety.enabled = monitor;
    let mut agent = SpatialAgent::new(c.clone()).unwrap();
    let sim = PotentialFieldHuman::<3, 6>::new(c.human.clone(), c.dt, 0.0);
    let robot_model = DoubleIntegrator::<3, 6>::new(c.dt);
    let mut r = Vector6::new(-5.0, 0.0, 1.0, 0.0, 0.0, 0.0);
    let mut h = Vector6::new(3.0, 0.2, 1.0, 0.0, 0.0, 0.0);
    let (gr, gh) = (Vector3::new(6.0, 0.0, 1.0), Vector3::new(-6.0, 0.0, 1.0));
    let mut min_d = f64::INFINITY;
    for _ in 0..100 {
        let humans = [HumanObservation::new(h, gh)];
        let out = agent
            .step(&Observation {
                robot: r,
                robot_goal: gr,
                humans: &humans,
                external_reference: None,
            })
            .unwrap();
        h = sim.next_mean(&h, &r, &gh);
        r = robot_model.step(&r, &out.u);
        min_d = min_d.min((r.fixed_rows::<3>(0) - h.fixed_rows::<3>(0)).norm());
    }
    (min_d, agent)
}

/// The spatial agent on a scene with power: with the monitor off every strategy drives into
/// the person (closer than d_min / 4); with it on, the same scene never comes closer than
/// d_min. The state of the spatial agent round-trips.
#[test]
fn spatial_agent_keeps_a_distance_it_loses_without_the_monitor() {
    let d_min = Config::default().safety.d_min;
    for st in [
        Strategy::RiskNeutral,
        Strategy::RiskSeeking,
        Strategy::RiskAverse,
    ] {
        let (open, _) = spatial_head_on(st, false);
        let (guarded, agent) = spatial_head_on(st, true);
        assert!(open < 0.25 * d_min, "{st:?} unguarded: min distance {open}");
        assert!(guarded >= d_min, "{st:?} guarded: min distance {guarded}");
        let bytes = agent.to_bytes();
        assert_eq!(SpatialAgent::from_bytes(&bytes).unwrap().to_bytes(), bytes);
    }
}

#[test]
fn reset_returns_to_the_initial_state() {
    let c = config(Strategy::RiskAverse, Uncertainty::Interactive);
    let fresh = PlanarAgent::new(c.clone()).unwrap().to_bytes();
    let mut agent = PlanarAgent::new(c).unwrap();
    let humans = [HumanObservation::new(
        SVector::<f64, 4>::new(1.0, 1.0, 0.0, 0.0),
        Vector2::zeros(),
    )];
    for _ in 0..5 {
        agent
            .step(&Observation {
                robot: Vector4::new(5.0, 5.0, 0.0, 0.0),
                robot_goal: Vector2::zeros(),
                humans: &humans,
                external_reference: None,
            })
            .unwrap();
    }
    assert_ne!(agent.to_bytes(), fresh);
    agent.reset();
    assert_eq!(agent.to_bytes(), fresh);
}

/// The tie rule at agent level: under intrinsic uncertainty the estimated features do not
/// depend on the robot, so J is the same for every control and the exploring strategies must
/// fall back to the risk-neutral reference (the candidate nearest the anchor), step after step,
/// with and without the trust region. The twin: under full uncertainty J depends on u and the
/// exploring references leave the risk-neutral one.
#[test]
fn ties_in_j_make_the_exploring_reference_the_risk_neutral_one() {
    for goal_aware in [true, false] {
        for st in [Strategy::RiskSeeking, Strategy::RiskAverse] {
            let mut c = config(st, Uncertainty::Intrinsic);
            c.explore.goal_aware = goal_aware;
            let mut neutral = c.clone();
            neutral.explore.strategy = Strategy::RiskNeutral;
            let explored = trajectory(&c, 40);
            let reference = trajectory(&neutral, 40);
            for (k, (a, b)) in explored.iter().zip(&reference).enumerate() {
                // J is tied: the chosen reference has the anchor's J, and it is the anchor
                // (the risk-neutral reference clamped to the box), so the safe control is the
                // risk-neutral agent's, bit for bit.
                assert!(a.objective.is_finite());
                let tol = safehri::explore::TIE_TOL * a.objective_neutral.abs();
                assert!((a.objective - a.objective_neutral).abs() <= tol, "{a:?}");
                assert_eq!(a.u, b.u, "{st:?} step {k}");
            }
            let mut full = c.clone();
            full.estimator.uncertainty = Uncertainty::Full;
            let mut full_neutral = full.clone();
            full_neutral.explore.strategy = Strategy::RiskNeutral;
            let differs = trajectory(&full, 40)
                .iter()
                .zip(&trajectory(&full_neutral, 40))
                .filter(|(a, b)| (a.reference - b.reference).norm() > 1e-6)
                .count();
            assert!(differs > 10, "{st:?} goal_aware {goal_aware}: {differs}");
        }
    }
}

/// The first prediction of an agent for `initial`, at a scene where the robot influences the
/// person.
fn first_prediction(
    uncertainty: Uncertainty,
    initial: InitialGuess,
) -> (Vector4<f64>, Vector4<f64>) {
    let mut c = config(Strategy::RiskNeutral, uncertainty);
    c.estimator.initial = initial;
    let mut agent = PlanarAgent::new(c.clone()).unwrap();
    let robot = Vector4::new(-1.0, 0.5, 0.8, 0.0);
    let human = Vector4::new(1.0, 0.0, 0.3, -0.2);
    let goal = Vector2::new(-6.0, 2.0);
    let out = agent
        .step(&Observation {
            robot,
            robot_goal: Vector2::new(5.0, 0.0),
            humans: &[HumanObservation::new(human, goal)],
            external_reference: None,
        })
        .unwrap();
    let truth = PotentialFieldHuman::<2, 4>::new(c.human.clone(), c.dt, 0.0)
        .next_mean(&human, &robot, &goal);
    (out.predicted, truth)
}

/// `estimator.initial = {scaled = s}`: the estimated blocks start at s times the nominal model.
/// With every block estimated, the first predicted displacement is s times the nominal
/// model's (the potential-field person's own next mean), and `hold` (s = 0) predicts no
/// motion; with only the interactive block estimated the prediction is affine in s, between
/// the known part (s = 0) and the nominal model (s = 1).
#[test]
fn the_scaled_initial_guess_is_the_nominal_model_times_the_scale() {
    let human = Vector4::new(1.0, 0.0, 0.3, -0.2);
    let (hold, truth) = first_prediction(Uncertainty::Full, InitialGuess::Hold);
    assert_eq!(hold, human, "hold predicts the person holds their state");
    for s in [0.5, 1.0, 1.3] {
        let (p, _) = first_prediction(Uncertainty::Full, InitialGuess::Scaled(s));
        let want = human + (truth - human) * s;
        assert!((p - want).norm() < 1e-12, "s {s}: {p} vs {want}");
    }
    assert!(
        (truth - human).norm() > 0.01,
        "the person moves: the check has power"
    );
    let (p0, _) = first_prediction(Uncertainty::Interactive, InitialGuess::Scaled(0.0));
    let (p1, _) = first_prediction(Uncertainty::Interactive, InitialGuess::Scaled(1.0));
    let (ph, _) = first_prediction(Uncertainty::Interactive, InitialGuess::Scaled(0.5));
    assert!((p1 - truth).norm() < 1e-12, "{p1} vs {truth}");
    assert!((ph - (p0 + p1) * 0.5).norm() < 1e-12);
    assert!(
        (p0 - human).norm() > 1e-3 && (p0 - truth).norm() > 1e-4,
        "{p0}"
    );
}

/// The constant-velocity model: under interactive uncertainty (nothing it can learn) it
/// predicts the last velocity carried forward, exactly; under full uncertainty it learns a
/// person who slows down by 10% a period, which the fixed guess keeps missing.
#[test]
fn the_constant_velocity_model_carries_the_velocity_and_learns_a_slowing_person() {
    use safehri::agent::PlanarCvAgent;
    use safehri::config::HumanModelKind;
    let config = |u| {
        let mut c = Config {
            model: HumanModelKind::ConstantVelocity,
            ..Config::default()
        };
        c.estimator.uncertainty = u;
        c.estimator.initial = InitialGuess::Scaled(1.0);
        // The person is put back at the start every 40 periods: the same person, not a swap.
        c.estimator.jump_distance = 0.0;
        c
    };
    let mut fixed = PlanarCvAgent::new(config(Uncertainty::Interactive)).unwrap();
    let mut learning = PlanarCvAgent::new(config(Uncertainty::Full)).unwrap();
    let dt = fixed.config().dt;
    let robot = Vector4::new(-20.0, -20.0, 0.0, 0.0);
    // The person: p(k+1) = p + dt v, v(k+1) = 0.9 v, restarted at 1.5 m/s every 40 periods.
    let mut x = Vector4::new(0.0, 0.0, 1.5, -0.5);
    let (mut fixed_err, mut learned_err) = (0.0, 0.0);
    for k in 0..400 {
        if k % 40 == 0 {
            x = Vector4::new(0.0, 0.0, 1.5, -0.5);
        }
        let humans = [HumanObservation::new(x, Vector2::new(100.0, 100.0))];
        let obs = Observation {
            robot,
            robot_goal: Vector2::zeros(),
            humans: &humans,
            external_reference: None,
        };
        fixed.step(&obs).unwrap();
        learning.step(&obs).unwrap();
        let carried = Vector4::new(x[0] + dt * x[2], x[1] + dt * x[3], x[2], x[3]);
        assert_eq!(fixed.human(0).unwrap().predicted, carried, "step {k}");
        let next = Vector4::new(x[0] + dt * x[2], x[1] + dt * x[3], 0.9 * x[2], 0.9 * x[3]);
        if k >= 300 && k % 40 != 39 {
            fixed_err += (fixed.human(0).unwrap().predicted - next).norm();
            learned_err += (learning.human(0).unwrap().predicted - next).norm();
        }
        x = next;
    }
    assert!(
        learned_err < 0.1 * fixed_err,
        "learned {learned_err} vs fixed {fixed_err}"
    );
}
