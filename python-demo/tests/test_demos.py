"""The fmpy demo, the benchmark script and the fmpy loop of docs/fmu.md."""

import re

import numpy as np

import bench
import fmpy_demo
import fmu_util


def test_fmpy_demo_simulates_and_plots(tmp_path, fmu_path):
    out = tmp_path / "fmpy_demo.png"
    signals, result = fmpy_demo.main(["--out", str(out), "--fmu", str(fmu_path)])
    assert len(result) == len(signals) == 121
    assert result["u.x"][0] == 0.0 and result["u.y"][0] == 0.0  # start values before step 1
    active = result["safety_active"].astype(bool)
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


def test_bench_reports_the_fmpy_period_and_the_rust_step(fmu_path):
    rows = bench.main(["--steps", "400", "--fmu", str(fmu_path)])
    neutral = rows["risk_neutral"]
    assert 0 < neutral["fmpy_dostep_ns"] < neutral["fmpy_period_ns"]
    assert neutral["rust_step_ns"] is not None and neutral["rust_step_ns"] > 0
    # The FMU's own share (doStep, the agent step included) is small next to fmpy's overhead.
    assert neutral["fmpy_dostep_ns"] < 0.5 * neutral["fmpy_period_ns"]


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
