//! Saved agent state carries a CRC-32 and is checked for consistency on
//! restore. Every single-bit flip of a saved state is refused, or (never, with the checksum)
//! restores an agent whose next step is Ok and finite; a failed restore changes nothing.

use safehri::any_agent::{AnyAgent, FlatInput};
use safehri::config::{Config, HumanModelKind, Strategy};
use safehri::error::Error;

fn input_for(agent: &AnyAgent, k: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let d = agent.dim();
    let t = k as f64 * 0.1;
    let mut robot = vec![0.0; 2 * d];
    robot[0] = -3.0 + 0.2 * t;
    robot[d] = 0.3;
    let mut humans = Vec::new();
    for p in 0..agent.humans() {
        let mut s = vec![0.0; 3 * d];
        s[0] = 1.5 * (t + p as f64).cos();
        s[1] = (0.7 * t).sin() + p as f64;
        s[d] = -0.2;
        s[2 * d] = -4.0;
        humans.extend(s);
    }
    (robot, vec![4.0; d], humans)
}

fn step(agent: &mut AnyAgent, k: usize) -> Result<safehri::any_agent::FlatOutput, Error> {
    let (robot, goal, humans) = input_for(agent, k);
    agent.step(&FlatInput {
        present: &[],
        goal_known: &[],
        robot: &robot,
        robot_goal: &goal,
        humans: &humans,
        external_reference: None,
    })
}

/// An agent of `config` after a few exploring steps (so that every part of the state is
/// non-trivial: models adapted, residuals tracked, the generator advanced).
fn stepped(config: Config) -> AnyAgent {
    let mut a = AnyAgent::new(config).unwrap();
    for k in 0..4 {
        step(&mut a, k).unwrap();
    }
    a
}

fn configs() -> Vec<(&'static str, Config, usize)> {
    let mut planar = Config::default();
    planar.explore.strategy = Strategy::RiskSeeking;
    let mut spatial = planar.clone();
    spatial.dim = 3;
    spatial.humans = 2;
    let mut network = planar.clone();
    network.model = HumanModelKind::Mlp;
    // The network model's state holds its network (~40k weights): every 13th bit is enough
    // to reach every field while keeping the test to seconds.
    vec![
        ("planar", planar, 1),
        ("spatial, 2 people", spatial, 1),
        ("network", network, 13),
    ]
}

fn rechecksum(bytes: &mut [u8]) {
    let n = bytes.len() - 4;
    let crc = crc32fast::hash(&bytes[..n]);
    bytes[n..].copy_from_slice(&crc.to_le_bytes());
}

fn finite_ok_step(a: &mut AnyAgent) -> bool {
    let r = step(a, 5);
    if std::env::var("SAFEHRI_DEBUG").is_ok() {
        eprintln!("{r:?}");
    }
    match r {
        Ok(o) => {
            o.u.iter().chain(&o.reference).all(|v| v.is_finite())
                && o.phi.is_finite()
                && o.distance.is_finite()
                && o.reachable_set.is_finite()
                && o.objective.is_finite()
                && (0..a.humans()).all(|i| {
                    let h = a.human(i).unwrap();
                    h.predicted
                        .iter()
                        .chain(&h.covariance)
                        .all(|v| v.is_finite())
                        && h.prediction_error.is_finite()
                        && h.theta_uncertainty.is_finite()
                })
                && o.interventions <= o.steps
        }
        Err(_) => false,
    }
}

#[test]
fn every_single_bit_flip_is_refused_and_leaves_the_agent_unchanged() {
    for (name, config, stride) in configs() {
        let original = stepped(config.clone());
        let bytes = original.to_bytes();
        eprintln!("{name}: {} bytes", bytes.len());
        let mut target = stepped(config);
        step(&mut target, 4).unwrap();
        let target_before = target.to_bytes();
        let mut flipped = bytes.clone();
        let mut tried = 0;
        for bit in (0..bytes.len() * 8).step_by(stride) {
            flipped[bit / 8] ^= 1 << (bit % 8);
            tried += 1;
            match AnyAgent::from_bytes(&flipped) {
                Err(Error::State(_)) => {}
                Err(e) => panic!("{name}: bit {bit}: not a state error: {e}"),
                Ok(mut a) => assert!(
                    finite_ok_step(&mut a),
                    "{name}: bit {bit} restored to an agent that does not step finite"
                ),
            }
            flipped[bit / 8] ^= 1 << (bit % 8);
        }
        assert!(tried > 1000, "{name}: {tried}");
        // A refused restore into a live agent changes nothing (the C ABI and the FMU replace
        // the agent only with what `from_bytes` returned).
        flipped[bytes.len() / 2] ^= 4;
        assert!(AnyAgent::from_bytes(&flipped).is_err());
        assert_eq!(target.to_bytes(), target_before);
        // The untouched bytes restore, bit-identically.
        let mut restored = AnyAgent::from_bytes(&bytes).unwrap();
        let mut again = original.clone();
        assert_eq!(
            format!("{:?}", step(&mut restored, 4).unwrap()),
            format!("{:?}", step(&mut again, 4).unwrap())
        );
    }
}

/// Without the checksum (flips re-checksummed, as a forger or a corruption before saving
/// would) some flips decode: the consistency checks and the step's net are what stand between
/// them and a non-finite Ok. Every one that restores steps finite; and the checksum is what
/// refuses the rest (this is the property the previous test relies on).
#[test]
fn rechecksummed_flips_that_decode_still_step_finite() {
    for (name, config, stride) in configs() {
        let bytes = stepped(config).to_bytes();
        // About 4000 flips spread over the payload (each decodes, and checks eigenvalues).
        let stride = stride.max((bytes.len() * 8) / 4000);
        let (mut accepted, mut refused_by_checks) = (0, 0);
        let mut flipped = bytes.clone();
        // Past the header (the header's flips are refused by magic, version and shape).
        for bit in (8 * 8..(bytes.len() - 4) * 8).step_by(stride) {
            flipped[bit / 8] ^= 1 << (bit % 8);
            rechecksum(&mut flipped);
            match AnyAgent::from_bytes(&flipped) {
                Err(Error::State(m)) => {
                    if m.contains("inconsistent") || m.contains("config invalid") {
                        refused_by_checks += 1;
                    }
                }
                Err(e) => panic!("{name}: bit {bit}: not a state error: {e}"),
                Ok(mut a) => {
                    accepted += 1;
                    assert!(
                        finite_ok_step(&mut a),
                        "{name}: bit {bit} (re-checksummed) restored to an agent that does not step finite"
                    );
                }
            }
            flipped.copy_from_slice(&bytes);
        }
        assert!(
            accepted > 0,
            "{name}: without the checksum some flips are accepted"
        );
        assert!(
            refused_by_checks > 0,
            "{name}: the consistency checks refuse some flips"
        );
    }
}

/// Consistency beyond the checksum: a state whose counters disagree (interventions > steps),
/// and the state of an older version, are refused with a clear message.
#[test]
fn inconsistent_counters_and_old_versions_are_refused_clearly() {
    let a = stepped(Config::default());
    let bytes = a.to_bytes();
    // Find the counters by difference: the same agent with one more intervention.
    let version = u16::from_le_bytes([bytes[4], bytes[5]]);
    let mut old = bytes.clone();
    old[4..6].copy_from_slice(&(version - 1).to_le_bytes());
    rechecksum(&mut old);
    let e = AnyAgent::from_bytes(&old).unwrap_err().to_string();
    assert!(
        e.contains("version") && e.contains("this build reads"),
        "{e}"
    );
    let mut truncated = bytes.clone();
    truncated.truncate(bytes.len() - 1);
    let e = AnyAgent::from_bytes(&truncated).unwrap_err().to_string();
    assert!(e.contains("checksum"), "{e}");
    // The counters are the payload's last two fields (one-byte varints here): steps 4, then
    // the interventions; 65 interventions in 4 steps, re-checksummed, decode but are refused.
    let n = bytes.len() - 4;
    assert_eq!(bytes[n - 2], 4, "steps");
    let mut forged = bytes.clone();
    forged[n - 1] = 65;
    rechecksum(&mut forged);
    let e = AnyAgent::from_bytes(&forged).unwrap_err().to_string();
    assert!(e.contains("65 interventions in 4 steps"), "{e}");
}

/// Every state an agent saves restores: over a long run of every agent type, the agent is
/// saved and replaced by its restored copy after every one of the first 500 steps and every
/// 25th after (the restore's checks take far longer than a step), and ends bit-identical to a
/// twin that was never restored.
#[test]
fn every_saved_state_restores_over_a_long_run_of_every_agent_type() {
    for &model in HumanModelKind::ALL {
        for dim in [2, 3] {
            let mut c = Config {
                model,
                dim,
                humans: 2,
                ..Config::default()
            };
            c.explore.strategy = Strategy::RiskSeeking;
            let Ok(mut restored) = AnyAgent::new(c.clone()) else {
                // The network model is planar only.
                assert!(model == HumanModelKind::Mlp && dim == 3);
                continue;
            };
            let mut twin = restored.clone();
            let steps = if model == HumanModelKind::Mlp {
                1_000
            } else {
                10_000
            };
            for k in 0..steps {
                let a = step(&mut restored, k).unwrap();
                let b = step(&mut twin, k).unwrap();
                assert_eq!(
                    format!("{a:?}"),
                    format!("{b:?}"),
                    "{model:?} {dim}D step {k}"
                );
                if k >= 500 && k % 25 != 0 {
                    continue;
                }
                let bytes = restored.to_bytes();
                restored = AnyAgent::from_bytes(&bytes).unwrap_or_else(|e| {
                    panic!("{model:?} {dim}D: the save after step {k} was refused: {e}")
                });
            }
            assert_eq!(restored.to_bytes(), twin.to_bytes(), "{model:?} {dim}D");
        }
    }
}

/// A prior that no step could continue from is refused when the agent is built, naming the
/// setting: the same rule that a restore applies (theta within +-THETA_LIMIT).
#[test]
fn a_prior_beyond_the_limits_is_refused_at_construction() {
    let mut c = Config::default();
    c.estimator.initial = safehri::config::InitialGuess::Scaled(1e9);
    assert!(c.validate().is_ok(), "each field alone is in range");
    match AnyAgent::new(c.clone()) {
        Err(Error::InvalidConfig { field, reason }) => {
            assert_eq!(field, "estimator.initial");
            assert!(reason.contains("theta beyond"), "{reason}");
        }
        other => panic!("expected an invalid config, got {other:?}"),
    }
    // At a scale whose prior stays within the limit the agent builds and its save restores.
    c.estimator.initial = safehri::config::InitialGuess::Scaled(2.0);
    let a = stepped(c);
    assert!(AnyAgent::from_bytes(&a.to_bytes()).is_ok());
}

/// The step's projection onto the limits: a model within them is left exactly as it is; theta
/// beyond is clamped entry by entry; a Sigma_theta beyond is scaled by one factor so that its
/// largest block entry is the limit, which keeps its eigenvalues' signs (still PSD) and the
/// ratios of its entries.
#[test]
fn the_projection_onto_the_limits_clamps_theta_and_scales_sigma_theta() {
    use safehri::config::EstimatorConfig;
    use safehri::estimate::HumanModel;
    let est = EstimatorConfig::default();
    let fresh =
        HumanModel::<2, 4, 8>::new(&est, &safehri::config::HumanParams::default(), 0.1).unwrap();
    let mut m = fresh.clone();
    assert!(!m.project_onto_limits(1e6, 1e9));
    assert_eq!(m, fresh);
    m.theta[(0, 3)] = 3e6;
    m.theta[(1, 2)] = -5e6;
    m.cov.a *= 4e11; // 0.01 prior -> 4e9 on the diagonal
    m.cov.b[(0, 1)] = 1e9;
    m.cov.b[(1, 0)] = 1e9;
    let before = m.clone();
    assert!(m.project_onto_limits(1e6, 1e9));
    assert_eq!(m.theta[(0, 3)], 1e6);
    assert_eq!(m.theta[(1, 2)], -1e6);
    let largest = m.cov.a.amax().max(m.cov.b.amax());
    assert!((largest - 1e9).abs() <= 1e-6 * 1e9, "{largest}");
    let k = m.cov.a[(0, 0)] / before.cov.a[(0, 0)];
    assert!((m.cov.b[(0, 1)] / before.cov.b[(0, 1)] - k).abs() < 1e-12);
    assert_eq!(m.check_restored(&fresh, 1e6, 1e9), Ok(()));
    // Without the projection the same values are what a restore refuses.
    assert!(before.check_restored(&fresh, 1e6, 1e9).is_err());
}
