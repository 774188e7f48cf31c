"""Benchmark: one control period through fmpy (set the 12 state inputs, doStep, get the
outputs) against the same agent step through the Rust API (`safehri bench`), and one period
with a crowd (32 people) through SafeHri.fmu's FMI 2.0 scalars and SafeHri3.fmu's FMI 3.0 arrays.

    python python-demo/bench.py [--steps 5000] [--people 32] [--json]

The scene is closed loop (the robot integrates u, the person walks to goals crossing the
robot's lane, a fresh episode every 100 steps), outside the timed region. Reported: medians of
the whole period and of fmi2DoStep alone (the FMU's own share, the agent step included).
"""

import argparse
import json
import pathlib
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import fmu_util  # noqa: E402
from fmu_util import BOOLEAN_OUTPUTS, REAL_OUTPUTS, STATE_INPUTS, SafeHri  # noqa: E402


def bench_fmu(strategy, steps, unzipdir, episode=100, seed=7):
    rng = np.random.default_rng(seed)
    period, dostep = [], []
    ctrl = None
    for k in range(steps):
        if k % episode == 0:
            if ctrl is not None:
                ctrl.close()
            ctrl = SafeHri(unzipdir=unzipdir, name="bench", parameters={"strategy": strategy})
            fmu = ctrl.fmu
            vin = [ctrl.vr[n] for n in STATE_INPUTS]
            vout = [ctrl.vr[n] for n in REAL_OUTPUTS]
            vbool = [ctrl.vr[n] for n in BOOLEAN_OUTPUTS]
            vint = [ctrl.vr["interventions"]]
            dt = ctrl.dt
            r, rv = rng.uniform(-6, -4, 2), np.zeros(2)
            h, hv = rng.uniform(-1, 1, 2) + [0.0, -4.0], np.zeros(2)
            hg = np.array([rng.uniform(-2, 2), 5.0])
            rg = np.array([6.0, rng.uniform(-1, 1)])
            t = 0.0
            n = 0
        state = [*r, *rv, *h, *hv, *hg, *rg]
        t0 = time.perf_counter_ns()
        fmu.setReal(vin, state)
        t1 = time.perf_counter_ns()
        fmu.doStep(t, dt)
        t2 = time.perf_counter_ns()
        u = fmu.getReal(vout)
        fmu.getBoolean(vbool)
        fmu.getInteger(vint)
        t3 = time.perf_counter_ns()
        period.append(t3 - t0)
        dostep.append(t2 - t1)
        n += 1
        t = n * dt
        # the plant, untimed: double integrator robot, person walking to its goal at ~1.2 m/s
        a = np.array(u[0:2])
        r, rv = r + rv * dt + 0.5 * a * dt**2, rv + a * dt
        v_des = 1.2 * (hg - h) / max(np.linalg.norm(hg - h), 1.0)
        ha = (v_des - hv) / 0.5
        h, hv = h + hv * dt + 0.5 * ha * dt**2, hv + ha * dt
    ctrl.close()
    return float(np.median(period)), float(np.median(dostep))


def bench_crowd(fmu_path, people, steps, seed=7):
    """One control period with `people` person slots: set the robot and every person's six
    inputs, doStep, get u, the flags and every person's distance and prediction. FMI 2.0 sets
    and gets 6 * people scalars by value reference; FMI 3.0 six arrays. Same closed loop as
    above (people walking across, one episode), outside the timed region."""
    from fmpy import extract

    unzipdir = extract(str(fmu_path))
    ctrl = SafeHri(unzipdir=unzipdir, name="crowd", parameters={"humans": people})
    f, version = ctrl.fmu, ctrl.version
    vin_robot = ctrl._robot
    vin_people = ctrl.person_refs(fmu_util.PERSON_FIELDS)
    vout = [ctrl.vr["u.x"], ctrl.vr["u.y"]]
    vbool = [ctrl.vr[n] for n in BOOLEAN_OUTPUTS]
    vper = ctrl.person_refs(["human.distance", "human_pred.x", "human_pred.y"])
    set_real = f.setFloat64 if version == 3 else f.setReal
    get_real = f.getFloat64 if version == 3 else f.getReal
    n_per = 3 * people
    rng = np.random.default_rng(seed)
    r, rv, rg = np.array([-8.0, 0.0]), np.zeros(2), np.array([8.0, 0.0])
    h = np.column_stack([rng.uniform(-6, 6, people), rng.choice([-6.0, 6.0], people)])
    hg = np.column_stack([h[:, 0], -h[:, 1]])
    hv = np.zeros((people, 2))
    dt = ctrl.dt
    period, dostep = [], []
    for k in range(steps):
        rows = np.column_stack([h, hv, hg])
        values = list(rows.T.ravel()) if version == 3 else list(rows.ravel())
        t0 = time.perf_counter_ns()
        set_real(vin_robot, [*r, *rv, *rg])
        set_real(vin_people, values)
        t1 = time.perf_counter_ns()
        f.doStep(k * dt, dt)
        t2 = time.perf_counter_ns()
        u = get_real(vout)
        f.getBoolean(vbool)
        if version == 3:
            get_real(vper, nValues=n_per)
        else:
            get_real(vper)
        t3 = time.perf_counter_ns()
        period.append(t3 - t0)
        dostep.append(t2 - t1)
        a = np.array(u[0:2])
        r, rv = r + rv * dt + 0.5 * a * dt**2, rv + a * dt
        v_des = 1.2 * (hg - h) / np.maximum(np.linalg.norm(hg - h, axis=1), 1.0)[:, None]
        ha = (v_des - hv) / 0.5
        h, hv = h + hv * dt + 0.5 * ha * dt**2, hv + ha * dt
    ctrl.close()
    return {"people": people, "fmpy_period_ns": round(float(np.median(period))),
            "fmpy_dostep_ns": round(float(np.median(dostep)))}


def bench_rust(steps):
    exe = fmu_util.ROOT / "target" / "release" / "safehri"
    if not exe.exists():
        return None
    out = subprocess.run([str(exe), "bench", "--json", "--steps", str(steps)], check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fmu", default=str(fmu_util.FMU_PATH))
    ap.add_argument("--fmu3", default=str(fmu_util.FMU3_PATH))
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--people", type=int, default=32, help="person slots of the crowd rows")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    from fmpy import extract

    unzipdir = extract(args.fmu)
    rust = bench_rust(args.steps)
    rows = {}
    for strategy, name, n in ((0, "risk_neutral", args.steps), (1, "risk_seeking", args.steps // 4),
                              (2, "risk_averse", args.steps // 4)):
        total, step = bench_fmu(strategy, max(n, 100), unzipdir)
        rows[name] = {"fmpy_period_ns": round(total), "fmpy_dostep_ns": round(step),
                      "rust_step_ns": rust["step_ns"][name] if rust else None}
    print(f"{'strategy':<14}{'fmpy period':>14}{'of it doStep':>14}{'Rust step':>12}")
    for name, r in rows.items():
        rs = f"{r['rust_step_ns'] / 1000:.1f} us" if r["rust_step_ns"] is not None else "n/a"
        print(f"{name:<14}{r['fmpy_period_ns'] / 1000:>11.1f} us{r['fmpy_dostep_ns'] / 1000:>11.1f} us"
              f"{rs:>12}")
    crowd = {pathlib.Path(p).name: bench_crowd(p, args.people, max(args.steps // 5, 100))
             for p in (args.fmu, args.fmu3)}
    print(f"{'crowd':<14}{'fmpy period':>14}{'of it doStep':>14}{'people':>8}")
    for name, r in crowd.items():
        print(f"{name:<14}{r['fmpy_period_ns'] / 1000:>11.1f} us{r['fmpy_dostep_ns'] / 1000:>11.1f} us"
              f"{r['people']:>8}")
    rows["crowd"] = crowd
    if args.json:
        print(json.dumps(rows))
    return rows


if __name__ == "__main__":
    main()
