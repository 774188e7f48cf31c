"""Overhead of a Python `agent.step` over the Rust step it wraps.

Both step copies of the same agent on the same inputs (one person, the crossing scene of the
tests, after a warm-up): the Rust number is `AnyAgent::step` timed inside the native module
(`Agent._core_step_ns`, no Python in the loop), the Python numbers time `agent.step(...)` from a
Python loop, with and without reading `out.u`, interleaved, in thread CPU time. Prints the
minimum and the median over repeats (ns per step). A measurement, not a test.

    python python/bench_step.py [--steps 5000] [--repeats 21] [--json]
"""

import argparse
import json
import statistics
import time

import numpy as np

import safehri


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--repeats", type=int, default=21)
    ap.add_argument("--strategy", default="risk_neutral")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    robot = np.array([-3.0, 0.2, 0.8, 0.0])
    goal = np.array([6.0, 0.0])
    humans = np.array([[1.0, 2.0, -0.3, -0.5]])
    human_goals = np.array([[-5.0, -3.0]])
    agent = safehri.Agent({"explore": {"strategy": args.strategy}})
    for _ in range(1000):
        agent.step(robot, goal, humans, human_goals)

    n = args.steps
    clock = time.thread_time_ns
    step = agent.step
    rust, call, call_u, kw = [], [], [], []
    for _ in range(args.repeats):
        # Thread CPU time, not wall time: on a machine shared with other processes the time
        # this thread was preempted is not the binding's cost. The Rust loop runs on this
        # thread too (the call holds it), so both sides are measured alike.
        t = clock()
        agent._core_step_ns(robot, goal, humans, human_goals, n)
        rust.append((clock() - t) / n)
        t = clock()
        for _ in range(n):
            step(robot, goal, humans, human_goals)
        call.append((clock() - t) / n)
        t = clock()
        for _ in range(n):
            step(robot, goal, humans, human_goals).u
        call_u.append((clock() - t) / n)
        t = clock()
        for _ in range(n):
            step(robot=robot, robot_goal=goal, humans=humans, human_goals=human_goals).u
        kw.append((clock() - t) / n)
        # The empty loop's own cost is not overhead of the binding.
    t = clock()
    for _ in range(n):
        pass
    loop = (clock() - t) / n

    series = {"rust_step_ns": rust, "python_step_ns": call, "python_step_u_ns": call_u,
              "python_step_kwargs_u_ns": kw}
    result = {"strategy": args.strategy, "steps": n, "repeats": args.repeats, "loop_ns": loop}
    for stat, f in (("min", min), ("median", statistics.median)):
        m = {k: f(v) for k, v in series.items()}
        m["overhead_ns"] = m["python_step_ns"] - m["rust_step_ns"] - loop
        m["overhead_u_ns"] = m["python_step_u_ns"] - m["rust_step_ns"] - loop
        m["overhead_kwargs_u_ns"] = m["python_step_kwargs_u_ns"] - m["rust_step_ns"] - loop
        result[stat] = {k: round(v, 1) for k, v in m.items()}
    if args.json:
        print(json.dumps(result))
    else:
        print(f"strategy {args.strategy}, {n} steps x {args.repeats} repeats (ns/step), "
              f"min / median; the empty loop ({loop:.0f} ns) is not counted as overhead:")
        lo, md = result["min"], result["median"]
        rows = [("Rust step (AnyAgent::step)", "rust_step_ns", None),
                ("Python agent.step(...)", "python_step_ns", "overhead_ns"),
                ("Python agent.step(...).u", "python_step_u_ns", "overhead_u_ns"),
                ("Python agent.step(robot=..., ...).u", "python_step_kwargs_u_ns",
                 "overhead_kwargs_u_ns")]
        for label, key, over in rows:
            line = f"  {label:<38}{lo[key]:8.0f} / {md[key]:<8.0f}"
            if over:
                line += f"  overhead {lo[over]:6.0f} / {md[over]:.0f}"
            print(line)
    return result


if __name__ == "__main__":
    main()
