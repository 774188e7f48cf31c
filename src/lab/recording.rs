//! Recordings of real people walking (the ETH and UCY scenes of pedestrian-motion prediction):
//! a file of rows `frame person x y` read into one track per person on the file's grid of
//! periods, and everyone's position and velocity at any time of a replay.
//!
//! The format, as distributed with Trajectron++ (`experiments/pedestrians/raw/raw/all_data/`;
//! tests/data/eth-ucy/README.md): one row per person and annotated frame, four numbers
//! separated by tabs or spaces (any run of them): the frame number, the person's id, and the
//! position x, y in metres. Frame numbers and ids are whole numbers, written either way
//! (`780` or `780.0`). Rows may come in any order. A blank line (nothing or only whitespace)
//! is skipped; every other line must be a row, and anything else is refused with the file's
//! name, the line number and what is wrong ([`RecordingError`]): a wrong number of fields,
//! a field that is not a finite number, a frame or id that is not whole (or beyond 2^53), a
//! negative frame, a frame off the file's grid of periods, the same person twice in one
//! frame, a file without rows. Nothing is skipped silently, nothing panics.
//!
//! The clock: consecutive annotated frames are `frame_step` frame numbers apart (inferred from
//! the file; 10 in every shared file) and [`RecordingOptions::frame_dt`] seconds apart (0.4 s,
//! the benchmark's convention), times [`RecordingOptions::time_scale`]. biwi_eth's frame
//! numbers run on another clock: at 0.4 s per period its median walking speed is 2.45 m/s;
//! a time scale of about 1.6 gives normal walking speeds (1.5 m/s). Whatever scale is used
//! must be stated with the results.

use nalgebra::Vector2;
use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

/// The frame step of a file with one distinct frame (nothing to infer it from; with a single
/// period it changes nothing): the benchmark's 10 frame numbers per annotated frame.
const DEFAULT_FRAME_STEP: i64 = 10;

/// Largest frame number or person id read: up to 2^53 an f64 holds every whole number.
const MAX_WHOLE: f64 = 9_007_199_254_740_992.0;

/// A time within this many periods (relative to the period index, at least 1) of a sample
/// time is that sample time: a replay's `k * dt` or a sum of periods lands a few ulps off.
const SNAP: f64 = 1e-9;

/// The names of a row's four fields, in order (for messages).
const FIELDS: [&str; 4] = ["frame", "person", "x", "y"];

/// How to read a recording's clock.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RecordingOptions {
    /// Seconds between two consecutive annotated frames before scaling (default 0.4).
    pub frame_dt: f64,
    /// Multiplies every duration (default 1.0; about 1.6 for biwi_eth, see the module docs).
    pub time_scale: f64,
}

impl Default for RecordingOptions {
    fn default() -> Self {
        RecordingOptions {
            frame_dt: 0.4,
            time_scale: 1.0,
        }
    }
}

impl RecordingOptions {
    /// Seconds per period (`frame_dt * time_scale`), or why these options give none.
    fn period(&self) -> Result<f64, String> {
        for (name, v) in [("frame_dt", self.frame_dt), ("time_scale", self.time_scale)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!(
                    "invalid options: {name} must be finite and positive, got {v}"
                ));
            }
        }
        let period = self.frame_dt * self.time_scale;
        if !(period.is_finite() && period > 0.0) {
            return Err(format!(
                "invalid options: the period frame_dt * time_scale = {} * {} is {period}",
                self.frame_dt, self.time_scale
            ));
        }
        Ok(period)
    }
}

/// Why a recording could not be read: the file, the line at fault (when one is) and what is
/// wrong. Displayed as `name:line: message` (or `name: message`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RecordingError {
    /// The file name as given.
    pub name: String,
    /// The 1-based line number at fault, if one line is.
    pub line: Option<usize>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for RecordingError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(line) => write!(f, "{}:{line}: {}", self.name, self.message),
            None => write!(f, "{}: {}", self.name, self.message),
        }
    }
}

impl std::error::Error for RecordingError {}

/// A recording: one track per person on the file's grid of periods.
#[derive(Clone, Debug, PartialEq)]
pub struct Recording {
    /// The file name as given (for messages and reports): the path passed to
    /// [`Recording::read`], or the name passed to [`Recording::parse`].
    pub name: String,
    /// Seconds between consecutive annotated frames: `frame_dt * time_scale`.
    pub period: f64,
    /// Frame-number difference of one period (inferred: the most common positive difference
    /// between consecutive distinct frame numbers of one person, the smaller on a tie; with
    /// nobody seen twice, the most common between the file's consecutive distinct frames; 10
    /// in every shared file).
    pub frame_step: i64,
    /// First frame number of the file (period index 0).
    pub first_frame: i64,
    /// Number of periods spanned: last period index + 1.
    pub periods: usize,
    /// One entry per person id, in order of first appearance (the earliest frame; on the same
    /// frame, the earlier line).
    pub people: Vec<PersonTrack>,
}

/// One person's samples.
#[derive(Clone, Debug, PartialEq)]
pub struct PersonTrack {
    /// The person's id in the file.
    pub id: i64,
    /// (period index k, position in m) sorted by k, no duplicates; time = k * period.
    pub samples: Vec<(usize, Vector2<f64>)>,
}

/// A person's state at some time: position and velocity (m, m/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PersonState {
    /// Index into [`Recording::people`].
    pub person: usize,
    /// Position (m).
    pub position: Vector2<f64>,
    /// Velocity (m/s).
    pub velocity: Vector2<f64>,
}

/// One row of the file.
struct Row {
    frame: i64,
    person: i64,
    position: Vector2<f64>,
    /// 1-based line number.
    line: usize,
}

/// The number in field `i` of a row, or what is wrong with it.
fn number(i: usize, field: &str) -> Result<f64, String> {
    let name = FIELDS[i];
    let v: f64 = field
        .parse()
        .map_err(|_| format!("{name} `{field}` is not a number"))?;
    if !v.is_finite() {
        return Err(format!("{name} `{field}` is not finite"));
    }
    Ok(v)
}

/// The whole number in field `i` of a row (a frame or an id), or what is wrong with it.
fn whole(i: usize, field: &str) -> Result<i64, String> {
    let name = FIELDS[i];
    let v = number(i, field)?;
    if v.fract() != 0.0 {
        return Err(format!("{name} `{field}` is not a whole number"));
    }
    if v.abs() > MAX_WHOLE {
        return Err(format!("{name} `{field}` is too large (at most 2^53)"));
    }
    Ok(v as i64)
}

/// A line's row (frame, person, position), None for a blank line, or what is wrong with it.
fn parse_line(line: &str) -> Result<Option<(i64, i64, Vector2<f64>)>, String> {
    let fields = line.split_ascii_whitespace();
    let count = fields.clone().count();
    if count == 0 {
        return Ok(None);
    }
    if count != 4 {
        return Err(format!(
            "expected 4 tab- or space-separated numbers (frame person x y), got {count}"
        ));
    }
    let mut f = ["", "", "", ""];
    for (slot, field) in f.iter_mut().zip(fields) {
        *slot = field;
    }
    let frame = whole(0, f[0])?;
    if frame < 0 {
        return Err(format!("frame `{}` is negative", f[0]));
    }
    let person = whole(1, f[1])?;
    let position = Vector2::new(number(2, f[2])?, number(3, f[3])?);
    Ok(Some((frame, person, position)))
}

/// The most common key of `counts`, the smaller on a tie.
fn most_common(counts: &BTreeMap<i64, usize>) -> Option<i64> {
    counts
        .iter()
        .max_by_key(|(d, c)| (**c, std::cmp::Reverse(**d)))
        .map(|(d, _)| *d)
}

impl Recording {
    /// Reads the recording in the file at `path` (its name in messages: `path` as given).
    /// Refuses what [`Recording::from_bytes`] refuses, and a file it cannot read.
    pub fn read(path: &Path, opts: &RecordingOptions) -> Result<Recording, RecordingError> {
        let name = path.display().to_string();
        opts.period().map_err(|m| RecordingError {
            name: name.clone(),
            line: None,
            message: m,
        })?;
        let bytes = std::fs::read(path).map_err(|e| RecordingError {
            name: name.clone(),
            line: None,
            message: format!("cannot read: {e}"),
        })?;
        Self::from_bytes(&name, &bytes, opts)
    }

    /// Reads the recording in the bytes of a file named `name` (for front ends that read the
    /// file their own way, e.g. Python's, for its own exceptions): refuses what
    /// [`Recording::parse`] refuses, and bytes that are not UTF-8 (naming their line).
    pub fn from_bytes(
        name: &str,
        bytes: &[u8],
        opts: &RecordingOptions,
    ) -> Result<Recording, RecordingError> {
        opts.period().map_err(|m| RecordingError {
            name: name.to_string(),
            line: None,
            message: m,
        })?;
        let text = std::str::from_utf8(bytes).map_err(|e| RecordingError {
            name: name.to_string(),
            line: Some(
                1 + bytes[..e.valid_up_to()]
                    .iter()
                    .filter(|b| **b == b'\n')
                    .count(),
            ),
            message: "not UTF-8 text".into(),
        })?;
        Self::parse(name, text, opts)
    }

    /// Reads the recording in `text`, named `name` in messages (see the module docs for the
    /// format and what is refused). A leading byte-order mark is ignored.
    pub fn parse(
        name: &str,
        text: &str,
        opts: &RecordingOptions,
    ) -> Result<Recording, RecordingError> {
        let fail = |line, message| RecordingError {
            name: name.to_string(),
            line,
            message,
        };
        let period = opts.period().map_err(|m| fail(None, m))?;
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut rows = Vec::new();
        for (i, line) in text.lines().enumerate() {
            if let Some((frame, person, position)) =
                parse_line(line).map_err(|m| fail(Some(i + 1), m))?
            {
                rows.push(Row {
                    frame,
                    person,
                    position,
                    line: i + 1,
                });
            }
        }
        if rows.is_empty() {
            return Err(fail(None, "no rows (the file is empty or blank)".into()));
        }
        rows.sort_unstable_by_key(|r| (r.person, r.frame, r.line));

        // The same person twice in one frame: the first line (in the file) repeating one.
        if let Some(w) = rows
            .windows(2)
            .filter(|w| w[0].person == w[1].person && w[0].frame == w[1].frame)
            .min_by_key(|w| w[1].line)
        {
            return Err(fail(
                Some(w[1].line),
                format!(
                    "person {} appears twice in frame {} (also on line {})",
                    w[1].person, w[1].frame, w[0].line
                ),
            ));
        }

        // The frame step: the most common difference between a person's consecutive frames.
        let mut steps = BTreeMap::new();
        for w in rows.windows(2).filter(|w| w[0].person == w[1].person) {
            *steps.entry(w[1].frame - w[0].frame).or_insert(0usize) += 1;
        }
        if steps.is_empty() {
            // Nobody seen twice: the file's consecutive distinct frames.
            let mut frames: Vec<i64> = rows.iter().map(|r| r.frame).collect();
            frames.sort_unstable();
            frames.dedup();
            for w in frames.windows(2) {
                *steps.entry(w[1] - w[0]).or_insert(0usize) += 1;
            }
        }
        let frame_step = most_common(&steps).unwrap_or(DEFAULT_FRAME_STEP);

        let first_frame = rows.iter().map(|r| r.frame).min().unwrap_or(0);
        let last_frame = rows.iter().map(|r| r.frame).max().unwrap_or(0);
        if let Some(r) = rows
            .iter()
            .filter(|r| (r.frame - first_frame) % frame_step != 0)
            .min_by_key(|r| r.line)
        {
            return Err(fail(
                Some(r.line),
                format!(
                    "frame {} is not on the file's frame grid (first frame {first_frame}, frame \
                     step {frame_step}: the most common difference between a person's \
                     consecutive frames)",
                    r.frame
                ),
            ));
        }
        let index = |frame: i64| ((frame - first_frame) / frame_step) as usize;

        // One track per person (rows are grouped by person, sorted by frame), then in order
        // of first appearance.
        let mut people: Vec<((i64, usize), PersonTrack)> = Vec::new();
        for r in &rows {
            match people.last_mut() {
                Some((_, track)) if track.id == r.person => {
                    track.samples.push((index(r.frame), r.position));
                }
                _ => people.push((
                    (r.frame, r.line),
                    PersonTrack {
                        id: r.person,
                        samples: vec![(index(r.frame), r.position)],
                    },
                )),
            }
        }
        people.sort_unstable_by_key(|(first, _)| *first);

        Ok(Recording {
            name: name.to_string(),
            period,
            frame_step,
            first_frame,
            periods: index(last_frame) + 1,
            people: people.into_iter().map(|(_, track)| track).collect(),
        })
    }

    /// Everyone in view at time `t` (s, from the first frame), in the order of
    /// [`Recording::people`]. A person is in view on each segment of their track (a run of
    /// samples exactly one period apart; a gap means they left and came back), from its first
    /// to its last sample, ends included. The position is interpolated linearly between the
    /// samples around `t`; the velocity is the slope of the current interval `[t_j, t_{j+1})`
    /// (at a segment's last sample the slope of its last interval; a one-sample segment:
    /// zero). This is the people's motion for a replay at any agent period `dt <= period`
    /// (the resampling). A `t` within 1e-9 periods (relative, for large times) of a sample
    /// time counts as that sample time; a negative, non-finite or later `t` has nobody.
    /// Writes into `out`, cleared first (no allocation once it has the capacity).
    pub fn states_at(&self, t: f64, out: &mut Vec<PersonState>) {
        out.clear();
        let Some((k, frac)) = self.period_of(t) else {
            return;
        };
        for (person, track) in self.people.iter().enumerate() {
            if let Some((position, velocity)) = track.state_at(k, frac, self.period) {
                out.push(PersonState {
                    person,
                    position,
                    velocity,
                });
            }
        }
    }

    /// Period index and fraction of the period past it at time `t`, None outside the
    /// recording.
    fn period_of(&self, t: f64) -> Option<(usize, f64)> {
        let s = t / self.period;
        if !s.is_finite() {
            return None;
        }
        let nearest = s.round();
        let (k, frac) = if (s - nearest).abs() <= SNAP * nearest.abs().max(1.0) {
            (nearest, 0.0)
        } else {
            (s.floor(), s - s.floor())
        };
        if k < 0.0 || k >= self.periods as f64 {
            return None;
        }
        Some((k as usize, frac))
    }

    /// The largest number of people in view at once (at the annotated frames: the most
    /// samples with one period index).
    pub fn most_at_once(&self) -> usize {
        let mut ks: Vec<usize> = self
            .people
            .iter()
            .flat_map(|p| p.samples.iter().map(|(k, _)| *k))
            .collect();
        ks.sort_unstable();
        ks.chunk_by(|a, b| a == b)
            .map(|run| run.len())
            .max()
            .unwrap_or(0)
    }

    /// Bounding box (min, max) of all positions (m); (+inf, -inf) for a recording without
    /// samples (which [`Recording::parse`] never returns).
    pub fn bounds(&self) -> (Vector2<f64>, Vector2<f64>) {
        let mut lo = Vector2::repeat(f64::INFINITY);
        let mut hi = Vector2::repeat(f64::NEG_INFINITY);
        for (_, p) in self.people.iter().flat_map(|p| p.samples.iter()) {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        (lo, hi)
    }

    /// Duration in seconds: `(periods - 1) * period`.
    pub fn duration(&self) -> f64 {
        self.periods.saturating_sub(1) as f64 * self.period
    }
}

impl PersonTrack {
    /// Position and velocity at fraction `frac` of period `k` past its start, None when out of
    /// view then.
    fn state_at(&self, k: usize, frac: f64, period: f64) -> Option<(Vector2<f64>, Vector2<f64>)> {
        let j = self.samples.partition_point(|(ks, _)| *ks <= k);
        let (ka, a) = *self.samples.get(j.checked_sub(1)?)?;
        if ka != k {
            // Between segments, or after the last.
            return None;
        }
        match self.samples.get(j) {
            Some((kb, b)) if *kb == k + 1 => Some((a + (b - a) * frac, (b - a) / period)),
            // The segment's last sample: in view at it, not after.
            _ if frac == 0.0 => {
                let velocity = match j.checked_sub(2).map(|i| self.samples[i]) {
                    Some((kp, p)) if kp + 1 == k => (a - p) / period,
                    _ => Vector2::zeros(),
                };
                Some((a, velocity))
            }
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shared test files (tests/data/eth-ucy/README.md).
    fn shared(file: &str, opts: &RecordingOptions) -> Recording {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/eth-ucy")
            .join(file);
        Recording::read(&path, opts).unwrap_or_else(|e| panic!("{e}"))
    }

    fn parse(text: &str) -> Recording {
        Recording::parse("tiny.txt", text, &RecordingOptions::default())
            .unwrap_or_else(|e| panic!("{e}"))
    }

    fn states(r: &Recording, t: f64) -> Vec<PersonState> {
        let mut out = Vec::new();
        r.states_at(t, &mut out);
        out
    }

    fn close(a: Vector2<f64>, b: [f64; 2]) -> bool {
        (a - Vector2::new(b[0], b[1])).norm() < 1e-12
    }

    /// The error for `text` (with line `line` at fault, or None), checked to name the file,
    /// the line and `what`.
    fn refused(text: &str, opts: &RecordingOptions, line: Option<usize>, what: &str) {
        let e = Recording::parse("bad.txt", text, opts).expect_err(text);
        assert_eq!(e.name, "bad.txt");
        assert_eq!(e.line, line, "{e}");
        assert!(e.message.contains(what), "{e}: not `{what}`");
        let shown = e.to_string();
        let prefix = match line {
            Some(l) => format!("bad.txt:{l}: "),
            None => "bad.txt: ".to_string(),
        };
        assert!(shown.starts_with(&prefix), "{shown}");
    }

    #[test]
    fn every_error_names_the_file_the_line_and_the_problem() {
        let ok = RecordingOptions::default();
        let head = "0\t1\t0.0\t0.0\n10\t1\t1.0\t0.0\n";
        let with = |row: &str| format!("{head}{row}\n");
        let count = "expected 4 tab- or space-separated numbers (frame person x y), got 3";
        refused(&with("20\t1\t2.0"), &ok, Some(3), count);
        refused(&with("20 1 2.0 0.0 7"), &ok, Some(3), "got 5");
        refused(
            &with("20\t1\tabc\t0.0"),
            &ok,
            Some(3),
            "x `abc` is not a number",
        );
        refused(
            &with("20\t1\t2.0\tinf"),
            &ok,
            Some(3),
            "y `inf` is not finite",
        );
        refused(
            &with("20\t1\tNaN\t0.0"),
            &ok,
            Some(3),
            "x `NaN` is not finite",
        );
        refused(
            &with("twenty 1 2 0"),
            &ok,
            Some(3),
            "frame `twenty` is not a number",
        );
        refused(
            &with("20.5\t1\t2.0\t0.0"),
            &ok,
            Some(3),
            "frame `20.5` is not a whole",
        );
        refused(
            &with("20\t1.5\t2.0\t0.0"),
            &ok,
            Some(3),
            "person `1.5` is not a whole",
        );
        refused(
            &with("1e20\t1\t2.0\t0.0"),
            &ok,
            Some(3),
            "frame `1e20` is too large",
        );
        refused(
            &with("-10\t1\t2.0\t0.0"),
            &ok,
            Some(3),
            "frame `-10` is negative",
        );
        refused(
            &with("25\t2\t2.0\t0.0"),
            &ok,
            Some(3),
            "frame 25 is not on the file's frame grid (first frame 0, frame step 10",
        );
        refused(
            &with("10\t1\t1.0\t0.0"),
            &ok,
            Some(3),
            "person 1 appears twice in frame 10 (also on line 2)",
        );
        refused("", &ok, None, "no rows (the file is empty or blank)");
        refused("\n  \n\t\n", &ok, None, "no rows");
        for (frame_dt, time_scale, what) in [
            (0.0, 1.0, "frame_dt must be finite and positive, got 0"),
            (-0.4, 1.0, "frame_dt must be finite and positive, got -0.4"),
            (
                f64::NAN,
                1.0,
                "frame_dt must be finite and positive, got NaN",
            ),
            (
                0.4,
                f64::INFINITY,
                "time_scale must be finite and positive, got inf",
            ),
            (
                0.4,
                -1.6,
                "time_scale must be finite and positive, got -1.6",
            ),
            (1e300, 1e300, "the period frame_dt * time_scale"),
        ] {
            let opts = RecordingOptions {
                frame_dt,
                time_scale,
            };
            refused(head, &opts, None, what);
        }
        // Line numbers count blank lines; the first bad line in the file is named.
        refused(
            "0 1 0 0\n\n10 1 1 0\n\n15 2 0 0\n5 3 0 0\n",
            &ok,
            Some(5),
            "frame 15",
        );
        refused(
            "0 1 0 0\n0 2 0 0\n0 1 1 1\n0 2 1 1\n",
            &ok,
            Some(3),
            "person 1",
        );
        // read: a missing file, and bytes that are not UTF-8 (the line they are on).
        let missing = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/eth-ucy/none.txt");
        let e = Recording::read(&missing, &ok).unwrap_err();
        assert!(e
            .to_string()
            .starts_with(&format!("{}: cannot read: ", missing.display())));
        let dir = std::env::temp_dir().join(format!("safehri-recording-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let latin1 = dir.join("latin1.txt");
        std::fs::write(&latin1, b"0 1 0 0\n10 1 1 0 \xe9\n").unwrap();
        let e = Recording::read(&latin1, &ok).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!("{}:2: not UTF-8 text", latin1.display())
        );
        std::fs::remove_dir_all(&dir).unwrap();
        let e = Recording::from_bytes("bad.txt", b"0 1 0 0\n\n\xff 1 0 0\n", &ok).unwrap_err();
        assert_eq!(e.to_string(), "bad.txt:3: not UTF-8 text");
        let bad = RecordingOptions {
            frame_dt: 0.0,
            time_scale: 1.0,
        };
        let e = Recording::from_bytes("bad.txt", b"\xff", &bad).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("bad.txt: invalid options: frame_dt"),
            "{e}"
        );
    }

    /// Two people, period 0.4 s: person 7 walks (0,0) -> (1,0) -> (1,2) at frames 100, 110,
    /// 120; person 3 appears at frame 110 at (5,5) and is at (5,4) at frame 120 (written as
    /// floats, rows out of order, CRLF line ends and a blank line).
    const TINY: &str = "110.0\t3.0\t5.0\t5.0\r\n100\t7\t0\t0\r\n\r\n120 7 1 2\r\n110 7  1 0\r\n\
                        120.0 3.0 5.0 4.0\r\n";

    #[test]
    fn a_tiny_recording_by_hand() {
        let r = parse(TINY);
        assert_eq!((r.frame_step, r.first_frame, r.periods), (10, 100, 3));
        assert_eq!(r.period, 0.4);
        assert!((r.duration() - 0.8).abs() < 1e-15);
        // Order of first appearance: 7 (frame 100) before 3 (frame 110).
        let ids: Vec<i64> = r.people.iter().map(|p| p.id).collect();
        assert_eq!(ids, [7, 3]);
        let ks: Vec<usize> = r.people[0].samples.iter().map(|s| s.0).collect();
        assert_eq!(ks, [0, 1, 2]);
        assert_eq!(r.most_at_once(), 2);
        assert_eq!(r.bounds(), (Vector2::new(0.0, 0.0), Vector2::new(5.0, 5.0)));

        // t = 0.1 s: person 7 a quarter of the way to (1,0), at 1/0.4 = 2.5 m/s; 3 not yet.
        let s = states(&r, 0.1);
        assert_eq!(s.len(), 1);
        assert_eq!(s[0].person, 0);
        assert!(close(s[0].position, [0.25, 0.0]) && close(s[0].velocity, [2.5, 0.0]));
        // t = 0.6 s: 7 half way from (1,0) to (1,2) at 5 m/s up; 3 half way down at 2.5 m/s.
        let s = states(&r, 0.6);
        assert_eq!(s.len(), 2);
        assert!(close(s[0].position, [1.0, 1.0]) && close(s[0].velocity, [0.0, 5.0]));
        assert_eq!(s[1].person, 1);
        assert!(close(s[1].position, [5.0, 4.5]) && close(s[1].velocity, [0.0, -2.5]));
        // At the sample time 0.4 s: the samples, and the slope of the interval starting there.
        let s = states(&r, 0.4);
        assert_eq!(s[0].position, Vector2::new(1.0, 0.0));
        assert!(close(s[0].velocity, [0.0, 5.0]));
        assert_eq!(s[1].position, Vector2::new(5.0, 5.0));
        // At the last sample 0.8 s: the slope of the last interval; after it, nobody.
        let s = states(&r, 0.8);
        assert_eq!(s[0].position, Vector2::new(1.0, 2.0));
        assert!(close(s[0].velocity, [0.0, 5.0]) && close(s[1].velocity, [0.0, -2.5]));
        assert!(states(&r, 0.8 + 1e-6).is_empty());
        assert!(states(&r, -1e-6).is_empty());
        assert!(states(&r, f64::NAN).is_empty());
        assert!(states(&r, f64::INFINITY).is_empty());
        // A time a few ulps off a sample time is that sample time (0.1 * 8 != 0.8).
        let s = states(&r, 0.1 * 8.0);
        assert_eq!(s.len(), 2);
        assert_eq!(s[0].position, Vector2::new(1.0, 2.0));
        // The same recording from rows in file order.
        let sorted = "100 7 0 0\n110 7 1 0\n110 3 5 5\n120 7 1 2\n120 3 5 4\n";
        assert_eq!(parse(sorted), r);
    }

    /// A replay resampling at dt = 0.1 s (four agent periods per recorded one): within an
    /// interval, position + velocity * dt is the next position.
    #[test]
    fn resampling_steps_along_the_velocity() {
        let r = parse(TINY);
        let mut now = Vec::new();
        let mut next = Vec::new();
        for step in 0..8 {
            let dt = 0.1;
            r.states_at(step as f64 * dt, &mut now);
            r.states_at((step + 1) as f64 * dt, &mut next);
            let p = now[0].position + now[0].velocity * dt;
            assert!((p - next[0].position).norm() < 1e-12, "step {step}");
        }
    }

    #[test]
    fn a_gap_splits_a_track() {
        // Person 1 at frames 0, 10, then away, back at 40 and 50; person 2 once, at 20.
        let r = parse("0 1 0 0\n10 1 1 0\n40 1 3 3\n50 1 3 4\n20 2 9 9\n");
        assert_eq!(r.periods, 6);
        let p1 = |t: f64| states(&r, t).into_iter().find(|s| s.person == 0);
        // End of the first segment: in view with the slope of its last interval.
        let end = p1(0.4).unwrap();
        assert!(close(end.position, [1.0, 0.0]) && close(end.velocity, [2.5, 0.0]));
        // Away in between: no interpolation across the gap.
        for t in [0.5, 0.8, 1.0, 1.5] {
            assert!(p1(t).is_none(), "t = {t}");
        }
        let back = p1(1.6).unwrap();
        assert!(close(back.position, [3.0, 3.0]) && close(back.velocity, [0.0, 2.5]));
        let mid = p1(1.8).unwrap();
        assert!(close(mid.position, [3.0, 3.5]));
        // A one-sample segment: in view at its sample only, standing still.
        let s = states(&r, 0.8);
        assert_eq!(s.len(), 1);
        assert_eq!((s[0].person, s[0].position), (1, Vector2::new(9.0, 9.0)));
        assert_eq!(s[0].velocity, Vector2::zeros());
        assert!(states(&r, 0.9).is_empty());
        assert_eq!(r.most_at_once(), 1);
    }

    #[test]
    fn time_scale_scales_the_period_and_the_velocities_not_the_positions() {
        let base = parse(TINY);
        let opts = RecordingOptions {
            frame_dt: 0.4,
            time_scale: 1.6,
        };
        let slow = Recording::parse("tiny.txt", TINY, &opts).unwrap();
        assert!((slow.period - 0.64).abs() < 1e-15);
        assert!((slow.duration() - 1.28).abs() < 1e-12);
        assert_eq!(slow.people, base.people);
        // The same fraction of a period: the same positions, velocities / 1.6.
        for frac in [0.0, 0.25, 1.5, 2.0] {
            let (a, b) = (states(&base, frac * 0.4), states(&slow, frac * 0.64));
            assert_eq!(a.len(), b.len());
            for (a, b) in a.iter().zip(&b) {
                assert!((a.position - b.position).norm() < 1e-12);
                assert!((a.velocity / 1.6 - b.velocity).norm() < 1e-12);
            }
        }
    }

    /// At every sample time of a shared file, everyone sampled then is in view at exactly the
    /// sample, and nobody else; `out` keeps its buffer.
    #[test]
    fn states_at_sample_times_are_the_samples() {
        let r = shared("uni_examples.txt", &RecordingOptions::default());
        let mut at: BTreeMap<usize, Vec<(usize, Vector2<f64>)>> = BTreeMap::new();
        for (i, p) in r.people.iter().enumerate() {
            for (k, x) in &p.samples {
                at.entry(*k).or_default().push((i, *x));
            }
        }
        let mut out = Vec::with_capacity(r.people.len());
        let buffer = out.as_ptr();
        for k in 0..r.periods {
            r.states_at(k as f64 * r.period, &mut out);
            let got: Vec<(usize, Vector2<f64>)> =
                out.iter().map(|s| (s.person, s.position)).collect();
            assert_eq!(got, at.remove(&k).unwrap_or_default(), "period {k}");
        }
        assert_eq!(out.as_ptr(), buffer);
    }

    /// The README's table (tests/data/eth-ucy/README.md): people, rows, most at once.
    #[test]
    fn the_shared_files_have_the_readmes_numbers() {
        for (file, people, rows, most, first) in [
            ("biwi_eth.txt", 360, 5492, 27, 780),
            ("crowds_zara01.txt", 148, 5153, 20, 0),
            ("uni_examples.txt", 118, 2747, 9, 0),
        ] {
            let r = shared(file, &RecordingOptions::default());
            assert!(r.name.ends_with(file), "{}", r.name);
            assert_eq!(r.people.len(), people, "{file}");
            let samples: usize = r.people.iter().map(|p| p.samples.len()).sum();
            assert_eq!(samples, rows, "{file}");
            assert_eq!(r.most_at_once(), most, "{file}");
            assert_eq!((r.frame_step, r.first_frame), (10, first), "{file}");
            let (lo, hi) = r.bounds();
            assert!(lo.x < hi.x && lo.y < hi.y && hi.norm() < 30.0, "{file}");
        }
    }

    /// biwi_eth at 0.4 s per period: a median speed near 2.4 m/s; scaled by 1.6, about 1.5
    /// (the README's note on its clock).
    #[test]
    fn biwi_eth_walks_too_fast_unless_time_is_scaled() {
        let median_speed = |time_scale| {
            let opts = RecordingOptions {
                time_scale,
                ..RecordingOptions::default()
            };
            let r = shared("biwi_eth.txt", &opts);
            let mut speeds = Vec::new();
            for p in &r.people {
                for w in p.samples.windows(2).filter(|w| w[1].0 == w[0].0 + 1) {
                    speeds.push((w[1].1 - w[0].1).norm() / r.period);
                }
            }
            speeds.sort_by(f64::total_cmp);
            speeds[speeds.len() / 2]
        };
        let fast = median_speed(1.0);
        assert!((2.3..2.6).contains(&fast), "{fast}");
        let scaled = median_speed(1.6);
        assert!((1.3..1.6).contains(&scaled), "{scaled}");
    }
}
