//! The settings reference: one row per configuration key (the keys `safehri config` prints),
//! with what it means, its unit and the FMU parameter that also sets it. The defaults and the
//! accepted values are not written here: they are read from `Config::default()` and searched
//! from `Config::validate()` (and the serde spellings), so they cannot drift from the code.
//! docs/settings.md is this table as Markdown (`safehri config --reference`); a test keeps it
//! fresh, another that every key has a row and every row a key.

use super::{Config, Fallback, HumanModelKind, Neutral, Objective, Pooling, Strategy, Uncertainty};
use serde_json::Value;

/// One configuration key.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Setting {
    /// Dotted key: `dt`, `safety.d_min` (the TOML table, then the field).
    pub key: &'static str,
    /// SI unit, or "" for a number without one (a count, a ratio, a flag).
    pub unit: &'static str,
    /// What it does, in one or two sentences.
    pub meaning: &'static str,
    /// The FMU parameter that sets it besides the `config` text (both FMUs use the name).
    pub fmu: Option<&'static str>,
}

const fn row(
    key: &'static str,
    unit: &'static str,
    meaning: &'static str,
    fmu: Option<&'static str>,
) -> Setting {
    Setting {
        key,
        unit,
        meaning,
        fmu,
    }
}

/// Every key, in the order of `safehri config`.
#[rustfmt::skip]
pub const SETTINGS: &[Setting] = &[
    row("dim", "", "Position dimension: 2 (planar) or 3 (spatial; not with the network model).", None),
    row("humans", "", "Person slots the agent guards (each adds a constraint); the FMUs take 1 to 32.", Some("humans")),
    row("dt", "s", "Control period: the agent steps every dt and its control holds for dt.", Some("dt")),
    row("seed", "", "Seed of every random draw the agent makes (the exploring candidates).", Some("seed")),
    row("model", "", "The robot's model of each person: `linear` (the paper's RLS-PA on the potential-field features), `mlp` (the network of Section VIII, last layer adapted), `constant_velocity`.", Some("human_model")),
    row("network.weights", "", "Weights file of the network model (JSON from `safehri train-mlp`); empty: the built-in weights.", None),
    row("network.f0", "", "F(0) = f0 I on the network's last layer (normalized output units).", None),
    row("network.sigma0", "", "Sigma_theta(0) = sigma0 I on the network's last layer (normalized output units).", None),
    row("robot.u_max", "m/s^2", "Control bound per axis, |u_i| <= u_max.", Some("u_max")),
    row("robot.v_max", "m/s", "Speed limit per axis, enforced as a per-step control box.", None),
    row("robot.k_p", "1/s^2", "Risk-neutral position gain (K = [k_p I, k_v I]).", Some("k_p")),
    row("robot.k_v", "1/s", "Risk-neutral velocity gain.", Some("k_v")),
    row("safety.enabled", "", "The monitor filters the reference (phi is reported either way).", Some("safety_enabled")),
    row("safety.d_min", "m", "Minimum distance d_min of the safety index phi = d_min^2 + rho - d^2 - k_phi d_dot.", Some("d_min")),
    row("safety.eta", "m^2/s", "Safety margin eta_R: where phi >= 0, phi must fall at least this fast.", Some("eta")),
    row("safety.lambda0", "m^2/s", "lambda_0 of lambda_SEA (the margin for the person's uncertainty).", Some("lambda0")),
    row("safety.k_phi", "m s", "k_phi of the safety index (weight of the closing speed).", Some("k_phi")),
    row("safety.sigma_bound", "", "Standard deviations of the robust constraint (3 in the paper).", None),
    row("safety.discrete_guard", "", "Where phi < 0, also require the linearised phi(k+1) <= 0, so that a sampled robot cannot jump across the boundary between two samples.", None),
    row("safety.backstop", "", "Model-free backstop: keep a separation the robot can defend against anyone slower than human.v_max.", Some("backstop")),
    row("safety.backstop_accel", "m/s^2", "Deceleration the backstop plans its escape with (at most robot.u_max).", None),
    row("safety.fallback", "", "What the monitor applies when no control satisfies every person's constraint (docs/safety.md, Crowds).", None),
    row("estimator.uncertainty", "", "Which blocks of theta are estimated: `intrinsic`, `interactive` or `full` (the paper's three cases).", Some("uncertainty")),
    row("estimator.forgetting", "", "RLS-PA forgetting factor lambda in (0, 1].", Some("forgetting")),
    row("estimator.f0", "", "F(0) = f0 I on the estimated features.", None),
    row("estimator.sigma0", "", "Sigma_theta(0) = sigma0 I on the estimated parameters.", None),
    row("estimator.d_theta", "", "Assumed drift of each estimated parameter per step.", None),
    row("estimator.w_var", "", "Process-noise variance W = w_var I over the person's state (m^2 for positions, m^2/s^2 for velocities).", Some("w_var")),
    row("estimator.f_trace_max", "", "Anti-windup: forgetting pauses while trace(F) would exceed this many times trace(F(0)).", None),
    row("estimator.initial", "", "Initial guess of the estimated blocks: `hold` (the person holds their state) or `{ scaled = k }` (k times the nominal model).", None),
    row("estimator.drift", "", "How the drift enters Sigma_theta: `bounded` (a random walk, each variance capped at sigma_cap times its prior) or `paper` (the paper's deterministic drift).", None),
    row("estimator.sigma_cap", "", "With bounded drift, each parameter's variance stays at most this many times its prior.", None),
    row("estimator.residual_window", "", "Time constant (steps) of the running covariance of prediction residuals that widens the margin where the model's Sigma_H is too small; 0 turns it off.", None),
    row("estimator.bound_prediction", "", "Sigma_H never claims more uncertainty than a person within human.a_max can produce in one period.", None),
    row("estimator.jump_distance", "m", "A person whose position moves more than this in one period was swapped by the tracker: the slot restarts. 0 turns the check off.", None),
    row("estimator.pooling", "", "Whose data an estimator learns from: `person` (each their own, the paper) or `crowd` (one for everyone guarded).", None),
    row("estimator.coverage", "", "Calibration of Sigma_H: the probability that the next position lies in its 3-sigma ellipse, kept online (0: off).", None),
    row("human.k1_p", "1/s^2", "Nominal person: goal attraction, position gain (K1 = [k1_p I, k1_v I]).", None),
    row("human.k1_v", "1/s", "Nominal person: goal attraction, velocity gain.", None),
    row("human.k2_p", "1/s^2", "Nominal person: robot repulsion on the relative position (K2 = [k2_p I, k2_v I]).", None),
    row("human.k2_v", "1/s", "Nominal person: robot repulsion on the relative velocity.", None),
    row("human.gamma", "", "Nominal person: influence gamma of the robot on the person.", None),
    row("human.v_max", "m/s", "Largest speed of any person (the backstop's assumption; below robot.v_max).", Some("human_v_max")),
    row("human.a_max", "m/s^2", "Largest acceleration of any person (bounds Sigma_H's one-period growth).", None),
    row("explore.strategy", "", "Reference strategy: `risk_neutral`, `risk_seeking` (argmax J), `risk_averse` (argmin J), `external` (the caller's u_ref).", Some("strategy")),
    row("explore.objective", "", "What the exploring strategies optimize: `sigma_norm` (the paper's ||Sigma_theta(k+2)||), `information_gain` (log det of the next observation's information) or `predictive_variance` (the expected drop of the person's predictive variance over the next `explore.horizon` predicted states).", None),
    row("explore.norm", "", "Norm in J(u) for `sigma_norm`: `frobenius` or `trace`.", None),
    row("explore.grid", "", "Grid points per control axis of the coarse search.", None),
    row("explore.samples", "", "Seeded random candidates per step on top of the grid.", None),
    row("explore.refine", "", "Pattern-search refinement rounds around the best candidate.", None),
    row("explore.goal_aware", "", "The exploring reference stays within trust |u_neutral| of the risk-neutral one, so the robot still does its task (false: the paper's pure argmax / argmin).", Some("goal_aware")),
    row("explore.trust", "", "Radius of that trust region relative to |u_neutral|.", Some("trust")),
    row("explore.horizon", "periods", "`predictive_variance`: predicted states ahead at which the variance is evaluated (the network model: the next one only).", None),
    row("explore.neutral", "", "The risk-neutral reference (and the exploring strategies' anchor): `feedback` (the paper's u = -K (x_R - x_G^R)) or `detour` (the same feedback towards a velocity target that keeps d_min + `explore.detour_margin` from the people's predicted paths; the paper's where that is clear or fewer than two people are near).", None),
    row("explore.detour_horizon", "s", "`neutral = \"detour\"`: how far ahead the robot's and the people's paths are compared.", None),
    row("explore.detour_margin", "m", "`neutral = \"detour\"`: the clearance beyond d_min a path must keep over that horizon to count as clear.", None),
];

/// The row of `key`.
pub fn setting(key: &str) -> Option<&'static Setting> {
    SETTINGS.iter().find(|s| s.key == key)
}

/// Every key of `config` as a dotted path with its value (tables flattened).
pub fn flatten(config: &Config) -> Vec<(String, Value)> {
    fn walk(prefix: &str, v: &Value, out: &mut Vec<(String, Value)>) {
        match v {
            Value::Object(map) if prefix.is_empty() || !is_inline_value(prefix) => {
                for (k, x) in map {
                    let key = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    walk(&key, x, out);
                }
            }
            _ => out.push((prefix.to_string(), v.clone())),
        }
    }
    let mut out = Vec::new();
    let tree = serde_json::to_value(config).expect("a config serializes");
    walk("", &tree, &mut out);
    out
}

/// Keys whose value is a small table of its own (`estimator.initial = { scaled = 1.0 }`).
fn is_inline_value(key: &str) -> bool {
    key == "estimator.initial"
}

/// `config` with `key` set to `value`, if it deserializes and validates.
fn with(config: &Config, key: &str, value: Value) -> Option<Config> {
    let mut tree = serde_json::to_value(config).ok()?;
    let slot = tree.pointer_mut(&format!("/{}", key.replace('.', "/")))?;
    *slot = value;
    let c: Config = serde_json::from_value(tree).ok()?;
    c.validate().ok().map(|_| c)
}

/// What a key accepts, with every other key at its default.
#[derive(Clone, Debug, PartialEq)]
pub enum Accepted {
    /// A real number in [min, max] (None: no bound that side besides finiteness).
    Real(Option<f64>, Option<f64>),
    /// An integer in [min, max].
    Integer(u64, Option<u64>),
    /// true or false.
    Boolean,
    /// One of these spellings.
    OneOf(Vec<&'static str>),
    /// Text (a path).
    Text,
}

/// The spellings of the enum-valued keys, from the code tables where they have one.
fn spellings(key: &str) -> Option<Vec<&'static str>> {
    fn names<T: Copy>(all: &[T], name: fn(T) -> &'static str) -> Vec<&'static str> {
        all.iter().map(|v| name(*v)).collect()
    }
    Some(match key {
        "model" => names(HumanModelKind::ALL, HumanModelKind::name),
        "safety.fallback" => names(Fallback::ALL, Fallback::name),
        "estimator.uncertainty" => names(Uncertainty::ALL, Uncertainty::name),
        "estimator.pooling" => names(Pooling::ALL, Pooling::name),
        "explore.strategy" => names(Strategy::ALL, Strategy::name),
        "explore.objective" => names(Objective::ALL, Objective::name),
        "explore.neutral" => names(Neutral::ALL, Neutral::name),
        // No code table (no front end sets them by number): checked against serde in the tests.
        "explore.norm" => vec!["frobenius", "trace"],
        "estimator.drift" => vec!["bounded", "paper"],
        "estimator.initial" => vec!["hold", "{ scaled = k }"],
        _ => return None,
    })
}

/// What `key` accepts at the defaults: searched from `Config::validate()`.
pub fn accepted(key: &str) -> Option<Accepted> {
    let defaults = Config::default();
    let (_, value) = flatten(&defaults).into_iter().find(|(k, _)| k == key)?;
    if let Some(names) = spellings(key) {
        return Some(Accepted::OneOf(names));
    }
    Some(match value {
        Value::Bool(_) => Accepted::Boolean,
        Value::String(_) => Accepted::Text,
        Value::Number(n) if n.is_u64() => {
            let start = n.as_u64().unwrap();
            let ok = |x: u64| with(&defaults, key, Value::from(x)).is_some();
            // JSON integers exactly: up to 2^53.
            let top = 1u64 << 53;
            let (mut lo, mut hi) = (0u64, start);
            if !ok(0) {
                while hi - lo > 1 {
                    let mid = lo + (hi - lo) / 2;
                    if ok(mid) {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                lo = hi;
            }
            let max = if ok(top) {
                None
            } else {
                let (mut inside, mut outside) = (start, top);
                while outside - inside > 1 {
                    let mid = inside + (outside - inside) / 2;
                    if ok(mid) {
                        inside = mid;
                    } else {
                        outside = mid;
                    }
                }
                Some(inside)
            };
            Accepted::Integer(lo, max)
        }
        Value::Number(n) => {
            let start = n.as_f64().unwrap();
            let ok = |x: f64| {
                serde_json::Number::from_f64(x)
                    .is_some_and(|n| with(&defaults, key, Value::Number(n)).is_some())
            };
            Accepted::Real(
                accepted_end(start, f64::MIN, ok),
                accepted_end(start, f64::MAX, ok),
            )
        }
        _ => return None,
    })
}

/// A double's position in the total order of the finite doubles (-0.0 just below 0.0).
fn order_key(x: f64) -> u64 {
    let bits = x.to_bits();
    if bits >> 63 == 1 {
        !bits
    } else {
        bits | 1 << 63
    }
}

fn from_order_key(k: u64) -> f64 {
    f64::from_bits(if k >> 63 == 1 { k & !(1 << 63) } else { !k })
}

/// The end, towards `limit`, of the run of values from `start` that `accepts` takes
/// (bisection over the doubles between them; `accepts(start)` holds). None when `limit`
/// itself is accepted.
pub fn accepted_end(start: f64, limit: f64, accepts: impl Fn(f64) -> bool) -> Option<f64> {
    if accepts(limit) {
        return None;
    }
    let (mut inside, mut outside) = (order_key(start), order_key(limit));
    while inside.abs_diff(outside) > 1 {
        let mid = inside / 2 + outside / 2 + (inside % 2 + outside % 2) / 2;
        if accepts(from_order_key(mid)) {
            inside = mid;
        } else {
            outside = mid;
        }
    }
    // -0.0 and 0.0 are the same bound.
    Some(from_order_key(inside) + 0.0)
}

fn number(x: f64) -> String {
    if x != 0.0 && (x.abs() < 1e-3 || x.abs() >= 1e6) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// The accepted values as the reference prints them.
pub fn accepted_text(a: &Accepted) -> String {
    match a {
        Accepted::Real(lo, hi) => {
            // An open end (a strict inequality) is the double next to a round number.
            let short = |x: f64| number(x).len() <= 8;
            let lower = match lo {
                None => "[-inf".to_string(),
                Some(x) if !short(*x) && short(x.next_down()) => {
                    format!("({}", number(x.next_down()))
                }
                Some(x) => format!("[{}", number(*x)),
            };
            let upper = match hi {
                None => "inf]".to_string(),
                Some(x) if !short(*x) && short(x.next_up()) => format!("{})", number(x.next_up())),
                Some(x) => format!("{}]", number(*x)),
            };
            format!("{lower}, {upper}")
        }
        Accepted::Integer(lo, hi) => match hi {
            Some(hi) if hi == lo => format!("{lo}"),
            Some(hi) => format!("{lo} to {hi}"),
            None => format!("{lo} or more"),
        },
        Accepted::Boolean => "true, false".into(),
        Accepted::OneOf(names) => names
            .iter()
            .map(|n| format!("`{n}`"))
            .collect::<Vec<_>>()
            .join(", "),
        Accepted::Text => "a path, or empty".into(),
    }
}

fn default_text(v: &Value) -> String {
    match v {
        Value::String(s) => format!("`\"{s}\"`"),
        Value::Object(map) => {
            let inner: Vec<String> = map.iter().map(|(k, x)| format!("{k} = {x}")).collect();
            format!("`{{ {} }}`", inner.join(", "))
        }
        other => format!("`{other}`"),
    }
}

/// docs/settings.md's table: key, meaning, unit, default, accepted values, FMU parameter.
pub fn markdown() -> String {
    let defaults = flatten(&Config::default());
    let mut out = String::from(
        "| key | meaning | unit | default | accepted (others at their defaults) | FMU parameter |\n\
         | --- | --- | --- | --- | --- | --- |\n",
    );
    for s in SETTINGS {
        let value = defaults
            .iter()
            .find(|(k, _)| k == s.key)
            .map(|(_, v)| v.clone())
            .unwrap_or(Value::Null);
        let accepted = accepted(s.key).map_or(String::new(), |a| accepted_text(&a));
        out += &format!(
            "| `{}` | {} | {} | {} | {} | {} |\n",
            s.key,
            s.meaning.replace('|', "\\|"),
            s.unit,
            default_text(&value),
            accepted.replace('|', "\\|"),
            s.fmu.map_or(String::new(), |f| format!("`{f}`"))
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Where `key` is in the TOML `safehri config` prints (its table's header, then the field).
    fn toml_position(toml: &str, key: &str) -> usize {
        let (table, field) = key.rsplit_once('.').unwrap_or(("", key));
        let from = if table.is_empty() {
            0
        } else {
            toml.find(&format!("\n[{table}]\n"))
                .unwrap_or_else(|| panic!("[{table}]"))
        };
        let line = format!("\n{field} = ");
        if from == 0 && toml.starts_with(&line[1..]) {
            return 0;
        }
        from + toml[from..].find(&line).unwrap_or_else(|| panic!("{key}"))
    }

    #[test]
    fn every_key_of_the_configuration_has_one_row_and_every_row_is_a_key() {
        let mut keys: Vec<String> = flatten(&Config::default())
            .into_iter()
            .map(|(k, _)| k)
            .collect();
        let mut rows: Vec<&str> = SETTINGS.iter().map(|s| s.key).collect();
        // In the order of `safehri config`.
        let toml = Config::default().to_toml();
        let at: Vec<usize> = rows.iter().map(|k| toml_position(&toml, k)).collect();
        assert!(
            at.windows(2).all(|w| w[0] < w[1]),
            "SETTINGS out of order: {rows:?}"
        );
        keys.sort();
        rows.sort();
        assert_eq!(keys, rows);
    }

    #[test]
    fn the_accepted_ranges_are_what_validate_enforces() {
        // d_min > 0 (the settings' minimum) up to the limit; forgetting in (0, 1].
        let range = |k| accepted(k).unwrap();
        let (min, limit) = (crate::config::SETTING_MIN, crate::config::SETTING_LIMIT);
        assert_eq!(
            range("safety.d_min"),
            Accepted::Real(Some(min), Some(limit))
        );
        assert_eq!(
            range("estimator.forgetting"),
            Accepted::Real(Some(min), Some(1.0))
        );
        assert_eq!(
            range("humans"),
            Accepted::Integer(1, Some(crate::config::MAX_HUMANS as u64))
        );
        assert_eq!(range("dim"), Accepted::Integer(2, Some(3)));
        // The backstop's deceleration is bounded by the robot's control bound (10 by default).
        assert_eq!(
            range("safety.backstop_accel"),
            Accepted::Real(Some(min), Some(10.0))
        );
        // The ends really are the edges: inside accepted, the next double outside refused.
        let c = Config::default();
        for key in [
            "safety.d_min",
            "estimator.forgetting",
            "dt",
            "explore.trust",
        ] {
            let Accepted::Real(lo, hi) = range(key) else {
                panic!("{key}")
            };
            for (end, outward) in [(lo, f64::MIN), (hi, f64::MAX)] {
                let Some(end) = end else { continue };
                assert!(with(&c, key, Value::from(end)).is_some(), "{key} at {end}");
                let beyond = if outward < 0.0 {
                    end.next_down()
                } else {
                    end.next_up()
                };
                assert!(
                    with(&c, key, Value::from(beyond)).is_none(),
                    "{key} at {beyond}"
                );
            }
        }
    }

    #[test]
    fn every_listed_spelling_is_accepted_and_others_are_not() {
        let c = Config::default();
        for s in SETTINGS {
            let Some(names) = spellings(s.key) else {
                continue;
            };
            for name in names {
                let value = if name.starts_with('{') {
                    serde_json::json!({ "scaled": 1.0 })
                } else {
                    Value::from(name)
                };
                assert!(with(&c, s.key, value).is_some(), "{} = {name}", s.key);
            }
            assert!(
                with(&c, s.key, Value::from("no_such_value")).is_none(),
                "{}",
                s.key
            );
        }
    }

    #[test]
    fn the_reference_has_a_row_per_key_with_its_default() {
        let md = markdown();
        assert_eq!(md.lines().count(), 2 + SETTINGS.len());
        assert!(md.contains("| `safety.d_min` | Minimum distance"), "{md}");
        assert!(
            md.contains("| m | `2.0` | [1e-12, 1e9] | `d_min` |"),
            "{md}"
        );
        assert!(md.contains("| `explore.strategy` |"));
        // robot.v_max must exceed human.v_max = 1.8: an open end.
        assert!(md.contains("| m/s | `2.0` | (1.8, 1e9] |"), "{md}");
        assert!(md.contains("`risk_neutral`, `risk_seeking`, `risk_averse`, `external`"));
    }
}
