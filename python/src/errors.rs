//! The core's errors as the exceptions of `safehri.errors` (defined in Python, so that
//! `ConfigError` can be both a `safehri.Error` and a `ValueError`). Which class an error
//! raises is the core's status table (`safehri::Error::python_exception`), not a list here.
//! The lab's recording reader has its own error, raised as `RecordingError`.

use pyo3::prelude::*;

pyo3::import_exception!(safehri.errors, ConfigError);
pyo3::import_exception!(safehri.errors, InputError);
pyo3::import_exception!(safehri.errors, RecordingError);

/// A `ConfigError` naming `field` (None: not one field's fault, e.g. a syntax error).
pub fn config_error(message: String, field: Option<String>) -> PyErr {
    ConfigError::new_err((message, field))
}

/// A `RecordingError` from the lab's reader: its message (`name:line: what`), file and line.
pub fn recording_error(e: safehri::lab::recording::RecordingError) -> PyErr {
    RecordingError::new_err((e.to_string(), e.name, e.line))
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

/// The exception for a core error: the class of `safehri.errors` that the core's status table
/// names for it, given the field at fault (as the caller spelled it) when there is one.
pub fn to_py(e: safehri::Error) -> PyErr {
    use safehri::Error as E;
    let (message, field) = match &e {
        E::InvalidInput { what, reason } => {
            let name = python_input_name(what);
            (format!("invalid input `{name}`: {reason}"), Some(name))
        }
        E::InvalidConfig { field, .. } => (e.to_string(), Some(field.clone())),
        E::Weights(_) => (e.to_string(), Some("network.weights".to_string())),
        _ => (e.to_string(), None),
    };
    Python::attach(|py| {
        let class = py.import("safehri.errors")?.getattr(e.python_exception())?;
        let exception = match field {
            Some(field) => class.call1((message, field))?,
            None => class.call1((message,))?,
        };
        Ok::<_, PyErr>(PyErr::from_value(exception))
    })
    .unwrap_or_else(|failed| failed)
}
