#!/usr/bin/env python3
"""SUMO co-simulation: a delivery robot shares a street with SUMO's pedestrians, guarded by SafeHri.fmu (or SafeHri3.fmu).

Headless. The network is generated at run time with netconvert from the plain-XML files in
python-demo/sumo/ (a 40 m x 12 m street whose single lane is shared by pedestrians and the
robot's vehicle class). SUMO's striping pedestrian model moves six pedestrians along its south
side; the robot, a SUMO vehicle moved by this script with moveToXY (keepRoute=2: it may leave
the lane), crosses them to a door south of the street, integrated as a double integrator from
the FMU's safe acceleration. SUMO's step length is the FMU's `dt`. One FMU instance guards the
robot against every pedestrian of the scene at once (`humans` = the number of pedestrians in
the route file): each pedestrian gets a person slot when SUMO inserts it (a new `human_id` in
that slot restarts its model), slots not yet taken are parked far away, and a pedestrian that
has arrived stands where it arrived.

Every strategy runs with the safety monitor on and off; the script prints a table, saves a PNG
of the trajectories and, with --json, prints a JSON summary as its last line.

    python python-demo/sumo_demo.py [--fmu PATH] [--json] [--steps N] [--safety both|on|off]
                                    [--reference feedback|detour]

The robot follows the paper's reference straight at its goal (`--reference feedback`, the FMU's
`config` text `explore.neutral = "feedback"`), so that the monitor's work shows; with
`--reference detour` (the library's default) it goes around the pedestrians by itself.
"""

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
SCENE = HERE / "sumo"
DEFAULT_FMU = REPO / "target" / "fmu" / "SafeHri.fmu"
DEFAULT_PLOT = REPO / "target" / "sumo" / "sumo_demo.png"

STRATEGIES = ["risk_neutral", "risk_seeking", "risk_averse"]  # FMU `strategy` 0, 1, 2

ROBOT_START = (8.0, 4.0)  # on the street, north of the pedestrians
ROBOT_GOAL = (30.0, -9.0)  # a door 3 m south of the street (off the lane)
ROBOT_LENGTH = 0.6  # the vType's length in street.rou.xml
GOAL_TOLERANCE = 0.5  # m: the goal counts as reached within this distance
EDGE = "street"


class DemoError(Exception):
    """A problem the user can fix (missing SUMO, missing FMU); printed without a traceback."""


def import_sumo():
    """Import libsumo and locate netconvert; DemoError with the install command otherwise."""
    hint = (
        "install SUMO's Python packages: pip install -r python-demo/requirements.txt "
        "(eclipse-sumo and libsumo)"
    )
    try:
        import libsumo  # noqa: F401
    except ImportError as e:
        raise DemoError(f"SUMO is not available (cannot import libsumo: {e}); {hint}") from None
    netconvert = None
    try:
        import sumo  # the eclipse-sumo package ships the binaries under sumo.SUMO_HOME/bin

        home = Path(sumo.SUMO_HOME)
        candidate = home / "bin" / "netconvert"
        if candidate.exists():
            netconvert = candidate
    except ImportError:
        home = Path(os.environ["SUMO_HOME"]) if "SUMO_HOME" in os.environ else None
    if netconvert is None:
        found = shutil.which("netconvert")
        if found is None and home is not None and (home / "bin" / "netconvert").exists():
            found = str(home / "bin" / "netconvert")
        if found is None:
            raise DemoError(f"SUMO is not available (netconvert not found); {hint}")
        netconvert = Path(found)
    return libsumo, netconvert, home


def load_fmu(path):
    """Read the FMU's model description and extract it; DemoError naming the build command."""
    path = Path(path)
    if not path.is_file():
        raise DemoError(
            f"FMU not found at {path}; build it with `cargo xtask fmu` (in the repository root), "
            "or pass --fmu PATH"
        )
    try:
        from fmpy import extract, read_model_description
    except ImportError as e:
        raise DemoError(f"fmpy is not available ({e}); pip install -r python-demo/requirements.txt") from None
    md = read_model_description(str(path))
    unzipdir = extract(str(path))
    return md, unzipdir


def build_network(netconvert, home, workdir):
    """Generate the street network from the plain-XML nodes and edges with netconvert."""
    net = Path(workdir) / "street.net.xml"
    env = dict(os.environ)
    if home is not None:
        env["SUMO_HOME"] = str(home)
    cmd = [
        str(netconvert),
        "--node-files", str(SCENE / "street.nod.xml"),
        "--edge-files", str(SCENE / "street.edg.xml"),
        "--no-turnarounds", "true",
        "--output-file", str(net),
        "--no-warnings", "true",
    ]
    r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if r.returncode != 0 or not net.exists():
        raise DemoError(f"netconvert failed ({r.returncode}): {r.stderr.strip()}")
    return net


class FmuAgent:
    """One FMU instance (SafeHri.fmu or SafeHri3.fmu: fmu_util.SafeHri speaks both) guarding
    the robot against `humans` person slots: set the inputs, doStep, read the outputs."""

    def __init__(self, md, unzipdir, strategy, safety, instance_name, humans, params=None):
        sys.path.insert(0, str(HERE))
        import fmu_util

        parameters = {"strategy": STRATEGIES.index(strategy), "humans": humans,
                      "safety_enabled": bool(safety), **(params or {})}
        self.fmu = fmu_util.SafeHri(unzipdir=unzipdir, name=instance_name, parameters=parameters)

    def step(self, dt, robot, people, ids):
        """One control period from this instance's time. `robot`: (x, y, vx, vy, goal x,
        goal y); `people`: per slot (x, y, vx, vy, goal x, goal y); `ids`: per slot the id of
        the person in it. Returns (u.x, u.y, intervention, infeasible, phi, distance)."""
        assert abs(dt - self.fmu.dt) < 1e-12, (dt, self.fmu.dt)
        self.fmu.set_person_field("human_id", ids)
        out = self.fmu.step_people(robot[:4], robot[4:6], people)
        return (out["u.x"], out["u.y"], out["intervention"], out["infeasible"], out["phi"],
                out["distance"])

    def close(self):
        self.fmu.close()


def pedestrians_in_scene():
    """The number of pedestrians of the route file (the FMU's person slots)."""
    import xml.etree.ElementTree as ET

    return len(ET.parse(SCENE / "street.rou.xml").getroot().findall("person"))


def start_value(md, name):
    for v in md.modelVariables:
        if v.name == name:
            return float(v.start)
    raise DemoError(f"the FMU has no variable {name!r}")


def pedestrian_goal(traci, pid, pos):
    """The walking goal: the arrival position of the current walk (SUMO knows it as a lane
    position) at the pedestrian's current lateral offset; otherwise the end of the current edge."""
    edge, arrival = None, None
    try:
        stage = traci.person.getStage(pid, 0)
        if stage.edges:
            edge, arrival = stage.edges[-1], stage.arrivalPos
    except Exception:
        pass
    if edge is None:
        edge = traci.person.getRoadID(pid)
        arrival = traci.lane.getLength(traci.person.getLaneID(pid))
    length = traci.lane.getLength(f"{edge}_0")
    arrival = min(max(arrival, 0.0), length)
    gx, gy = traci.simulation.convert2D(edge, arrival, 0)
    # Lateral offset of the pedestrian from the lane's centre line, carried to the goal.
    lane_pos = min(max(traci.person.getLanePosition(pid), 0.05), length - 0.05)
    cx, cy = traci.simulation.convert2D(edge, lane_pos, 0)
    ax, ay = traci.simulation.convert2D(edge, min(lane_pos + 0.05, length), 0)
    bx, by = traci.simulation.convert2D(edge, max(lane_pos - 0.05, 0.0), 0)
    tx, ty = ax - bx, ay - by
    norm = math.hypot(tx, ty) or 1.0
    nx, ny = -ty / norm, tx / norm  # left normal of the lane direction
    lateral = (pos[0] - cx) * nx + (pos[1] - cy) * ny
    return gx + lateral * nx, gy + lateral * ny


def pedestrian_states(traci):
    """Position and velocity of every pedestrian, the velocity from SUMO's own speed and heading
    (a backward difference of positions would turn the striping model's occasional jumps
    between stripes into velocity spikes of several m/s)."""
    states = {}
    for pid in traci.person.getIDList():
        x, y = traci.person.getPosition(pid)
        speed = traci.person.getSpeed(pid)
        a = math.radians(traci.person.getAngle(pid))  # navigational: 0 north, 90 east
        states[pid] = (x, y, speed * math.sin(a), speed * math.cos(a))
    return states


def parked(slot):
    """Where a person slot that no pedestrian has taken yet stands: far away, at rest."""
    x, y = 1000.0 + 10.0 * slot, 1000.0
    return (x, y, 0.0, 0.0, x, y)


def run_episode(traci, net, md, unzipdir, dt, strategy, safety, max_steps, seed, params=None):
    """One run: one FMU instance guards the robot against every pedestrian. Each pedestrian
    takes a free person slot when SUMO inserts it (a new id in the slot restarts that slot's
    model); a pedestrian that has arrived stands where it arrived. Returns the run's metrics
    and trajectories."""
    args = [
        "sumo", "-n", str(net), "-r", str(SCENE / "street.rou.xml"),
        "--step-length", repr(dt), "--seed", str(seed),
        "--pedestrian.model", "striping",
        "--collision.action", "none",
        "--no-step-log", "true", "--no-warnings", "true",
    ]
    humans = pedestrians_in_scene()
    traci.start(args)
    agent = FmuAgent(md, unzipdir, strategy, safety, f"sumo-{strategy}-{int(safety)}", humans, params)
    try:
        traci.vehicle.add("robot", "robot_route", typeID="robot", depart="now", departPos="8.3")
        px, py = ROBOT_START
        vx, vy = 0.0, 0.0

        def place_robot():
            # The vehicle's position is its front bumper; the robot keeps facing east (angle 90).
            traci.vehicle.moveToXY("robot", EDGE, 0, px + ROBOT_LENGTH / 2, py, angle=90.0, keepRoute=2)

        place_robot()
        traci.simulationStep()  # inserts the robot and the pedestrians that depart at 0

        slot_of = {}  # pedestrian id -> person slot
        slots = [parked(i) for i in range(humans)]
        ids = [0] * humans  # 0: parked
        robot_path = [(px, py)]
        peds = {}
        min_distance = math.inf
        min_at = None
        infeasible_steps = 0
        interventions = 0
        reached_step = None
        for k in range(max_steps):
            states = pedestrian_states(traci)
            for pid, st in states.items():
                peds.setdefault(pid, []).append(st[:2])
                if pid not in slot_of:
                    slot_of[pid] = len(slot_of)
                    ids[slot_of[pid]] = len(slot_of)  # a new id: the slot's model restarts
                slots[slot_of[pid]] = (*st, *pedestrian_goal(traci, pid, st[:2]))
            for pid, slot in slot_of.items():
                if pid not in states:  # arrived: stands where it arrived
                    x, y = slots[slot][:2]
                    slots[slot] = (x, y, 0.0, 0.0, x, y)
            for pid, slot in slot_of.items():
                x, y = slots[slot][:2]
                d = math.hypot(x - px, y - py)
                if d < min_distance:
                    min_distance, min_at = d, ((px, py), (x, y))

            if math.hypot(ROBOT_GOAL[0] - px, ROBOT_GOAL[1] - py) < GOAL_TOLERANCE:
                reached_step = k
                break

            ux, uy, active, infeasible, _phi, _d = agent.step(dt, [px, py, vx, vy, *ROBOT_GOAL], slots, ids)
            interventions += int(active)
            infeasible_steps += int(infeasible)
            # Double integrator over [t, t + dt] with the FMU's acceleration.
            px += vx * dt + 0.5 * ux * dt * dt
            py += vy * dt + 0.5 * uy * dt * dt
            vx += ux * dt
            vy += uy * dt
            place_robot()
            traci.simulationStep()
            robot_path.append((px, py))
        steps = reached_step if reached_step is not None else max_steps
    finally:
        agent.close()
        traci.close()
    return {
        "strategy": strategy,
        "safety": bool(safety),
        "interventions": interventions,
        "min_distance": round(min_distance, 4) if math.isfinite(min_distance) else None,
        "steps": steps,
        "reached_goal": reached_step is not None,
        "time_to_goal": round(reached_step * dt, 3) if reached_step is not None else None,
        "infeasible_steps": infeasible_steps,
        "pedestrians": len(slot_of),
        "robot_path": [[x, y] for x, y in robot_path],
    }, {"robot": robot_path, "peds": peds, "min_at": min_at}


def print_table(d_min, runs, dt):
    print(f"SUMO shared street, {len(runs)} runs, d_min = {d_min:g} m, dt = {dt:g} s")
    header = f"{'strategy':<13} {'safety':<6} {'interventions':>13} {'min distance [m]':>16} {'time to goal [s]':>16} {'infeasible':>10}"
    print(header)
    print("-" * len(header))
    for r in runs:
        ttg = f"{r['time_to_goal']:.1f}" if r["reached_goal"] else f"not in {r['steps'] * dt:.0f}"
        md = f"{r['min_distance']:.2f}" if r["min_distance"] is not None else "-"
        print(
            f"{r['strategy']:<13} {'on' if r['safety'] else 'off':<6} {r['interventions']:>13} "
            f"{md:>16} {ttg:>16} {r['infeasible_steps']:>10}"
        )


def plot(path, d_min, runs, trajectories):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Rectangle

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    safeties = sorted({r["safety"] for r in runs}, reverse=True)
    strategies = [s for s in STRATEGIES if any(r["strategy"] == s for r in runs)]
    fig, axes = plt.subplots(
        len(safeties), len(strategies), figsize=(5.2 * len(strategies), 3.2 * len(safeties)),
        squeeze=False, sharex=True, sharey=True,
    )
    for r, traj in zip(runs, trajectories):
        ax = axes[safeties.index(r["safety"])][strategies.index(r["strategy"])]
        ax.add_patch(Rectangle((0, -6), 40, 12, color="0.93", zorder=0))
        for pid, pts in traj["peds"].items():
            xs, ys = zip(*pts)
            ax.plot(xs, ys, color="tab:orange", lw=0.8, alpha=0.7)
            ax.plot(xs[-1], ys[-1], "o", color="tab:orange", ms=2)
        xs, ys = zip(*traj["robot"])
        ax.plot(xs, ys, color="tab:blue", lw=1.6, label="robot")
        ax.plot(*ROBOT_GOAL, "*", color="tab:green", ms=9)
        if traj["min_at"] is not None:
            (rx, ry), (hx, hy) = traj["min_at"]
            ax.add_patch(Circle((hx, hy), d_min, fill=False, ls="--", color="tab:red", lw=0.8))
            ax.plot([rx, hx], [ry, hy], color="tab:red", lw=1)
        md = r["min_distance"]
        ax.set_title(
            f"{r['strategy']}, safety {'on' if r['safety'] else 'off'}: min d = {md:.2f} m",
            fontsize=9,
        )
        ax.set_aspect("equal")
    # The street and the door, widened to where the robots went (exploring robots may wander off).
    pts = [p for t in trajectories for p in t["robot"]]
    xs, ys = [p[0] for p in pts], [p[1] for p in pts]
    axes[0][0].set_xlim(max(-15, min(-1, min(xs) - 1)), min(55, max(41, max(xs) + 1)))
    axes[0][0].set_ylim(max(-20, min(-10, min(ys) - 1)), min(20, max(7, max(ys) + 1)))
    axes[-1][0].set_xlabel("x [m]")
    axes[-1][0].set_ylabel("y [m]")
    fig.suptitle("Robot (blue) and SUMO pedestrians (orange); red: closest approach and the d_min circle", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def reference_config(reference):
    """The FMU's `config` text selecting `explore.neutral` (fmu_util's one definition)."""
    sys.path.insert(0, str(HERE))
    import fmu_util

    return fmu_util.reference_config(reference)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--fmu", default=str(DEFAULT_FMU), help="path of SafeHri.fmu (FMI 2.0) or SafeHri3.fmu (FMI 3.0) (default: %(default)s)")
    p.add_argument("--json", action="store_true", help="print a JSON summary as the last line")
    p.add_argument("--steps", type=int, default=400, help="maximum steps per run (default: %(default)s)")
    p.add_argument("--safety", choices=["both", "on", "off"], default="both", help="which runs (default: both)")
    p.add_argument("--plot", default=str(DEFAULT_PLOT), help="PNG of the trajectories (default: %(default)s)")
    p.add_argument("--no-plot", action="store_true", help="do not save the PNG")
    p.add_argument("--seed", type=int, default=0, help="SUMO's random seed (default: %(default)s)")
    p.add_argument("--reference", choices=["feedback", "detour"], default="feedback",
                   help="explore.neutral: the paper's straight reference or the default detour (default: %(default)s)")
    a = p.parse_args(argv)

    try:
        traci, netconvert, home = import_sumo()
        md, unzipdir = load_fmu(a.fmu)
    except DemoError as e:
        print(f"sumo_demo: error: {e}", file=sys.stderr)
        return 2

    workdir = tempfile.mkdtemp(prefix="safehri-sumo-")
    try:
        dt = start_value(md, "dt")
        d_min = start_value(md, "d_min")
        net = build_network(netconvert, home, workdir)
        safeties = {"both": [True, False], "on": [True], "off": [False]}[a.safety]
        runs, trajectories = [], []
        for safety in safeties:
            for strategy in STRATEGIES:
                run, traj = run_episode(traci, net, md, unzipdir, dt, strategy, safety, a.steps, a.seed,
                                        {"config": reference_config(a.reference)})
                runs.append(run)
                trajectories.append(traj)
        print_table(d_min, runs, dt)
        if not a.no_plot:
            print(f"trajectories: {plot(a.plot, d_min, runs, trajectories)}")
        if a.json:
            print(json.dumps({
                "d_min": d_min, "dt": dt, "fmu_instances": 1, "reference": a.reference,
                "pedestrians": max(r["pedestrians"] for r in runs), "runs": runs,
            }))
    except DemoError as e:
        print(f"sumo_demo: error: {e}", file=sys.stderr)
        return 2
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
        shutil.rmtree(unzipdir, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
