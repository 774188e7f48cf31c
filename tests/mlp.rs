//! The network human model in the agent (paper Section VIII): consistency with the trained
//! network, adaptation after the gamma shift, safety, state round trip, weights errors, and
//! the shipped default weights being what `train-mlp` makes with the default seed.

use nalgebra::{Vector2, Vector4};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use safehri::agent::{HumanObservation, Observation, PlanarMlpAgent};
use safehri::any_agent::AnyAgent;
use safehri::config::{Config, HumanModelKind, Strategy};
use safehri::estimate::network::{default_weights, DEFAULT_WEIGHTS_JSON};
use safehri::lab::episode::run_episode;
use safehri::lab::scene::{Scene, SceneSettings};
use safehri::lab::TrainConfig;
use safehri::nn::MlpScratch;
use safehri::Error;

fn mlp_config() -> Config {
    Config {
        model: HumanModelKind::Mlp,
        ..Config::default()
    }
}

#[test]
fn the_first_prediction_is_the_trained_network() {
    let w = default_weights().unwrap();
    let mut agent = PlanarMlpAgent::with_network(mlp_config(), &w).unwrap();
    let x_h = Vector4::new(1.0, -2.0, 0.3, 0.1);
    let x_r = Vector4::new(3.0, 0.0, -0.5, 0.2);
    let goal = Vector2::new(-4.0, 5.0);
    let humans = [HumanObservation::new(x_h, goal)];
    let out = agent
        .step(&Observation {
            robot: x_r,
            robot_goal: Vector2::zeros(),
            humans: &humans,
            external_reference: None,
        })
        .unwrap();
    // The network alone, fed the same (padded) window, in raw units.
    let net = w.network();
    let mut history = safehri::nn::History::new(2, w.history);
    history.push(x_h.as_slice(), x_r.as_slice(), goal.as_slice());
    let mut input = vec![0.0; net.input_len()];
    history.write_input(&mut input);
    let mut scratch = MlpScratch::new(&net);
    let mut dx = [0.0; 4];
    net.forward(&input, &mut scratch, &mut dx);
    for i in 0..4 {
        assert!(
            (out.predicted[i] - (x_h[i] + dx[i])).abs() < 1e-12,
            "{} vs {}",
            out.predicted[i],
            x_h[i] + dx[i]
        );
    }
}

/// Mean runtime error over steps 20..100 of `episodes` noise-free episodes against the
/// gamma = 30 person (the network was trained on gamma = 50).
fn runtime_error(config: &Config, episodes: u64) -> f64 {
    let w = default_weights().unwrap();
    let settings = SceneSettings {
        human_noise_var: 0.0,
        ..SceneSettings::default()
    };
    let mut sum = 0.0;
    let mut n = 0.0;
    for e in 0..episodes {
        let mut rng = ChaCha8Rng::seed_from_u64(300 + e);
        let scene = Scene::<2, 4>::draw(&settings, &mut rng);
        let agent = PlanarMlpAgent::with_network(config.clone(), &w).unwrap();
        let log = run_episode(agent, &config.human, &scene, &settings, 100, 700 + e, None).unwrap();
        sum += log.runtime_error[20..].iter().sum::<f64>();
        n += 80.0;
    }
    sum / n
}

#[test]
fn adaptation_lowers_the_runtime_error_after_the_gamma_shift() {
    let adapted = runtime_error(&mlp_config(), 20);
    let mut frozen = mlp_config();
    frozen.network.f0 = 1e-12;
    let frozen = runtime_error(&frozen, 20);
    assert!(
        adapted < 0.9 * frozen,
        "adapted {adapted} vs frozen {frozen}"
    );
}

#[test]
fn with_safety_on_the_network_agent_never_comes_closer_than_d_min() {
    let w = default_weights().unwrap();
    let settings = SceneSettings::default();
    let (mut worst, mut close) = (f64::INFINITY, 0);
    let mut close_without = 0;
    for strategy in [
        Strategy::RiskNeutral,
        Strategy::RiskSeeking,
        Strategy::RiskAverse,
    ] {
        for e in 0..40u64 {
            for safety in [true, false] {
                let mut c = mlp_config();
                c.explore.strategy = strategy;
                c.safety.enabled = safety;
                c.seed = e;
                let mut rng = ChaCha8Rng::seed_from_u64(10_000 + e);
                let scene = Scene::<2, 4>::draw(&settings, &mut rng);
                let agent = PlanarMlpAgent::with_network(c.clone(), &w).unwrap();
                let log =
                    run_episode(agent, &c.human, &scene, &settings, 100, 20_000 + e, None).unwrap();
                let below = log.distance.iter().filter(|d| **d < c.safety.d_min).count();
                if safety {
                    close += below;
                    worst = log.distance.iter().copied().fold(worst, f64::min);
                } else {
                    close_without += below;
                }
            }
        }
    }
    assert_eq!(close, 0, "closest approach {worst}");
    assert!(close_without > 0, "the scenes must be able to collide");
}

#[test]
fn network_state_round_trips_bit_identically() {
    let mut c = mlp_config();
    c.explore.strategy = Strategy::RiskSeeking;
    let mut a = AnyAgent::new(c).unwrap();
    assert!(matches!(a, AnyAgent::PlanarMlp(_)));
    assert_eq!(a.theta_shape(), (4, 33));
    let human = |k: f64| [1.0 + 0.1 * k, 0.5, 0.4, 0.0, -6.0, 3.0];
    let robot = |k: f64| [-3.0 + 0.15 * k, 0.0, 1.5, 0.0];
    let input = |h: &[f64; 6], r: &[f64; 4]| (*h, *r);
    for k in 0..15 {
        let (h, r) = input(&human(k as f64), &robot(k as f64));
        a.step(&safehri::any_agent::FlatInput {
            present: &[],
            goal_known: &[],
            robot: &r,
            robot_goal: &[8.0, 0.0],
            humans: &h,
            external_reference: None,
        })
        .unwrap();
    }
    let bytes = a.to_bytes();
    let mut b = AnyAgent::from_bytes(&bytes).unwrap();
    for k in 15..30 {
        let (h, r) = input(&human(k as f64), &robot(k as f64));
        let inp = safehri::any_agent::FlatInput {
            present: &[],
            goal_known: &[],
            robot: &r,
            robot_goal: &[8.0, 0.0],
            humans: &h,
            external_reference: None,
        };
        let (oa, ob) = (a.step(&inp).unwrap(), b.step(&inp).unwrap());
        assert_eq!(format!("{oa:?}"), format!("{ob:?}"));
    }
    assert_eq!(a.to_bytes(), b.to_bytes());
    // A linear agent's bytes do not restore into a network agent.
    let linear = safehri::PlanarAgent::new(Config::default())
        .unwrap()
        .to_bytes();
    assert!(
        matches!(PlanarMlpAgent::from_bytes(&linear), Err(Error::State(m)) if m.contains("features"))
    );
}

#[test]
fn bad_weights_are_clear_errors() {
    let dir = std::env::temp_dir().join(format!("safehri-mlp-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut c = mlp_config();
    c.network.weights = dir.join("missing.json").to_string_lossy().into_owned();
    // The agent itself reads no files: it says so and points to the reader.
    assert!(
        matches!(AnyAgent::new(c.clone()), Err(Error::Weights(m)) if m.contains("reads no files"))
    );
    let agent_for = safehri::files::agent_for;
    assert!(matches!(agent_for(c.clone()), Err(Error::Weights(m)) if m.contains("cannot read")));
    let wrong = DEFAULT_WEIGHTS_JSON.replacen("\"version\": 1", "\"version\": 9", 1);
    let path = dir.join("v9.json");
    std::fs::write(&path, wrong).unwrap();
    c.network.weights = path.to_string_lossy().into_owned();
    assert!(matches!(agent_for(c.clone()), Err(Error::Weights(m)) if m.contains("version")));
    std::fs::write(&path, &DEFAULT_WEIGHTS_JSON[..1000]).unwrap();
    assert!(matches!(agent_for(c.clone()), Err(Error::Weights(_))));
    // A good file works through the reader.
    std::fs::write(&path, DEFAULT_WEIGHTS_JSON).unwrap();
    assert!(agent_for(c.clone()).is_ok());
    std::fs::remove_dir_all(&dir).ok();
    // The network model is planar and adapts its whole last layer.
    let mut c3 = mlp_config();
    c3.dim = 3;
    assert!(
        matches!(AnyAgent::new(c3), Err(Error::InvalidConfig { field, .. }) if field == "model")
    );
}

/// The shipped default is `safehri train-mlp` with the default seed. Training is deterministic
/// on one platform (bit-identical here); other platforms' libm may round the seeded normal
/// draws differently, so there the losses must agree to 1e-3 relative.
#[test]
fn retraining_with_the_default_seed_reproduces_the_shipped_weights() {
    let trained = safehri::lab::train(&TrainConfig::default(), &mut |_, _, _| {}).unwrap();
    let shipped = default_weights().unwrap();
    if cfg!(all(target_arch = "x86_64", target_os = "linux")) {
        assert!(trained.to_json_pretty() == DEFAULT_WEIGHTS_JSON, "assets/mlp_default.json is stale: run `safehri train-mlp --out assets/mlp_default.json`");
    } else {
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
        assert!(rel(trained.training.heldout_loss, shipped.training.heldout_loss) < 1e-3);
    }
    assert_eq!(trained.training.seed, shipped.training.seed);
}

/// docs/network.md: "on fresh trajectories its error is about 1% of the `hold` model's". The
/// shipped network on 40 trajectories of another dataset seed, against the noise-free labels:
/// between 0.3% and 3% of the error of predicting no motion (hold), and the hold model's own
/// error is what a person walking at this dataset's speeds makes (the check has power: a
/// network that predicted nothing would be at 100%).
#[test]
fn the_shipped_network_error_is_about_one_percent_of_the_hold_models() {
    use safehri::lab::dataset::{generate, DatasetConfig};
    use safehri::lab::{displacement_mse, hold_mse};
    let test = generate(&DatasetConfig {
        trajectories: 40,
        seed: 99,
        ..Default::default()
    });
    let net = default_weights().unwrap().network();
    let (e_net, e_hold) = (displacement_mse(&net, &test, true), hold_mse(&test, true));
    let ratio = e_net / e_hold;
    assert!(
        (0.003..0.03).contains(&ratio),
        "net {e_net:e}, hold {e_hold:e}: {ratio}"
    );
    assert!(e_hold > 1e-4, "{e_hold}");
}

/// `safehri train-mlp --history N` writes a weights file whose input window is N samples (the
/// network's input length follows), which an agent configured with it loads and runs; the
/// default window is 3. One epoch keeps it short; the losses are not the point here.
#[test]
fn train_mlp_history_sets_the_input_window_of_the_written_weights() {
    use safehri::nn::{input_len, MlpWeights};
    let dir = std::env::temp_dir().join(format!("safehri-train-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut lens = Vec::new();
    for history in [Some(2usize), None] {
        let out = dir.join(format!("h{history:?}.json"));
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_safehri"));
        cmd.args(["train-mlp", "--quiet", "--epochs", "1", "--out"])
            .arg(&out);
        if let Some(h) = history {
            cmd.args(["--history", &h.to_string()]);
        }
        let run = cmd.output().unwrap();
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let w = MlpWeights::from_json(&std::fs::read_to_string(&out).unwrap()).unwrap();
        let want = history.unwrap_or(3);
        assert_eq!(w.history, want);
        assert_eq!(w.network().input_len(), input_len(2, want));
        // An agent reads the file and steps.
        let mut c = mlp_config();
        c.network.weights = out.to_str().unwrap().to_string();
        let mut agent = safehri::files::agent_for(c).unwrap();
        let input = safehri::any_agent::FlatInput {
            present: &[],
            goal_known: &[],
            robot: &[-3.0, 0.0, 0.5, 0.0],
            robot_goal: &[5.0, 0.0],
            humans: &[1.0, 0.5, 0.0, 0.0, 4.0, 4.0],
            external_reference: None,
        };
        for _ in 0..5 {
            let o = agent.step(&input).unwrap();
            assert!(o.u.iter().all(|v| v.is_finite()));
        }
        lens.push(w.network().input_len());
    }
    assert_ne!(lens[0], lens[1]);
    std::fs::remove_dir_all(&dir).unwrap();
}
