"""fmpy demo: fmpy's simulate_fmu runs SafeHri.fmu with a scripted person as input signals.

Open loop: the robot's state is scripted too (parked at its goal, the origin), so the plot shows
what SafeHri commands while a person walks past: the safe acceleration u against the reference,
the safety index and distance, and the learned prediction of the person with its 1-sigma band.

    python python-demo/fmpy_demo.py [--out results/fmpy_demo.png] [--fmu PATH] [--stop-time 12]

Every input of the FMU is a signal (the ones the scene does not script hold their start
values: slot 1 present, its goal known), so fmpy warns about none.
"""

import argparse
import pathlib
import sys

import numpy as np
from fmpy import read_model_description, simulate_fmu

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import fmu_util  # noqa: E402

OUTPUTS = ["u.x", "u.y", "reference.x", "reference.y", "phi", "distance", "human_pred.x",
           "human_pred.y", "human_pred_std.x", "human_pred_std.y", "prediction_error",
           "theta_uncertainty", "intervention", "interventions"]


def scripted_inputs(stop_time, dt):
    """The person walks from (-6, 1.5) toward (6, -1.5) at about 1.1 m/s with a small sway;
    the robot is parked at the origin, which is also its goal."""
    t = np.arange(0.0, stop_time + dt / 2, dt)
    goal = np.array([6.0, -1.5])
    start = np.array([-6.0, 1.5])
    direction = (goal - start) / np.linalg.norm(goal - start)
    s = 1.1 * t
    sway = 0.3 * np.sin(0.8 * t)
    normal = np.array([-direction[1], direction[0]])
    px = start[0] + s * direction[0] + sway * normal[0]
    py = start[1] + s * direction[1] + sway * normal[1]
    vx = np.gradient(px, dt)
    vy = np.gradient(py, dt)
    zeros = np.zeros_like(t)
    columns = {
        "robot.x": zeros, "robot.y": zeros, "robot.vx": zeros, "robot.vy": zeros,
        "human.x": px, "human.y": py, "human.vx": vx, "human.vy": vy,
        "human_goal.x": zeros + goal[0], "human_goal.y": zeros + goal[1],
        "robot_goal.x": zeros, "robot_goal.y": zeros,
        "u_ref.x": zeros, "u_ref.y": zeros,  # unused unless strategy = 3 (external)
    }
    signals = np.zeros(len(t), dtype=[("time", np.float64)] + [(n, np.float64) for n in columns])
    signals["time"] = t
    for name in columns:
        signals[name] = columns[name]
    return signals


def with_every_input(signals, fmu_path):
    """`signals` plus a column for every other input of the FMU, so that fmpy's simulate_fmu
    warns about none: FMI 2.0's `human[1].x` gets the scripted `human.x` (both set slot 1,
    the second is the first release's name), the rest (FMI 2.0 declares 32 slots'
    `human[i].present`, `human_goal[i].known`, `human_id[i]`, ...) hold their start values."""
    md = read_model_description(str(fmu_path))
    given = set(signals.dtype.names)
    extra = [v for v in md.modelVariables if v.causality == "input" and v.name not in given]
    kinds = {"Boolean": np.bool_, "Integer": np.int32, "Int32": np.int32}
    dtype = signals.dtype.descr + [(v.name, kinds.get(v.type, np.float64)) for v in extra]
    out = np.zeros(len(signals), dtype=dtype)
    for name in signals.dtype.names:
        out[name] = signals[name]
    for v in extra:
        if v.name.replace("[1]", "") in given:
            out[v.name] = signals[v.name.replace("[1]", "")]
        elif v.type == "Boolean":
            out[v.name] = v.start.lower() == "true"
        else:
            out[v.name] = float(v.start)
    return out


def simulate(fmu_path=fmu_util.FMU_PATH, stop_time=12.0, dt=0.1):
    signals = with_every_input(scripted_inputs(stop_time, dt), fmu_path)
    result = simulate_fmu(str(fmu_path), stop_time=stop_time, output_interval=dt, input=signals,
                          output=OUTPUTS)
    return signals, result


def plot(signals, result, path, fmu_name="SafeHri.fmu"):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = result["time"]
    fig, ax = plt.subplots(2, 2, figsize=(12, 7))
    a = ax[0, 0]
    a.plot(signals["human.x"], signals["human.y"], color="tab:orange", label="person (input)")
    # Outputs at t + dt predict the person at t + dt from the inputs at t.
    a.plot(result["human_pred.x"][1:], result["human_pred.y"][1:], "--", color="tab:green",
           lw=1, label="predicted x_H(k+1|k)")
    a.scatter([0.0], [0.0], color="tab:blue", marker="s", label="robot (parked)")
    a.set_aspect("equal", adjustable="datalim")
    a.set_title("person and the learned prediction")
    a.legend(fontsize=8)
    a = ax[0, 1]
    a.step(t, result["u.x"], where="post", label="u.x (safe)")
    a.step(t, result["u.y"], where="post", label="u.y (safe)")
    a.step(t, result["reference.x"], where="post", ls=":", label="reference.x")
    a.fill_between(t, -10, 10, where=result["intervention"].astype(bool), step="post",
                   color="tab:red", alpha=0.15, label="monitor acted")
    a.set_ylim(-11, 11)
    a.set_title("control held over [t, t+dt]  [m/s^2]")
    a.legend(fontsize=8)
    a = ax[1, 0]
    a.plot(t[1:], result["distance"][1:], label="distance [m]")
    a.plot(t[1:], result["phi"][1:] / 10.0, label="phi / 10")
    a.axhline(2.0, color="k", lw=0.8, ls=":", label="d_min")
    a.set_xlabel("t [s]")
    a.legend(fontsize=8)
    a = ax[1, 1]
    a.semilogy(t[1:], result["human_pred_std.x"][1:], label="std of human_pred.x [m]")
    a.semilogy(t[2:], np.maximum(result["prediction_error"][2:], 1e-6), label="prediction error")
    a.semilogy(t[1:], result["theta_uncertainty"][1:], label="||Sigma_theta||")
    a.set_xlabel("t [s]")
    a.legend(fontsize=8)
    fig.suptitle(f"{fmu_name} under fmpy.simulate_fmu: {int(result['interventions'][-1])} interventions")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fmu", default=str(fmu_util.FMU_PATH),
                    help="SafeHri.fmu (FMI 2.0) or SafeHri3.fmu (FMI 3.0) (default: %(default)s)")
    ap.add_argument("--stop-time", type=float, default=12.0)
    ap.add_argument("--out", default=str(fmu_util.ROOT / "results" / "fmpy_demo.png"),
                    help="PNG of the run (default: %(default)s)")
    args = ap.parse_args(argv)
    signals, result = simulate(args.fmu, args.stop_time)
    pathlib.Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    plot(signals, result, args.out, pathlib.Path(args.fmu).name)
    d = result["distance"][1:]
    print(f"{len(result)} samples, interventions {int(result['interventions'][-1])}, "
          f"closest approach {d.min():.2f} m, plot: {args.out}")
    print("open loop: the robot stays parked at its goal whatever SafeHri commands (the plot "
          "shows the commands), so the person walks into it; the MuJoCo and SUMO demos close "
          "the loop")
    return signals, result


if __name__ == "__main__":
    main()
