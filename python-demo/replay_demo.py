#!/usr/bin/env python3
"""Replay of a real recording: a robot crosses a scene of recorded pedestrians, guarded by SafeHri.fmu.

Headless. The people are an ETH/UCY recording (default tests/data/eth-ucy/crowds_zara01.txt)
read with the Python package's reader (`safehri.read_recording`, docs/python.md) and fed to
the FMU every control period (dt = 0.1 s) from `states_at(t)`: positions interpolated
between the annotated frames, velocities the slope of the current interval. They are
recorded, so they do not react to the robot: keeping away is the robot's job alone. Nobody
knows where they are going: every slot's goal is marked unknown (`human_goal[i].known` =
false, the goal inputs NaN). The FMU runs with the settings of configs/crowd.toml (through
its `config` String parameter: one estimator learned from everyone, Sigma_H calibrated
online), `humans` = the most people the recording has in view at once (at most 32, the FMU's
slots).

Each person takes the lowest free slot when they come into view and keeps it while in view
(a new `human_id[i]` in the slot restarts its model); an empty slot is
`human[i].present` = false with NaN inputs. The robot, a double integrator whose state is fed
back from the FMU's own control u, crosses the scene at mid-height from 1 m inside the
recording's bounds on one side to 1 m inside on the other. The run ends when the robot is
within 0.5 m of its goal, after 60 s, or after --duration seconds of the recording.

It prints the time to the goal, the closest distance to anyone (at the sample instants), the
steps closer than d_min / 2 while the robot moved faster than 0.05 m/s (a robot standing
still can be walked into by people who do not see it), and the steps the monitor found
infeasible; with --json a JSON summary as the last line; with --plot PATH a PNG of the
robot's and the people's paths.

    python python-demo/replay_demo.py [--fmu PATH] [--file PATH] [--time-scale S]
        [--duration S] [--start S] [--config PATH] [--plot out.png] [--json]
"""

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))

import fmu_util  # noqa: E402

DEFAULT_FILE = REPO / "tests" / "data" / "eth-ucy" / "crowds_zara01.txt"
DEFAULT_CONFIG = REPO / "configs" / "crowd.toml"
FRAME_DT = 0.4  # s between annotated frames: the ETH/UCY benchmark's convention
DT = 0.1  # the control period (configs/crowd.toml's dt)
MAX_SLOTS = 32  # the FMU's person slots (FMU_MAX_HUMANS)
INSET = 1.0  # m: start and goal lie this far inside the recording's bounds
GOAL_TOLERANCE = 0.5  # m
MAX_TIME = 60.0  # s
MOVING = 0.05  # m/s: faster than this the robot is moving


class DemoError(Exception):
    """A problem the user can fix (missing FMU, missing package); printed without a traceback."""


def import_safehri():
    try:
        import safehri
    except ImportError as e:
        raise DemoError(f"the safehri Python package is not installed ({e}): "
                        "pip install ./python (docs/python.md)") from None
    if not hasattr(safehri, "read_recording"):
        raise DemoError("this safehri package has no read_recording: install this tree's "
                        "(pip install ./python)")
    return safehri


class Slots:
    """Person slots: a person keeps their slot while in view; newcomers take the lowest free
    one; more people than slots are left unguarded (and counted)."""

    def __init__(self, n):
        self.n = n
        self.of = {}  # person index -> slot
        self.unguarded = set()

    def assign(self, people):
        """Slots for the people in view; returns (slot -> person, the slots newly taken)."""
        here = set(int(p) for p in people)
        for p in [p for p in self.of if p not in here]:
            del self.of[p]
        taken = set(self.of.values())
        free = [s for s in range(self.n) if s not in taken]
        new = []
        for p in sorted(here - set(self.of)):
            if not free:
                self.unguarded.add(p)
                continue
            s = free.pop(0)
            self.of[p] = s
            new.append(s)
        return {s: p for p, s in self.of.items()}, new


def run(fmu_path=fmu_util.FMU_PATH, file=DEFAULT_FILE, time_scale=1.0, duration=None, start=0.0,
        config=DEFAULT_CONFIG, humans=None, max_time=MAX_TIME):
    """One replay; returns a dict of what happened (see main for the printed summary)."""
    safehri = import_safehri()
    fmu_path = Path(fmu_path)
    if not fmu_path.is_file():
        raise DemoError(f"{fmu_path} is missing: build it with `cargo xtask fmu`")
    rec = safehri.read_recording(str(file), frame_dt=FRAME_DT, time_scale=time_scale)
    (x0, y0), (x1, y1) = rec.bounds
    mid = 0.5 * (y0 + y1)
    start_xy = np.array([x0 + INSET, mid])
    goal_xy = np.array([x1 - INSET, mid])
    n = int(humans or min(MAX_SLOTS, rec.most_at_once))
    text = Path(config).read_text()
    log = fmu_util.CapturingCallbacks()
    fmu = fmu_util.SafeHri(fmu_path, name="replay", parameters={"humans": n, "config": text},
                           callbacks=log)
    vr = fmu.vr
    f = fmu.fmu
    d_min = fmu.get(["d_min"])["d_min"]
    assert abs(fmu.dt - DT) < 1e-12, f"the configuration's dt is {fmu.dt}, the replay's {DT}"
    present_vr = [vr[f"human[{i + 1}].present"] for i in range(n)]
    id_vr = [vr[f"human_id[{i + 1}]"] for i in range(n)]
    # Nobody's goal is known: the flags hold from now on, the goal inputs stay NaN.
    f.setBoolean([vr[f"human_goal[{i + 1}].known"] for i in range(n)], [False] * n)
    slots = Slots(n)
    nobody = [math.nan] * 6
    x = np.concatenate([start_xy, [0.0, 0.0]])
    robot_path, distances, fmu_distances = [x[:2].copy()], [], []
    people_paths = {}
    close_moving, infeasible, steps, reached = 0, 0, 0, None
    out = None
    t = 0.0
    limit = max_time if duration is None else min(max_time, duration)
    while t < limit - 1e-9:
        people, states = rec.states_at(start + t)
        owner, new = slots.assign(people)
        row = {int(p): s for p, s in zip(people, states)}
        for p, s in row.items():
            people_paths.setdefault(p, []).append((t, s[0], s[1]))
        f.setBoolean(present_vr, [s in owner for s in range(n)])
        if new:
            f.setInteger([id_vr[s] for s in new], [owner[s] + 1 for s in new])
        inputs = [list(row[owner[s]]) + [math.nan, math.nan] if s in owner else nobody
                  for s in range(n)]
        out = fmu.step_people(list(x), list(goal_xy), inputs)
        steps += 1
        # Distances at this sample instant: to everyone in view, and the FMU's own (guarded).
        d = min((math.hypot(x[0] - s[0], x[1] - s[1]) for s in states), default=math.inf)
        distances.append(d)
        fmu_distances.append(out["distance"])
        speed = math.hypot(x[2], x[3])
        close_moving += d < 0.5 * d_min and speed > MOVING
        infeasible += bool(out["infeasible"])
        # The robot: a double integrator driven by the FMU's control over [t, t + dt].
        u = np.array([out["u.x"], out["u.y"]])
        x = np.concatenate([x[:2] + DT * x[2:] + 0.5 * DT * DT * u, x[2:] + DT * u])
        t = steps * DT
        robot_path.append(x[:2].copy())
        if np.linalg.norm(x[:2] - goal_xy) < GOAL_TOLERANCE:
            reached = t
            break
    interventions = out["interventions"] if out else 0
    errors = log.errors()
    fmu.close()
    path = np.array(robot_path)
    return {
        "file": Path(file).name,
        "time_scale": time_scale,
        "start": start,
        "slots": n,
        "people": len(people_paths),
        "most_at_once": rec.most_at_once,
        "unguarded": len(slots.unguarded),
        "d_min": d_min,
        "robot_start": start_xy.tolist(),
        "robot_goal": goal_xy.tolist(),
        "steps": steps,
        "time": round(steps * DT, 9),
        "time_to_goal": None if reached is None else round(reached, 9),
        "to_go": float(np.linalg.norm(path[-1] - goal_xy)),
        "moved": float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1))),
        "closest": min(distances, default=math.inf),
        "close_moving": close_moving,
        "infeasible": infeasible,
        "interventions": interventions,
        "distances": distances,
        "fmu_distances": fmu_distances,
        "robot_path": path.tolist(),
        "people_paths": people_paths,
        "errors": errors,
    }


def plot(res, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 7))
    for k, track in enumerate(res["people_paths"].values()):
        track = np.array(track)
        ax.plot(track[:, 1], track[:, 2], color="tab:orange", lw=0.8, alpha=0.7,
                label="people (recorded)" if k == 0 else None)
        ax.plot(track[-1, 1], track[-1, 2], ".", color="tab:orange", ms=4)
    path = np.array(res["robot_path"])
    ax.plot(path[:, 0], path[:, 1], color="tab:blue", lw=2, label="robot")
    ax.plot(*res["robot_start"], "s", color="tab:blue", label="start")
    ax.plot(*res["robot_goal"], "*", color="tab:green", ms=14, label="goal")
    k = int(np.argmin(res["distances"])) if res["distances"] else None
    if k is not None and math.isfinite(res["distances"][k]):
        ax.add_patch(plt.Circle(path[k], res["d_min"], fill=False, ls="--", color="tab:red",
                                label=f"d_min at the closest approach ({res['closest']:.2f} m)"))
    reached = (f"goal in {res['time_to_goal']:.1f} s" if res["time_to_goal"] is not None
               else f"goal not reached in {res['time']:.1f} s")
    ax.set_title(f"{res['file']}: {res['people']} people, {reached}")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def summary(res):
    lines = [
        f"replay of {res['file']} (time scale {res['time_scale']:g}, from t = {res['start']:g} s): "
        f"{res['people']} people, up to {res['most_at_once']} at once, {res['slots']} slots, "
        f"every goal unknown",
        f"robot ({res['robot_start'][0]:.2f}, {res['robot_start'][1]:.2f}) -> "
        f"({res['robot_goal'][0]:.2f}, {res['robot_goal'][1]:.2f}), d_min {res['d_min']:g} m",
        (f"time to goal: {res['time_to_goal']:.1f} s" if res["time_to_goal"] is not None
         else f"time to goal: not reached in {res['time']:.1f} s ({res['to_go']:.2f} m to go)"),
        f"closest distance to anyone: {res['closest']:.2f} m",
        f"steps closer than d_min/2 = {0.5 * res['d_min']:g} m while moving faster than "
        f"{MOVING:g} m/s: {res['close_moving']}",
        f"infeasible steps: {res['infeasible']} of {res['steps']}",
        f"interventions: {res['interventions']}",
    ]
    if res["unguarded"]:
        lines.append(f"people beyond the {res['slots']} slots (not guarded): {res['unguarded']}")
    return "\n".join(lines)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--fmu", default=str(fmu_util.FMU_PATH),
                   help="path of SafeHri.fmu (default: %(default)s)")
    p.add_argument("--file", default=str(DEFAULT_FILE),
                   help="ETH/UCY recording (default: %(default)s)")
    p.add_argument("--time-scale", type=float, default=1.0,
                   help="multiplies every duration of the recording (1.6 for biwi_eth; "
                        "default: %(default)s)")
    p.add_argument("--duration", type=float, default=None,
                   help="seconds of the recording to replay at most (default: until the goal "
                        f"or {MAX_TIME:g} s)")
    p.add_argument("--start", type=float, default=0.0,
                   help="recording time (s) at which the robot starts (default: %(default)s)")
    p.add_argument("--config", default=str(DEFAULT_CONFIG),
                   help="TOML settings passed through the FMU's `config` (default: %(default)s)")
    p.add_argument("--plot", default=None, help="save a PNG of the paths there")
    p.add_argument("--json", action="store_true", help="print a JSON summary as the last line")
    a = p.parse_args(argv)
    try:
        res = run(a.fmu, a.file, a.time_scale, a.duration, a.start, a.config)
    except (DemoError, FileNotFoundError) as e:
        print(f"replay_demo: {e}", file=sys.stderr)
        sys.exit(2)
    print(summary(res))
    if a.plot:
        plot(res, a.plot)
        print(f"plot: {a.plot}")
    if a.json:
        keep = {k: v for k, v in res.items()
                if k not in ("distances", "fmu_distances", "robot_path", "people_paths")}
        print(json.dumps(keep))
    return res


if __name__ == "__main__":
    main()
