//! Every step that returns Ok has finite outputs, whatever a caller configures or
//! sets within the documented limits; what is beyond them is refused up front.

use safehri::any_agent::{AnyAgent, FlatInput, FlatOutput};
use safehri::config::{Config, Objective, Strategy};
use safehri::error::Error;

/// Every numeric leaf of the configuration, as a dotted path (the C ABI's spelling).
fn numeric_paths() -> Vec<String> {
    fn walk(v: &serde_json::Value, prefix: &str, out: &mut Vec<String>) {
        match v {
            serde_json::Value::Object(m) => {
                for (k, v) in m {
                    let p = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    walk(v, &p, out);
                }
            }
            serde_json::Value::Number(_) => out.push(prefix.to_string()),
            _ => {}
        }
    }
    let mut out = Vec::new();
    walk(
        &serde_json::to_value(Config::default()).unwrap(),
        "",
        &mut out,
    );
    out
}

/// `config` with the numeric field at `path` set to `value` (None: not representable).
fn with_field(config: &Config, path: &str, value: f64) -> Option<Result<Config, Error>> {
    let mut tree = serde_json::to_value(config).unwrap();
    let slot = tree.pointer_mut(&format!("/{}", path.replace('.', "/")))?;
    *slot = if slot.is_u64() {
        if value < 0.0 || value.fract() != 0.0 || value > 1e15 {
            return None;
        }
        serde_json::Value::from(value as u64)
    } else {
        serde_json::Value::Number(serde_json::Number::from_f64(value)?)
    };
    let c: Config = serde_json::from_value(tree).ok()?;
    Some(c.validate().map(|()| c))
}

/// Whether a step's result is finite where the output contract promises it.
pub fn finite_output(o: &FlatOutput, agent: &AnyAgent) -> Result<(), String> {
    let c = agent.config();
    let exploring = matches!(
        c.explore.strategy,
        Strategy::RiskSeeking | Strategy::RiskAverse
    );
    let mut values = vec![o.phi, o.distance, o.lambda_sea, o.reachable_set];
    values.extend_from_slice(&o.u);
    values.extend_from_slice(&o.reference);
    if exploring {
        values.extend([o.objective, o.objective_neutral]);
    }
    if c.safety.backstop {
        values.push(o.backstop_phi);
    }
    for i in 0..agent.humans() {
        let h = agent.human(i).unwrap();
        values.extend_from_slice(&h.predicted);
        values.extend_from_slice(&h.predicted_std);
        values.extend_from_slice(&h.covariance);
        values.extend([
            h.prediction_error,
            h.theta_uncertainty,
            h.phi,
            h.distance,
            h.lambda_sea,
        ]);
    }
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(format!("value {i} is {}", values[i])),
    }
}

/// Steps `agent` through a scene in which the robot and every person move (and pass close),
/// asserting every step is Ok and finite.
fn run_scene(agent: &mut AnyAgent, steps: usize) -> Result<(), String> {
    let d = agent.dim();
    let n = agent.humans();
    let mut robot = vec![0.0; 2 * d];
    robot[0] = -3.0;
    let goal = vec![4.0; d];
    for k in 0..steps {
        let t = k as f64 * 0.1;
        let mut humans = Vec::new();
        for p in 0..n {
            let mut s = vec![0.0; 3 * d];
            s[0] = 2.0 * (t + p as f64).cos();
            s[1] = 1.5 * (0.7 * t).sin() + p as f64;
            s[d] = -0.3 * (t + p as f64).sin();
            s[2 * d] = -5.0;
            humans.extend(s);
        }
        let reference = vec![0.5; d];
        let input = FlatInput {
            present: &[],
            goal_known: &[],
            robot: &robot,
            robot_goal: &goal,
            humans: &humans,
            external_reference: Some(&reference),
        };
        let out = agent.step(&input).map_err(|e| format!("step {k}: {e}"))?;
        finite_output(&out, agent).map_err(|e| format!("step {k}: {e}"))?;
        let dt = agent.config().dt.min(0.1);
        for i in 0..d {
            robot[d + i] = (robot[d + i] + out.u[i] * dt).clamp(-2.0, 2.0);
            robot[i] += robot[d + i] * dt;
        }
    }
    Ok(())
}

/// Every numeric field at edge values (0, subnormal, tiny, huge, infinite,
/// negative) is refused by validation or gives finite Ok steps under every strategy. Without
/// the lower bound on settings that must be > 0, `safety.backstop_accel = 1e-320` validated
/// and stepped to an infinite backstop index (before the net: with status Ok).
#[test]
fn every_numeric_field_at_edge_values_is_refused_or_steps_finite() {
    let edges = [
        0.0,
        -0.0,
        5e-324,
        1e-320,
        1e-300,
        1e-13,
        1e-12,
        1e-6,
        0.5,
        1.0,
        2.0,
        1e9,
        1.1e9,
        1e300,
        f64::MAX,
        -1.0,
        -1e9,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
    ];
    let paths = numeric_paths();
    assert!(paths.len() >= 23, "{paths:?}");
    let mut accepted = 0;
    let mut refused = 0;
    let mut failures = Vec::new();
    for (strategy, objective) in [
        (Strategy::RiskSeeking, Objective::SigmaNorm),
        (Strategy::RiskSeeking, Objective::InformationGain),
        (Strategy::RiskAverse, Objective::SigmaNorm),
        (Strategy::External, Objective::SigmaNorm),
    ] {
        let mut base = Config::default();
        base.explore.strategy = strategy;
        base.explore.objective = objective;
        for path in &paths {
            for &v in &edges {
                let Some(result) = with_field(&base, path, v) else {
                    continue;
                };
                let Ok(config) = result else {
                    refused += 1;
                    continue;
                };
                accepted += 1;
                let mut agent = match AnyAgent::new(config) {
                    Ok(a) => a,
                    Err(e) => {
                        failures.push(format!(
                            "{strategy:?} {objective:?} {path} = {v:e}: new: {e}"
                        ));
                        continue;
                    }
                };
                if let Err(e) = run_scene(&mut agent, 25) {
                    failures.push(format!("{strategy:?} {objective:?} {path} = {v:e}: {e}"));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
    // The test exercised both sides.
    assert!(
        accepted > 100 && refused > 100,
        "{accepted} accepted, {refused} refused"
    );
}

/// The subnormal period of the issue is refused by every front door: TOML, JSON and the
/// dotted-path setter.
#[test]
fn a_subnormal_period_is_refused_everywhere() {
    assert!(matches!(
        Config::from_toml("dt = 1e-320"),
        Err(Error::InvalidConfig { field, .. }) if field == "dt"
    ));
    assert!(matches!(
        Config::from_json("{\"dt\": 1e-320}"),
        Err(Error::InvalidConfig { field, .. }) if field == "dt"
    ));
    assert!(matches!(
        with_field(&Config::default(), "dt", 1e-320),
        Some(Err(Error::InvalidConfig { .. }))
    ));
}
