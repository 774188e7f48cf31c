//! `Agent::step` allocates nothing with one human, for every strategy and both human models,
//! and neither do the monitor's intervening and infeasible steps, counted on a scene that
//! reaches them (a counting global allocator watches the calling thread).

use safehri::agent::{HumanObservation, Observation, PlanarAgent, SpatialAgent};
use safehri::config::{Config, Strategy, Uncertainty};

mod common;
use common::allocations;

#[test]
fn one_human_steps_allocate_nothing() {
    for strategy in [
        Strategy::RiskNeutral,
        Strategy::RiskSeeking,
        Strategy::RiskAverse,
        Strategy::External,
    ] {
        for uncertainty in [Uncertainty::Intrinsic, Uncertainty::Full] {
            let mut c = Config::default();
            c.explore.strategy = strategy;
            c.estimator.uncertainty = uncertainty;
            let mut agent = PlanarAgent::new(c.clone()).unwrap();
            let mut robot = nalgebra::Vector4::new(-3.0, 0.0, 1.0, 0.0);
            let humans = [HumanObservation::new(
                nalgebra::Vector4::new(0.5, 0.2, 0.0, 0.0),
                nalgebra::Vector2::new(4.0, 4.0),
            )];
            let before = allocations();
            for _ in 0..50 {
                let obs = Observation {
                    robot,
                    robot_goal: nalgebra::Vector2::new(5.0, 0.0),
                    humans: &humans,
                    external_reference: Some(nalgebra::Vector2::new(3.0, 0.0)),
                };
                let out = agent.step(&obs).unwrap();
                robot[0] += 0.1 * robot[2];
                robot[2] += 0.1 * out.u[0];
            }
            assert_eq!(allocations() - before, 0, "{strategy:?} {uncertainty:?}");
            let mut spatial_cfg = c.clone();
            spatial_cfg.dim = 3;
            let mut spatial = SpatialAgent::new(spatial_cfg).unwrap();
            let hs = [HumanObservation::new(
                nalgebra::Vector6::new(0.5, 0.2, 0.0, 0.0, 0.0, 0.0),
                nalgebra::Vector3::new(4.0, 4.0, 0.0),
            )];
            let before = allocations();
            for _ in 0..20 {
                let obs = Observation {
                    robot: nalgebra::Vector6::new(-3.0, 0.0, 0.0, 1.0, 0.0, 0.0),
                    robot_goal: nalgebra::Vector3::new(5.0, 0.0, 0.0),
                    humans: &hs,
                    external_reference: Some(nalgebra::Vector3::new(3.0, 0.0, 0.0)),
                };
                spatial.step(&obs).unwrap();
            }
            assert_eq!(
                allocations() - before,
                0,
                "spatial {strategy:?} {uncertainty:?}"
            );
        }
    }
    // The network model: its buffers are allocated when it is built.
    let weights = safehri::estimate::network::default_weights().unwrap();
    for strategy in [Strategy::RiskNeutral, Strategy::RiskSeeking] {
        let mut c = Config {
            model: safehri::config::HumanModelKind::Mlp,
            ..Config::default()
        };
        c.explore.strategy = strategy;
        let mut agent = safehri::agent::PlanarMlpAgent::with_network(c, &weights).unwrap();
        let humans = [HumanObservation::new(
            nalgebra::Vector4::new(0.5, 0.2, 0.0, 0.0),
            nalgebra::Vector2::new(4.0, 4.0),
        )];
        let before = allocations();
        for k in 0..30 {
            let obs = Observation {
                robot: nalgebra::Vector4::new(-3.0 + 0.1 * k as f64, 0.0, 1.0, 0.0),
                robot_goal: nalgebra::Vector2::new(5.0, 0.0),
                humans: &humans,
                external_reference: None,
            };
            agent.step(&obs).unwrap();
        }
        assert_eq!(allocations() - before, 0, "network {strategy:?}");
    }
    // The counter works: a Vec allocates.
    let before = allocations();
    let v = std::hint::black_box(vec![1u8; 16]);
    assert!(allocations() > before && v.len() == 16);
}

/// The agent's own path through the monitor's expensive branches: a robot scripted to drive at
/// 2 m/s straight at a person walking at it (and, with two people, between them) makes the
/// monitor intervene and then find no feasible control; those steps allocate nothing either,
/// for every human model. The branches are counted, so the test cannot pass on a scene
/// where they are not reached.
#[test]
fn intervening_and_infeasible_steps_allocate_nothing() {
    use safehri::agent::StepOutput;
    use safehri::config::HumanModelKind;
    let weights = safehri::estimate::network::default_weights().unwrap();
    for &model in HumanModelKind::ALL {
        for humans in [1usize, 2] {
            for strategy in [Strategy::RiskNeutral, Strategy::RiskSeeking] {
                let mut c = Config {
                    model,
                    humans,
                    ..Config::default()
                };
                c.explore.strategy = strategy;
                let people = [
                    HumanObservation::new(
                        nalgebra::Vector4::new(0.0, 0.0, -1.5, 0.0),
                        nalgebra::Vector2::new(-10.0, 0.0),
                    ),
                    HumanObservation::new(
                        nalgebra::Vector4::new(-2.0, 2.6, 0.0, -1.0),
                        nalgebra::Vector2::new(-2.0, -10.0),
                    ),
                ];
                let mut step: Box<dyn FnMut(&Observation<'_, 2, 4>) -> StepOutput<2, 4>> =
                    match model {
                        HumanModelKind::Linear => {
                            let mut a = PlanarAgent::new(c.clone()).unwrap();
                            Box::new(move |o| a.step(o).unwrap())
                        }
                        HumanModelKind::Mlp => {
                            let mut a =
                                safehri::agent::PlanarMlpAgent::with_network(c.clone(), &weights)
                                    .unwrap();
                            Box::new(move |o| a.step(o).unwrap())
                        }
                        HumanModelKind::ConstantVelocity => {
                            let mut a = safehri::agent::PlanarCvAgent::new(c.clone()).unwrap();
                            Box::new(move |o| a.step(o).unwrap())
                        }
                    };
                let (mut interventions, mut infeasible) = (0, 0);
                let before = allocations();
                for k in 0..40 {
                    // Scripted, whatever the monitor asks: x = -6 + 0.2 k at 2 m/s.
                    let x = -6.0 + 0.2 * k as f64;
                    let obs = Observation {
                        robot: nalgebra::Vector4::new(x, 0.0, 2.0, 0.0),
                        robot_goal: nalgebra::Vector2::new(5.0, 0.0),
                        humans: &people[..humans],
                        external_reference: None,
                    };
                    let out = step(&obs);
                    interventions += out.intervention as usize;
                    infeasible += out.infeasible as usize;
                }
                let n = allocations() - before;
                let what = format!("{model:?} {humans} people {strategy:?}");
                assert_eq!(n, 0, "{what}: {n} allocations");
                assert!(interventions > 0, "{what}: the monitor never intervened");
                // The constant-velocity model predicts nobody reacting, which keeps this scene
                // feasible: for it the test covers the intervening steps only.
                if model != HumanModelKind::ConstantVelocity {
                    assert!(
                        infeasible > 0,
                        "{what}: no infeasible step ({interventions} interventions)"
                    );
                    assert!(infeasible < interventions, "{what}");
                }
            }
        }
    }
}
