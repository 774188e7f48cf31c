"""safehri: keep a robot safe around people while it learns how they move.

    import numpy as np, safehri
    agent = safehri.Agent({"safety": {"d_min": 1.5}})
    out = agent.step(robot=np.array([-3.0, 0.5, 1.0, 0.0]), robot_goal=np.array([6.0, 0.0]),
                     humans=np.array([[2.0, 0.0, 0.0, 0.0]]), human_goals=np.array([[-5.0, 1.0]]))
    out.u, out.phi, out.humans[0]["distance"]

The agent is the Rust core (the same one as the C library and SafeHri.fmu); the outputs
are the channels of one contract (`STEP_CHANNELS`, `HUMAN_CHANNELS`; docs/outputs.md).
"""

import pathlib as _pathlib

from . import _native
from ._native import Agent, Recording, StepResult, check_config, default_config, read_recording
from .errors import (ConfigError, Error, InputError, NumericalError, RecordingError, SolverError,
                     StateError)

__version__ = _native.__version__

#: Step-level output channels: (name, kind, unit, shape, description), from the core's table.
STEP_CHANNELS = tuple(_native.STEP_CHANNELS)
#: Per-person output channels, from the core's table.
HUMAN_CHANNELS = tuple(_native.HUMAN_CHANNELS)
#: Most people one agent guards.
MAX_HUMANS = _native.MAX_HUMANS

__all__ = [
    "Agent", "StepResult", "ConfigError", "Error", "InputError", "NumericalError", "SolverError",
    "StateError", "Recording", "RecordingError", "read_recording",
    "STEP_CHANNELS", "HUMAN_CHANNELS", "MAX_HUMANS", "check_config", "default_config",
    "fmu_path", "__version__",
]


def fmu_path(fmi_version=2):
    """Path of an FMU shipped in this package: SafeHri.fmu (`fmi_version=2`, FMI 2.0
    co-simulation) or SafeHri3.fmu (`fmi_version=3`, FMI 3.0 co-simulation, the people as
    arrays); the same agent behind value references. Raises ValueError for another version
    and FileNotFoundError when this build has none (a package built from source without the
    FMUs: `cargo xtask dist` builds the wheel that has them)."""
    names = {2: "SafeHri.fmu", 3: "SafeHri3.fmu"}
    if fmi_version not in names:
        raise ValueError(f"fmi_version must be 2 or 3, got {fmi_version!r}")
    path = _pathlib.Path(__file__).resolve().parent / names[fmi_version]
    if not path.is_file():
        raise FileNotFoundError(
            f"{path} is missing: this safehri package was built without its FMUs. Install the "
            "wheel `cargo xtask dist` writes into dist/, or build the FMUs (`cargo xtask fmu "
            "--portable`), copy target/fmu/SafeHri.fmu and SafeHri3.fmu to python/safehri/ and "
            "reinstall")
    return path
