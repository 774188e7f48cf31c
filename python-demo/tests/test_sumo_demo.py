"""The SUMO co-simulation demo (python-demo/sumo_demo.py): safety with SUMO's pedestrians, and
clear errors when SUMO or the FMU is missing."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

DEMO = Path(__file__).resolve().parents[1] / "sumo_demo.py"
REPO = DEMO.parents[1]
FMU = REPO / "target" / "fmu" / "SafeHri.fmu"
STRATEGIES = ["risk_neutral", "risk_seeking", "risk_averse"]


def run_demo(*args, env=None, timeout=120):
    return subprocess.run(
        [sys.executable, str(DEMO), *args], capture_output=True, text=True, env=env, timeout=timeout
    )


@pytest.fixture(scope="module")
def demo_runs(tmp_path_factory):
    assert FMU.is_file(), f"{FMU} is missing: build it with `cargo xtask fmu`"
    png = tmp_path_factory.mktemp("sumo") / "trajectories.png"
    r = run_demo("--json", "--steps", "300", "--plot", str(png))
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    return summary, png, r.stdout


def test_safety_on_keeps_every_distance_above_d_min(demo_runs):
    summary, _, _ = demo_runs
    d_min = summary["d_min"]
    on = {r["strategy"]: r for r in summary["runs"] if r["safety"]}
    assert sorted(on) == sorted(STRATEGIES)
    for strategy, run in on.items():
        assert run["min_distance"] is not None, strategy
        assert run["min_distance"] > d_min, (strategy, run)


def test_one_fmu_instance_guards_every_pedestrian(demo_runs):
    summary, _, _ = demo_runs
    assert summary["fmu_instances"] == 1
    assert summary["pedestrians"] >= 5
    # Every guarded run saw at least five pedestrians at once or in turn in the same instance.
    assert all(r["pedestrians"] >= 5 for r in summary["runs"] if r["safety"])


def test_every_strategy_with_safety_on_reaches_its_goal(demo_runs):
    # Goal-aware exploration: the exploring robots cross the street too.
    summary, _, _ = demo_runs
    for r in summary["runs"]:
        if r["safety"]:
            assert r["reached_goal"], (r["strategy"], r)


def test_the_scene_is_dangerous_without_the_monitor(demo_runs):
    # Without this, the safety test above would pass on a scene where nobody comes close.
    summary, _, _ = demo_runs
    d_min = summary["d_min"]
    runs = {(r["strategy"], r["safety"]): r for r in summary["runs"]}
    assert len(runs) == 2 * len(STRATEGIES)
    off, on = runs[("risk_neutral", False)], runs[("risk_neutral", True)]
    assert off["min_distance"] < d_min, off
    assert off["interventions"] == 0, off
    assert on["interventions"] > 0, on
    # The guarded robot still gets through, later than the unguarded one.
    assert on["reached_goal"] and off["reached_goal"], (on, off)
    assert on["steps"] > off["steps"], (on, off)


def test_table_and_plot(demo_runs):
    _, png, stdout = demo_runs
    assert "interventions" in stdout and "min distance" in stdout and "time to goal" in stdout
    for strategy in STRATEGIES:
        assert strategy in stdout
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_missing_fmu_is_a_clear_error(tmp_path):
    missing = tmp_path / "nowhere" / "SafeHri.fmu"
    r = run_demo("--fmu", str(missing), "--no-plot")
    assert r.returncode != 0
    assert "cargo xtask fmu" in r.stderr
    assert str(missing) in r.stderr
    assert "Traceback" not in r.stderr


def test_missing_sumo_is_a_clear_error(tmp_path):
    # A libsumo that fails to import, first on the path: the demo must say SUMO is missing and
    # how to install it, before looking at the FMU.
    (tmp_path / "libsumo.py").write_text("raise ImportError('No module named libsumo')\n")
    env = {"PYTHONPATH": str(tmp_path), "PATH": "/usr/bin:/bin"}
    r = run_demo("--fmu", str(tmp_path / "missing.fmu"), "--no-plot", env=env)
    assert r.returncode != 0
    assert "SUMO is not available" in r.stderr
    assert "eclipse-sumo" in r.stderr and "libsumo" in r.stderr
    assert "cargo xtask fmu" not in r.stderr
    assert "Traceback" not in r.stderr
