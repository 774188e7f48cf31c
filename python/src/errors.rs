//! The core's errors as the exceptions of `safehri.errors` (defined in Python, so that
//! `ConfigError` can be both a `safehri.Error` and a `ValueError`).

use pyo3::prelude::*;

pyo3::import_exception!(safehri.errors, ConfigError);
pyo3::import_exception!(safehri.errors, InputError);
pyo3::import_exception!(safehri.errors, StateError);
pyo3::import_exception!(safehri.errors, SolverError);
pyo3::import_exception!(safehri.errors, NumericalError);

/// A `ConfigError` naming `field` (None: not one field's fault, e.g. a syntax error).
pub fn config_error(message: String, field: Option<String>) -> PyErr {
    ConfigError::new_err((message, field))
}

/// An `InputError` naming the input `field` as the caller spelled it.
pub fn input_error(field: &str, reason: &str) -> PyErr {
    InputError::new_err((
        format!("invalid input `{field}`: {reason}"),
        field.to_string(),
    ))
}

/// The core names a person's inputs `human[i].state[j]` and `human[i].goal[j]`; Python
/// callers pass them as the arrays `humans` and `human_goals`, so errors use those names
/// (python/tests/test_agent.py checks them).
fn python_input_name(core: &str) -> String {
    let Some(rest) = core.strip_prefix("human[") else {
        return core.to_string();
    };
    let Some((i, rest)) = rest.split_once(']') else {
        return core.to_string();
    };
    let (array, rest) = if let Some(r) = rest.strip_prefix(".state") {
        ("humans", r)
    } else if let Some(r) = rest.strip_prefix(".goal") {
        ("human_goals", r)
    } else {
        return core.to_string();
    };
    match rest.strip_prefix('[').and_then(|r| r.strip_suffix(']')) {
        Some(j) => format!("{array}[{i}, {j}]"),
        None => format!("{array}[{i}]"),
    }
}

/// The exception for a core error.
pub fn to_py(e: safehri::Error) -> PyErr {
    use safehri::Error as E;
    let message = e.to_string();
    match e {
        E::InvalidConfig { field, .. } => config_error(message, Some(field)),
        E::Parse(_) => config_error(message, None),
        E::Weights(_) => config_error(message, Some("network.weights".into())),
        E::InvalidInput { what, reason } => input_error(&python_input_name(&what), &reason),
        E::State(_) => StateError::new_err(message),
        E::Solver(_) => SolverError::new_err(message),
        E::Numerical(_) => NumericalError::new_err(message),
    }
}
