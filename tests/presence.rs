//! People enter and leave: an absent slot is neither guarded nor adapted on, whoever takes a
//! slot next starts from the prior, and a tracker's identity swap (a jump no person can make
//! in one period) restarts that slot's estimator, so one jump does not disable the monitor.

use nalgebra::{Vector2, Vector4};
use safehri::agent::{HumanObservation, Observation, PlanarAgent, StepOutput};
use safehri::config::{Config, MAX_HUMANS};

fn step(
    agent: &mut PlanarAgent,
    robot: Vector4<f64>,
    humans: &[HumanObservation<2, 4>],
) -> StepOutput<2, 4> {
    agent
        .step(&Observation {
            robot,
            robot_goal: Vector2::new(8.0, 0.0),
            humans,
            external_reference: None,
        })
        .unwrap()
}

fn two_people() -> Config {
    Config {
        humans: 2,
        ..Config::default()
    }
}

/// Walks a person at constant velocity for one period.
fn walk(h: &mut HumanObservation<2, 4>, dt: f64) {
    h.state[0] += dt * h.state[2];
    h.state[1] += dt * h.state[3];
}

#[test]
fn an_absent_slot_is_neither_guarded_nor_adapted_on() {
    let mut two = PlanarAgent::new(two_people()).unwrap();
    let mut one = PlanarAgent::new(Config::default()).unwrap();
    let mut person = HumanObservation::new(Vector4::new(2.0, 1.5, -0.4, 0.0), Vector2::zeros());
    // The absent slot holds garbage right at the robot: it is not read.
    let mut nobody = HumanObservation::absent();
    nobody.state = Vector4::new(f64::NAN, 0.0, f64::INFINITY, 0.0);
    let mut robot = Vector4::new(-1.0, 0.0, 0.8, 0.0);
    let mut intervened = false;
    for _ in 0..40 {
        let a = step(&mut two, robot, &[person, nobody]);
        let b = step(&mut one, robot, &[person]);
        assert_eq!((a.u, a.phi, a.distance), (b.u, b.phi, b.distance));
        intervened |= b.intervention;
        let h = two.human(1).unwrap();
        assert_eq!((h.phi, h.distance), (f64::NEG_INFINITY, f64::INFINITY));
        robot = safehri::dynamics::DoubleIntegrator::<2, 4>::new(0.1).step(&robot, &a.u);
        walk(&mut person, 0.1);
    }
    assert!(
        intervened,
        "the scene is close enough for the monitor to act"
    );
    let fresh = PlanarAgent::new(two_people()).unwrap();
    assert_eq!(
        two.model(1),
        fresh.model(1),
        "nothing was learned on the slot"
    );
    // Nobody present at all: the reference passes (clamped), phi = -inf, distance = +inf.
    let out = step(&mut two, robot, &[nobody, nobody]);
    assert_eq!((out.phi, out.distance), (f64::NEG_INFINITY, f64::INFINITY));
    assert!(!out.intervention && !out.infeasible);
}

#[test]
fn whoever_takes_a_slot_next_starts_from_the_prior() {
    let mut agent = PlanarAgent::new(two_people()).unwrap();
    let fresh = PlanarAgent::new(two_people()).unwrap();
    let mut a = HumanObservation::new(Vector4::new(3.0, 4.0, 0.0, -0.5), Vector2::new(3.0, -6.0));
    let mut b = HumanObservation::new(Vector4::new(-3.0, -4.0, 0.3, 0.4), Vector2::new(2.0, 3.0));
    let robot = Vector4::new(-6.0, 0.0, 0.5, 0.0);
    for _ in 0..30 {
        step(&mut agent, robot, &[a, b]);
        walk(&mut a, 0.1);
        walk(&mut b, 0.1);
    }
    assert_ne!(agent.model(1), fresh.model(1), "person b was learned");
    let learned_a = agent.model(0).cloned();
    step(&mut agent, robot, &[a, HumanObservation::absent()]);
    assert_eq!(agent.model(1), fresh.model(1), "b's model is gone with b");
    // Someone new takes the slot: from then on slot 1 is exactly a fresh agent's person 0.
    let mut c = HumanObservation::new(Vector4::new(1.0, 3.0, 0.0, -0.8), Vector2::new(1.0, -5.0));
    let mut only_c = PlanarAgent::new(Config::default()).unwrap();
    for _ in 0..20 {
        step(&mut agent, robot, &[a, c]);
        step(&mut only_c, robot, &[c]);
        walk(&mut c, 0.1);
    }
    assert_eq!(agent.model(1), only_c.model(0));
    assert_eq!(agent.human(1), only_c.human(0));
    assert_ne!(agent.model(0).cloned(), learned_a, "a kept learning");
}

/// The field report: a slot parked 1000 m away at 3 s (what a tracker without presence flags
/// does) and taken by a new person at 5 s. Each jump restarts the slot, and the monitor is
/// feasible again within 1 s of the takeover; with the jump check off the same replay keeps the
/// margin inflated (the check is what the test measures).
#[test]
fn an_identity_swap_restarts_the_estimator_and_the_monitor_recovers_within_a_second() {
    let replay = |jump_distance: f64| {
        let mut c = two_people();
        c.estimator.jump_distance = jump_distance;
        let mut agent = PlanarAgent::new(c).unwrap();
        let robot_model = safehri::dynamics::DoubleIntegrator::<2, 4>::new(0.1);
        let mut robot = Vector4::new(-6.0, 0.0, 0.0, 0.0);
        let mut a =
            HumanObservation::new(Vector4::new(4.0, 5.0, 0.0, -0.6), Vector2::new(4.0, -6.0));
        let mut b =
            HumanObservation::new(Vector4::new(-2.0, -5.0, 0.2, 0.5), Vector2::new(0.0, 5.0));
        let (mut infeasible_late, mut phi_late) = (0, f64::NEG_INFINITY);
        let mut restarted_at_takeover = false;
        for k in 0..150 {
            if k == 30 {
                b.state = Vector4::new(1000.0, 1000.0, 0.0, 0.0);
            }
            if k == 50 {
                // The new person appears 3.5 m ahead of the robot, walking across.
                b.state = Vector4::new(robot[0] + 3.0, robot[1] - 2.0, 0.0, 0.9);
                b.goal = Some(Vector2::new(robot[0] + 3.0, 6.0));
            }
            let out = step(&mut agent, robot, &[a, b]);
            if k == 50 {
                restarted_at_takeover = agent.human(1).unwrap().prediction_error == 0.0;
            }
            if k >= 60 {
                infeasible_late += out.infeasible as usize;
                phi_late = phi_late.max(agent.human(1).unwrap().phi);
            }
            robot = robot_model.step(&robot, &out.u);
            walk(&mut a, 0.1);
            if !(30..50).contains(&k) {
                walk(&mut b, 0.1);
            }
        }
        (restarted_at_takeover, infeasible_late, phi_late)
    };
    let (restarted, infeasible, phi) = replay(Config::default().estimator.jump_distance);
    assert!(restarted, "the takeover restarted the slot");
    assert_eq!(infeasible, 0, "feasible from 1 s after the takeover on");
    let (restarted, infeasible_off, phi_off) = replay(0.0);
    assert!(!restarted);
    assert!(
        phi_off > phi + 100.0 || infeasible_off > 10,
        "without the check the margin stays inflated: phi {phi_off} vs {phi}, \
         infeasible {infeasible_off}"
    );
}

#[test]
fn a_crowd_beyond_the_limit_is_refused_naming_the_limit() {
    let c = Config {
        humans: MAX_HUMANS + 1,
        ..Config::default()
    };
    let e = PlanarAgent::new(c).unwrap_err().to_string();
    assert!(
        e.contains("humans") && e.contains(&MAX_HUMANS.to_string()),
        "{e}"
    );
    assert_eq!(MAX_HUMANS, 128);
    let c = Config {
        humans: MAX_HUMANS,
        ..Config::default()
    };
    assert!(PlanarAgent::new(c).is_ok());
}
