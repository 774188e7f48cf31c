//! `safehri.read_recording` and `safehri.Recording`: the lab's reader of real pedestrian
//! recordings (`safehri::lab::recording`, the one definition of the format) with its tracks
//! and states as numpy arrays.

use crate::errors::recording_error;
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::{PyIndexError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyTuple};
use safehri::lab::recording::{self, PersonState, RecordingOptions};

/// Columns per row of `samples` (t, person index, x, y) and of `states_at` (x, y, vx, vy).
const COLUMNS: usize = 4;

/// A recording of real people walking (ETH/UCY rows `frame person x y`), read by
/// `safehri.read_recording`: one track per person on the file's grid of periods.
#[pyclass(module = "safehri", frozen)]
pub struct Recording {
    inner: recording::Recording,
    /// `inner.most_at_once()`, counted once.
    most_at_once: usize,
}

/// `rows` rows of `cols` values as a (rows, cols) float64 array.
fn matrix<'py>(
    py: Python<'py>,
    values: Vec<f64>,
    rows: usize,
    cols: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    PyArray1::from_vec(py, values).reshape([rows, cols])
}

#[pymethods]
impl Recording {
    /// The file name as given.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// Seconds between consecutive annotated frames (frame_dt * time_scale).
    #[getter]
    fn period(&self) -> f64 {
        self.inner.period
    }

    /// Frame-number difference of one period (inferred from the file).
    #[getter]
    fn frame_step(&self) -> i64 {
        self.inner.frame_step
    }

    /// First frame number of the file (period index 0, time 0).
    #[getter]
    fn first_frame(&self) -> i64 {
        self.inner.first_frame
    }

    /// Number of periods spanned (last period index + 1).
    #[getter]
    fn periods(&self) -> usize {
        self.inner.periods
    }

    /// Duration in seconds: (periods - 1) * period.
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration()
    }

    /// The largest number of people in view at once (at the annotated frames).
    #[getter]
    fn most_at_once(&self) -> usize {
        self.most_at_once
    }

    /// The person ids, in order of first appearance (person index i is `people[i]`).
    #[getter]
    fn people(&self) -> Vec<i64> {
        self.inner.people.iter().map(|p| p.id).collect()
    }

    /// Bounding box of all positions as a (2, 2) array: [[min x, min y], [max x, max y]] (m).
    #[getter]
    fn bounds<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (lo, hi) = self.inner.bounds();
        matrix(py, vec![lo.x, lo.y, hi.x, hi.y], 2, 2)
    }

    /// Person index `i`'s samples as an (n, 3) array of rows [k, x, y] (period index k,
    /// time k * period; x, y in m), sorted by k. Negative `i` counts from the end.
    fn track<'py>(&self, py: Python<'py>, i: isize) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.inner.people.len();
        let j = if i < 0 { i + n as isize } else { i };
        let track = usize::try_from(j)
            .ok()
            .and_then(|j| self.inner.people.get(j))
            .ok_or_else(|| PyIndexError::new_err(format!("person {i} out of range (0..{n})")))?;
        let values = track
            .samples
            .iter()
            .flat_map(|(k, p)| [*k as f64, p.x, p.y])
            .collect();
        matrix(py, values, track.samples.len(), 3)
    }

    /// Every sample as one (rows, 4) array of rows [t, person index, x, y] (x, y in m; t in seconds from
    /// the first frame), sorted by time, then person index.
    #[getter]
    fn samples<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let mut rows: Vec<(usize, usize, f64, f64)> = self
            .inner
            .people
            .iter()
            .enumerate()
            .flat_map(|(i, p)| p.samples.iter().map(move |(k, x)| (*k, i, x.x, x.y)))
            .collect();
        rows.sort_unstable_by_key(|r| (r.0, r.1));
        let n = rows.len();
        let period = self.inner.period;
        let values = rows
            .into_iter()
            .flat_map(|(k, i, x, y)| [k as f64 * period, i as f64, x, y])
            .collect();
        matrix(py, values, n, COLUMNS)
    }

    /// Everyone in view at time `t` (s, from the first frame): (person indices as an int64
    /// array of m, an (m, 4) array of rows [x, y, vx, vy] in m and m/s). Positions are interpolated
    /// linearly between samples, velocities are the slope of the current interval; a gap in
    /// a track means the person left (the core's `Recording::states_at`, docs/python.md).
    fn states_at<'py>(&self, py: Python<'py>, t: f64) -> PyResult<Bound<'py, PyTuple>> {
        let mut out: Vec<PersonState> = Vec::with_capacity(self.most_at_once);
        self.inner.states_at(t, &mut out);
        let people: Vec<i64> = out.iter().map(|s| s.person as i64).collect();
        let values = out
            .iter()
            .flat_map(|s| [s.position.x, s.position.y, s.velocity.x, s.velocity.y])
            .collect();
        let states = matrix(py, values, out.len(), COLUMNS)?;
        PyTuple::new(
            py,
            [PyArray1::from_vec(py, people).into_any(), states.into_any()],
        )
    }

    fn __repr__(&self) -> String {
        format!(
            "Recording({:?}, {} people, {} periods of {} s, most at once {})",
            self.inner.name,
            self.inner.people.len(),
            self.inner.periods,
            self.inner.period,
            self.most_at_once
        )
    }
}

/// Reads the recording at `path` (a str or os.PathLike; ETH/UCY rows `frame person x y`).
/// `frame_dt` is the seconds between consecutive annotated frames, `time_scale` multiplies
/// every duration (about 1.6 for biwi_eth). A missing or unreadable file raises Python's
/// OSError (FileNotFoundError, ...); a malformed one, or options that are not finite and
/// positive, `safehri.RecordingError` (a ValueError) naming the file and line.
#[pyfunction]
#[pyo3(signature = (path, frame_dt=0.4, time_scale=1.0))]
pub fn read_recording(
    py: Python<'_>,
    path: &Bound<'_, PyAny>,
    frame_dt: f64,
    time_scale: f64,
) -> PyResult<Recording> {
    let name: String = py
        .import("os")?
        .call_method1("fspath", (path,))?
        .extract()
        .map_err(|_| PyValueError::new_err("path must be a str or an os.PathLike of str"))?;
    // Through pathlib, so that a missing file raises Python's own exception.
    let bytes = py
        .import("pathlib")?
        .getattr("Path")?
        .call1((&name,))?
        .call_method0("read_bytes")?
        .cast_into::<PyBytes>()?
        .as_bytes()
        .to_vec();
    let opts = RecordingOptions {
        frame_dt,
        time_scale,
    };
    let inner = py
        .detach(|| recording::Recording::from_bytes(&name, &bytes, &opts))
        .map_err(recording_error)?;
    let most_at_once = inner.most_at_once();
    Ok(Recording {
        inner,
        most_at_once,
    })
}
