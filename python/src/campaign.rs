//! Seeded episodes of the lab for the safety campaigns (`safehri.campaign`): episode i of a
//! run seeded s against a person of the suite is `safehri::lab::long_run::run_episode`, the
//! same episode `safehri simulate --seed s --episodes N` runs as its run i. Its report goes
//! to Python as a dict with the core's field names (`RunReport`'s serde form).

use crate::config::resolve;
use crate::errors::{config_error, to_py};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use safehri::config::Strategy;
use safehri::lab::long_run::{run_episode, RunSettings};
use safehri::lab::people::PersonKind;

/// Runs episodes `start .. start + count` of a run of `config` seeded `seed` against a
/// person of `person` (model, noisy, erratic, walker), each `steps` periods long, without
/// the GIL; returns one dict per episode: `episode` and the core's report (`steps`,
/// `steps_below_d_min`, `min_distance` (m), `interventions`, `infeasible_steps`,
/// `goals_reached`, `heldout_error_final`, ...; nested dicts for the extremes; the columns
/// of docs/campaigns.md).
/// `heldout_rollouts` > 0 measures the final model's held-out error.
#[pyfunction]
#[pyo3(signature = (config=None, *, person="model", steps=100, seed=0, start=0, count=1,
                    goal_reach=None, heldout_rollouts=0, heldout_steps=100))]
#[allow(clippy::too_many_arguments)]
pub fn run_episodes<'py>(
    py: Python<'py>,
    config: Option<&Bound<'py, PyAny>>,
    person: &str,
    steps: usize,
    seed: u64,
    start: u64,
    count: u64,
    goal_reach: Option<f64>,
    heldout_rollouts: usize,
    heldout_steps: usize,
) -> PyResult<Bound<'py, PyList>> {
    let config = resolve(py, config)?;
    // The lab's episodes run one person under the agent's own reference (as `simulate`).
    if config.humans != 1 {
        return Err(config_error(
            format!(
                "invalid config `humans`: an episode runs one person, got {}",
                config.humans
            ),
            Some("humans".into()),
        ));
    }
    if config.explore.strategy == Strategy::External {
        return Err(config_error(
            "invalid config `explore.strategy`: an episode has no external reference".into(),
            Some("explore.strategy".into()),
        ));
    }
    let person: PersonKind = person
        .parse()
        .map_err(|m: String| config_error(m, Some("person".into())))?;
    if steps == 0 {
        return Err(PyValueError::new_err("steps must be at least 1"));
    }
    let defaults = RunSettings::default();
    let goal_reach = goal_reach.unwrap_or(defaults.goal_reach);
    // Goals are drawn in [x - reach, x + reach]: a negative or non-finite reach has no range.
    if !(goal_reach.is_finite() && goal_reach >= 0.0) {
        return Err(PyValueError::new_err(format!(
            "goal_reach must be a finite number >= 0, got {goal_reach}"
        )));
    }
    if heldout_rollouts > 0 && heldout_steps == 0 {
        return Err(PyValueError::new_err(
            "heldout_steps must be at least 1 when heldout_rollouts > 0",
        ));
    }
    let settings = RunSettings {
        steps,
        person,
        goal_reach,
        heldout_rollouts,
        heldout_steps,
        ..defaults
    };
    let end = start
        .checked_add(count)
        .ok_or_else(|| PyValueError::new_err("start + count overflows"))?;
    let reports = py
        .detach(|| {
            (start..end)
                .map(|i| run_episode(&config, &settings, seed, i, &|_| {}))
                .collect::<Result<Vec<_>, _>>()
        })
        .map_err(to_py)?;
    let list = PyList::empty(py);
    for (i, report) in (start..end).zip(&reports) {
        let row = pythonize::pythonize(py, report)
            .map_err(|e| PyValueError::new_err(e.to_string()))?
            .cast_into::<PyDict>()?;
        row.set_item("episode", i)?;
        list.append(row)?;
    }
    Ok(list)
}

/// The names of the suite's people, in table order.
pub fn person_kinds() -> Vec<&'static str> {
    PersonKind::ALL.iter().map(|k| k.name()).collect()
}

/// The names of the strategies an episode can run (the external one needs a caller).
pub fn episode_strategies() -> Vec<&'static str> {
    Strategy::ALL
        .iter()
        .filter(|s| **s != Strategy::External)
        .map(|s| s.name())
        .collect()
}

/// The exact (Clopper-Pearson) interval of a rate from `k` events in `n` trials at
/// `confidence` (the core's `lab::stats::clopper_pearson`).
#[pyfunction]
#[pyo3(signature = (k, n, confidence=0.95))]
pub fn clopper_pearson(k: u64, n: u64, confidence: f64) -> PyResult<(f64, f64)> {
    if k > n || !(confidence > 0.0 && confidence < 1.0) {
        return Err(PyValueError::new_err(format!(
            "need 0 <= k <= n and 0 < confidence < 1, got k = {k}, n = {n}, confidence = {confidence}"
        )));
    }
    let [lo, hi] = safehri::lab::stats::clopper_pearson(k, n, confidence);
    Ok((lo, hi))
}
