"""MuJoCo demo: a planar robot and a person, both actuated bodies in an MJCF scene. The person
walks between goals that cross the robot's path (a potential field: attraction to the goal,
mild repulsion from the robot, walking-speed limit); the robot is driven by SafeHri.fmu through
fmpy's FMU2Slave, called once per control period dt with the states at t, its output u
(acceleration) applied as a force over [t, t+dt] while MuJoCo steps.

Prints, for each strategy with safety on and off, the interventions and the minimum distance
(over every physics step), and saves a trajectory plot.

    python python-demo/mujoco_demo.py [--steps 400] [--out mujoco_demo.png] [--fmu PATH]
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

MJCF = """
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
    </body>
    <body name="person" pos="0 0 0.9">
      <joint name="person_x" type="slide" axis="1 0 0"/>
      <joint name="person_y" type="slide" axis="0 1 0"/>
      <geom type="capsule" size="0.25 0.6" mass="70" rgba=".9 .4 .2 1"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="robot_fx" joint="robot_x"/>
    <motor name="robot_fy" joint="robot_y"/>
    <motor name="person_fx" joint="person_x"/>
    <motor name="person_fy" joint="person_y"/>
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


def person_goal(rng, k):
    """Goals alternate above and below the robot's lane, so the person keeps crossing it."""
    side = 1.0 if k % 2 == 0 else -1.0
    return np.array([rng.uniform(-3.0, 3.0), side * rng.uniform(4.0, 6.0)])


def run(strategy=0, safety=True, steps=400, seed=1, fmu_path=fmu_util.FMU_PATH, unzipdir=None):
    """One episode; returns trajectories, the FMU's interventions and the minimum distance."""
    model = mujoco.MjModel.from_xml_string(MJCF)
    data = mujoco.MjData(model)
    j = {n: model.joint(n).qposadr[0] for n in ("robot_x", "robot_y", "person_x", "person_y")}
    dv = {n: model.joint(n).dofadr[0] for n in j}
    m_robot = model.body("robot").subtreemass[0]
    m_person = model.body("person").subtreemass[0]
    rng = np.random.default_rng(seed)
    data.qpos[j["robot_x"]], data.qpos[j["robot_y"]] = -5.0, 0.0
    data.qpos[j["person_x"]], data.qpos[j["person_y"]] = 0.5, -5.0
    mujoco.mj_forward(model, data)

    ctrl = SafeHri(fmu_path, name=f"mujoco-{strategy}-{int(safety)}", unzipdir=unzipdir,
                   parameters={"strategy": strategy, "safety_enabled": safety, "seed": seed})
    d_min = ctrl.get(["d_min"])["d_min"]
    substeps = int(round(ctrl.dt / model.opt.timestep))
    assert abs(substeps * model.opt.timestep - ctrl.dt) < 1e-9, "dt must be a multiple of the timestep"

    robot_goal_k, person_goal_k = 1, 0
    hgoal = person_goal(rng, person_goal_k)
    rgoal = np.array(ROBOT_GOALS[0])
    traj_r, traj_h, distances, flags = [], [], [], []
    out = {"interventions": 0}
    for _ in range(steps):
        r = np.array([data.qpos[j["robot_x"]], data.qpos[j["robot_y"]]])
        rv = np.array([data.qvel[dv["robot_x"]], data.qvel[dv["robot_y"]]])
        h = np.array([data.qpos[j["person_x"]], data.qpos[j["person_y"]]])
        hv = np.array([data.qvel[dv["person_x"]], data.qvel[dv["person_y"]]])
        if np.linalg.norm(h - hgoal) < 0.5:
            person_goal_k += 1
            hgoal = person_goal(rng, person_goal_k)
        if np.linalg.norm(r - rgoal) < 0.5:
            rgoal = np.array(ROBOT_GOALS[robot_goal_k % 2])
            robot_goal_k += 1
        out = ctrl.step([*r, *rv, *h, *hv, *hgoal, *rgoal])
        data.ctrl[0] = m_robot * out["u.x"]
        data.ctrl[1] = m_robot * out["u.y"]
        flags.append(out["safety_active"])
        for _ in range(substeps):
            p = np.array([data.qpos[j["person_x"]], data.qpos[j["person_y"]]])
            v = np.array([data.qvel[dv["person_x"]], data.qvel[dv["person_y"]]])
            rr = np.array([data.qpos[j["robot_x"]], data.qpos[j["robot_y"]]])
            a = person_acceleration(p, v, hgoal, rr)
            data.ctrl[2], data.ctrl[3] = m_person * a[0], m_person * a[1]
            mujoco.mj_step(model, data)
            distances.append(math.dist(rr, p))
        traj_r.append(r)
        traj_h.append(h)
    ctrl.close()
    return {
        "strategy": STRATEGIES[strategy], "safety": safety, "d_min": d_min,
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
        ax.plot(h[:, 0], h[:, 1], color="tab:orange", lw=1, label="person")
        ax.plot(r[:, 0], r[:, 1], color="tab:blue", lw=1, label="robot")
        act = res["active"]
        ax.scatter(r[act, 0], r[act, 1], s=8, color="tab:red", label="monitor acted", zorder=3)
        ax.set_title(f"{res['strategy']}, safety {'on' if res['safety'] else 'off'}\n"
                     f"interventions {res['interventions']}, min distance {res['min_distance']:.2f} m",
                     fontsize=9)
        ax.scatter(*r[0], marker="s", color="tab:blue")
        ax.scatter(*h[0], marker="s", color="tab:orange")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8, loc="upper left")
    fig.suptitle("SafeHri.fmu driving a MuJoCo robot around a walking person "
                 f"(d_min = {results[0]['d_min']} m)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fmu", default=str(fmu_util.FMU_PATH))
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", default="mujoco_demo.png")
    args = ap.parse_args(argv)
    from fmpy import extract

    unzipdir = extract(args.fmu)
    results = []
    print(f"{'strategy':<14}{'safety':<8}{'interventions':>14}{'min distance [m]':>18}{'goals':>7}")
    for strategy in (0, 1, 2):
        for safety in (True, False):
            res = run(strategy, safety, args.steps, args.seed, args.fmu, unzipdir)
            results.append(res)
            print(f"{res['strategy']:<14}{'on' if safety else 'off':<8}"
                  f"{res['interventions']:>14}{res['min_distance']:>18.3f}{res['goals_reached']:>7}")
    plot(results, args.out)
    print(f"d_min = {results[0]['d_min']} m; trajectory plot: {args.out}")
    return results


if __name__ == "__main__":
    main()
