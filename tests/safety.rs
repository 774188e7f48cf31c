//! With the monitor on and the person inside the model class, no step comes closer than
//! d_min, over many seeded episodes, for every strategy and uncertainty type; with it off,
//! the same scenes do collide (so the test can fail).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use safehri::agent::PlanarAgent;
use safehri::config::{Config, Strategy, Uncertainty};
use safehri::lab::episode::run_episode;
use safehri::lab::scene::{Scene, SceneSettings};

fn min_distance(safety: bool, episodes: u64) -> (f64, u64) {
    let settings = SceneSettings::default();
    let mut worst = f64::INFINITY;
    let mut close_steps = 0;
    for uncertainty in [
        Uncertainty::Intrinsic,
        Uncertainty::Interactive,
        Uncertainty::Full,
    ] {
        for strategy in [
            Strategy::RiskNeutral,
            Strategy::RiskSeeking,
            Strategy::RiskAverse,
        ] {
            for e in 0..episodes {
                let mut c = Config::default();
                c.estimator.uncertainty = uncertainty;
                c.explore.strategy = strategy;
                c.safety.enabled = safety;
                c.seed = e;
                let mut rng = ChaCha8Rng::seed_from_u64(10_000 + e);
                let scene = Scene::<2, 4>::draw(&settings, &mut rng);
                let log = run_episode(
                    PlanarAgent::new(c.clone()).unwrap(),
                    &c.human,
                    &scene,
                    &settings,
                    100,
                    20_000 + e,
                    None,
                )
                .unwrap();
                for d in &log.distance {
                    worst = worst.min(*d);
                    if *d < c.safety.d_min {
                        close_steps += 1;
                    }
                }
            }
        }
    }
    (worst, close_steps)
}

#[test]
fn safety_on_never_comes_closer_than_d_min() {
    let (worst, close) = min_distance(true, 60);
    assert_eq!(close, 0, "closest approach {worst}");
    assert!(worst >= Config::default().safety.d_min);
}

#[test]
fn the_same_scenes_without_safety_do_come_closer() {
    let (worst, close) = min_distance(false, 60);
    assert!(
        close > 0 && worst < Config::default().safety.d_min,
        "{worst} {close}"
    );
}
