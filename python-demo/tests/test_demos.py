"""The fmpy demo, the benchmark script and the fmpy loop of docs/fmu.md."""

import json
import re

import numpy as np

import bench
import fmpy_demo
import fmu_util


def test_fmpy_demo_simulates_and_plots(tmp_path, fmu_path, capfd):
    out = tmp_path / "fmpy_demo.png"
    signals, result = fmpy_demo.main(["--out", str(out), "--fmu", str(fmu_path)])
    printed = capfd.readouterr()
    # Every input has a signal (no fmpy warning), and the demo says the robot is parked.
    assert "Warning" not in printed.out + printed.err, printed
    assert "robot stays parked" in printed.out
    assert len(result) == len(signals) == 121
    assert result["u.x"][0] == 0.0 and result["u.y"][0] == 0.0  # start values before step 1
    active = result["intervention"].astype(bool)
    assert active.any() and not active[-10:].any()  # acts while the person passes, then not
    assert int(result["interventions"][-1]) == active.sum()
    # The sample at t holds the outputs of doStep(t - dt): x_H(t | t - dt), the prediction of
    # the person at t. After a few steps the learned model tracks the scripted walk.
    err = np.hypot(result["human_pred.x"][10:] - signals["human.x"][10:],
                   result["human_pred.y"][10:] - signals["human.y"][10:])
    assert err.max() < 0.05
    lag = np.hypot(result["human_pred.x"][10:-1] - signals["human.x"][11:],
                   result["human_pred.y"][10:-1] - signals["human.y"][11:])
    assert err.mean() < 0.5 * lag.mean()  # and it is a prediction, not a copy of the input
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bench_reports_the_fmpy_period_and_the_rust_step(fmu_path, capsys):
    """Structure, not speed: every strategy has a row with the three fields in integer
    nanoseconds, positive and finite; doStep is a part of each measured period, so its median
    is at most the period's; the table prints the same numbers in microseconds. No timing
    assertion: how fast a shared machine runs is not a property of the code."""
    rows = bench.main(["--steps", "400", "--fmu", str(fmu_path), "--people", "32", "--json"])
    assert set(rows) == {"risk_neutral", "risk_seeking", "risk_averse", "crowd"}
    out = capsys.readouterr().out
    # The crowd rows: one per FMU (FMI 2.0 scalars, FMI 3.0 arrays), 32 people each.
    crowd = rows["crowd"]
    assert set(crowd) == {"SafeHri.fmu", "SafeHri3.fmu"}
    for name, row in crowd.items():
        assert row["people"] == 32, name
        assert 0 < row["fmpy_dostep_ns"] <= row["fmpy_period_ns"] < 10**12, (name, row)
        line = next(ln for ln in out.splitlines() if ln.startswith(name))
        assert f"{row['fmpy_period_ns'] / 1000:.1f} us" in line, line
    for name, row in rows.items():
        if name == "crowd":
            continue
        assert set(row) == {"fmpy_period_ns", "fmpy_dostep_ns", "rust_step_ns"}, name
        for key in ("fmpy_period_ns", "fmpy_dostep_ns"):
            assert isinstance(row[key], int) and 0 < row[key] < 10**12, (name, key, row[key])
        assert row["fmpy_dostep_ns"] <= row["fmpy_period_ns"], (name, row)
        rust = row["rust_step_ns"]
        if (fmu_util.ROOT / "target" / "release" / "safehri").exists():
            assert isinstance(rust, int) and 0 < rust < 10**12, (name, rust)
        else:
            assert rust is None
        line = next(ln for ln in out.splitlines() if ln.startswith(name))
        assert f"{row['fmpy_period_ns'] / 1000:.1f} us" in line, line
        assert f"{row['fmpy_dostep_ns'] / 1000:.1f} us" in line, line
    # The last line is the same rows as JSON.
    assert json.loads(out.strip().splitlines()[-1]) == rows


def test_docs_fmpy_loop_runs_as_written(monkeypatch):
    doc = (fmu_util.ROOT / "docs" / "fmu.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", doc, re.S)
    assert blocks, "docs/fmu.md has a python block"
    code = blocks[0]
    assert code.count("\n") <= 20
    monkeypatch.chdir(fmu_util.ROOT)
    scope = {}
    exec(compile(code, "docs/fmu.md", "exec"), scope)
    # The loop drove the robot past the person to its goal at x = 6.
    assert abs(scope["x"][0] - 6.0) < 0.5
