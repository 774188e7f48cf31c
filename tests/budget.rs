//! The compute budget. No timed assertions (the bench measures, `safehri
//! bench` prints the worst case of the largest allowed configuration): the formula refuses
//! the configuration the issue timed at 50-170 ms and accepts the defaults.

use safehri::config::{Config, HumanModelKind};
use safehri::error::Error;

fn issue_config() -> Config {
    let mut c = Config {
        dim: 3,
        humans: 16,
        ..Config::default()
    };
    c.explore.grid = 21;
    c.explore.samples = 256;
    c.explore.refine = 16;
    c
}

#[test]
fn the_issues_configuration_is_refused_and_names_what_to_reduce() {
    let c = issue_config();
    assert!(c.step_shape().predicted_ns() > safehri::budget::STEP_BUDGET_NS);
    match c.validate() {
        Err(Error::InvalidConfig { field, reason }) => {
            assert_eq!(field, "explore");
            assert!(
                reason.contains("explore.grid") && reason.contains("ms"),
                "{reason}"
            );
        }
        other => panic!("expected the budget to refuse it, got {other:?}"),
    }
    // Every front door refuses it: TOML as the C ABI and the FMU read it.
    let text = "dim = 3\nhumans = 16\n[explore]\ngrid = 21\nsamples = 256\nrefine = 16\n";
    assert!(matches!(
        Config::from_toml(text),
        Err(Error::InvalidConfig { .. })
    ));
}

#[test]
fn the_defaults_and_the_shipped_crowds_are_within_the_budget() {
    let d = Config::default();
    d.validate().unwrap();
    assert!(d.step_shape().predicted_ns() < 0.1 * safehri::budget::STEP_BUDGET_NS);
    for (model, dim, humans) in [
        (HumanModelKind::Linear, 2, 32),
        (HumanModelKind::Linear, 3, 8),
        (HumanModelKind::Mlp, 2, 6),
    ] {
        let c = Config {
            model,
            dim,
            humans,
            ..Config::default()
        };
        assert!(c.validate().is_ok(), "{model:?} {dim}D {humans} people");
    }
}

/// The cost grows with every setting it depends on (so the formula cannot be fooled by
/// moving cost from one setting to another).
#[test]
fn the_predicted_cost_grows_with_every_setting() {
    let base = Config::default().step_shape();
    let p = base.predicted_ns();
    let mut more = base;
    more.humans += 1;
    assert!(more.predicted_ns() > p);
    let mut more = base;
    more.grid += 1;
    assert!(more.predicted_ns() > p);
    let mut more = base;
    more.samples += 1;
    assert!(more.predicted_ns() > p);
    let mut more = base;
    more.refine += 1;
    assert!(more.predicted_ns() > p);
    let mut more = base;
    more.dim = 3;
    assert!(more.predicted_ns() > p);
    let mut more = base;
    more.model = HumanModelKind::Mlp;
    assert!(more.predicted_ns() > p);
}

/// Calibration (run by hand: `cargo test --release --test budget -- --ignored --nocapture`):
/// measured nanoseconds per evaluation beside the formula's constants.
#[test]
#[ignore]
fn calibrate() {
    for (model, dim, humans, grid, samples) in [
        (HumanModelKind::Linear, 2, 1, 2, 0),
        (HumanModelKind::Linear, 2, 32, 2, 0),
        (HumanModelKind::Linear, 2, 4, 11, 256),
        (HumanModelKind::Linear, 3, 4, 7, 256),
        (HumanModelKind::Linear, 3, 1, 2, 0),
        (HumanModelKind::Linear, 3, 4, 2, 0),
        (HumanModelKind::Linear, 3, 8, 2, 0),
        (HumanModelKind::Linear, 3, 16, 2, 0),
        (HumanModelKind::Linear, 2, 16, 2, 0),
        (HumanModelKind::Mlp, 2, 1, 5, 64),
        (HumanModelKind::Mlp, 2, 4, 2, 0),
        (HumanModelKind::ConstantVelocity, 2, 4, 11, 256),
        (HumanModelKind::ConstantVelocity, 3, 4, 7, 256),
    ] {
        let mut c = Config {
            model,
            dim,
            humans,
            ..Config::default()
        };
        c.explore.grid = grid;
        c.explore.samples = samples;
        c.explore.refine = if samples == 0 { 0 } else { 16 };
        let shape = c.step_shape();
        let (median, max) = safehri::lab::bench::step_ns_config(&c, 60);
        let evals = (shape.humans * shape.candidates()) as f64;
        println!(
            "{model:?} {dim}D {humans} people grid {grid} samples {samples}: predicted {:.0} us, median {:.0} us, max {:.0} us, {:.0} ns/eval",
            shape.predicted_ns() / 1e3,
            median / 1e3,
            max / 1e3,
            median / evals
        );
    }
}
