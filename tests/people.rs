//! Safety against the people of the suite, including people the model does not describe, on
//! seeds nobody tuned on (the README's tables come from the same code with more episodes:
//! `safehri simulate --person KIND --episodes N`). Every property has its twin that fails.

use safehri::config::{Config, Strategy, Uncertainty};
use safehri::lab::long_run::{aggregate, run_episodes, RunAggregate, RunSettings};
use safehri::lab::people::PersonKind;

const SEED: u64 = 20_261_215;

fn cell(config: &Config, person: PersonKind, episodes: usize) -> RunAggregate {
    let settings = RunSettings {
        steps: 100,
        person,
        heldout_rollouts: 0,
        ..RunSettings::default()
    };
    let runs = run_episodes(config, &settings, episodes, SEED, 2, &|_| {}).unwrap();
    aggregate(&runs, config.safety.d_min)
}

fn with(u: Uncertainty, s: Strategy) -> Config {
    let mut c = Config::default();
    c.estimator.uncertainty = u;
    c.explore.strategy = s;
    c
}

/// Defaults, every strategy under interactive and full uncertainty: the model-class person
/// never comes closer than d_min, the slower out-of-class people never closer than 0.9 d_min.
#[test]
fn the_defaults_keep_every_person_of_the_suite_out() {
    for person in PersonKind::ALL {
        for u in [Uncertainty::Interactive, Uncertainty::Full] {
            for s in [
                Strategy::RiskNeutral,
                Strategy::RiskSeeking,
                Strategy::RiskAverse,
            ] {
                let a = cell(&with(u, s), person, 60);
                let what = format!(
                    "{person} {u:?} {s:?}: min distance {}",
                    a.total.min_distance
                );
                match person {
                    PersonKind::Model => assert_eq!(a.total.steps_below_d_min, 0, "{what}"),
                    _ => assert_eq!(a.episodes_below_0_9_d_min, 0, "{what}"),
                }
                assert!(a.total.goals_reached > 0, "{what}");
            }
        }
    }
}

/// The paper's algorithm on the same scenes lets the noisy person in: the defaults' margin
/// (residual covariance, bounded Sigma_H, backstop) is what keeps it out.
#[test]
fn the_papers_margin_lets_the_noisy_person_in_on_the_same_scenes() {
    let mut paper = Config::paper();
    paper.estimator.uncertainty = Uncertainty::Interactive;
    let a = cell(&paper, PersonKind::Noisy, 300);
    assert!(a.episodes_below_d_min >= 3, "{}", a.episodes_below_d_min);
    let b = cell(
        &with(Uncertainty::Interactive, Strategy::RiskNeutral),
        PersonKind::Noisy,
        300,
    );
    assert_eq!(b.episodes_below_d_min, 0, "{}", b.total.min_distance);
}

/// With the 3-sigma margin switched off (sigma_bound 0, no residual covariance) the backstop
/// alone keeps the people slower than the robot beyond 0.9 d_min; without it the same scenes
/// come closer. It costs few goals.
#[test]
fn the_backstop_alone_keeps_slower_people_out_at_a_small_price() {
    let mut weak = with(Uncertainty::Interactive, Strategy::RiskNeutral);
    weak.safety.sigma_bound = 0.0;
    weak.estimator.residual_window = 0.0;
    let mut unguarded = weak.clone();
    unguarded.safety.backstop = false;
    for person in [PersonKind::Erratic, PersonKind::Walker] {
        let guarded = cell(&weak, person, 200);
        let open = cell(&unguarded, person, 200);
        assert_eq!(
            guarded.episodes_below_0_9_d_min, 0,
            "{person}: {}",
            guarded.total.min_distance
        );
        assert!(
            open.episodes_below_0_9_d_min > 0,
            "{person}: {}",
            open.total.min_distance
        );
        assert!(
            guarded.total.goals_reached as f64 >= 0.7 * open.total.goals_reached as f64,
            "{person}: {} vs {} goals",
            guarded.total.goals_reached,
            open.total.goals_reached
        );
    }
}

/// The discrete guard (default on): with the backstop off, so that the guard is the only
/// thing between phi < 0 at one sample and phi > 0 below d_min at the next, the model-class
/// person never comes closer than d_min; turning the guard off on the same scenes brings the
/// close approaches back (docs/design.md, "Discrete guard"). Both for the defaults and for
/// the paper's margin.
#[test]
fn without_the_discrete_guard_the_sampled_robot_comes_closer_than_d_min() {
    for mut c in [Config::default(), Config::paper()] {
        c.safety.backstop = false;
        assert!(c.safety.discrete_guard);
        let guarded = cell(&c, PersonKind::Model, 60);
        c.safety.discrete_guard = false;
        let open = cell(&c, PersonKind::Model, 60);
        assert_eq!(
            guarded.total.steps_below_d_min, 0,
            "guarded: min distance {}",
            guarded.total.min_distance
        );
        assert!(
            open.total.steps_below_d_min > 5,
            "unguarded: {} steps below d_min, min distance {}",
            open.total.steps_below_d_min,
            open.total.min_distance
        );
    }
}

/// Per-episode seeds: the same (seed, episode) always gives the same run, whatever the
/// thread count; another seed gives other scenes.
#[test]
fn episodes_are_reproducible_and_seeds_do_not_share_scenes() {
    let c = with(Uncertainty::Full, Strategy::RiskNeutral);
    let settings = RunSettings {
        steps: 50,
        heldout_rollouts: 0,
        ..RunSettings::default()
    };
    let one = run_episodes(&c, &settings, 8, 5, 1, &|_| {}).unwrap();
    let two = run_episodes(&c, &settings, 8, 5, 2, &|_| {}).unwrap();
    // (NaN fields make == false: compare the printed reports.)
    assert_eq!(format!("{one:?}"), format!("{two:?}"));
    let other = run_episodes(&c, &settings, 8, 6, 2, &|_| {}).unwrap();
    for a in &one {
        assert!(other.iter().all(|b| b.robot_travel != a.robot_travel));
    }
}
