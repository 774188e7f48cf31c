"""Small helpers shared by the demos, the benchmark and the tests: load SafeHri.fmu (FMI 2.0)
or SafeHri3.fmu (FMI 3.0) with fmpy and call it once per control period.

`SafeHri` speaks one vocabulary for both standards: the scalar names both model descriptions
share (`robot.x`, `u.x`, `phi`, `dt`, ...), and per-person fields by their FMI 3.0 array names
(`human.x`, `human_goal.known`, `human.distance`, ...). FMI 3.0 sets and gets each field as one
array; FMI 2.0 spells slot i of the field as a scalar (`human[i].x`, `distance[i]`), the naming
rule of docs/fmu.md: drop the index, and prefix `human.` where the name is a step-level output.
"""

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
FMU3_PATH = FMU_PATH.with_name("SafeHri3.fmu")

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
BOOLEAN_OUTPUTS = ["intervention", "infeasible"]
STRATEGIES = {0: "risk_neutral", 1: "risk_seeking", 2: "risk_averse", 3: "external"}

# `explore.neutral`: the reference the robot tries to follow. The demos drive the paper's
# `feedback` (straight at the goal) unless told otherwise, so that with the monitor off the
# robot meets the people and with it on the monitor's work shows; the default `detour` goes
# around them, and the monitor then has little to do.
REFERENCES = ("feedback", "detour")


def reference_config(reference):
    """The FMU's `config` text (TOML) that selects `reference`."""
    if reference not in REFERENCES:
        raise ValueError(f"reference must be one of {REFERENCES}, got {reference!r}")
    return f'[explore]\nneutral = "{reference}"\n'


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

    def fmi3_logger(self, env, status, category, message):
        """The same capture as FMI 3.0's logMessage callback (status codes agree: 3 = Error)."""
        self.messages.append((status, category.decode(), message.decode()))

    def errors(self):
        return [m for s, _, m in self.messages if s >= 3]


# The per-person input fields of a person slot, in the order of `step_people`'s rows.
PERSON_FIELDS = ["human.x", "human.y", "human.vx", "human.vy", "human_goal.x", "human_goal.y"]
ROBOT_INPUTS = ["robot.x", "robot.y", "robot.vx", "robot.vy", "robot_goal.x", "robot_goal.y"]
# Variable types by standard, as the kinds the setters and getters below know.
KINDS = {"Real": "real", "Float64": "real", "Integer": "int", "Int32": "int", "UInt64": "uint",
         "Boolean": "bool", "String": "str"}


def fmi_version(md):
    """3 for an FMI 3.0 model description, 2 for FMI 2.0."""
    return 3 if md.fmiVersion.startswith("3") else 2


class SafeHri:
    """One FMU instance (SafeHri.fmu or SafeHri3.fmu, by its model description) driven as a
    sampled controller: `step` sets the 12 state inputs at the FMU's time t, calls doStep(t, dt)
    and returns the outputs (the control for [t, t+dt]); `step_people` does the same for every
    person slot. With `initialize=False` the instance stays just instantiated (for tests of what
    it refuses there)."""

    def __init__(self, fmu_path=FMU_PATH, name="safehri", unzipdir=None, guid=None,
                 parameters=None, callbacks=None, logging_on=False, initialize=True):
        self.unzipdir = unzipdir or extract(str(fmu_path))
        self.md = read_model_description(self.unzipdir)
        self.version = fmi_version(self.md)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.callbacks = callbacks
        ident = self.md.coSimulation.modelIdentifier
        if self.version == 3:
            from fmpy.fmi3 import FMU3Slave

            self.fmu = FMU3Slave(guid=guid or self.md.guid, unzipDirectory=self.unzipdir,
                                 modelIdentifier=ident, instanceName=name)
            self.fmu.instantiate(loggingOn=logging_on,
                                 logMessage=callbacks.fmi3_logger if callbacks else None)
            self._set = {"real": self.fmu.setFloat64, "int": self.fmu.setInt32,
                         "uint": self.fmu.setUInt64, "bool": self.fmu.setBoolean,
                         "str": self.fmu.setString}
            self._get = {"real": self.fmu.getFloat64, "int": self.fmu.getInt32,
                         "uint": self.fmu.getUInt64, "bool": self.fmu.getBoolean}
        else:
            self.fmu = FMU2Slave(guid=guid or self.md.guid, unzipDirectory=self.unzipdir,
                                 modelIdentifier=ident, instanceName=name)
            self.fmu.instantiate(callbacks=callbacks.struct if callbacks else None,
                                 loggingOn=logging_on)
            self._set = {"real": self.fmu.setReal, "int": self.fmu.setInteger,
                         "uint": self.fmu.setInteger, "bool": self.fmu.setBoolean,
                         "str": self.fmu.setString}
            self._get = {"real": self.fmu.getReal, "int": self.fmu.getInteger,
                         "uint": self.fmu.getInteger, "bool": self.fmu.getBoolean}
        if initialize:
            self.initialize(parameters or {})

    def initialize(self, parameters):
        if self.version == 2:
            self.fmu.setupExperiment(startTime=0.0)
        self.set(parameters)
        self.humans = int(parameters.get("humans", 1))
        if self.version == 3:
            self.fmu.enterInitializationMode(startTime=0.0)
        else:
            self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.dt = self.get(["dt"])["dt"]
        self.t = 0.0
        self._in = [self.vr[n] for n in STATE_INPUTS]
        self._out = [self.vr[n] for n in REAL_OUTPUTS]
        # FMI 3.0 arrays (the per-person outputs) hold `humans` values: keep element 1, what
        # FMI 2.0's `human_pred.x` (an alias of `human_pred[1].x`) reports.
        dims = {v.name: bool(getattr(v, "dimensions", None)) for v in self.md.modelVariables}
        sizes = [self.humans if dims[n] else 1 for n in REAL_OUTPUTS]
        self._out_n = sum(sizes)
        self._out_first = [sum(sizes[:i]) for i in range(len(sizes))]
        self._bool = [self.vr[n] for n in BOOLEAN_OUTPUTS]
        self._int = [self.vr["interventions"]]
        self._robot = [self.vr[n] for n in ROBOT_INPUTS]
        self._people = self.person_refs(PERSON_FIELDS)
        self._distance = self.person_refs(["human.distance"])
        self.k = 0

    def person_names(self, field):
        """The names of `field` (an FMI 3.0 array name) for this instance's slots: the array
        itself in FMI 3.0, slot i's scalar in FMI 2.0."""
        if self.version == 3:
            return [field]
        stem, _, member = field.partition(".")
        if stem == "human" and member and f"human[1].{member}" not in self.vr:
            stem, member = member, ""  # human.distance -> distance[i]
        return [f"{stem}[{i + 1}]" + (f".{member}" if member else "") for i in range(self.humans)]

    def person_refs(self, fields):
        """Value references that set or get `fields` for every slot in one call: FMI 3.0 field
        by field (each array whole), FMI 2.0 slot by slot (the fields of slot 1, of slot 2...)."""
        if self.version == 3:
            return [self.vr[f] for f in fields]
        names = [self.person_names(f) for f in fields]
        return [self.vr[n[i]] for i in range(self.humans) for n in names]

    def set_people(self, refs, rows, kind="real"):
        """Set per-slot rows (one tuple per slot, in the order of the fields of `refs`)."""
        if self.version == 3:
            values = [v for column in zip(*rows) for v in column]
        else:
            values = [v for row in rows for v in row]
        self._set[kind](refs, values)

    def set_person_field(self, field, values):
        """Set one per-person field for every slot: `values` has one entry per slot."""
        kind = KINDS[self.types[self.person_names(field)[0]]]
        self._set[kind]([self.vr[n] for n in self.person_names(field)], list(values))

    def get_person_field(self, field):
        """One per-person output (or input) for every slot, as a list."""
        names = self.person_names(field)
        kind = KINDS[self.types[names[0]]]
        refs = [self.vr[n] for n in names]
        if self.version == 3:
            return list(self._get[kind](refs, nValues=self.humans))
        return list(self._get[kind](refs))

    def set(self, values):
        for name, value in values.items():
            kind = KINDS[self.types[name]]
            cast = {"real": float, "int": int, "uint": int, "bool": bool, "str": str}[kind]
            self._set[kind]([self.vr[name]], [cast(value)])

    def get(self, names):
        out = {}
        for name in names:
            out[name] = self._get[KINDS[self.types[name]]]([self.vr[name]])[0]
        return out

    def set_reals(self, names, values):
        """One set call of Real (FMI 3.0: Float64) values over several names."""
        self._set["real"]([self.vr[n] for n in names], list(values))

    def do_step(self, t, h):
        """doStep(t, h) as called, without advancing this wrapper's clock."""
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def reset(self, parameters=None):
        """fmi2Reset / fmi3Reset, then initialize again with `parameters`."""
        self.fmu.reset()
        self.initialize(parameters or {})

    # FMU states by one set of names (fmpy spells them getFMUstate in 2.0, getFMUState in 3.0).
    def get_state(self):
        return self.fmu.getFMUState() if self.version == 3 else self.fmu.getFMUstate()

    def set_state(self, state):
        (self.fmu.setFMUState if self.version == 3 else self.fmu.setFMUstate)(state)

    def free_state(self, state):
        (self.fmu.freeFMUState if self.version == 3 else self.fmu.freeFMUstate)(state)

    def serialize(self, state):
        if self.version == 3:
            return bytes(self.fmu.serializeFMUState(state))
        return bytes(self.fmu.serializeFMUstate(state))

    def deserialize(self, blob):
        if self.version == 3:
            return self.fmu.deserializeFMUState(blob)
        return self.fmu.deSerializeFMUstate(blob)

    def _do_step(self):
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=self.dt)
        self.k += 1
        self.t = self.k * self.dt

    def _outputs(self):
        if self.version == 3:
            flat = self._get["real"](self._out, nValues=self._out_n)
            out = {n: flat[i] for n, i in zip(REAL_OUTPUTS, self._out_first)}
        else:
            out = dict(zip(REAL_OUTPUTS, self._get["real"](self._out)))
        out.update(zip(BOOLEAN_OUTPUTS, self._get["bool"](self._bool)))
        out["interventions"] = self._get["int"](self._int)[0]
        return out

    def step(self, state, u_ref=None):
        """state: the 12 values of STATE_INPUTS at the FMU's time (one person: `humans` = 1);
        returns the outputs."""
        if u_ref is not None:
            self._set["real"]([self.vr["u_ref.x"], self.vr["u_ref.y"]], list(u_ref))
        self._set["real"](self._in, list(state))
        self._do_step()
        return self._outputs()

    def step_people(self, robot, robot_goal, people):
        """robot: (x, y, vx, vy); people: per person slot (x, y, vx, vy, goal x, goal y) for
        the `humans` slots; returns the step outputs plus `distances` (one per person)."""
        self._set["real"](self._robot, list(robot) + list(robot_goal))
        self.set_people(self._people, [[float(v) for v in p] for p in people])
        self._do_step()
        out = self._outputs()
        out["distances"] = self.get_person_field("human.distance")
        return out

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
