"""The MuJoCo demo: MuJoCo steps the bodies, SafeHri.fmu (through fmpy) drives the robot."""

import numpy as np
import pytest

import mujoco_demo


@pytest.fixture(scope="module")
def runs(unzipdir, fmu_path):
    return {(s, on): mujoco_demo.run(s, on, steps=300, seed=1, fmu_path=fmu_path, unzipdir=unzipdir)
            for s in (0, 1, 2) for on in (True, False)}


def test_safety_on_keeps_every_distance_above_d_min(runs):
    for strategy in (0, 1, 2):
        res = runs[(strategy, True)]
        # every physics step (20 per control period), not only the sampled ones
        assert len(res["distances"]) == 300 * 20
        assert res["min_distance"] > res["d_min"], (res["strategy"], res["min_distance"])


def test_every_strategy_with_safety_on_reaches_its_goals(runs):
    # Goal-aware exploration: the exploring robots do the task too.
    for strategy in (0, 1, 2):
        res = runs[(strategy, True)]
        assert res["goals_reached"] >= 1, (res["strategy"], res["goals_reached"])


def test_the_scene_is_dangerous_without_the_monitor(runs):
    # Without this, the test above would pass on a scene where nobody comes close.
    on, off = runs[(0, True)], runs[(0, False)]
    assert off["min_distance"] < off["d_min"]
    assert off["interventions"] == 0 and not off["active"].any()
    assert on["interventions"] > 0 and on["interventions"] == on["active"].sum()


def test_mujoco_really_moves_the_bodies(runs):
    res = runs[(0, True)]
    assert res["people"] == 3 and res["person"].shape[1:] == (3, 2)
    assert np.ptp(res["robot"][:, 0]) > 5.0  # the robot travels toward its goals
    for i in range(3):
        assert np.ptp(res["person"][:, i, 1]) > 5.0  # every person crosses the robot's lane


def test_one_instance_guards_every_person_of_the_scene(runs):
    # The distance kept is to the nearest of the three people at every physics step, and the
    # monitor acts for people other than the first: with only person 1 guarded the scene is
    # not safe (the twin below).
    on = runs[(0, True)]
    assert on["min_distance"] > on["d_min"]


def test_guarding_only_the_first_person_is_not_enough(fmu_path, unzipdir):
    import mujoco_demo as demo

    # The same scene, the FMU told about person 1 only (humans = 1 through the first slot):
    # the other two come closer than d_min.
    res = demo.run(0, True, steps=300, seed=1, fmu_path=fmu_path, unzipdir=unzipdir, people=3,
                   guarded=1)
    assert res["min_distance"] < res["d_min"], res["min_distance"]


def test_main_prints_the_table_and_saves_the_plot(tmp_path, fmu_path, capsys):
    out = tmp_path / "mujoco.png"
    results = mujoco_demo.main(["--steps", "60", "--out", str(out), "--fmu", str(fmu_path)])
    text = capsys.readouterr().out
    assert len(results) == 6
    for name in ("risk_neutral", "risk_seeking", "risk_averse", "interventions", "min distance", "goals"):
        assert name in text
    assert out.stat().st_size > 10_000
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# The native backend: the same demo stepping the Python package (`import safehri`) instead of
# the FMU. It needs the package installed (scripts/test.d/40-python.sh installs it and runs
# these tests with -k native; 30-fmu.sh deselects them: it runs before the install).

@pytest.fixture(scope="module")
def native_runs():
    pytest.importorskip("safehri")
    return {(s, on): mujoco_demo.run(s, on, steps=300, seed=1, backend="native")
            for s in (0, 1, 2) for on in (True, False)}


def test_native_backend_steps_the_same_agent_as_the_fmu(runs, native_runs):
    # One core behind both: the same controls, so the same trajectories and counts.
    for key, fmu in runs.items():
        native = native_runs[key]
        assert native["backend"] == "native" and fmu["backend"] == "fmu"
        assert native["interventions"] == fmu["interventions"], key
        assert native["goals_reached"] == fmu["goals_reached"], key
        np.testing.assert_allclose(native["robot"], fmu["robot"], rtol=0, atol=1e-9, err_msg=str(key))
        np.testing.assert_allclose(native["distances"], fmu["distances"], rtol=0, atol=1e-9)


def test_native_backend_keeps_every_distance_above_d_min(native_runs):
    for strategy in (0, 1, 2):
        res = native_runs[(strategy, True)]
        assert res["min_distance"] > res["d_min"], (res["strategy"], res["min_distance"])
    off = native_runs[(0, False)]
    assert off["min_distance"] < off["d_min"] and off["interventions"] == 0


def test_native_backend_main_runs_without_the_fmu(tmp_path, capsys):
    pytest.importorskip("safehri")
    out = tmp_path / "native.png"
    results = mujoco_demo.main(["--steps", "40", "--out", str(out), "--backend", "native",
                                "--fmu", str(tmp_path / "absent.fmu")])
    assert len(results) == 6 and all(r["backend"] == "native" for r in results)
    assert "backend native" in capsys.readouterr().out
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
