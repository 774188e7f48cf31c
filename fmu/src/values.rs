//! Get and Set on an instance, whatever the standard: the scalar behind a scalar reference
//! (its position in `VARIABLES`, FMI 2.0's value reference), its current value, and setting a
//! batch all or nothing (every value is checked on a copy first).

use crate::instance::Instance;
use crate::logging::number;
use crate::text::value_text;
use crate::variables::*;
use safehri::agent::INPUT_LIMIT;

fn finite(name: &str, v: f64) -> Result<(), String> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(format!(
            "variable `{name}` must be finite, got {}; nothing was applied",
            number(v)
        ))
    }
}

impl Instance {
    /// The `config` text (GetString on the String parameter).
    pub fn get_text(&self, vr: u32) -> Result<&str, String> {
        self.lookup(vr, Kind::String)?;
        Ok(&self.model.params.text)
    }

    /// Sets the `config` text (SetString): before ExitInitializationMode only; on error
    /// nothing changes.
    pub fn set_texts(&mut self, pairs: &[(u32, String)]) -> Result<(), String> {
        let mut params = self.model.params.clone();
        for (vr, text) in pairs {
            let v = self.lookup(*vr, Kind::String)?;
            if !self.model.mode.before_initialization_ends() {
                return Err(format!(
                    "parameter `{}` is fixed: set it before ExitInitializationMode (or after Reset); nothing was applied",
                    v.name
                ));
            }
            params
                .set_text(text)
                .map_err(|e| format!("parameter `{}`: {e}; nothing was applied", v.name))?;
        }
        self.model.params = params;
        Ok(())
    }

    fn lookup(&self, vr: u32, kind: Kind) -> Result<&'static Var, String> {
        let v = by_vr(vr).ok_or_else(|| format!("unknown value reference {vr}"))?;
        if v.kind != kind {
            return Err(format!(
                "variable `{}` (vr {vr}) is {}, not {}",
                v.name,
                v.kind.name(),
                kind.name()
            ));
        }
        Ok(v)
    }

    /// The current value of `vr`, which must be of `kind`.
    pub fn get(&self, vr: u32, kind: Kind) -> Result<Value, String> {
        let v = self.lookup(vr, kind)?;
        let m = &self.model;
        Ok(match v.slot {
            Slot::Param(p) => p.get(&m.params),
            Slot::Input(i) => Value::Real(m.inputs[i]),
            Slot::Output(i) => match kind {
                Kind::Boolean => Value::Boolean(m.outputs[i] != 0.0),
                // Counts saturate at the largest 32-bit integer.
                Kind::Integer => Value::Integer(m.outputs[i].min(i32::MAX as f64) as i32),
                _ => Value::Real(m.outputs[i]),
            },
            Slot::PersonId(i) => Value::Integer(m.ids[i]),
            Slot::Present(i) => Value::Boolean(m.present[i]),
            Slot::GoalKnown(i) => Value::Boolean(m.goal_known[i]),
            Slot::ConfigText => return Err(format!("variable `{}` is a String", v.name)),
        })
    }

    /// Sets every (vr, value) pair or none: all are checked against a copy first.
    pub fn set(&mut self, pairs: &[(u32, Value)]) -> Result<(), String> {
        let mode = self.model.mode;
        let mut params = self.model.params.clone();
        let mut inputs = self.model.inputs.clone();
        let mut ids = self.model.ids.clone();
        let mut present = self.model.present.clone();
        let mut goal_known = self.model.goal_known.clone();
        let mut safety_changed = false;
        for &(vr, value) in pairs {
            let v = self.lookup(vr, value.kind())?;
            let before_init = mode.before_initialization_ends();
            // A person slot's inputs may be NaN or infinite ("no data"): they are read only
            // while the slot is present, and DoStep checks them then (the presence flag
            // and the values may be set in either order).
            let person_input = matches!(v.slot, Slot::Input(i) if person_of_input(i).is_some());
            if let (Value::Real(x), false) = (value, person_input) {
                finite(&v.name, x)?;
            }
            match v.slot {
                Slot::Param(p) => {
                    if v.variability == Variability::Fixed && !before_init {
                        return Err(format!(
                            "parameter `{}` is fixed: set it before ExitInitializationMode (or after Reset); nothing was applied",
                            v.name
                        ));
                    }
                    p.set(&mut params, value).map_err(|reason| {
                        format!(
                            "parameter `{}` = {}: {reason}; nothing was applied",
                            v.name,
                            value_text(value)
                        )
                    })?;
                    safety_changed = true;
                }
                Slot::Input(i) => {
                    if let Value::Real(x) = value {
                        if x.is_finite() && x.abs() > INPUT_LIMIT {
                            return Err(format!(
                                "variable `{}` must be within +-{}, got {}; nothing was applied",
                                v.name,
                                number(INPUT_LIMIT),
                                number(x)
                            ));
                        }
                        inputs[i] = x;
                    }
                }
                Slot::ConfigText => {
                    return Err(format!("variable `{}` is a String: use SetString", v.name));
                }
                Slot::PersonId(i) => {
                    if let Value::Integer(id) = value {
                        ids[i] = id;
                    }
                }
                Slot::Present(i) => {
                    if let Value::Boolean(b) = value {
                        present[i] = b;
                    }
                }
                Slot::GoalKnown(i) => {
                    if let Value::Boolean(b) = value {
                        goal_known[i] = b;
                    }
                }
                Slot::Output(_) => {
                    return Err(format!(
                        "output `{}` is computed by the FMU (zero until the first DoStep) and cannot be set; nothing was applied",
                        v.name
                    ));
                }
            }
        }
        if safety_changed {
            if let Some(agent) = self.model.agent.as_mut() {
                // Only tunable parameters can differ here (checked above): the safety block.
                agent
                    .set_safety(params.config.safety.clone())
                    .map_err(|e| format!("{e}; nothing was applied"))?;
            }
        }
        self.model.params = params;
        self.model.inputs = inputs;
        self.model.ids = ids;
        self.model.present = present;
        self.model.goal_known = goal_known;
        Ok(())
    }
}
