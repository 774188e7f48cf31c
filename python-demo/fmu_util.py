"""Small helpers shared by the demos, the benchmark and the tests: load SafeHri.fmu with fmpy's
FMU2Slave and call it once per control period."""

import os
import pathlib
from ctypes import byref

from fmpy import extract, read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy import calloc, free

ROOT = pathlib.Path(__file__).resolve().parent.parent
FMU_PATH = pathlib.Path(os.environ.get("SAFEHRI_FMU", ROOT / "target" / "fmu" / "SafeHri.fmu"))

STATE_INPUTS = [
    "robot.x", "robot.y", "robot.vx", "robot.vy",
    "human.x", "human.y", "human.vx", "human.vy",
    "human_goal.x", "human_goal.y", "robot_goal.x", "robot_goal.y",
]
REAL_OUTPUTS = [
    "u.x", "u.y", "reference.x", "reference.y", "phi", "distance",
    "human_pred.x", "human_pred.y", "human_pred.vx", "human_pred.vy",
    "human_pred_std.x", "human_pred_std.y", "human_pred_std.vx", "human_pred_std.vy",
    "prediction_error", "theta_uncertainty",
]
BOOLEAN_OUTPUTS = ["safety_active", "infeasible"]
STRATEGIES = {0: "risk_neutral", 1: "risk_seeking", 2: "risk_averse", 3: "external"}


# fmpy's native logger proxy (addLoggerProxy) keeps the Python logger it forwards to in one
# process-wide variable: the latest one registered serves every FMU instance, fmpy's default
# callbacks included. A logger that was garbage-collected would then be called through a
# dangling pointer (a segmentation fault), so every CapturingCallbacks lives until the end.
_REGISTERED = []


class CapturingCallbacks:
    """fmi2CallbackFunctions whose logger appends (status, category, message) to `messages`;
    fmpy's native proxy formats the printf-style message (the FMU passes "%s"). While it is
    the latest one created, it also receives the messages of instances with fmpy's default
    callbacks (see _REGISTERED)."""

    def __init__(self):
        self.messages = []
        _REGISTERED.append(self)

        def logger(env, name, status, category, message):
            self.messages.append((status, category.decode(), message.decode()))

        self.struct = fmi2CallbackFunctions()
        self.struct.logger = fmi2CallbackLoggerTYPE(logger)
        self.struct.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.struct.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(byref(self.struct))

    def errors(self):
        return [m for s, _, m in self.messages if s >= 3]


class SafeHri:
    """One FMU instance driven as a sampled controller: `step` sets the 12 state inputs at the
    FMU's time t, calls doStep(t, dt) and returns the outputs (the control for [t, t+dt])."""

    def __init__(self, fmu_path=FMU_PATH, name="safehri", unzipdir=None, guid=None,
                 parameters=None, callbacks=None, logging_on=False):
        self.unzipdir = unzipdir or extract(str(fmu_path))
        self.md = read_model_description(self.unzipdir)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.callbacks = callbacks
        self.fmu = FMU2Slave(guid=guid or self.md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate(callbacks=callbacks.struct if callbacks else None,
                             loggingOn=logging_on)
        self.initialize(parameters or {})

    def initialize(self, parameters):
        self.fmu.setupExperiment(startTime=0.0)
        self.set(parameters)
        self.humans = int(parameters.get("humans", 1))
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.dt = self.get(["dt"])["dt"]
        self.t = 0.0
        self._in = [self.vr[n] for n in STATE_INPUTS]
        self._out = [self.vr[n] for n in REAL_OUTPUTS]
        self._bool = [self.vr[n] for n in BOOLEAN_OUTPUTS]
        self._int = [self.vr["interventions"]]
        self._robot = [self.vr[n] for n in ("robot.x", "robot.y", "robot.vx", "robot.vy",
                                            "robot_goal.x", "robot_goal.y")]
        self._people = [self.vr[f"{name}[{i + 1}].{a}"] for i in range(self.humans)
                        for name, a in [("human", "x"), ("human", "y"), ("human", "vx"),
                                        ("human", "vy"), ("human_goal", "x"), ("human_goal", "y")]]
        self._per_person = [[self.vr[f"distance[{i + 1}]"]] for i in range(self.humans)]
        self.k = 0

    def set(self, values):
        for name, value in values.items():
            kind = self.types[name]
            if kind == "Real":
                self.fmu.setReal([self.vr[name]], [float(value)])
            elif kind == "Integer":
                self.fmu.setInteger([self.vr[name]], [int(value)])
            elif kind == "String":
                self.fmu.setString([self.vr[name]], [str(value)])
            else:
                self.fmu.setBoolean([self.vr[name]], [bool(value)])

    def get(self, names):
        out = {}
        for name in names:
            kind = self.types[name]
            getter = {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger,
                      "Boolean": self.fmu.getBoolean}[kind]
            out[name] = getter([self.vr[name]])[0]
        return out

    def step(self, state, u_ref=None):
        """state: the 12 values of STATE_INPUTS at the FMU's time; returns the outputs."""
        if u_ref is not None:
            self.fmu.setReal([self.vr["u_ref.x"], self.vr["u_ref.y"]], list(u_ref))
        self.fmu.setReal(self._in, list(state))
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=self.dt)
        self.k += 1
        self.t = self.k * self.dt
        out = dict(zip(REAL_OUTPUTS, self.fmu.getReal(self._out)))
        out.update(zip(BOOLEAN_OUTPUTS, self.fmu.getBoolean(self._bool)))
        out["interventions"] = self.fmu.getInteger(self._int)[0]
        return out

    def step_people(self, robot, robot_goal, people):
        """robot: (x, y, vx, vy); people: per person slot (x, y, vx, vy, goal x, goal y) for
        the `humans` slots; returns the step outputs plus `distances` (one per person)."""
        self.fmu.setReal(self._robot, list(robot) + list(robot_goal))
        self.fmu.setReal(self._people, [float(v) for p in people for v in p])
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=self.dt)
        self.k += 1
        self.t = self.k * self.dt
        out = dict(zip(REAL_OUTPUTS, self.fmu.getReal(self._out)))
        out.update(zip(BOOLEAN_OUTPUTS, self.fmu.getBoolean(self._bool)))
        out["interventions"] = self.fmu.getInteger(self._int)[0]
        out["distances"] = [self.fmu.getReal(v)[0] for v in self._per_person]
        return out

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
