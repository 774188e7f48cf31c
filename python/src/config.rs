//! A configuration from what a Python caller has at hand: None (the defaults), a dict (the
//! TOML/JSON structure as nested dicts), TOML text, or a path (str or os.PathLike) to a
//! .toml or .json file. Parsing and validation are the core's (`Config::from_toml`,
//! `from_json`, `validate`); this only routes the value there.

use crate::errors::{config_error, to_py};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use safehri::config::Config;

/// A str is a path rather than TOML text when it is one line without `=` that names a file
/// or ends in .toml/.json (TOML text that sets anything has an `=`).
fn looks_like_path(s: &str) -> bool {
    !s.contains('\n')
        && !s.contains('=')
        && !s.trim().is_empty()
        && (s.ends_with(".toml") || s.ends_with(".json") || std::path::Path::new(s).is_file())
}

/// Reads the file at `path` (through pathlib, so that a missing file raises Python's own
/// FileNotFoundError with the file name) and parses it by its extension.
fn from_path(py: Python<'_>, path: &str) -> PyResult<Config> {
    let text: String = py
        .import("pathlib")?
        .getattr("Path")?
        .call1((path,))?
        .call_method0("read_text")?
        .extract()?;
    let parsed = if path.ends_with(".json") {
        Config::from_json(&text)
    } else {
        Config::from_toml(&text)
    };
    parsed.map_err(|e| match e {
        safehri::Error::Parse(m) => config_error(format!("config file `{path}`: {m}"), None),
        other => to_py(other),
    })
}

/// Nested dicts deserialized as the core's `Config` (missing keys take the defaults); a
/// wrongly typed or unknown key is named by its dotted path.
fn from_dict(obj: &Bound<'_, PyAny>) -> PyResult<Config> {
    let mut de = pythonize::Depythonizer::from_object(obj);
    let config: Config = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let field = (path != ".").then_some(path);
        let message = match &field {
            Some(f) => format!("invalid config `{f}`: {}", e.inner()),
            None => format!("invalid config: {}", e.inner()),
        };
        config_error(message, field)
    })?;
    config.validate().map_err(to_py)?;
    Ok(config)
}

/// The configuration `obj` stands for.
pub fn resolve(py: Python<'_>, obj: Option<&Bound<'_, PyAny>>) -> PyResult<Config> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(Config::default());
    };
    if obj.is_instance_of::<PyDict>() {
        return from_dict(obj);
    }
    if let Ok(s) = obj.cast::<PyString>() {
        let s = s.to_str()?;
        if looks_like_path(s) {
            return from_path(py, s);
        }
        return Config::from_toml(s).map_err(to_py);
    }
    if obj.hasattr("__fspath__")? {
        let path: String = py.import("os")?.call_method1("fspath", (obj,))?.extract()?;
        return from_path(py, &path);
    }
    Err(PyTypeError::new_err(format!(
        "config must be None, a dict, TOML text or a path to a .toml/.json file, got {}",
        obj.get_type().name()?
    )))
}

/// The default configuration as nested dicts.
#[pyfunction]
pub fn default_config(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    pythonize::pythonize(py, &Config::default()).map_err(|e| PyTypeError::new_err(e.to_string()))
}

/// The configuration `config` stands for, validated, as nested dicts (raises ConfigError
/// naming the field otherwise).
#[pyfunction]
#[pyo3(signature = (config=None))]
pub fn check_config<'py>(
    py: Python<'py>,
    config: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let c = resolve(py, config)?;
    pythonize::pythonize(py, &c).map_err(|e| PyTypeError::new_err(e.to_string()))
}
