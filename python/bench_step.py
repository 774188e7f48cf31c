"""Overhead of a Python `agent.step` over the Rust step it wraps.

Both step copies of the same agent on the same inputs (one person, the crossing scene of the
tests, after a warm-up): the Rust number is `AnyAgent::step` timed inside the native module
(`Agent._core_step_ns`, no Python in the loop), the Python numbers time `agent.step(...)` from a
Python loop, with and without reading `out.u`. Prints medians over repeats (ns per step); a
measurement, not a test.

    python python/bench_step.py [--steps 20000] [--repeats 7] [--json]
"""

import argparse
import json
import statistics
import time

import numpy as np

import safehri


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=7)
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
    step = agent.step
    rust, call, call_u, kw = [], [], [], []
    for _ in range(args.repeats):
        rust.append(agent._core_step_ns(robot, goal, humans, human_goals, n))
        t = time.perf_counter_ns()
        for _ in range(n):
            step(robot, goal, humans, human_goals)
        call.append((time.perf_counter_ns() - t) / n)
        t = time.perf_counter_ns()
        for _ in range(n):
            step(robot, goal, humans, human_goals).u
        call_u.append((time.perf_counter_ns() - t) / n)
        t = time.perf_counter_ns()
        for _ in range(n):
            step(robot=robot, robot_goal=goal, humans=humans, human_goals=human_goals).u
        kw.append((time.perf_counter_ns() - t) / n)
        # The empty loop's own cost is not overhead of the binding.
    t = time.perf_counter_ns()
    for _ in range(n):
        pass
    loop = (time.perf_counter_ns() - t) / n

    med = {k: statistics.median(v) for k, v in
           {"rust_step_ns": rust, "python_step_ns": call, "python_step_u_ns": call_u,
            "python_step_kwargs_u_ns": kw}.items()}
    med["loop_ns"] = loop
    med["overhead_ns"] = med["python_step_ns"] - med["rust_step_ns"] - loop
    med["overhead_u_ns"] = med["python_step_u_ns"] - med["rust_step_ns"] - loop
    med["overhead_kwargs_u_ns"] = med["python_step_kwargs_u_ns"] - med["rust_step_ns"] - loop
    if args.json:
        print(json.dumps({k: round(v, 1) for k, v in med.items()} | {"strategy": args.strategy}))
    else:
        print(f"strategy {args.strategy}, {n} steps x {args.repeats} repeats, medians (ns/step):")
        print(f"  Rust step (AnyAgent::step)                    {med['rust_step_ns']:9.0f}")
        print(f"  Python agent.step(...)                         {med['python_step_ns']:9.0f}"
              f"   overhead {med['overhead_ns']:6.0f}")
        print(f"  Python agent.step(...).u                       {med['python_step_u_ns']:9.0f}"
              f"   overhead {med['overhead_u_ns']:6.0f}")
        print(f"  Python agent.step(robot=..., ...).u (kwargs)   {med['python_step_kwargs_u_ns']:9.0f}"
              f"   overhead {med['overhead_kwargs_u_ns']:6.0f}")
    return med


if __name__ == "__main__":
    main()
