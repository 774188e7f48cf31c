//! `safehri.Agent` and `safehri.StepResult`: the core's `AnyAgent` stepped from numpy arrays,
//! its flat output read through the channel tables of `safehri::output`.

use crate::config::resolve;
use crate::errors::{input_error, to_py};
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyAttributeError, PyIndexError, PyKeyError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList, PyString, PyType};
use safehri::any_agent::{AnyAgent, FlatInput};
use safehri::config::MAX_HUMANS;
use safehri::output::{
    human_channel, step_channel, Channel, FlatHuman, FlatOutput, Kind, Shape, HUMAN_CHANNELS,
    MAX_POS, MAX_STATE, STEP_CHANNELS,
};

/// Values of one person in the core's flat layout: state (2D), then goal (D).
const PER_HUMAN: usize = MAX_STATE + MAX_POS;

/// Copies `obj` (a numpy array or anything numpy.asarray takes) into `out`, row r at
/// `out[r * stride + offset..][..len]`, checking its shape: `(len,)` when `rows` is None,
/// `(rows, len)` otherwise, where a single person may also be given as a 1-D `(len,)` row.
fn read_array(
    py: Python<'_>,
    name: &str,
    obj: &Bound<'_, PyAny>,
    rows: Option<usize>,
    len: usize,
    (stride, offset): (usize, usize),
    out: &mut [f64],
) -> PyResult<()> {
    let converted;
    // Fast path: a float64 ndarray, no conversion.
    let array: &Bound<'_, PyArrayDyn<f64>> = match obj.cast::<PyArrayDyn<f64>>() {
        Ok(a) => a,
        Err(_) => {
            converted = py
                .import("numpy")?
                .call_method1("asarray", (obj, "float64"))
                .map_err(|e| input_error(name, &format!("must be an array of numbers ({e})")))?;
            converted.cast::<PyArrayDyn<f64>>()?
        }
    };
    let shape = array.shape();
    let ok = match (rows, shape) {
        (None, [n]) => *n == len,
        (Some(r), [n, m]) => *n == r && *m == len,
        (Some(1), [n]) => *n == len,
        _ => false,
    };
    if !ok {
        let want = match rows {
            None => format!("({len},)"),
            Some(r) => format!("({r}, {len})"),
        };
        // A crowd of another size: say which setting decides the number of rows.
        let people = match (rows, shape) {
            (Some(r), [n, m]) if *m == len && *n != r => format!(
                " ({n} people given, the agent guards `humans` = {r}: create it with \
                 {{\"humans\": {n}}} in its configuration, 1 to {MAX_HUMANS})"
            ),
            _ => String::new(),
        };
        return Err(input_error(
            name,
            &format!("expected shape {want}, got {shape:?}{people}"),
        ));
    }
    if array.is_c_contiguous() {
        // SAFETY: the GIL is held and no Python code runs while the slice is read, so nothing
        // can write to the array meanwhile; it is copied out at once.
        let src = unsafe { array.as_slice() }.map_err(|e| input_error(name, &e.to_string()))?;
        for (r, row) in src.chunks_exact(len).enumerate() {
            out[r * stride + offset..][..len].copy_from_slice(row);
        }
    } else {
        // Strided views (a column, a transposed array): element by element, logical order.
        let view = array.try_readonly()?;
        for (k, v) in view.as_array().iter().enumerate() {
            out[(k / len) * stride + offset + k % len] = *v;
        }
    }
    Ok(())
}

/// Reads one bool per person from `flags` (None: not given, returns false) into `out` for `h`
/// people; a wrong length, something not iterable or an entry that is not a bool raises
/// `InputError` naming `name` or `name[i]` (`meaning` says what True means).
fn read_flags(
    name: &str,
    meaning: &str,
    h: usize,
    flags: Option<&Bound<'_, PyAny>>,
    out: &mut [bool],
) -> PyResult<bool> {
    let Some(flags) = flags.filter(|p| !p.is_none()) else {
        return Ok(false);
    };
    let not_a_sequence = |e: PyErr| {
        input_error(
            name,
            &format!("must be a sequence of {h} bools, one per person ({e})"),
        )
    };
    let mut n = 0;
    for item in flags.try_iter().map_err(not_a_sequence)? {
        let item = item?;
        if n < h {
            out[n] = item.extract::<bool>().map_err(|_| {
                input_error(
                    &format!("{name}[{n}]"),
                    &format!(
                        "must be a bool ({meaning}), got {}",
                        item.repr().map_or_else(|_| "?".into(), |r| r.to_string())
                    ),
                )
            })?;
        }
        n += 1;
    }
    if n != h {
        return Err(input_error(
            name,
            &format!("expected {h} values, one per person, got {n}"),
        ));
    }
    Ok(true)
}

/// Value `c` of `v` as Python: a float, int or bool for scalars; a 1-D array for axes and
/// states; an N x N array for matrices.
fn channel_value<'py, T>(
    py: Python<'py>,
    c: &Channel<T>,
    v: &T,
    dim: usize,
) -> PyResult<Bound<'py, PyAny>> {
    Ok(match c.shape {
        Shape::Scalar => {
            let x = (c.read)(v, 0);
            match c.kind {
                Kind::Real => x.into_pyobject(py)?.into_any(),
                Kind::Integer => (x as u64).into_pyobject(py)?.into_any(),
                Kind::Boolean => (x != 0.0).into_pyobject(py)?.to_owned().into_any(),
            }
        }
        Shape::Axes | Shape::State => {
            let n = c.shape.len(dim);
            let mut buf = [0.0; MAX_STATE];
            for (k, b) in buf[..n].iter_mut().enumerate() {
                *b = (c.read)(v, k);
            }
            PyArray1::from_slice(py, &buf[..n]).into_any()
        }
        Shape::Matrix => {
            let n = 2 * dim;
            let values: Vec<f64> = (0..n * n).map(|k| (c.read)(v, k)).collect();
            PyArray1::from_vec(py, values).reshape([n, n])?.into_any()
        }
    })
}

/// What one step produced: the step-level channels as attributes and keys (`out.u` in m/s^2,
/// `out["phi"]` in m^2; names, units and meanings in `safehri.STEP_CHANNELS`), and per person the
/// per-person channels (`out.humans[i]["distance"]`, `safehri.HUMAN_CHANNELS`). Values are
/// converted when read.
#[pyclass(module = "safehri", frozen)]
pub struct StepResult {
    out: FlatOutput,
    /// Person 0's report inline and the others' in `rest`: one person (the usual case)
    /// costs no allocation beyond the result object.
    first: FlatHuman,
    rest: Vec<FlatHuman>,
}

impl StepResult {
    fn people(&self) -> usize {
        1 + self.rest.len()
    }

    fn person(&self, i: usize) -> &FlatHuman {
        if i == 0 {
            &self.first
        } else {
            &self.rest[i - 1]
        }
    }

    fn step_value<'py>(&self, py: Python<'py>, name: &str) -> Option<PyResult<Bound<'py, PyAny>>> {
        step_channel(name).map(|c| channel_value(py, c, &self.out, self.out.dim))
    }

    fn human_dict<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyDict>> {
        let h = self.person(i);
        let d = PyDict::new(py);
        for c in HUMAN_CHANNELS {
            d.set_item(c.name, channel_value(py, c, h, self.out.dim)?)?;
        }
        Ok(d)
    }
}

#[pymethods]
impl StepResult {
    /// Channels first: `out.u` is then one lookup, not a failed generic lookup (an
    /// AttributeError raised and cleared, about 1 us) followed by `__getattr__`.
    fn __getattribute__<'py>(
        slf: &Bound<'py, Self>,
        name: &Bound<'py, PyString>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if let Some(v) = slf.get().step_value(slf.py(), name.to_str()?) {
            return v;
        }
        // SAFETY: both pointers are live objects held by the Bound references.
        unsafe {
            Bound::from_owned_ptr_or_err(
                slf.py(),
                pyo3::ffi::PyObject_GenericGetAttr(slf.as_ptr(), name.as_ptr()),
            )
        }
    }

    fn __getattr__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        self.step_value(py, name).unwrap_or_else(|| {
            Err(PyAttributeError::new_err(format!(
                "StepResult has no channel `{name}` (see safehri.STEP_CHANNELS)"
            )))
        })
    }

    fn __getitem__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        self.step_value(py, name)
            .unwrap_or_else(|| Err(PyKeyError::new_err(name.to_string())))
    }

    fn __contains__(&self, name: &str) -> bool {
        step_channel(name).is_some()
    }

    /// The step-level channel names, in table order.
    fn keys(&self) -> Vec<&'static str> {
        STEP_CHANNELS.iter().map(|c| c.name).collect()
    }

    /// Position dimension D (2 or 3).
    #[getter]
    fn dim(&self) -> usize {
        self.out.dim
    }

    /// Per person (in the order of `humans`), a dict of the per-person channels.
    #[getter]
    fn humans<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for i in 0..self.people() {
            list.append(self.human_dict(py, i)?)?;
        }
        Ok(list)
    }

    /// Person `i`'s channels as a dict.
    fn human<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyDict>> {
        if i >= self.people() {
            return Err(PyIndexError::new_err(format!(
                "person {i} out of range (0..{})",
                self.people()
            )));
        }
        self.human_dict(py, i)
    }

    /// Per-person channel `name` of every person stacked: shape (H,) for scalars, (H, 2D)
    /// for states, (H, 2D, 2D) for matrices.
    fn per_person<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let c = human_channel(name).ok_or_else(|| {
            PyKeyError::new_err(format!(
                "no per-person channel `{name}` (see safehri.HUMAN_CHANNELS)"
            ))
        })?;
        let n = c.shape.len(self.out.dim);
        let values: Vec<f64> = (0..self.people())
            .flat_map(|i| (0..n).map(move |k| (c.read)(self.person(i), k)))
            .collect();
        let flat = PyArray1::from_vec(py, values);
        let h = self.people();
        let d2 = 2 * self.out.dim;
        Ok(match c.shape {
            Shape::Scalar => flat.into_any(),
            Shape::Axes | Shape::State => flat.reshape([h, n])?.into_any(),
            Shape::Matrix => flat.reshape([h, d2, d2])?.into_any(),
        })
    }

    /// Every step-level channel, and `humans` (a list of per-person dicts).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for c in STEP_CHANNELS {
            d.set_item(c.name, channel_value(py, c, &self.out, self.out.dim)?)?;
        }
        d.set_item("humans", self.humans(py)?)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let o = &self.out;
        format!(
            "StepResult(u={:?}, phi={}, distance={}, intervention={}, infeasible={}, steps={})",
            &o.u[..o.dim],
            o.phi,
            o.distance,
            o.intervention,
            o.infeasible,
            o.steps
        )
    }
}

/// The safehri agent: human-model estimation, the reference strategy and the safety monitor
/// of one robot guarding `humans` people (planar or spatial, as its config says).
///
/// `Agent(config=None)`: config is None (the defaults), a dict, TOML text or a path to a
/// .toml/.json file; errors raise `safehri.ConfigError` naming the field.
#[pyclass(module = "safehri")]
pub struct Agent {
    inner: AnyAgent,
    /// The inputs of the latest step (reused: no allocation or initialisation per step).
    buf: Box<Inputs>,
}

/// The flat inputs of one step, gathered from Python arrays into fixed buffers (sized for
/// the largest agent, about 9 KB, so that `__setstate__` may bring an agent of any size).
struct Inputs {
    robot: [f64; MAX_STATE],
    robot_goal: [f64; MAX_POS],
    /// Per person, state (2D) then goal (D): the core's layout.
    humans: [f64; MAX_HUMANS * PER_HUMAN],
    u_ref: [f64; MAX_POS],
    has_u_ref: bool,
    /// Per person, whether the slot holds someone (`present=`); read when `has_present`.
    present: [bool; MAX_HUMANS],
    has_present: bool,
    /// Per person, whether their goal is known (`goal_known=`); read when `has_goal_known`.
    goal_known: [bool; MAX_HUMANS],
    has_goal_known: bool,
}

impl Inputs {
    fn new() -> Box<Self> {
        Box::new(Inputs {
            robot: [0.0; MAX_STATE],
            robot_goal: [0.0; MAX_POS],
            humans: [0.0; MAX_HUMANS * PER_HUMAN],
            u_ref: [0.0; MAX_POS],
            has_u_ref: false,
            present: [true; MAX_HUMANS],
            has_present: false,
            goal_known: [true; MAX_HUMANS],
            has_goal_known: false,
        })
    }

    /// Reads `present` (None: everyone; otherwise one bool per person) for `h` people.
    fn gather_present(&mut self, h: usize, present: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        self.has_present = read_flags(
            "present",
            "True: someone is in the slot",
            h,
            present,
            &mut self.present,
        )?;
        Ok(())
    }

    /// Reads `goal_known` (None: every goal known; otherwise one bool per person) for `h`
    /// people.
    fn gather_goal_known(
        &mut self,
        h: usize,
        goal_known: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        self.has_goal_known = read_flags(
            "goal_known",
            "True: the person's goal is known",
            h,
            goal_known,
            &mut self.goal_known,
        )?;
        Ok(())
    }

    /// Reads the step's arguments for an agent of dimension `d` guarding `h` people.
    #[allow(clippy::too_many_arguments)]
    fn gather(
        &mut self,
        py: Python<'_>,
        (d, h): (usize, usize),
        robot: &Bound<'_, PyAny>,
        robot_goal: &Bound<'_, PyAny>,
        humans: &Bound<'_, PyAny>,
        human_goals: &Bound<'_, PyAny>,
        u_ref: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        read_array(py, "robot", robot, None, 2 * d, (0, 0), &mut self.robot)?;
        read_array(
            py,
            "robot_goal",
            robot_goal,
            None,
            d,
            (0, 0),
            &mut self.robot_goal,
        )?;
        read_array(
            py,
            "humans",
            humans,
            Some(h),
            2 * d,
            (3 * d, 0),
            &mut self.humans,
        )?;
        read_array(
            py,
            "human_goals",
            human_goals,
            Some(h),
            d,
            (3 * d, 2 * d),
            &mut self.humans,
        )?;
        self.has_u_ref = false;
        if let Some(r) = u_ref.filter(|r| !r.is_none()) {
            read_array(py, "u_ref", r, None, d, (0, 0), &mut self.u_ref)?;
            self.has_u_ref = true;
        }
        Ok(())
    }

    fn flat(&self, (d, h): (usize, usize)) -> FlatInput<'_> {
        FlatInput {
            present: if self.has_present {
                &self.present[..h]
            } else {
                &[]
            },
            goal_known: if self.has_goal_known {
                &self.goal_known[..h]
            } else {
                &[]
            },
            robot: &self.robot[..2 * d],
            robot_goal: &self.robot_goal[..d],
            humans: &self.humans[..h * 3 * d],
            external_reference: self.has_u_ref.then(|| &self.u_ref[..d]),
        }
    }
}

impl Agent {
    fn shape(&self) -> (usize, usize) {
        (self.inner.dim(), self.inner.humans())
    }

    fn wrap(inner: AnyAgent) -> Self {
        Agent {
            inner,
            buf: Inputs::new(),
        }
    }
}

#[pymethods]
impl Agent {
    #[new]
    #[pyo3(signature = (config=None))]
    fn new(py: Python<'_>, config: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let config = resolve(py, config)?;
        let inner = safehri::files::agent_for(config).map_err(to_py)?;
        Ok(Agent::wrap(inner))
    }

    /// One control period, the states at its start (SI units: m, m/s, m/s^2). `robot`: x_R =
    /// [position (m); velocity (m/s)] (2D values); `robot_goal`: D values (m); `humans`: one
    /// row per person, [position (m); velocity (m/s)] (shape (H, 2D)); `human_goals`: one row
    /// per person (m, shape (H, D)); `u_ref`: D values (m/s^2), for the external strategy; `present`: None (everyone) or one bool per person, False for an empty slot,
    /// whose rows of `humans` and `human_goals` are not read (NaN is fine) and which is
    /// neither guarded nor adapted on: it reports phi = -inf and distance = inf, and its
    /// model restarts from the prior, so whoever takes the slot next starts afresh;
    /// `goal_known`: None (every goal known) or one bool per person, False for a person whose
    /// goal nobody knows, whose row of `human_goals` is not read (NaN is fine) and who is
    /// predicted as if their goal were where they stand (no goal term). Returns a
    /// `StepResult` (`.u` is the safe control). Bad input raises `safehri.InputError` naming
    /// it; the agent is then unchanged.
    #[pyo3(signature = (robot, robot_goal, humans, human_goals, u_ref=None, present=None, goal_known=None))]
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        py: Python<'_>,
        robot: &Bound<'_, PyAny>,
        robot_goal: &Bound<'_, PyAny>,
        humans: &Bound<'_, PyAny>,
        human_goals: &Bound<'_, PyAny>,
        u_ref: Option<&Bound<'_, PyAny>>,
        present: Option<&Bound<'_, PyAny>>,
        goal_known: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<StepResult> {
        let shape = self.shape();
        self.buf
            .gather(py, shape, robot, robot_goal, humans, human_goals, u_ref)?;
        self.buf.gather_present(shape.1, present)?;
        self.buf.gather_goal_known(shape.1, goal_known)?;
        let out = self.inner.step(&self.buf.flat(shape)).map_err(to_py)?;
        let report = |i| self.inner.human(i).unwrap_or_default();
        Ok(StepResult {
            out,
            first: report(0),
            rest: (1..self.inner.humans()).map(report).collect(),
        })
    }

    /// Back to the state right after construction.
    fn reset(&mut self) {
        self.inner.reset()
    }

    /// Restarts person `i`'s model from the prior (another person took that slot).
    fn reset_human(&mut self, i: usize) -> PyResult<()> {
        self.inner.reset_human(i).map_err(to_py)
    }

    /// Switches the reference strategy (`risk_neutral`, `risk_seeking`, `risk_averse`,
    /// `external`) from the next step on.
    fn set_strategy(&mut self, strategy: &str) -> PyResult<()> {
        let s = strategy.parse().map_err(|e: safehri::Error| {
            crate::errors::config_error(e.to_string(), Some("explore.strategy".into()))
        })?;
        self.inner.set_strategy(s);
        Ok(())
    }

    /// Turns the safety monitor on or off from the next step on.
    fn set_safety_enabled(&mut self, on: bool) {
        self.inner.set_safety_enabled(on)
    }

    /// The configuration in force, as nested dicts (what `Agent(config=...)` takes).
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        pythonize::pythonize(py, self.inner.config())
            .map_err(|e| pyo3::exceptions::PyTypeError::new_err(e.to_string()))
    }

    /// The configuration in force as TOML text.
    fn config_toml(&self) -> String {
        self.inner.config().to_toml()
    }

    /// Position dimension D (2 or 3).
    #[getter]
    fn dim(&self) -> usize {
        self.inner.dim()
    }

    /// Number of people guarded (rows of `humans`).
    #[getter]
    fn humans(&self) -> usize {
        self.inner.humans()
    }

    /// The whole state as versioned bytes (`Agent.from_bytes` restores it; continuing the
    /// restored agent is bit-identical).
    fn to_bytes<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        PyBytes::new(py, &self.inner.to_bytes())
    }

    /// An agent restored from `to_bytes` output; raises `safehri.StateError` on foreign,
    /// truncated or other-version bytes.
    #[classmethod]
    fn from_bytes(_cls: &Bound<'_, PyType>, state: &[u8]) -> PyResult<Self> {
        Ok(Agent::wrap(AnyAgent::from_bytes(state).map_err(to_py)?))
    }

    /// Replaces this agent's state by `state` (pickle's restore step).
    fn __setstate__(&mut self, state: &[u8]) -> PyResult<()> {
        self.inner = AnyAgent::from_bytes(state).map_err(to_py)?;
        Ok(())
    }

    /// Pickle (and copy) through the state bytes: `Agent()` then `__setstate__(bytes)`.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyType>, (), Bound<'py, PyBytes>)> {
        let state = slf.borrow().to_bytes(slf.py());
        Ok((slf.get_type(), (), state))
    }

    fn __repr__(&self) -> String {
        let c = self.inner.config();
        format!(
            "Agent(dim={}, humans={}, strategy={}, model={})",
            c.dim,
            c.humans,
            c.explore.strategy,
            c.model.name()
        )
    }

    /// Nanoseconds per step of the core alone (`AnyAgent::step` from flat slices, no Python)
    /// over `n` steps of a copy of this agent on the same inputs: the baseline that the
    /// Python step's overhead is measured against (python/bench_step.py).
    #[pyo3(signature = (robot, robot_goal, humans, human_goals, n))]
    fn _core_step_ns(
        &mut self,
        py: Python<'_>,
        robot: &Bound<'_, PyAny>,
        robot_goal: &Bound<'_, PyAny>,
        humans: &Bound<'_, PyAny>,
        human_goals: &Bound<'_, PyAny>,
        n: usize,
    ) -> PyResult<f64> {
        let shape = self.shape();
        self.buf
            .gather(py, shape, robot, robot_goal, humans, human_goals, None)?;
        let mut copy = self.inner.clone();
        let input = self.buf.flat(shape);
        let start = std::time::Instant::now();
        for _ in 0..n {
            let out = copy.step(&input).map_err(to_py)?;
            std::hint::black_box(out);
        }
        Ok(start.elapsed().as_nanos() as f64 / n.max(1) as f64)
    }
}
