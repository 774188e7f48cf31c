"""SafeHri3.fmu (FMI 3.0 Co-Simulation) through fmpy's FMI 3 API, beside SafeHri.fmu (FMI 2.0):
fmpy validates it, simulates it, and both FMUs give the same robot trajectory for the same
scene; FMU states round-trip bit-exactly; each binary carries its own SONAME and exports
only its standard's functions."""

import json
import math
import pathlib
import re
import shutil
import subprocess
import sys
import zipfile

import numpy as np

import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

import fmu_util

FMU3_PATH = fmu_util.FMU_PATH.with_name("SafeHri3.fmu")
PEOPLE = 3
DT = 0.1


@pytest.fixture(scope="module")
def fmu3():
    assert FMU3_PATH.is_file(), f"{FMU3_PATH} is missing: build it with `cargo xtask fmu`"
    md = read_model_description(str(FMU3_PATH))
    return md, extract(str(FMU3_PATH))


@pytest.fixture(scope="module")
def fmu2():
    md = read_model_description(str(fmu_util.FMU_PATH))
    return md, extract(str(fmu_util.FMU_PATH))


def vrs(md):
    return {v.name: v.valueReference for v in md.modelVariables}


def person(k, p):
    """Person slot p (0-based) at step k: walking across the robot's path."""
    t = k * DT
    return (1.0 + p, 4.0 - 0.8 * t + 0.5 * p, 0.0, -0.8)


def run_fmi3(fmu3, steps, name="a", state_at=None):
    md, unz = fmu3
    vr = vrs(md)
    s = FMU3Slave(guid=md.guid, unzipDirectory=unz, modelIdentifier="SafeHri3", instanceName=name)
    s.instantiate()
    s.setUInt64([vr["humans"]], [PEOPLE])
    s.enterInitializationMode(startTime=0.0)
    s.exitInitializationMode()
    out, saved = [], None
    for k in range(steps):
        if state_at == k:
            saved = s.serializeFMUState(s.getFMUState())
        people = [person(k, p) for p in range(PEOPLE)]
        for i, axis in enumerate(["human.x", "human.y", "human.vx", "human.vy"]):
            s.setFloat64([vr[axis]], [q[i] for q in people])
        s.doStep(k * DT, DT)
        u = s.getFloat64([vr["u.x"], vr["u.y"]])
        d = s.getFloat64([vr["human.distance"]], nValues=PEOPLE)
        out.append((u[0], u[1], *d))
    return s, out, saved


def run_fmi2(fmu2, steps):
    md, unz = fmu2
    vr = vrs(md)
    s = FMU2Slave(guid=md.guid, unzipDirectory=unz, modelIdentifier="SafeHri", instanceName="b")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.setInteger([vr["humans"]], [PEOPLE])
    s.enterInitializationMode()
    s.exitInitializationMode()
    out = []
    for k in range(steps):
        for p in range(PEOPLE):
            q = person(k, p)
            names = [f"human[{p + 1}].{a}" for a in ("x", "y", "vx", "vy")]
            s.setReal([vr[n] for n in names], list(q))
        s.doStep(k * DT, DT)
        u = s.getReal([vr["u.x"], vr["u.y"]])
        d = s.getReal([vr[f"distance[{p + 1}]"] for p in range(PEOPLE)])
        out.append((u[0], u[1], *d))
    s.terminate()
    s.freeInstance()
    return out


def test_fmpy_validates_safehri3_and_its_arrays_have_the_humans_dimension(fmu3):
    assert validate_fmu(str(FMU3_PATH)) == []
    md, _ = fmu3
    assert md.fmiVersion == "3.0" and md.coSimulation.modelIdentifier == "SafeHri3"
    by_name = {v.name: v for v in md.modelVariables}
    humans = by_name["humans"]
    assert humans.causality == "structuralParameter" and humans.type == "UInt64"
    for name in ["human.x", "human_goal.y", "human.present", "human_pred.vx", "human.distance"]:
        dims = by_name[name].dimensions
        assert len(dims) == 1 and dims[0].valueReference == humans.valueReference, name
    assert not by_name["u.x"].dimensions and "safety_active" not in by_name
    # Units through declared types, the same as FMI 2.0's for every scalar both have (and an
    # array's as its elements').
    two = {v.name: v for v in read_model_description(str(fmu_util.FMU_PATH)).modelVariables}
    compared = 0
    for name, v in by_name.items():
        element = name if name in two else f"{name.replace('human.', '')}[1]"
        element = element if element in two else name.replace(".", "[1].", 1)
        if element in two:
            unit = v.declaredType.unit if v.declaredType else None
            assert unit == two[element].unit, (name, unit, two[element].unit)
            compared += 1
    assert compared > 50 and by_name["u.x"].declaredType.unit == "m/s2"


def test_plain_simulate_fmu_runs_safehri3(fmu3):
    result = simulate_fmu(str(FMU3_PATH), stop_time=2.0, output=["u.x", "u.y", "phi"])
    assert len(result) > 10
    assert all(math.isfinite(x) for x in result["u.x"])


def test_fmi2_and_fmi3_give_the_same_robot_trajectory(fmu2, fmu3):
    s, three, _ = run_fmi3(fmu3, 40)
    s.terminate()
    s.freeInstance()
    two = run_fmi2(fmu2, 40)
    assert len(two) == len(three) == 40
    worst = max(abs(a - b) for r2, r3 in zip(two, three) for a, b in zip(r2, r3))
    assert worst <= 1e-12, worst
    assert any(abs(r[0]) > 1e-6 for r in two), "the robot moved"


def test_fmu_state_round_trips_bit_exactly_through_the_fmi3_api(fmu3):
    a, reference, blob = run_fmi3(fmu3, 30, name="a", state_at=10)
    assert bytes(blob[:4]) == b"SHFM"
    md, unz = fmu3
    vr = vrs(md)
    b = FMU3Slave(guid=md.guid, unzipDirectory=unz, modelIdentifier="SafeHri3", instanceName="c")
    b.instantiate()
    state = b.deserializeFMUState(blob)
    b.setFMUState(state)
    assert b.getUInt64([vr["humans"]]) == [PEOPLE]
    for k in range(10, 30):
        people = [person(k, p) for p in range(PEOPLE)]
        for i, axis in enumerate(["human.x", "human.y", "human.vx", "human.vy"]):
            b.setFloat64([vr[axis]], [q[i] for q in people])
        b.doStep(k * DT, DT)
        u = b.getFloat64([vr["u.x"], vr["u.y"]])
        d = b.getFloat64([vr["human.distance"]], nValues=PEOPLE)
        assert (u[0], u[1], *d) == reference[k], k
    b.freeFMUState(state)
    for s in (a, b):
        s.terminate()
        s.freeInstance()


def test_wrong_counts_event_mode_and_missing_features_are_refused_not_aborted(fmu3):
    md, unz = fmu3
    vr = vrs(md)
    s = FMU3Slave(guid=md.guid, unzipDirectory=unz, modelIdentifier="SafeHri3", instanceName="e")
    with pytest.raises(Exception):
        s.instantiate(eventModeUsed=True)
    s = FMU3Slave(guid=md.guid, unzipDirectory=unz, modelIdentifier="SafeHri3", instanceName="f")
    s.instantiate()
    s.enterInitializationMode(startTime=0.0)
    s.exitInitializationMode()
    # humans = 1: `human.x` holds one value; asking for three is an error, not a crash.
    with pytest.raises(Exception):
        s.getFloat64([vr["human.x"]], nValues=3)
    s.reset()
    with pytest.raises(Exception):
        s.enterEventMode()
    s.reset()
    s.enterInitializationMode(startTime=0.0)
    s.exitInitializationMode()
    s.doStep(0.0, DT)
    s.terminate()
    s.freeInstance()


def dynamic_section(binary):
    return subprocess.run(["readelf", "-d", str(binary)], capture_output=True, text=True,
                          check=True).stdout


def exported(binary):
    out = subprocess.run(["nm", "-D", "--defined-only", str(binary)], capture_output=True,
                         text=True, check=True).stdout
    return {line.split()[-1] for line in out.splitlines() if " T " in line}


@pytest.mark.skipif(shutil.which("readelf") is None, reason="needs binutils")
def test_each_binary_has_its_own_soname_and_exports_only_its_standard(fmu2, fmu3):
    binaries = {
        "SafeHri.so": pathlib.Path(fmu2[1]) / "binaries" / "linux64" / "SafeHri.so",
        "SafeHri3.so": pathlib.Path(fmu3[1]) / "binaries" / "x86_64-linux" / "SafeHri3.so",
    }
    for soname, binary in binaries.items():
        dynamic = dynamic_section(binary)
        # Its own SONAME or none (the zig linker of the portable build writes none); never
        # the C library's.
        names = [line for line in dynamic.splitlines() if "(SONAME)" in line]
        assert all(f"[{soname}]" in line for line in names), names
        assert "libsafehri" not in dynamic, dynamic
    two, three = exported(binaries["SafeHri.so"]), exported(binaries["SafeHri3.so"])
    assert two and all(f.startswith("fmi2") for f in two), sorted(two)
    assert len(three) == 75 and all(f.startswith("fmi3") for f in three), sorted(three)


# The demos with either FMU (`--fmu PATH`): fmu_util.SafeHri speaks FMI 2.0 and FMI 3.0, so the
# same scene through SafeHri.fmu and SafeHri3.fmu gives the same robot (within 1e-12).

def worst_difference(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, (a.shape, b.shape)
    return float(np.max(np.abs(a - b))) if a.size else 0.0


def test_mujoco_demo_drives_the_same_robot_through_either_fmu(fmu2, fmu3):
    import mujoco_demo

    runs = {}
    for name, (path, (_, unz)) in {"2": (fmu_util.FMU_PATH, fmu2), "3": (FMU3_PATH, fmu3)}.items():
        runs[name] = mujoco_demo.run(0, True, steps=150, seed=1, fmu_path=path, unzipdir=unz)
    two, three = runs["2"], runs["3"]
    assert (two["fmu"], three["fmu"]) == ("SafeHri.fmu", "SafeHri3.fmu")
    assert worst_difference(two["robot"], three["robot"]) <= 1e-12
    assert worst_difference(two["distances"], three["distances"]) <= 1e-12
    assert (two["active"] == three["active"]).all()
    assert two["interventions"] == three["interventions"] > 0  # the monitor acted in both
    assert np.ptp(two["robot"][:, 0]) > 2.0  # and the robot really travelled


def test_fmpy_demo_gives_the_same_signals_through_either_fmu(tmp_path):
    import fmpy_demo

    _, two = fmpy_demo.main(["--out", str(tmp_path / "2.png"), "--fmu", str(fmu_util.FMU_PATH)])
    _, three = fmpy_demo.main(["--out", str(tmp_path / "3.png"), "--fmu", str(FMU3_PATH)])
    assert len(two) == len(three) == 121
    for name in fmpy_demo.OUTPUTS:
        # An FMI 3.0 array (`human_pred.x`, dimension humans = 1) is a column of one.
        column = np.reshape(three[name], np.shape(two[name]))
        assert worst_difference(two[name], column) <= 1e-12, name
    assert two["intervention"].astype(bool).any()


def run_sumo(fmu_path):
    demo = pathlib.Path(__file__).resolve().parents[1] / "sumo_demo.py"
    r = subprocess.run([sys.executable, str(demo), "--fmu", str(fmu_path), "--json", "--steps",
                        "200", "--no-plot"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_sumo_demo_moves_the_same_robot_through_either_fmu():
    two, three = run_sumo(fmu_util.FMU_PATH), run_sumo(FMU3_PATH)
    assert len(two["runs"]) == len(three["runs"]) == 6
    for a, b in zip(two["runs"], three["runs"]):
        assert (a["strategy"], a["safety"]) == (b["strategy"], b["safety"])
        assert worst_difference(a["robot_path"], b["robot_path"]) <= 1e-12, a["strategy"]
        assert (a["interventions"], a["infeasible_steps"]) == (b["interventions"], b["infeasible_steps"])
    assert any(r["interventions"] > 0 for r in two["runs"] if r["safety"])


# fmu-manipulation-toolbox's checker (fmutool -check): the FMI schemas and its semantic checks.

def fmutool_check(path):
    fmutool = pathlib.Path(sys.executable).with_name("fmutool")
    r = subprocess.run([str(fmutool), "-input", str(path), "-check"], capture_output=True,
                       text=True, timeout=120)
    return r.returncode, r.stdout + r.stderr


@pytest.mark.parametrize("path, standard", [(fmu_util.FMU_PATH, "FMI-2.0"), (FMU3_PATH, "FMI-3.0")])
def test_fmu_manipulation_toolbox_check_passes(path, standard):
    rc, out = fmutool_check(path)
    assert rc == 0, out
    assert f"compliant with {standard}" in out and "ERROR" not in out, out


def test_fmu_manipulation_toolbox_check_fails_an_fmu_without_its_token(tmp_path):
    # The twin: the same FMU with the instantiation token removed does not pass.
    broken = tmp_path / "broken.fmu"
    with zipfile.ZipFile(FMU3_PATH) as src, zipfile.ZipFile(broken, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = re.sub(rb'instantiationToken="[^"]*"', b"", data)
            dst.writestr(item, data)
    rc, out = fmutool_check(broken)
    assert rc != 0 and "instantiationToken" in out, out


# rust-fmi's fmi-sim (a second, independent FMI 3.0 master, in Rust): it co-simulates
# SafeHri3.fmu (and SafeHri.fmu) and gets the same outputs as fmpy. scripts/test.d/30-fmu.sh
# installs it (cargo install fmi-sim, cached) and names it in SAFEHRI_FMI_SIM.

def fmi_sim():
    import os

    found = os.environ.get("SAFEHRI_FMI_SIM") or shutil.which("fmi-sim")
    cached = pathlib.Path.home() / ".cache" / "safehri-tools" / "bin" / "fmi-sim"
    if not found and cached.is_file():
        found = str(cached)
    if not found:
        pytest.fail("fmi-sim is missing: scripts/test.d/30-fmu.sh installs it "
                    "(cargo install fmi-sim --version 0.7.0 --locked)")
    return found


def read_csv(path):
    import csv

    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    assert rows, path
    return rows


@pytest.mark.parametrize("path", [fmu_util.FMU_PATH, FMU3_PATH], ids=["fmi2", "fmi3"])
def test_rust_fmi_sim_co_simulates_the_fmu_as_fmpy_does(path, tmp_path):
    out = tmp_path / "fmi-sim.csv"
    r = subprocess.run([fmi_sim(), "--model", str(path), "-o", str(out), "co-simulation",
                        "--step", str(DT), "-f", "3.0", "-n", "0"],
                       capture_output=True, text=True, timeout=120, env={"RUST_BACKTRACE": "0"})
    assert r.returncode == 0, r.stderr[-3000:]
    rows = read_csv(out)
    assert len(rows) == 31 and float(rows[-1]["time"]) == pytest.approx(3.0)
    names = ["u.x", "u.y", "phi", "distance"]
    ref = simulate_fmu(str(path), stop_time=3.0, output_interval=DT, output=names)
    assert len(ref) == len(rows)
    moved = False
    for k, row in enumerate(rows):
        assert float(row["time"]) == pytest.approx(ref["time"][k], abs=1e-9)
        for name in names:
            assert float(row[name]) == pytest.approx(float(ref[name][k]), rel=1e-12, abs=1e-12), \
                (k, name)
        moved |= abs(float(row["u.x"])) > 1e-6
    assert moved, "the robot was commanded"


def test_the_fmi3_binary_needs_glibc_2_17_at_most(fmu3):
    # Linked by zig (cargo-zigbuild's zig cc) for glibc 2.17, as SafeHri.fmu's.
    so = pathlib.Path(fmu3[1]) / "binaries" / "x86_64-linux" / "SafeHri3.so"
    out = subprocess.run(["objdump", "-T", str(so)], check=True, capture_output=True,
                         text=True).stdout
    versions = {tuple(int(p) for p in v.split(".")) for v in re.findall(r"GLIBC_([0-9.]+)", out)}
    assert versions, "the binary links glibc"
    assert max(versions) <= (2, 17), sorted(versions)
