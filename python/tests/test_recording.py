"""safehri.read_recording: the core's reader of real pedestrian recordings (ETH/UCY rows
`frame person x y`, src/lab/recording.rs) from Python, checked against plain Python over the
same file (tests/data/eth-ucy/uni_examples.txt, README.md beside it)."""

import collections

import numpy as np
import pytest

import safehri
from conftest import ROOT

DATA = ROOT / "tests" / "data" / "eth-ucy" / "uni_examples.txt"


def plain_rows(path):
    """(frame, person, x, y) of every non-blank line, by plain Python (no safehri)."""
    rows = []
    for line in path.read_text().splitlines():
        if line.strip():
            frame, person, x, y = (float(v) for v in line.split())
            rows.append((int(frame), int(person), x, y))
    return rows


@pytest.fixture(scope="module")
def rows():
    return plain_rows(DATA)


@pytest.fixture(scope="module")
def rec():
    return safehri.read_recording(DATA)


def test_counts_and_shapes_match_a_plain_count(rec, rows):
    people = {p for _, p, _, _ in rows}
    per_frame = collections.Counter(f for f, _, _, _ in rows)
    frames = sorted(per_frame)
    assert len(rows) == 2747 and len(people) == 118  # the README's table
    assert isinstance(rec, safehri.Recording)
    assert rec.name == str(DATA)
    assert len(rec.people) == len(people) and set(rec.people) == people
    assert rec.most_at_once == max(per_frame.values()) == 9
    assert (rec.frame_step, rec.first_frame, rec.period) == (10, frames[0], 0.4)
    assert rec.periods == (frames[-1] - frames[0]) // 10 + 1
    assert rec.duration == pytest.approx((rec.periods - 1) * 0.4)
    lo, hi = rec.bounds
    assert lo[0] == min(r[2] for r in rows) and hi[1] == max(r[3] for r in rows)

    samples = rec.samples
    assert samples.shape == (len(rows), 4) and samples.dtype == np.float64
    # Sorted by time, then person index.
    order = np.lexsort((samples[:, 1], samples[:, 0]))
    np.testing.assert_array_equal(order, np.arange(len(rows)))
    # The same rows as the file: t = (frame - first) / 10 * 0.4, person index -> id.
    ids = rec.people
    got = sorted((round(t / 0.4) * 10 + rec.first_frame, ids[int(i)], x, y)
                 for t, i, x, y in samples)
    assert got == sorted(rows)

    lengths = collections.Counter(p for _, p, _, _ in rows)
    for i, pid in enumerate(ids):
        track = rec.track(i)
        assert track.shape == (lengths[pid], 3)
        assert np.all(np.diff(track[:, 0]) > 0)
    np.testing.assert_array_equal(rec.track(-1), rec.track(len(ids) - 1))
    with pytest.raises(IndexError):
        rec.track(len(ids))


def test_states_at_interpolates_between_samples(rec, rows):
    # The first person seen at two consecutive frames, by hand.
    by_person = collections.defaultdict(dict)
    for f, p, x, y in rows:
        by_person[p][f] = np.array([x, y])
    pid, f0 = next((p, f) for f, p, _, _ in rows if f + 10 in by_person[p])
    a, b = by_person[pid][f0], by_person[pid][f0 + 10]
    k = (f0 - rec.first_frame) // 10
    index = rec.people.index(pid)
    for frac in (0.0, 0.25, 0.5):
        people, states = rec.states_at((k + frac) * 0.4)
        assert people.dtype == np.int64 and states.shape == (len(people), 4)
        # Everyone in view is someone sampled in this period or the next.
        assert len(people) >= 1
        row = states[list(people).index(index)]
        np.testing.assert_allclose(row[:2], a + frac * (b - a), rtol=0, atol=1e-12)
        np.testing.assert_allclose(row[2:], (b - a) / 0.4, rtol=0, atol=1e-12)
    # At a sample time: exactly the samples of that frame.
    people, states = rec.states_at(k * 0.4)
    expected = {rec.people.index(p): (x, y) for f, p, x, y in rows if f == f0}
    assert {int(i): tuple(s[:2]) for i, s in zip(people, states)} == expected
    # Before the first frame and after the last: nobody.
    for t in (-1.0, rec.duration + 1.0):
        people, states = rec.states_at(t)
        assert people.shape == (0,) and states.shape == (0, 4)
    # Scaled time: the same positions a scaled time later, velocities divided by the scale.
    slow = safehri.read_recording(DATA, time_scale=1.6)
    assert slow.period == pytest.approx(0.64)
    people, states = slow.states_at((k + 0.5) * 0.64)
    row = states[list(people).index(index)]
    np.testing.assert_allclose(row[:2], (a + b) / 2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(row[2:], (b - a) / 0.64, rtol=0, atol=1e-12)


@pytest.mark.parametrize("bad_line, what", [
    ("30\t2\t1.0", "expected 4 tab- or space-separated numbers (frame person x y), got 3"),
    ("30\t2\t1.0\tabc", "y `abc` is not a number"),
    ("30.5\t2\t1.0\t1.0", "frame `30.5` is not a whole number"),
    ("35\t2\t1.0\t1.0", "frame 35 is not on the file's frame grid"),
    ("20\t1\t1.0\t1.0", "person 1 appears twice in frame 20 (also on line 3)"),
])
def test_a_malformed_file_names_the_line(tmp_path, bad_line, what):
    path = tmp_path / "bad.txt"
    path.write_text(f"0\t1\t0.0\t0.0\n10\t1\t1.0\t0.0\n20\t1\t2.0\t0.0\n\n{bad_line}\n")
    with pytest.raises(safehri.RecordingError) as info:
        safehri.read_recording(path)
    e = info.value
    assert isinstance(e, ValueError) and isinstance(e, safehri.Error)
    assert str(e).startswith(f"{path}:5: {what}"), str(e)
    assert (e.name, e.line) == (str(path), 5)


def test_files_and_options_that_cannot_be_read(tmp_path):
    with pytest.raises(FileNotFoundError):
        safehri.read_recording(tmp_path / "missing.txt")
    empty = tmp_path / "empty.txt"
    empty.write_text("\n\n")
    with pytest.raises(safehri.RecordingError, match=r"empty\.txt: no rows") as info:
        safehri.read_recording(empty)
    assert info.value.line is None
    for kwargs in ({"frame_dt": 0.0}, {"time_scale": float("nan")}, {"time_scale": -1.6}):
        with pytest.raises(safehri.RecordingError, match="must be finite and positive"):
            safehri.read_recording(DATA, **kwargs)
