"""MuJoCo demo: a planar robot and several people (3 by default), all actuated bodies in an
MJCF scene. The people walk between goals that cross the robot's path (a potential field:
attraction to the goal, mild repulsion from the robot, walking-speed limit); the robot is
driven by one SafeHri.fmu instance guarding it against every person (`humans` = the number of
people), through fmpy (FMU2Slave; with `--fmu target/fmu/SafeHri3.fmu`, FMI 3.0's FMU3Slave and
the same robot trajectory), called once per control period dt with the states at t, its
output u (acceleration) applied as a force over [t, t+dt] while MuJoCo steps. With
`--backend native` the same agent is the Python package instead (`import safehri`, numpy in
and out, no FMU): the same numbers, without FMI.

Prints, for each strategy with safety on and off, the interventions, the minimum distance to
any person (over every physics step) and the goals reached, and saves a trajectory plot.

    python python-demo/mujoco_demo.py [--steps 400] [--people 3] [--out results/mujoco_demo.png] [--fmu PATH]
                                      [--backend fmu|native] [--reference feedback|detour]

The robot follows the paper's reference straight at its goal (`--reference feedback`, the
FMU's `config` text `explore.neutral = "feedback"`), so that the monitor's work shows; with
`--reference detour` (the library's default) it goes around the people by itself.
"""

import argparse
import math
import pathlib
import sys

import mujoco
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import fmu_util  # noqa: E402
from fmu_util import STRATEGIES, SafeHri  # noqa: E402

PERSON_BODY = """
    <body name="person{i}" pos="0 0 0.9">
      <joint name="person{i}_x" type="slide" axis="1 0 0"/>
      <joint name="person{i}_y" type="slide" axis="0 1 0"/>
      <geom type="capsule" size="0.25 0.6" mass="70" rgba=".9 .4 .2 1"/>
    </body>"""
PERSON_MOTORS = """
    <motor name="person{i}_fx" joint="person{i}_x"/>
    <motor name="person{i}_fy" joint="person{i}_y"/>"""


def mjcf(people):
    """The scene: the robot and `people` people, each with two slide joints and two motors."""
    bodies = "".join(PERSON_BODY.format(i=i) for i in range(people))
    motors = "".join(PERSON_MOTORS.format(i=i) for i in range(people))
    return f"""
<mujoco model="safehri_scene">
  <option timestep="0.005"/>
  <default><geom contype="0" conaffinity="0"/></default>
  <worldbody>
    <light pos="0 0 10"/>
    <geom name="floor" type="plane" size="12 12 0.1" rgba=".9 .9 .9 1"/>
    <body name="robot" pos="0 0 0.3">
      <joint name="robot_x" type="slide" axis="1 0 0"/>
      <joint name="robot_y" type="slide" axis="0 1 0"/>
      <geom type="cylinder" size="0.3 0.3" mass="20" rgba=".2 .4 .9 1"/>
    </body>{bodies}
  </worldbody>
  <actuator>
    <motor name="robot_fx" joint="robot_x"/>
    <motor name="robot_fy" joint="robot_y"/>{motors}
  </actuator>
</mujoco>
"""


ROBOT_GOALS = [(5.0, 0.0), (-5.0, 0.0)]
PERSON_SPEED = 1.3  # m/s, walking
PERSON_TAU = 0.5  # s, velocity tracking time constant
PERSON_REPULSION = 0.5  # m^2/s, how much the person steers away from the robot


def person_acceleration(p, v, goal, robot):
    """Potential field: desired velocity toward the goal plus repulsion from the robot."""
    to_goal = goal - p
    v_des = PERSON_SPEED * to_goal / max(np.linalg.norm(to_goal), 1.0)
    away = p - robot
    d = max(np.linalg.norm(away), 0.3)
    v_des = v_des + PERSON_REPULSION * away / d**2
    speed = np.linalg.norm(v_des)
    if speed > PERSON_SPEED:
        v_des *= PERSON_SPEED / speed
    a = (v_des - v) / PERSON_TAU
    norm = np.linalg.norm(a)
    return a if norm <= 3.0 else a * 3.0 / norm


def person_goal(rng, k, i=0):
    """Goals alternate above and below the robot's lane, so each person keeps crossing it
    (person i a little further along the lane)."""
    side = 1.0 if (k + i) % 2 == 0 else -1.0
    return np.array([rng.uniform(-3.0, 3.0) + 2.5 * i, side * rng.uniform(4.0, 6.0)])


# Where the people start: below and above the robot's lane.
PERSON_STARTS = [(0.5, -5.0), (3.0, 5.0), (-2.5, -4.0), (5.5, -5.5), (-4.5, 5.0), (1.5, 6.0),
                 (-1.0, -6.0), (4.0, 4.5)]


class NativeController:
    """The Python package (`safehri.Agent`) behind the calls the demo makes on fmu_util.SafeHri:
    `dt`, `get(["d_min"])`, `step_people` (same output keys) and `close`."""

    def __init__(self, parameters):
        import safehri

        self.agent = safehri.Agent({
            "seed": int(parameters["seed"]), "humans": int(parameters["humans"]),
            "explore": {"strategy": STRATEGIES[parameters["strategy"]],
                        "neutral": parameters["reference"]},
            "safety": {"enabled": bool(parameters["safety_enabled"])},
        })
        config = self.agent.config
        self.dt = config["dt"]
        self.d_min = config["safety"]["d_min"]

    def get(self, names):
        assert list(names) == ["d_min"], names
        return {"d_min": self.d_min}

    def step_people(self, robot, robot_goal, people):
        slots = np.asarray(people, dtype=float)
        out = self.agent.step(robot=np.asarray(robot, dtype=float), robot_goal=robot_goal,
                              humans=slots[:, :4], human_goals=slots[:, 4:])
        u = out.u
        # The FMU's names for the same channels.
        return {"u.x": u[0], "u.y": u[1], "intervention": out.intervention,
                "interventions": out.interventions, "distances": list(out.per_person("distance"))}

    def close(self):
        pass


BACKENDS = ("fmu", "native")


def run(strategy=0, safety=True, steps=400, seed=1, fmu_path=fmu_util.FMU_PATH, unzipdir=None,
        people=3, guarded=None, backend="fmu", reference="feedback"):
    """One episode; returns trajectories, the agent's interventions and the minimum distance to
    any person. `guarded` (default: all) is how many of the people the agent is told about;
    `backend` is "fmu" (SafeHri.fmu through fmpy) or "native" (the safehri Python package)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    guarded = people if guarded is None else guarded
    model = mujoco.MjModel.from_xml_string(mjcf(people))
    data = mujoco.MjData(model)
    names = ["robot_x", "robot_y"] + [f"person{i}_{a}" for i in range(people) for a in "xy"]
    j = {n: model.joint(n).qposadr[0] for n in names}
    dv = {n: model.joint(n).dofadr[0] for n in j}
    m_robot = model.body("robot").subtreemass[0]
    m_person = model.body("person0").subtreemass[0]
    rng = np.random.default_rng(seed)
    data.qpos[j["robot_x"]], data.qpos[j["robot_y"]] = -5.0, 0.0
    for i in range(people):
        data.qpos[j[f"person{i}_x"]], data.qpos[j[f"person{i}_y"]] = PERSON_STARTS[i]
    mujoco.mj_forward(model, data)

    parameters = {"strategy": strategy, "safety_enabled": safety, "seed": seed, "humans": guarded}
    if backend == "native":
        ctrl = NativeController({**parameters, "reference": reference})
    else:
        config = fmu_util.reference_config(reference)
        ctrl = SafeHri(fmu_path, name=f"mujoco-{strategy}-{int(safety)}", unzipdir=unzipdir,
                       parameters={"config": config, **parameters})
    d_min = ctrl.get(["d_min"])["d_min"]
    substeps = int(round(ctrl.dt / model.opt.timestep))
    assert abs(substeps * model.opt.timestep - ctrl.dt) < 1e-9, "dt must be a multiple of the timestep"

    def pos(name):
        return np.array([data.qpos[j[f"{name}_x"]], data.qpos[j[f"{name}_y"]]])

    def vel(name):
        return np.array([data.qvel[dv[f"{name}_x"]], data.qvel[dv[f"{name}_y"]]])

    robot_goal_k = 1
    goal_k = list(range(people))
    hgoals = [person_goal(rng, goal_k[i], i) for i in range(people)]
    rgoal = np.array(ROBOT_GOALS[0])
    traj_r, traj_h, distances, flags = [], [], [], []
    out = {"interventions": 0}
    for _ in range(steps):
        r, rv = pos("robot"), vel("robot")
        hs = [pos(f"person{i}") for i in range(people)]
        for i in range(people):
            if np.linalg.norm(hs[i] - hgoals[i]) < 0.5:
                goal_k[i] += 1
                hgoals[i] = person_goal(rng, goal_k[i], i)
        if np.linalg.norm(r - rgoal) < 0.5:
            rgoal = np.array(ROBOT_GOALS[robot_goal_k % 2])
            robot_goal_k += 1
        slots = [(*hs[i], *vel(f"person{i}"), *hgoals[i]) for i in range(people)]
        out = ctrl.step_people([*r, *rv], rgoal, slots[:guarded])
        data.ctrl[0] = m_robot * out["u.x"]
        data.ctrl[1] = m_robot * out["u.y"]
        flags.append(out["intervention"])
        for _ in range(substeps):
            rr = pos("robot")
            for i in range(people):
                a = person_acceleration(pos(f"person{i}"), vel(f"person{i}"), hgoals[i], rr)
                data.ctrl[2 + 2 * i], data.ctrl[3 + 2 * i] = m_person * a[0], m_person * a[1]
            mujoco.mj_step(model, data)
            distances.append(min(math.dist(rr, pos(f"person{i}")) for i in range(people)))
        traj_r.append(r)
        traj_h.append(hs)
    ctrl.close()
    return {
        "strategy": STRATEGIES[strategy], "safety": safety, "d_min": d_min, "people": people,
        "backend": backend, "fmu": pathlib.Path(fmu_path).name,
        "interventions": out["interventions"], "min_distance": min(distances),
        "goals_reached": robot_goal_k - 1,
        "robot": np.array(traj_r), "person": np.array(traj_h),
        "active": np.array(flags, dtype=bool),
        "distances": np.array(distances),
    }


def plot(results, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(13, 8))
    for ax, res in zip(axes.T.flat, results):
        r, h = res["robot"], res["person"]
        for i in range(h.shape[1]):
            ax.plot(h[:, i, 0], h[:, i, 1], color="tab:orange", lw=1,
                    label="people" if i == 0 else None)
            ax.scatter(*h[0, i], marker="s", color="tab:orange")
        ax.plot(r[:, 0], r[:, 1], color="tab:blue", lw=1, label="robot")
        act = res["active"]
        ax.scatter(r[act, 0], r[act, 1], s=8, color="tab:red", label="monitor acted", zorder=3)
        ax.set_title(f"{res['strategy']}, safety {'on' if res['safety'] else 'off'}\n"
                     f"interventions {res['interventions']}, min distance {res['min_distance']:.2f} m",
                     fontsize=9)
        ax.scatter(*r[0], marker="s", color="tab:blue")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8, loc="upper left")
    driver = results[0]["fmu"] if results[0]["backend"] == "fmu" else "safehri (Python package)"
    fig.suptitle(f"{driver} driving a MuJoCo robot around {results[0]['people']} walking people "
                 f"(d_min = {results[0]['d_min']} m)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fmu", default=str(fmu_util.FMU_PATH),
                    help="SafeHri.fmu (FMI 2.0) or SafeHri3.fmu (FMI 3.0) (default: %(default)s)")
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--people", type=int, default=3, help="people in the scene (1 to 32, the FMU's slots)")
    ap.add_argument("--out", default=str(fmu_util.ROOT / "results" / "mujoco_demo.png"),
                    help="trajectory plot (default: %(default)s)")
    ap.add_argument("--backend", choices=BACKENDS, default="fmu",
                    help="fmu: SafeHri.fmu through fmpy; native: the safehri Python package")
    ap.add_argument("--reference", choices=fmu_util.REFERENCES, default="feedback",
                    help="explore.neutral: the paper's straight reference or the default detour (default: %(default)s)")
    args = ap.parse_args(argv)
    unzipdir = None
    if args.backend == "fmu":
        from fmpy import extract

        unzipdir = extract(args.fmu)
    results = []
    print(f"{'strategy':<14}{'safety':<8}{'interventions':>14}{'min distance [m]':>18}{'goals':>7}")
    for strategy in (0, 1, 2):
        for safety in (True, False):
            res = run(strategy, safety, args.steps, args.seed, args.fmu, unzipdir, args.people,
                      backend=args.backend, reference=args.reference)
            results.append(res)
            print(f"{res['strategy']:<14}{'on' if safety else 'off':<8}"
                  f"{res['interventions']:>14}{res['min_distance']:>18.3f}{res['goals_reached']:>7}")
    pathlib.Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    plot(results, args.out)
    print(f"backend {args.backend}; reference {args.reference}; d_min = {results[0]['d_min']} m; "
          f"trajectory plot: {args.out}")
    return results


if __name__ == "__main__":
    main()
