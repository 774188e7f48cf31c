import pathlib

import numpy as np
import pytest

import safehri

ROOT = pathlib.Path(__file__).resolve().parents[2]


def crossing(k, dt=0.1):
    """A scripted scene (the one of python-demo/tests/test_fmu.py): the robot heads right along
    y = 0.2 while a person crosses its path. Returns (robot, robot_goal, human, human_goal)."""
    t = k * dt
    robot = np.array([-4.0 + 0.8 * t, 0.2, 0.8, 0.0])
    human = np.array([1.0 - 0.3 * t, 2.0 - 0.5 * t, -0.3, -0.5])
    return robot, np.array([6.0, 0.0]), human, np.array([-5.0, -3.0])


def step_crossing(agent, k):
    robot, goal, human, human_goal = crossing(k)
    return agent.step(robot=robot, robot_goal=goal, humans=human[None, :],
                      human_goals=human_goal[None, :])


def same_output(a, b):
    """Every channel of two StepResults equal (NaN equal to NaN), per person too."""
    da, db = a.to_dict(), b.to_dict()
    assert da.keys() == db.keys()
    for key in da:
        if key == "humans":
            for ha, hb in zip(da[key], db[key]):
                for name in ha:
                    np.testing.assert_array_equal(ha[name], hb[name], err_msg=name)
        else:
            np.testing.assert_array_equal(da[key], db[key], err_msg=key)


@pytest.fixture(scope="session")
def fmu():
    try:
        return safehri.fmu_path()
    except FileNotFoundError as e:
        pytest.fail(str(e))


class FmuAgent:
    """SafeHri.fmu through fmpy's FMU2Slave, one person, stepped as a sampled controller: the
    inputs at t, doStep(t, dt), the outputs for [t, t + dt]."""

    INPUTS = ["robot.x", "robot.y", "robot.vx", "robot.vy", "robot_goal.x", "robot_goal.y",
              "human.x", "human.y", "human.vx", "human.vy", "human_goal.x", "human_goal.y"]
    REALS = ["u.x", "u.y", "reference.x", "reference.y", "phi", "distance", "lambda_sea",
             "human_pred.x", "human_pred.y", "human_pred.vx", "human_pred.vy",
             "prediction_error", "theta_uncertainty", "reachable_set"]

    def __init__(self, path, config_text=""):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.dir = extract(str(path))
        md = read_model_description(self.dir)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self.dir,
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName="t")
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        if config_text:
            self.fmu.setString([self.vr["config"]], [config_text])
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.dt = self.fmu.getReal([self.vr["dt"]])[0]
        self.t = 0.0

    def step(self, robot, goal, human, human_goal):
        self.fmu.setReal([self.vr[n] for n in self.INPUTS],
                         [*map(float, robot), *map(float, goal), *map(float, human),
                          *map(float, human_goal)])
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=self.dt)
        self.t += self.dt
        out = dict(zip(self.REALS, self.fmu.getReal([self.vr[n] for n in self.REALS])))
        out["interventions"] = self.fmu.getInteger([self.vr["interventions"]])[0]
        return out

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
