"""The replay demo: SafeHri.fmu through fmpy among the recorded pedestrians of crowds_zara01,
every goal unknown, with configs/crowd.toml. It reads the recording with the installed
package's native reader (`safehri.read_recording`), so these tests carry "native" in their
names: 30-fmu.sh deselects them (it runs before the package is installed) and 40-python.sh
runs them after installing this tree's package."""

import json
import math

import numpy as np
import pytest

import replay_demo


@pytest.fixture(scope="module")
def first_20_s(fmu_path):
    return replay_demo.run(fmu_path, duration=20.0)


def test_native_replay_of_the_first_20_s_keeps_people_at_half_d_min_while_moving(first_20_s):
    res = first_20_s
    assert res["errors"] == [], res["errors"]
    assert res["file"] == "crowds_zara01.txt" and res["d_min"] == 1.0  # configs/crowd.toml
    assert res["slots"] == 20 and res["unguarded"] == 0 and res["people"] >= 10
    # It ran: 20 s of the recording, or fewer if the robot arrived.
    assert res["steps"] == (200 if res["time_to_goal"] is None
                            else round(res["time_to_goal"] / 0.1))
    assert res["moved"] >= 2.0, res["moved"]
    d, guarded = np.array(res["distances"]), np.array(res["fmu_distances"])
    assert len(d) == res["steps"] and np.all(np.isfinite(d)), d
    assert math.isfinite(res["closest"]) and res["closest"] == d.min()
    # Everyone in view is in a slot: the FMU's distance is the one to everyone.
    np.testing.assert_allclose(guarded, d, rtol=0, atol=1e-9)
    assert res["close_moving"] == 0, (res["close_moving"], res["closest"])


def test_native_replay_main_prints_the_summary_and_plots_where_asked(fmu_path, tmp_path, capsys):
    out = tmp_path / "replay.png"
    res = replay_demo.main(["--fmu", str(fmu_path), "--duration", "3", "--plot", str(out),
                            "--json"])
    text = capsys.readouterr().out
    for what in ("time to goal:", "closest distance to anyone:", "steps closer than d_min/2",
                 "infeasible steps:"):
        assert what in text, text
    summary = json.loads(text.strip().splitlines()[-1])
    assert summary["steps"] == res["steps"] == 30 and summary["closest"] == res["closest"]
    assert out.is_file() and out.stat().st_size > 10_000


def test_native_replay_refuses_a_missing_fmu_clearly(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        replay_demo.main(["--fmu", str(tmp_path / "none.fmu"), "--duration", "1"])
    assert e.value.code == 2
    assert "cargo xtask fmu" in capsys.readouterr().err
