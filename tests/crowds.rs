//! One agent guarding many people: nobody comes closer than d_min with the monitor on (and
//! the same crowds do without it), a step allocates nothing whatever the number of people, and
//! restarting one person's slot leaves the others alone.

use nalgebra::{Vector2, Vector4};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use safehri::agent::{HumanObservation, Observation, PlanarAgent};
use safehri::config::{Config, Fallback, Strategy};
use safehri::dynamics::DoubleIntegrator;
use safehri::lab::people::{Person, PersonKind};

mod common;
use common::allocations;

/// A crowd of `n` people of `kind` crossing the robot's way to its goal; returns the smallest
/// distance to anyone over the episode and, when `count` is set, the allocations of the steps.
fn crowd(
    n: usize,
    kind: PersonKind,
    strategy: Strategy,
    safety: bool,
    seed: u64,
    count: bool,
) -> (f64, usize) {
    crowd_with(
        n,
        kind,
        strategy,
        safety,
        seed,
        count,
        Config::default().safety.fallback,
    )
}

fn crowd_with(
    n: usize,
    kind: PersonKind,
    strategy: Strategy,
    safety: bool,
    seed: u64,
    count: bool,
    fallback: Fallback,
) -> (f64, usize) {
    let mut c = Config {
        humans: n,
        seed,
        ..Config::default()
    };
    c.explore.strategy = strategy;
    c.safety.enabled = safety;
    c.safety.fallback = fallback;
    let mut agent = PlanarAgent::new(c.clone()).unwrap();
    let robot = DoubleIntegrator::<2, 4>::new(c.dt);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut people: Vec<Person<2, 4>> = (0..n).map(|_| Person::new(kind, &c.human, c.dt)).collect();
    let mut states: Vec<Vector4<f64>> = (0..n)
        .map(|i| {
            let x = -3.0 + 6.0 * i as f64 / n.max(2) as f64 + rng.random_range(-0.5..0.5);
            let side = if i % 2 == 0 { 1.0 } else { -1.0 };
            Vector4::new(x, side * rng.random_range(4.0..6.0), 0.0, 0.0)
        })
        .collect();
    let goals: Vec<Vector2<f64>> = states.iter().map(|s| Vector2::new(s[0], -s[1])).collect();
    let mut obs: Vec<HumanObservation<2, 4>> = (0..n)
        .map(|i| HumanObservation::new(states[i], goals[i]))
        .collect();
    let mut x_r = Vector4::new(-9.0, 0.0, 0.0, 0.0);
    let goal_r = Vector2::new(9.0, 0.0);
    let mut smallest = f64::INFINITY;
    let mut allocations_of_steps = 0;
    for _ in 0..200 {
        for i in 0..n {
            obs[i] = HumanObservation::new(states[i], goals[i]);
        }
        let o = Observation {
            robot: x_r,
            robot_goal: goal_r,
            humans: &obs,
            external_reference: None,
        };
        // Per thread: the other tests of this file step their own agents on other threads at
        // the same time, and their allocations are not this step's.
        let before = allocations();
        let out = agent.step(&o).unwrap();
        if count {
            allocations_of_steps += allocations() - before;
        }
        for i in 0..n {
            states[i] = people[i].step(&states[i], &x_r, &goals[i], &mut rng).1;
        }
        x_r = robot.step(&x_r, &out.u);
        for s in &states {
            smallest =
                smallest.min((Vector2::new(s[0], s[1]) - Vector2::new(x_r[0], x_r[1])).norm());
        }
    }
    (smallest, allocations_of_steps)
}

/// People walking straight at the robot from both sides (the walkers, at 1.5 m/s), erratic
/// people and model-class people: with imminent-first's fallback and with the default max-min
/// margin nobody comes closer than d_min (the max-min margin let the walkers to 1.1 m while
/// its candidates were held for one period only, docs/safety.md, "Crowds"); without the
/// monitor people come closer than d_min.
#[test]
fn nobody_in_a_crowd_comes_closer_than_d_min_and_without_the_monitor_they_do() {
    let d_min = Config::default().safety.d_min;
    let mut unguarded_closest = f64::INFINITY;
    let mut default_closest = f64::INFINITY;
    for seed in 0..12 {
        for (n, kind) in [
            (3, PersonKind::Erratic),
            (6, PersonKind::Walker),
            (8, PersonKind::Model),
        ] {
            for strategy in [Strategy::RiskNeutral, Strategy::RiskSeeking] {
                let (d, _) = crowd_with(
                    n,
                    kind,
                    strategy,
                    true,
                    seed,
                    false,
                    Fallback::ImminentFirst,
                );
                assert!(d >= d_min, "{n} {kind} {strategy} seed {seed}: {d}");
                let (d, _) = crowd(n, kind, strategy, true, seed, false);
                assert!(
                    d >= d_min,
                    "default: {n} {kind} {strategy} seed {seed}: {d}"
                );
                default_closest = default_closest.min(d);
            }
            unguarded_closest =
                unguarded_closest.min(crowd(n, kind, Strategy::RiskNeutral, false, seed, false).0);
        }
    }
    assert!(default_closest >= d_min, "{default_closest}");
    assert!(unguarded_closest < d_min, "{unguarded_closest}");
}

#[test]
fn a_step_allocates_nothing_for_any_number_of_people() {
    for n in [2, 5, 16, 32] {
        for strategy in [Strategy::RiskNeutral, Strategy::RiskSeeking] {
            let (_, allocations) = crowd(n, PersonKind::Erratic, strategy, true, 3, true);
            assert_eq!(allocations, 0, "{n} people, {strategy}");
        }
    }
}

#[test]
fn restarting_one_slot_leaves_the_other_people_alone() {
    let c = Config {
        humans: 3,
        ..Config::default()
    };
    let mut agent = PlanarAgent::new(c.clone()).unwrap();
    let fresh = PlanarAgent::new(c).unwrap();
    let humans = [
        HumanObservation::new(Vector4::new(1.0, 3.0, 0.0, -0.5), Vector2::new(1.0, -5.0)),
        HumanObservation::new(Vector4::new(4.0, -3.0, 0.0, 0.6), Vector2::new(4.0, 5.0)),
        HumanObservation::new(Vector4::new(-2.0, 4.0, 0.3, 0.0), Vector2::new(6.0, 4.0)),
    ];
    let mut hs = humans;
    for k in 0..30 {
        for h in hs.iter_mut() {
            h.state[0] += 0.1 * h.state[2];
            h.state[1] += 0.1 * h.state[3];
        }
        agent
            .step(&Observation {
                robot: Vector4::new(-6.0 + 0.1 * k as f64, 0.0, 1.0, 0.0),
                robot_goal: Vector2::new(8.0, 0.0),
                humans: &hs,
                external_reference: None,
            })
            .unwrap();
    }
    let before: Vec<_> = (0..3).map(|i| agent.model(i).unwrap().clone()).collect();
    assert_ne!(before[1], *fresh.model(1).unwrap(), "person 2 was learned");
    agent.reset_human(1).unwrap();
    assert_eq!(agent.model(1).unwrap(), fresh.model(1).unwrap());
    assert_eq!(agent.model(0).unwrap(), &before[0]);
    assert_eq!(agent.model(2).unwrap(), &before[2]);
    assert_eq!(agent.steps(), 30);
    assert!(agent.reset_human(3).is_err());
}
