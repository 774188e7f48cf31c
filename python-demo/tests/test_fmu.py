"""SafeHri.fmu loaded by fmpy: validation, the contract, stepping, states, errors; the call
sequences of the tests that take the `either` fixture also run for SafeHri3.fmu (FMI 3.0)."""

import math
import os
import pathlib
import re
import subprocess
import sys
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

import fmu_util
from fmu_util import REAL_OUTPUTS, STATE_INPUTS, CapturingCallbacks, SafeHri

FMI2_CS_FUNCTIONS = """fmi2GetTypesPlatform fmi2GetVersion fmi2SetDebugLogging fmi2Instantiate
fmi2FreeInstance fmi2SetupExperiment fmi2EnterInitializationMode fmi2ExitInitializationMode
fmi2Terminate fmi2Reset fmi2GetReal fmi2GetInteger fmi2GetBoolean fmi2GetString fmi2SetReal
fmi2SetInteger fmi2SetBoolean fmi2SetString fmi2GetFMUstate fmi2SetFMUstate fmi2FreeFMUstate
fmi2SerializedFMUstateSize fmi2SerializeFMUstate fmi2DeSerializeFMUstate
fmi2GetDirectionalDerivative fmi2SetRealInputDerivatives fmi2GetRealOutputDerivatives
fmi2DoStep fmi2CancelStep fmi2GetStatus fmi2GetRealStatus fmi2GetIntegerStatus
fmi2GetBooleanStatus fmi2GetStringStatus""".split()


def scene(k, dt=0.1):
    """Robot heading right along y = 0.2, person crossing its path."""
    t = k * dt
    return [-4.0 + 0.8 * t, 0.2, 0.8, 0.0,
            1.0 - 0.3 * t, 2.0 - 0.5 * t, -0.3, -0.5,
            -5.0, -3.0, 6.0, 0.0]


def test_validate_fmu_finds_no_problems(fmu_path):
    assert validate_fmu(str(fmu_path)) == []
    with zipfile.ZipFile(fmu_path) as z:
        names = z.namelist()
    assert "modelDescription.xml" in names
    assert "binaries/linux64/SafeHri.so" in names
    assert "documentation/index.html" in names
    assert all("\\" not in n for n in names)


def test_binary_exports_exactly_the_34_fmi2_functions(unzipdir):
    assert len(FMI2_CS_FUNCTIONS) == 34
    so = pathlib.Path(unzipdir, "binaries", "linux64", "SafeHri.so")
    out = subprocess.run(["nm", "-D", "--defined-only", str(so)], check=True,
                         capture_output=True, text=True).stdout
    symbols = {line.split()[-1] for line in out.splitlines() if line.strip()}
    assert symbols == set(FMI2_CS_FUNCTIONS)


def test_linux64_binary_needs_glibc_2_17_at_most(unzipdir, fmu_path):
    # Linked by zig (cargo-zigbuild's zig cc) for glibc 2.17 (cargo xtask fmu --portable):
    # no symbol version above GLIBC_2.17, so it loads on glibc 2.17 and newer.
    so = pathlib.Path(unzipdir, "binaries", "linux64", "SafeHri.so")
    out = subprocess.run(["objdump", "-T", str(so)], check=True, capture_output=True,
                         text=True).stdout
    versions = {tuple(int(p) for p in v.split(".")) for v in re.findall(r"GLIBC_([0-9.]+)", out)}
    assert versions, "the binary links glibc"
    assert max(versions) <= (2, 17), sorted(versions)
    with zipfile.ZipFile(fmu_path) as z:
        names = z.namelist()
    assert {"documentation/licenses/LICENSE-MIT", "documentation/licenses/LICENSE-APACHE"} <= set(names)


def test_variable_contract_and_start_values_from_the_rust_defaults(unzipdir):
    md = read_model_description(unzipdir)
    v = {x.name: x for x in md.modelVariables}
    assert md.variableNamingConvention == "structured"
    cs = md.coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert not cs.canBeInstantiatedOnlyOncePerProcess
    for name in STATE_INPUTS + ["u_ref.x", "u_ref.y"]:
        assert (v[name].causality, v[name].type, v[name].variability) == ("input", "Real", "continuous")
    for name in REAL_OUTPUTS:
        # Sampled: an output changes only at the sample instants.
        assert (v[name].causality, v[name].type, v[name].variability) == ("output", "Real", "discrete")
    # Units wherever a quantity has one; bounds as the FMU checks them (dt > 0, inputs +-1e6).
    assert (v["phi"].unit, v["k_phi"].unit, v["eta"].unit, v["dt"].unit) == ("m2", "m.s", "m2/s", "s")
    assert v["human_pred_std.vx"].unit == "m/s" and v["u.x"].unit == "m/s2"
    assert float(v["dt"].min) > 0.0 and float(v["forgetting"].max) == 1.0
    assert (float(v["robot.x"].min), float(v["robot.x"].max)) == (-1e6, 1e6)
    # Input start values are a scene: the robot at (-5, 0), the person at (0, 3), 5.8 m apart.
    assert [float(v[n].start) for n in ("robot.x", "human.y", "robot_goal.x")] == [-5.0, 3.0, 5.0]
    assert md.license == "MIT OR Apache-2.0" and "safehri developers" in md.copyright
    assert md.generationDateAndTime.endswith("Z")
    assert (v["safety_active"].type, v["infeasible"].type, v["interventions"].type) == \
        ("Boolean", "Boolean", "Integer")
    ints = ["strategy", "uncertainty", "human_model", "seed"]
    reals = ["dt", "d_min", "eta", "lambda0", "k_phi", "u_max", "k_p", "k_v", "forgetting", "w_var"]
    for name in ints + reals + ["safety_enabled"]:
        assert v[name].causality == "parameter", name
    assert [v[n].type for n in ints] == ["Integer"] * 4
    tunable = {"safety_enabled", "d_min", "eta", "lambda0", "k_phi"}
    for name in ints + reals + ["safety_enabled"]:
        assert v[name].variability == ("tunable" if name in tunable else "fixed"), name
    # One source of truth: the start values are `safehri config` (Config::default()).
    exe = fmu_util.ROOT / "target" / "release" / "safehri"
    if not exe.exists():
        pytest.fail(f"{exe} missing: scripts/test.sh builds it with cargo test --release")
    import tomllib
    c = tomllib.loads(subprocess.run([str(exe), "config"], check=True, capture_output=True,
                                     text=True).stdout)
    expect = {"dt": c["dt"], "d_min": c["safety"]["d_min"], "eta": c["safety"]["eta"],
              "lambda0": c["safety"]["lambda0"], "k_phi": c["safety"]["k_phi"],
              "u_max": c["robot"]["u_max"], "k_p": c["robot"]["k_p"], "k_v": c["robot"]["k_v"],
              "forgetting": c["estimator"]["forgetting"], "w_var": c["estimator"]["w_var"]}
    for name, value in expect.items():
        assert float(v[name].start) == value, name
    assert v["seed"].start == str(c["seed"])
    assert v["safety_enabled"].start == str(c["safety"]["enabled"]).lower()
    assert int(v["strategy"].start) == ["risk_neutral", "risk_seeking", "risk_averse",
                                        "external"].index(c["explore"]["strategy"])
    assert int(v["uncertainty"].start) == ["intrinsic", "interactive", "full"].index(
        c["estimator"]["uncertainty"])
    assert md.defaultExperiment.stepSize == str(c["dt"]) or \
        float(md.defaultExperiment.stepSize) == c["dt"]


def test_plain_simulate_fmu_prints_and_logs_nothing(fmu_path, capfd, recwarn):
    result = simulate_fmu(str(fmu_path))
    captured = capfd.readouterr()
    assert (captured.out, captured.err) == ("", "")
    assert len(recwarn) == 0, [str(w.message) for w in recwarn]
    # The inputs' start values: the robot at rest heading for its goal, the person 5.8 m away.
    assert len(result) == 201  # DefaultExperiment: 20 s in steps of dt
    assert result["distance"][-1] == pytest.approx(math.hypot(5.0, 3.0))
    assert np.all(result["reference.x"][1:] > 0.0)  # risk-neutral: towards the goal


def test_fmpy_cli_with_an_output_interval_of_half_dt_holds_the_control(fmu_path, tmp_path):
    from fmpy.util import read_csv
    fmpy_cli = pathlib.Path(sys.executable).with_name("fmpy")
    runs = {}
    for interval in ("0.05", "0.1"):
        csv = tmp_path / f"interval-{interval}.csv"
        r = subprocess.run([str(fmpy_cli), "simulate", str(fmu_path), "--output-interval", interval,
                            "--stop-time", "3", "--output-variables", "u.x", "interventions",
                            "--output-file", str(csv)],
                           capture_output=True, text=True)
        assert r.returncode == 0, r.stdout + r.stderr
        assert "warning" not in (r.stdout + r.stderr).lower(), r.stdout + r.stderr
        runs[interval] = read_csv(str(csv))
    half, whole = runs["0.05"], runs["0.1"]
    assert len(half) == 61 and len(whole) == 31
    # The agent steps at t = 0, 0.1, ...: the sample after doStep(t, 0.05) from a sample instant
    # and the one after the next (hold) step both show the control of that instant, which is
    # what the dt run shows after doStep(t, 0.1).
    assert np.array_equal(half["u.x"][1::2], whole["u.x"][1:])
    assert np.array_equal(half["u.x"][2::2], whole["u.x"][1:])
    assert np.array_equal(half["interventions"][2::2], whole["interventions"][1:])


def test_simulate_fmu_with_a_scripted_person(fmu_path, capfd):
    t = np.arange(0.0, 6.0 + 1e-9, 0.1)
    # Every input, so that fmpy warns of none: the scene on the first release's names and on
    # person 1's slot names (two names of the same inputs: an input file sets both alike),
    # the other slots and the person ids at their start values.
    md = read_model_description(str(fmu_path))
    slot1 = [n.replace("human.", "human[1].").replace("human_goal.", "human_goal[1].")
             for n in STATE_INPUTS[4:10]]
    others = [v for v in md.modelVariables
              if v.causality == "input" and v.name not in STATE_INPUTS + slot1]
    names = STATE_INPUTS + slot1 + [v.name for v in others]
    starts = [v.start == "true" if v.type == "Boolean" else float(v.start) for v in others]
    rows = [tuple([ti] + scene(k) + scene(k)[4:10] + starts) for k, ti in enumerate(t)]
    kinds = {"Integer": np.int32, "Boolean": np.bool_}
    types = {v.name: kinds.get(v.type, np.float64) for v in md.modelVariables}
    signals = np.array(rows, dtype=[("time", np.float64)] + [(n, types[n]) for n in names])
    result = simulate_fmu(str(fmu_path), stop_time=6.0, output_interval=0.1, input=signals,
                          output=["u.x", "u.y", "reference.x", "reference.y", "distance", "phi",
                                  "safety_active", "interventions"])
    assert capfd.readouterr().out == ""
    assert len(result) == len(t)
    assert result["u.x"][0] == 0.0  # before the first step: zero control (start value)
    start = {v.name: float(v.start) for v in md.modelVariables
             if v.causality == "parameter" and v.type == "Real"}
    d_min, k_phi, eta, lambda0 = (start[n] for n in ("d_min", "k_phi", "eta", "lambda0"))
    u_max, k_p, k_v, dt = (start[n] for n in ("u_max", "k_p", "k_v", "dt"))
    v_max = 2.0  # robot.v_max, the speed limit of the control box (not an FMU parameter)
    active = result["safety_active"].astype(bool)
    # Row k holds what the step at t_(k-1) computed from the inputs at t_(k-1).
    for k in range(1, len(t)):
        x = scene(k - 1)
        p_r, v_r, p_h, v_h, g_r = (np.array(x[0:2]), np.array(x[2:4]), np.array(x[4:6]),
                                   np.array(x[6:8]), np.array(x[10:12]))
        row = result[k]
        # The distance the FMU reports is the one of the recorded positions.
        d = np.linalg.norm(p_r - p_h)
        assert abs(row["distance"] - d) < 1e-12, (k, row["distance"], d)
        # The risk-neutral reference -k_p (p - g) - k_v v, computed here.
        ref = -k_p * (p_r - g_r) - k_v * v_r
        assert np.allclose([row["reference.x"], row["reference.y"]], ref, rtol=0, atol=1e-12)
        # u lies in the control box |u| <= u_max, |v + dt u| <= v_max.
        u = np.array([row["u.x"], row["u.y"]])
        lo = np.clip((-v_max - v_r) / dt, -u_max, u_max)
        hi = np.clip((v_max - v_r) / dt, -u_max, u_max)
        assert np.all(u >= lo - 1e-9) and np.all(u <= hi + 1e-9), (k, u, lo, hi)
        # Where the monitor did not act, u is the reference clamped to that box.
        if not active[k]:
            assert np.allclose(u, np.clip(ref, lo, hi), rtol=0, atol=1e-12), (k, u, ref)
        # phi = d_min^2 + rho - d^2 - k_phi d_dot with rho = (eta + lambda_SEA) dt and
        # lambda_SEA >= lambda_0: the margin phi leaves is at least (eta + lambda_0) dt.
        d_dot = (p_r - p_h) @ (v_r - v_h) / d
        rho = row["phi"] - d_min**2 + d**2 + k_phi * d_dot
        assert rho >= (eta + lambda0) * dt - 1e-9, (k, rho)
    assert active.any() and not active.all(), "the person crosses the robot's path, then not"
    assert result["interventions"][-1] == active.sum()


# The call sequences below run for each standard (`either`: SafeHri.fmu through FMI 2.0 and
# SafeHri3.fmu through FMI 3.0, by fmu_util.SafeHri's one vocabulary).

def test_step_matches_between_two_instances_and_instances_are_independent(either):
    _, unzipdir = either
    alone = {}
    for strategy in (0, 2):
        a = SafeHri(unzipdir=unzipdir, name=f"alone{strategy}", parameters={"strategy": strategy})
        alone[strategy] = [a.step(scene(k)) for k in range(20)]
        a.close()
    a = SafeHri(unzipdir=unzipdir, name="a", parameters={"strategy": 0})
    b = SafeHri(unzipdir=unzipdir, name="b", parameters={"strategy": 2})
    for k in range(20):
        assert a.step(scene(k)) == alone[0][k]
        assert b.step(scene(k)) == alone[2][k]
    assert alone[0] != alone[2]
    a.close()
    b.close()


def test_state_get_set_and_serialize_round_trip(either):
    _, unzipdir = either
    a = SafeHri(unzipdir=unzipdir, name="a", parameters={"strategy": 1})
    for k in range(5):
        a.step(scene(k))
    state = a.get_state()
    blob = a.serialize(state)
    assert blob[:4] == b"SHFM"
    reference = [a.step(scene(k)) for k in range(5, 15)]
    a.set_state(state)
    a.k = 5
    a.t = 0.5
    assert [a.step(scene(k)) for k in range(5, 15)] == reference
    # Into another instance: time, mode and parameters come with the bytes.
    b = SafeHri(unzipdir=unzipdir, name="b")
    restored = b.deserialize(blob)
    b.set_state(restored)
    assert b.get(["strategy"])["strategy"] == 1
    b.k, b.t = 5, 0.5
    assert [b.step(scene(k)) for k in range(5, 15)] == reference
    a.free_state(state)
    b.free_state(restored)
    a.close()
    b.close()


def test_network_model_state_round_trips_through_fmpy(either, tmp_path):
    # The network human model (weights read from resources/ at initialization): its saved
    # state restores into the same instance and into a second one, and the continuation is
    # bit-identical; the state holds no path of the FMU's directory.
    path, unzipdir = either
    a = SafeHri(unzipdir=unzipdir, name="nn-a", parameters={"human_model": 1, "strategy": 1})
    for k in range(5):
        a.step(scene(k))
    state = a.get_state()
    blob = a.serialize(state)
    assert str(unzipdir).encode() not in blob
    reference = [a.step(scene(k)) for k in range(5, 15)]
    a.set_state(state)
    a.k, a.t = 5, 0.5
    assert [a.step(scene(k)) for k in range(5, 15)] == reference
    again = a.deserialize(blob)
    a.set_state(again)
    a.k, a.t = 5, 0.5
    assert [a.step(scene(k)) for k in range(5, 15)] == reference
    # A second instance, from another copy of the FMU.
    with zipfile.ZipFile(path) as z:
        z.extractall(tmp_path)
    b = SafeHri(unzipdir=str(tmp_path), name="nn-b")
    restored = b.deserialize(blob)
    b.set_state(restored)
    assert b.get(["human_model", "strategy"]) == {"human_model": 1, "strategy": 1}
    b.k, b.t = 5, 0.5
    assert [b.step(scene(k)) for k in range(5, 15)] == reference
    for fmu, s in ((a, state), (a, again), (b, restored)):
        fmu.free_state(s)
    a.close()
    b.close()


def test_a_state_of_one_standard_is_refused_by_the_other(either, tmp_path):
    # The same bytes (layout 8) carry the FMU's GUID or instantiationToken: a state saved by
    # SafeHri.fmu does not restore into SafeHri3.fmu, nor the other way round.
    path, unzipdir = either
    other = fmu_util.FMU3_PATH if path == fmu_util.FMU_PATH else fmu_util.FMU_PATH
    a = SafeHri(unzipdir=unzipdir, name="mine")
    a.step(scene(0))
    state = a.get_state()
    blob = a.serialize(state)
    log = CapturingCallbacks()
    b = SafeHri(other, name="other", callbacks=log)
    with pytest.raises(FMICallException):
        b.deserialize(blob)
    assert log.errors(), log.messages
    a.free_state(state)
    a.close()
    b.fmu.freeInstance()


def test_reset_returns_to_just_instantiated(either):
    _, unzipdir = either
    a = SafeHri(unzipdir=unzipdir, name="a", parameters={"strategy": 2, "d_min": 1.5})
    first = [a.step(scene(k)) for k in range(10)]
    a.reset({"strategy": 2, "d_min": 1.5})
    assert [a.step(scene(k)) for k in range(10)] == first
    a.reset()
    assert a.get(["strategy", "d_min"]) == {"strategy": 0, "d_min": 2.0}
    a.close()


def test_nan_input_is_an_error_naming_the_variable(either):
    _, unzipdir = either
    log = CapturingCallbacks()
    a = SafeHri(unzipdir=unzipdir, name="nan", callbacks=log)
    a.step(scene(0))
    with pytest.raises(FMICallException) as e:
        a.set_reals(["human.x", "robot.y"], [1.0, math.nan])
    assert e.value.status == 3
    assert any("`robot.y`" in m and "NaN" in m for m in log.errors()), log.messages
    # Error state: doStep is refused until reset.
    with pytest.raises(FMICallException):
        a.do_step(0.1, 0.1)
    assert any("illegal call sequence" in m for m in log.errors())
    a.reset()
    assert math.isfinite(a.step(scene(0))["u.x"])
    # A tunable parameter out of range.
    with pytest.raises(FMICallException):
        a.set({"d_min": -1.0})
    assert any("`d_min`" in m for m in log.errors())
    # A person's NaN is accepted when set (it may mean "nobody there") but refused at the step
    # while the slot is present, naming the input and the presence flag (element 1 of FMI 3.0's
    # arrays is named as FMI 2.0 names it).
    a.reset()
    a.set_person_field("human.y", [math.nan])
    with pytest.raises(FMICallException):
        a.do_step(0.0, 0.1)
    assert any("`human[1].y`" in m and "human[1].present" in m for m in log.errors()), \
        log.messages
    a.fmu.freeInstance()


def test_an_absent_person_with_nan_inputs_is_not_read_and_reports_an_infinite_distance(either):
    # Two people; slot 2 marked absent (human[2].present, element 2 of FMI 3.0's human.present,
    # = false) with NaN inputs for ten periods, then present again: no error, distance[2] = +inf
    # and phi[2] = -inf while absent (docs/fmu.md), and the newcomer's model starts from the prior.
    _, unzipdir = either
    log = CapturingCallbacks()
    a = SafeHri(unzipdir=unzipdir, name="presence", parameters={"humans": 2}, callbacks=log)
    v = {x.name: x for x in a.md.modelVariables}
    present = v[a.person_names("human.present")[-1]]
    assert (present.type, present.causality, present.variability, present.start) == \
        ("Boolean", "input", "discrete", "true")
    if a.version == 2:
        assert "human[32].present" in v and "distance[32]" in v and "human[33].x" not in v
    else:
        assert [d.valueReference for d in present.dimensions] == [v["humans"].valueReference]
    assert a.get_person_field("human.present") == [True, True]
    robot, goal = [-4.0, 0.0, 0.5, 0.0], [6.0, 0.0]

    def person1(k):
        return [1.0, 2.0 - 0.05 * k, 0.0, -0.5, 1.0, -6.0]

    def person2(k):
        return [2.0 + 0.03 * k, -2.0, 0.3, 0.0, 8.0, -2.0]

    nobody = [math.nan, math.inf, math.nan, -math.inf, math.nan, 0.0]
    seen_absent = 0
    for k in range(30):
        absent = 10 <= k < 20
        if k in (10, 20):
            a.set_person_field("human.present", [True, not absent])
        out = a.step_people(robot, goal, [person1(k), nobody if absent else person2(k)])
        d1, d2 = out["distances"]
        phi1, phi2 = a.get_person_field("human.phi")
        e1, e2 = a.get_person_field("prediction_error")
        assert math.isfinite(out["u.x"]) and math.isfinite(out["u.y"]), (k, out)
        assert d1 == pytest.approx(math.dist(robot[:2], person1(k)[:2]), abs=1e-12)
        if absent:
            assert (d2, phi2) == (math.inf, -math.inf), k
            assert out["distance"] == d1 and out["phi"] == phi1
            assert not a.get_person_field("human.present")[1]
            seen_absent += 1
        else:
            assert d2 == pytest.approx(math.dist(robot[:2], person2(k)[:2]), abs=1e-12), k
            assert out["distance"] == min(d1, d2)
        if k == 20:
            assert e2 == 0.0 and e1 > 0.0, "the newcomer starts from the prior"
    assert seen_absent == 10
    assert log.errors() == [], log.messages
    a.close()


def test_an_unknown_goal_is_not_read_and_predicts_as_the_goal_where_the_person_stands(either):
    # human_goal[2].known (element 2 of FMI 3.0's human_goal.known) = false with NaN goal
    # inputs: every step is accepted and equals the run given the person's own position as
    # their goal (docs/fmu.md); a far goal differs.
    _, unzipdir = either
    md = read_model_description(unzipdir)
    v = {x.name: x for x in md.modelVariables}
    log = CapturingCallbacks()
    nominal = {"humans": 2, "config": "[estimator]\ninitial = { scaled = 1.0 }\n"}
    unknown, here, far = (SafeHri(unzipdir=unzipdir, name=n, parameters=nominal, callbacks=log)
                          for n in ("unknown", "here", "far"))
    known = v[unknown.person_names("human_goal.known")[-1]]
    assert (known.type, known.causality, known.variability, known.start) == \
        ("Boolean", "input", "discrete", "true")
    if unknown.version == 2:
        assert "human_goal[32].known" in v and "human_goal[33].known" not in v
        # Appended after every other variable.
        assert min(v[f"human_goal[{i}].known"].valueReference for i in range(1, 33)) == \
            max(x.valueReference for x in md.modelVariables if not x.name.endswith(".known")) + 1
    else:
        assert known.valueReference == max(x.valueReference for x in md.modelVariables)
    unknown.set_person_field("human_goal.known", [True, False])
    assert unknown.get_person_field("human_goal.known") == [True, False]
    assert here.get_person_field("human_goal.known") == [True, True]
    robot, goal = [-4.0, 0.0, 0.5, 0.0], [6.0, 0.0]
    pred = ["human_pred.x", "human_pred.y", "human_pred.vx", "human_pred.vy"]

    def second(agent):
        return [agent.get_person_field(f)[1] for f in pred]

    differs = 0
    for k in range(30):
        p1 = [1.0, 2.0 - 0.05 * k, 0.0, -0.5, 1.0, -6.0]
        p2 = [2.0 - 0.03 * k, -2.0 + 0.04 * k, -0.3, 0.4]
        a = unknown.step_people(robot, goal, [p1, p2 + [math.nan, math.inf]])
        b = here.step_people(robot, goal, [p1, p2 + p2[:2]])
        far.step_people(robot, goal, [p1, p2 + [-9.0, -9.0]])
        assert a == b, k
        assert second(unknown) == second(here), k
        differs += second(unknown) != second(far)
    assert differs > 20, differs
    assert log.errors() == [], log.messages
    for agent in (unknown, here, far):
        agent.close()


def test_declared_parameter_bounds_are_what_the_fmu_accepts(either):
    # Each Real parameter at its declared min and max is accepted; the next double outside is not.
    _, unzipdir = either
    md = read_model_description(unzipdir)
    log = CapturingCallbacks()
    for v in md.modelVariables:
        if v.causality != "parameter" or v.type not in ("Real", "Float64"):
            continue
        for bound, outward in ((v.min, -math.inf), (v.max, math.inf)):
            assert bound is not None, v.name
            a = SafeHri(unzipdir=unzipdir, name="b", callbacks=log,
                        parameters={v.name: float(bound)})
            a.close()
            beyond = math.nextafter(float(bound), outward)
            b = SafeHri(unzipdir=unzipdir, name="b", callbacks=log, initialize=False)
            with pytest.raises(FMICallException):
                b.set({v.name: beyond})
            assert f"parameter `{v.name}`" in log.errors()[-1], log.errors()[-1]
            b.fmu.freeInstance()


def test_step_size_must_divide_dt_and_time_must_match(either):
    _, unzipdir = either
    log = CapturingCallbacks()
    a = SafeHri(unzipdir=unzipdir, name="h", callbacks=log)
    with pytest.raises(FMICallException):
        a.do_step(0.0, 0.03)
    assert any("must divide the control period dt = 0.1" in m for m in log.errors())
    a.reset()
    with pytest.raises(FMICallException):
        a.do_step(1.0, 0.1)
    assert any("does not match the FMU's time" in m for m in log.errors())
    a.fmu.freeInstance()


def nn_run(unzipdir, name, steps=30):
    """The network model's outputs on the scripted scene, from the FMU extracted at unzipdir."""
    log = CapturingCallbacks()
    nn = SafeHri(unzipdir=str(unzipdir), name=name, callbacks=log, parameters={"human_model": 1})
    outs = [nn.step(scene(k)) for k in range(steps)]
    nn.close()
    return outs


def test_neural_network_human_model_runs_from_the_packed_weights(unzipdir, fmu_path, tmp_path):
    import json
    import shutil

    with zipfile.ZipFile(fmu_path) as z:
        packed = z.read("resources/mlp_weights.json")
    # The packed file is the built-in default (assets/mlp_default.json), byte for byte.
    assert packed == (fmu_util.ROOT / "assets" / "mlp_default.json").read_bytes()
    base = nn_run(unzipdir, "nn")
    lin = SafeHri(unzipdir=unzipdir, name="lin")
    lin_outs = [lin.step(scene(k)) for k in range(30)]
    lin.close()
    assert all(math.isfinite(o[n]) for o in base for n in REAL_OUTPUTS)
    # A different model of the person: different predictions of the same scene.
    assert base[-1]["human_pred.x"] != lin_outs[-1]["human_pred.x"]
    # A bound derived from the step: the scripted person moves |(-0.3, -0.5)| dt = 0.058 m per
    # step at constant velocity, which is exactly the hold model's error. The network, trained
    # on people who accelerate towards their goals, starts worse than that on this person and,
    # its last layer adapted over 10 steps, errs by less than half of it.
    step = math.hypot(0.3, 0.5) * 0.1
    errors = [o["prediction_error"] for o in base]
    assert errors[0] == 0.0  # no prediction to compare with yet
    assert errors[1] > step, errors
    assert max(errors[10:]) < step / 2, errors
    # The weights are read from resources/: a copy of the FMU whose file has one bias of the
    # last layer moved by 0.05 predicts otherwise from the first step on ...
    perturbed = tmp_path / "perturbed"
    shutil.copytree(unzipdir, perturbed)
    w = json.loads(packed)
    w["layers"][-1]["bias"][0] += 0.05
    (perturbed / "resources" / "mlp_weights.json").write_text(json.dumps(w))
    moved = nn_run(perturbed, "nn_perturbed")
    assert moved[0]["human_pred.x"] != base[0]["human_pred.x"]
    assert all(m != b for m, b in zip(moved, base))
    # ... while a copy without the file falls back to the same built-in weights: the same
    # outputs as the packed file, bit for bit.
    fallback = tmp_path / "fallback"
    shutil.copytree(unzipdir, fallback)
    (fallback / "resources" / "mlp_weights.json").unlink()
    assert nn_run(fallback, "nn_builtin") == base
    # A malformed file is refused at initialization, naming the file.
    (perturbed / "resources" / "mlp_weights.json").write_text("{")
    log = CapturingCallbacks()
    with pytest.raises(FMICallException):
        SafeHri(unzipdir=str(perturbed), name="nn_bad", callbacks=log,
                parameters={"human_model": 1})
    assert any("mlp_weights.json" in m for m in log.errors()), log.messages
    # The network adapts its whole last layer: other uncertainty types are refused, with a reason.
    log = CapturingCallbacks()
    with pytest.raises(FMICallException):
        SafeHri(unzipdir=unzipdir, name="nn2", callbacks=log,
                parameters={"human_model": 1, "uncertainty": 0})
    assert any("uncertainty" in m for m in log.errors()), log.messages


def test_outputs_are_not_settable_stop_time_and_empty_directional_derivatives(unzipdir):
    md = read_model_description(unzipdir)
    v = {x.name: x for x in md.modelVariables}
    assert (v["u.x"].initial, v["u.x"].start) == ("calculated", None)
    log = CapturingCallbacks()
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier="SafeHri",
                    instanceName="mismatch")
    fmu.instantiate(callbacks=log.struct)
    with pytest.raises(FMICallException):
        fmu.setReal([v["u.x"].valueReference], [7.0])  # before initialization, too
    assert any("output `u.x`" in m and "cannot be set" in m for m in log.errors()), log.messages
    fmu.reset()
    with pytest.raises(FMICallException):
        fmu.setupExperiment(startTime=1.0, stopTime=0.5)
    assert any("stopTime = 0.5 is before startTime = 1" in m for m in log.errors())
    fmu.reset()
    fmu.setupExperiment(startTime=0.0, stopTime=1.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    assert fmu.getReal([v["u.x"].valueReference]) == [0.0]
    assert fmu.getDirectionalDerivative([], [], []) == []
    with pytest.raises(FMICallException):
        fmu.getDirectionalDerivative([v["u.x"].valueReference], [v["robot.x"].valueReference], [1.0])
    fmu.freeInstance()


def fnv1a_128(data):
    """FNV-1a, 128 bits (offset basis and prime of the FNV reference), written here."""
    h = 0x6C62272E07BB014262B821756295C58D
    for byte in data:
        h = ((h ^ byte) * 0x0000000001000000000000000000013B) % (1 << 128)
    return h


def test_guid_is_the_hash_of_the_model_description_and_the_binary_checks_it(unzipdir):
    # The hash, checked against published test vectors first.
    assert fnv1a_128(b"") == 0x6C62272E07BB014262B821756295C58D
    assert fnv1a_128(b"a") == 0xD228CB696F1A8CAF78912B704E4A8964
    # The GUID of modelDescription.xml is the hash of its own text with the GUID and the
    # generation date replaced by placeholders: computed here from the packed file, not by
    # the FMU's code.
    text = (pathlib.Path(unzipdir) / "modelDescription.xml").read_text()
    guid = re.search(r'guid="(\{[0-9a-f-]+\})"', text).group(1)
    date = re.search(r'generationDateAndTime="([^"]*)"', text).group(1)
    blank = text.replace(f'guid="{guid}"', 'guid="@GUID@"', 1).replace(
        f'generationDateAndTime="{date}"', 'generationDateAndTime="@DATE@"', 1)
    h = f"{fnv1a_128(blank.encode()):032x}"
    assert guid == f"{{{h[:8]}-{h[8:12]}-{h[12:16]}-{h[16:20]}-{h[20:]}}}"
    assert read_model_description(unzipdir).guid == guid
    # The binary accepts that GUID and refuses it with one digit changed.
    SafeHri(unzipdir=unzipdir, name="g_ok", guid=guid).close()
    flipped = guid[:-2] + ("0" if guid[-2] != "0" else "1") + "}"
    log = CapturingCallbacks()
    with pytest.raises(Exception, match="instantiate"):
        SafeHri(unzipdir=unzipdir, name="g_flip", callbacks=log, guid=flipped)
    assert any("GUID mismatch" in m for m in log.errors()), log.messages


def test_wrong_guid_is_refused(unzipdir):
    log = CapturingCallbacks()
    with pytest.raises(Exception, match="instantiate"):
        SafeHri(unzipdir=unzipdir, name="g", callbacks=log,
                guid="{00000000-0000-0000-0000-000000000000}")
    assert any("GUID mismatch" in m for m in log.errors()), log.messages


def test_functions_not_provided_behave_as_documented(unzipdir):
    """docs/fmu.md, "Functions not provided": no String variables but `config`; input
    derivatives and output derivatives refused with fmi2Error (fmi2OK for empty lists);
    fmi2CancelStep refused (no step is ever pending); fmi2GetStatus fmi2Discard,
    fmi2LastSuccessfulTime the time, fmi2Terminated false, the other status kinds fmi2Discard."""
    import ctypes

    from fmpy.fmi2 import fmi2Discard, fmi2Error, fmi2OK

    def started(name):
        a = SafeHri(unzipdir=unzipdir, name=name)
        a.step(scene(0))
        a.step(scene(1))
        lib = a.fmu.dll
        for f in ("fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives",
                  "fmi2CancelStep", "fmi2GetStatus", "fmi2GetRealStatus",
                  "fmi2GetIntegerStatus", "fmi2GetBooleanStatus"):
            getattr(lib, f).restype = ctypes.c_int
        return a, lib, a.fmu.component

    one = (ctypes.c_int * 1)(1)
    value = (ctypes.c_double * 1)(1.0)
    nothing_u, nothing_i = (ctypes.c_uint * 1)(), (ctypes.c_int * 1)()
    nothing_d = (ctypes.c_double * 1)()
    a, lib, c = started("np")
    # Empty lists are fine; there is nothing to cancel.
    assert lib.fmi2SetRealInputDerivatives(c, nothing_u, 0, nothing_i, nothing_d) == fmi2OK
    assert lib.fmi2GetRealOutputDerivatives(c, nothing_u, 0, nothing_i, nothing_d) == fmi2OK
    # The status queries.
    status = ctypes.c_int(-1)
    assert lib.fmi2GetStatus(c, 0, ctypes.byref(status)) == fmi2Discard
    real = ctypes.c_double(-1.0)
    assert lib.fmi2GetRealStatus(c, 2, ctypes.byref(real)) == fmi2OK  # fmi2LastSuccessfulTime
    assert real.value == pytest.approx(2 * a.dt, abs=1e-12)
    assert lib.fmi2GetRealStatus(c, 0, ctypes.byref(real)) == fmi2Discard
    integer = ctypes.c_int(-1)
    assert lib.fmi2GetIntegerStatus(c, 0, ctypes.byref(integer)) == fmi2Discard
    flag = ctypes.c_int(7)
    assert lib.fmi2GetBooleanStatus(c, 3, ctypes.byref(flag)) == fmi2OK  # fmi2Terminated
    assert flag.value == 0
    assert a.fmu.getString([]) == []
    # The instance still steps after all of that.
    assert math.isfinite(a.step(scene(2))["u.x"])
    a.close()
    # Each refusal, on an instance of its own (fmi2Error ends an instance's normal life).
    a, lib, c = started("np_in")
    assert lib.fmi2SetRealInputDerivatives(c, (ctypes.c_uint * 1)(a.vr["robot.x"]), 1, one,
                                           value) == fmi2Error
    a.fmu.freeInstance()
    a, lib, c = started("np_out")
    assert lib.fmi2GetRealOutputDerivatives(c, (ctypes.c_uint * 1)(a.vr["u.x"]), 1, one,
                                            value) == fmi2Error
    a.fmu.freeInstance()
    a, lib, c = started("np_cancel")
    assert lib.fmi2CancelStep(c) == fmi2Error
    a.fmu.freeInstance()
    a, lib, c = started("np_str")
    with pytest.raises(FMICallException):
        a.fmu.getString([a.vr["robot.x"]])  # only `config` is a String variable
    a.fmu.freeInstance()


def test_resource_uri_with_spaces_and_logging_categories(tmp_path, fmu_path):
    # An FMU extracted to a path with a space: fmpy passes a percent-encoded file:/// URI.
    d = tmp_path / "with space"
    d.mkdir()
    with zipfile.ZipFile(fmu_path) as z:
        z.extractall(d)
    log = CapturingCallbacks()
    a = SafeHri(unzipdir=str(d), name="r", callbacks=log, logging_on=True)
    a.step(scene(0))
    events = [m for s, c, m in log.messages if c == "logEvents"]
    assert any("with space" in m for m in events), events  # decoded resource path
    assert any("step to t = 0.1" in m for m in events)
    a.fmu.setDebugLogging(False, ["logEvents"])
    n = len(log.messages)
    a.step(scene(1))
    assert len(log.messages) == n
    a.close()
