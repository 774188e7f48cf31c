"""A robot crosses a room while a person walks across its path, through the Python package:
the same scene as examples/crossing.rs and examples/c/crossing.c. One `agent.step` per
control period; the loop is the simulator (a double integrator for the robot, a person walking
at 1 m/s who stops at the goal). Exits with 1 if the robot came closer than d_min.

    pip install ./python && python examples/python/crossing.py
"""

import math
import sys

import numpy as np

import safehri


def main():
    agent = safehri.Agent()
    config = agent.config
    dt, d_min = config["dt"], config["safety"]["d_min"]
    robot = np.array([-6.0, 0.0, 0.0, 0.0])
    robot_goal = np.array([6.0, 0.0])
    human = np.array([[0.0, -4.0, 0.0, 1.0]])  # one row per person: position, velocity
    human_goal = np.array([[0.0, 6.0]])
    closest = math.inf
    for k in range(120):
        out = agent.step(robot=robot, robot_goal=robot_goal, humans=human, human_goals=human_goal)
        u = out.u
        for i in range(2):  # apply u for one period
            robot[i] += robot[2 + i] * dt + 0.5 * u[i] * dt * dt
            robot[2 + i] += u[i] * dt
        vy = 1.0 if human[0, 1] < human_goal[0, 1] else 0.0
        human[0, 1] += vy * dt
        human[0, 3] = vy
        d = math.hypot(robot[0] - human[0, 0], robot[1] - human[0, 1])
        closest = min(closest, d)
        if k % 10 == 0:
            print(f"t = {k * dt:4.1f} s  robot ({robot[0]:5.2f}, {robot[1]:5.2f})  d = {d:5.2f} m  "
                  f"phi = {out.phi:7.2f}  {'monitor acted' if out.intervention else ''}")
    print(f"closest approach {closest:.2f} m (d_min {d_min:g} m), {out.interventions} interventions, "
          f"robot at ({robot[0]:.2f}, {robot[1]:.2f})")
    return 1 if closest < d_min else 0


if __name__ == "__main__":
    sys.exit(main())
