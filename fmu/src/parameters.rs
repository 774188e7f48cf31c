//! The parameters of SafeHri.fmu: which configuration field each one maps to, their codes
//! (the core's code tables: `Strategy::code`, ...) and their checks, which are
//! `Config::validate()`'s. The configuration is the one source of truth: the human-model
//! choice is `Config::model`. The `config` String parameter is a TOML text applied first;
//! every parameter set explicitly (before or after it) wins over the text.

use crate::types::Value;
use safehri::config::reference::accepted_end;
use safehri::config::{Config, HumanModelKind, Strategy, Uncertainty};

/// Person slots of the FMU (the `humans` parameter is 1 to this).
pub const FMU_MAX_HUMANS: usize = 32;

/// A parameter and the configuration field it maps to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Param {
    /// explore.strategy.
    Strategy,
    /// estimator.uncertainty.
    Uncertainty,
    /// model (0 linear; 1 neural network).
    HumanModel,
    /// seed.
    Seed,
    /// safety.enabled.
    SafetyEnabled,
    /// dt.
    Dt,
    /// safety.d_min.
    DMin,
    /// safety.eta.
    Eta,
    /// safety.lambda0.
    Lambda0,
    /// safety.k_phi.
    KPhi,
    /// robot.u_max.
    UMax,
    /// robot.k_p.
    Kp,
    /// robot.k_v.
    Kv,
    /// estimator.forgetting.
    Forgetting,
    /// estimator.w_var.
    WVar,
    /// humans (1 to `FMU_MAX_HUMANS` in the FMU).
    Humans,
    /// explore.goal_aware.
    GoalAware,
    /// explore.trust.
    Trust,
    /// safety.backstop.
    Backstop,
    /// human.v_max.
    HumanVMax,
}

/// Every parameter (bit i of `Params::explicit` is `ALL[i]`).
pub const ALL: [Param; 20] = [
    Param::Strategy,
    Param::Uncertainty,
    Param::HumanModel,
    Param::Seed,
    Param::SafetyEnabled,
    Param::Dt,
    Param::DMin,
    Param::Eta,
    Param::Lambda0,
    Param::KPhi,
    Param::UMax,
    Param::Kp,
    Param::Kv,
    Param::Forgetting,
    Param::WVar,
    Param::Humans,
    Param::GoalAware,
    Param::Trust,
    Param::Backstop,
    Param::HumanVMax,
];

/// Parameter values: exactly the configuration the agent is (or will be) built from, the
/// `config` text it started from and which parameters were set explicitly.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Params {
    /// The configuration.
    pub config: Config,
    /// The `config` parameter's TOML text ("" for the defaults).
    pub text: String,
    /// Bit i: `ALL[i]` was set explicitly (it wins over the text).
    pub explicit: u32,
}

impl Params {
    /// Sets the `config` text: its configuration, with every explicitly set parameter applied
    /// on top. On error (a TOML error names the line and key, a bad value its field) nothing
    /// changes.
    pub fn set_text(&mut self, text: &str) -> Result<(), String> {
        let base = if text.trim().is_empty() {
            Config::default()
        } else {
            Config::from_toml(text).map_err(|e| format!("config text: {e}"))?
        };
        if base.dim != 2 {
            return Err(format!(
                "config text: dim = {}: the FMU is planar (dim = 2)",
                base.dim
            ));
        }
        if base.humans > FMU_MAX_HUMANS {
            return Err(format!(
                "config text: humans = {}: the FMU has {FMU_MAX_HUMANS} person slots",
                base.humans
            ));
        }
        let mut next = Params {
            config: base,
            text: text.to_string(),
            explicit: 0,
        };
        for (i, p) in ALL.iter().enumerate() {
            if self.explicit & (1 << i) != 0 {
                p.set(&mut next, p.get(self))
                    .map_err(|e| format!("config text with the parameters set explicitly: {e}"))?;
            }
        }
        validate_alone(&next.config)?;
        *self = next;
        Ok(())
    }
}

/// The code of a human model (the `human_model` parameter).
pub fn human_model_code(m: HumanModelKind) -> i32 {
    m.code()
}

/// `Config::validate()` except for the combination of the human model with the other
/// settings, which is checked when the agent is built (ExitInitializationMode), so that
/// the parameters can be set in any order.
fn validate_alone(c: &Config) -> Result<(), String> {
    let mut probe = c.clone();
    probe.model = HumanModelKind::Linear;
    probe.validate().map_err(|e| e.to_string())
}

impl Param {
    /// The current value.
    pub fn get(self, p: &Params) -> Value {
        let c = &p.config;
        match self {
            Param::Strategy => Value::Integer(c.explore.strategy.code()),
            Param::Uncertainty => Value::Integer(c.estimator.uncertainty.code()),
            Param::HumanModel => Value::Integer(c.model.code()),
            Param::Seed => Value::Integer(i32::try_from(c.seed).unwrap_or(i32::MAX)),
            Param::SafetyEnabled => Value::Boolean(c.safety.enabled),
            Param::Dt => Value::Real(c.dt),
            Param::DMin => Value::Real(c.safety.d_min),
            Param::Eta => Value::Real(c.safety.eta),
            Param::Lambda0 => Value::Real(c.safety.lambda0),
            Param::KPhi => Value::Real(c.safety.k_phi),
            Param::UMax => Value::Real(c.robot.u_max),
            Param::Kp => Value::Real(c.robot.k_p),
            Param::Kv => Value::Real(c.robot.k_v),
            Param::Forgetting => Value::Real(c.estimator.forgetting),
            Param::WVar => Value::Real(c.estimator.w_var),
            Param::Humans => Value::Integer(c.humans as i32),
            Param::GoalAware => Value::Boolean(c.explore.goal_aware),
            Param::Trust => Value::Real(c.explore.trust),
            Param::Backstop => Value::Boolean(c.safety.backstop),
            Param::HumanVMax => Value::Real(c.human.v_max),
        }
    }

    /// The configuration key this parameter sets (the settings reference's row:
    /// `safehri::config::reference::SETTINGS`).
    pub fn key(self) -> &'static str {
        match self {
            Param::Strategy => "explore.strategy",
            Param::Uncertainty => "estimator.uncertainty",
            Param::HumanModel => "model",
            Param::Seed => "seed",
            Param::SafetyEnabled => "safety.enabled",
            Param::Dt => "dt",
            Param::DMin => "safety.d_min",
            Param::Eta => "safety.eta",
            Param::Lambda0 => "safety.lambda0",
            Param::KPhi => "safety.k_phi",
            Param::UMax => "robot.u_max",
            Param::Kp => "robot.k_p",
            Param::Kv => "robot.k_v",
            Param::Forgetting => "estimator.forgetting",
            Param::WVar => "estimator.w_var",
            Param::Humans => "humans",
            Param::GoalAware => "explore.goal_aware",
            Param::Trust => "explore.trust",
            Param::Backstop => "safety.backstop",
            Param::HumanVMax => "human.v_max",
        }
    }

    /// Sets the value, checking its range and the whole configuration; on error `p` is
    /// unchanged and the reason is returned.
    pub fn set(self, p: &mut Params, v: Value) -> Result<(), String> {
        let mut next = p.clone();
        let c = &mut next.config;
        match (self, v) {
            (Param::Strategy, Value::Integer(i)) => {
                c.explore.strategy =
                    Strategy::from_code(i).ok_or(format!("must be 0, 1, 2 or 3, got {i}"))?
            }
            (Param::Uncertainty, Value::Integer(i)) => {
                c.estimator.uncertainty =
                    Uncertainty::from_code(i).ok_or(format!("must be 0, 1 or 2, got {i}"))?
            }
            (Param::HumanModel, Value::Integer(i)) => {
                c.model = HumanModelKind::from_code(i).ok_or_else(|| {
                    let codes: Vec<String> = HumanModelKind::ALL
                        .iter()
                        .map(|m| m.code().to_string())
                        .collect();
                    format!("must be one of {}, got {i}", codes.join(", "))
                })?
            }
            (Param::Seed, Value::Integer(i)) => {
                c.seed = u64::try_from(i).map_err(|_| format!("must be >= 0, got {i}"))?;
            }
            (Param::SafetyEnabled, Value::Boolean(b)) => c.safety.enabled = b,
            (Param::Dt, Value::Real(x)) => c.dt = x,
            (Param::DMin, Value::Real(x)) => c.safety.d_min = x,
            (Param::Eta, Value::Real(x)) => c.safety.eta = x,
            (Param::Lambda0, Value::Real(x)) => c.safety.lambda0 = x,
            (Param::KPhi, Value::Real(x)) => c.safety.k_phi = x,
            (Param::UMax, Value::Real(x)) => c.robot.u_max = x,
            (Param::Kp, Value::Real(x)) => c.robot.k_p = x,
            (Param::Kv, Value::Real(x)) => c.robot.k_v = x,
            (Param::Forgetting, Value::Real(x)) => c.estimator.forgetting = x,
            (Param::WVar, Value::Real(x)) => c.estimator.w_var = x,
            (Param::Humans, Value::Integer(i)) => {
                if !(1..=FMU_MAX_HUMANS as i32).contains(&i) {
                    return Err(format!("must be 1 to {FMU_MAX_HUMANS}, got {i}"));
                }
                c.humans = i as usize;
            }
            (Param::GoalAware, Value::Boolean(b)) => c.explore.goal_aware = b,
            (Param::Trust, Value::Real(x)) => c.explore.trust = x,
            (Param::Backstop, Value::Boolean(b)) => c.safety.backstop = b,
            (Param::HumanVMax, Value::Real(x)) => c.human.v_max = x,
            (_, v) => return Err(format!("wrong type {}", v.kind().name())),
        }
        validate_alone(&next.config)?;
        let bit = ALL
            .iter()
            .position(|q| *q == self)
            .expect("every parameter is in ALL");
        next.explicit |= 1 << bit;
        *p = next;
        Ok(())
    }
}

impl Param {
    /// The inclusive range of Real values this parameter accepts, with every other parameter
    /// at its start value: exactly the checks of `set` (that is, `Config::validate()`), found
    /// by bisection over the doubles, so that the declared bounds can never differ from the
    /// checks. None for an end without a bound, and for non-Real parameters.
    pub fn accepted_range(self) -> Option<(Option<f64>, Option<f64>)> {
        let defaults = Params::default();
        let Value::Real(start) = self.get(&defaults) else {
            return None;
        };
        let accepts = |x: f64| self.set(&mut defaults.clone(), Value::Real(x)).is_ok();
        Some((
            accepted_end(start, f64::MIN, accepts),
            accepted_end(start, f64::MAX, accepts),
        ))
    }
}

/// The strategy's name as in the configuration text.
pub fn strategy_name(s: Strategy) -> &'static str {
    s.name()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accepted_ranges_are_the_validators() {
        let range = |p: Param| p.accepted_range().unwrap();
        // > 0: the settings' minimum; >= 0: zero (not -0.0); the settings' limit.
        let (min, limit) = (safehri::config::SETTING_MIN, safehri::config::SETTING_LIMIT);
        assert_eq!(range(Param::DMin), (Some(min), Some(limit)));
        assert_eq!(range(Param::Eta), (Some(0.0), Some(limit)));
        assert!(range(Param::Eta).0.unwrap().is_sign_positive());
        assert_eq!(range(Param::Forgetting), (Some(min), Some(1.0)));
        assert_eq!(Param::Strategy.accepted_range(), None);
        // The search itself, on a range with both ends inside the doubles.
        let inside = |x: f64| (-0.25..=0.75).contains(&x);
        assert_eq!(accepted_end(0.5, f64::MIN, inside), Some(-0.25));
        assert_eq!(accepted_end(-0.1, f64::MAX, inside), Some(0.75));
        assert_eq!(accepted_end(0.5, f64::MAX, |x| x <= 0.75), Some(0.75));
        assert_eq!(accepted_end(0.5, f64::MAX, |x| x > 0.0), None);
    }

    #[test]
    fn bad_parameter_values_are_refused_and_change_nothing() {
        let mut p = Params::default();
        assert!(Param::DMin.set(&mut p, Value::Real(-1.0)).is_err());
        assert!(Param::Dt.set(&mut p, Value::Real(f64::NAN)).is_err());
        assert!(Param::Forgetting.set(&mut p, Value::Real(1.5)).is_err());
        assert!(Param::Strategy.set(&mut p, Value::Integer(4)).is_err());
        assert!(Param::Seed.set(&mut p, Value::Integer(-1)).is_err());
        let e = Param::HumanModel
            .set(&mut p, Value::Integer(3))
            .unwrap_err();
        assert!(e.contains("0, 1, 2"), "{e}");
        assert!(Param::DMin.set(&mut p, Value::Integer(2)).is_err());
        assert_eq!(p, Params::default());
        Param::Strategy.set(&mut p, Value::Integer(3)).unwrap();
        assert_eq!(p.config.explore.strategy, Strategy::External);
        let beyond = FMU_MAX_HUMANS as i32 + 1;
        let e = Param::Humans
            .set(&mut p, Value::Integer(beyond))
            .unwrap_err();
        assert!(e.contains(&format!("1 to {FMU_MAX_HUMANS}")), "{e}");
        Param::Humans
            .set(&mut p, Value::Integer(FMU_MAX_HUMANS as i32))
            .unwrap();
        assert_eq!(p.config.humans, FMU_MAX_HUMANS);
        assert!(Param::Humans.set(&mut p, Value::Integer(0)).is_err());
    }

    /// The config text sets anything; parameters set explicitly win, in either order.
    #[test]
    fn the_config_text_applies_and_explicit_parameters_win() {
        let mut p = Params::default();
        Param::DMin.set(&mut p, Value::Real(2.5)).unwrap();
        p.set_text("humans = 3\n[safety]\nd_min = 4.0\neta = 0.5\n[explore]\ntrust = 0.2\n")
            .unwrap();
        assert_eq!(p.config.humans, 3);
        assert_eq!(p.config.safety.eta, 0.5);
        assert_eq!(p.config.explore.trust, 0.2);
        assert_eq!(
            p.config.safety.d_min, 2.5,
            "the parameter set before the text wins"
        );
        Param::Trust.set(&mut p, Value::Real(0.7)).unwrap();
        assert_eq!(
            p.config.explore.trust, 0.7,
            "the parameter set after the text wins"
        );
        // Errors name the field and change nothing.
        let before = p.clone();
        let e = p.set_text("[safety]\nd_min = -1.0\n").unwrap_err();
        assert!(e.contains("safety.d_min"), "{e}");
        let e = p.set_text("[safety]\nbogus = 1\n").unwrap_err();
        assert!(e.contains("bogus"), "{e}");
        let e = p
            .set_text(&format!("humans = {}", FMU_MAX_HUMANS + 1))
            .unwrap_err();
        assert!(e.contains(&format!("{FMU_MAX_HUMANS} person slots")), "{e}");
        assert!(p.set_text("dim = 3").unwrap_err().contains("planar"));
        assert_eq!(p, before);
        // An empty text is the defaults (with the explicit parameters).
        p.set_text("").unwrap();
        assert_eq!(p.config.humans, 1);
        assert_eq!(p.config.safety.d_min, 2.5);
    }
}
