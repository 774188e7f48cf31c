"""Type stubs of safehri's native module (the Rust core through PyO3). Units are SI: positions
in m, velocities in m/s, accelerations in m/s^2, times in s. A test checks that every public
name of the module has a stub here and every stub a name."""

import os
from typing import Any, Mapping, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str
#: Step-level output channels: (name, kind, unit, shape, description).
STEP_CHANNELS: list[tuple[str, str, str, str, str]]
#: Per-person output channels: (name, kind, unit, shape, description).
HUMAN_CHANNELS: list[tuple[str, str, str, str, str]]
#: Most people one agent guards (128).
MAX_HUMANS: int
#: The simulated people of `run_episodes` (model, noisy, erratic, walker).
PERSON_KINDS: list[str]
#: The strategies an episode can run (risk_neutral, risk_seeking, risk_averse).
EPISODE_STRATEGIES: list[str]

ArrayLike = npt.ArrayLike
#: A configuration: None (the defaults), nested dicts, TOML text or a path to .toml / .json.
ConfigLike = Union[None, Mapping[str, Any], str, "os.PathLike[str]"]

class StepResult:
    """What one step produced. Step-level channels are attributes and keys (`out.u`,
    `out["phi"]`; `safehri.STEP_CHANNELS`); per-person channels are in `out.humans[i]`
    (`safehri.HUMAN_CHANNELS`)."""

    #: The safe acceleration to hold for the next period (m/s^2), shape (D,).
    u: npt.NDArray[np.float64]
    #: The reference before the monitor (m/s^2), shape (D,).
    reference: npt.NDArray[np.float64]
    #: Largest safety index over the people present (m^2; > 0: the unsafe side; -inf: nobody).
    phi: float
    #: Smallest robot-person distance (m; inf when nobody is present).
    distance: float
    #: The monitor changed the reference at this step.
    intervention: bool
    #: No control satisfied every constraint: `u` is the fallback of `safety.fallback`.
    infeasible: bool
    #: Interventions since the start or the last reset.
    interventions: int
    #: Steps since the start or the last reset, this one included.
    steps: int
    def __getattr__(self, name: str) -> Any: ...
    def __getitem__(self, name: str) -> Any: ...
    def __contains__(self, name: str) -> bool: ...
    def keys(self) -> list[str]:
        """The step-level channel names, in table order."""
    @property
    def dim(self) -> int:
        """Position dimension D (2 or 3)."""
    @property
    def humans(self) -> list[dict[str, Any]]:
        """Per person, a dict of the per-person channels (`human_pred` in m and m/s,
        `human_cov`, `distance` in m, `phi` in m^2, ...)."""
    def human(self, i: int) -> dict[str, Any]:
        """Person `i`'s channels as a dict."""
    def per_person(self, name: str) -> npt.NDArray[np.float64]:
        """Per-person channel `name` of every person stacked: (H,), (H, 2D) or (H, 2D, 2D)."""
    def to_dict(self) -> dict[str, Any]:
        """Every step-level channel, and `humans` (a list of per-person dicts)."""

class Agent:
    """One robot guarding `humans` people: the human-model estimator, the reference strategy
    and the safety monitor. `Agent(config=None)`; a bad config raises `safehri.ConfigError`
    naming the field."""

    def __init__(self, config: ConfigLike = None) -> None: ...
    def step(
        self,
        robot: ArrayLike,
        robot_goal: ArrayLike,
        humans: ArrayLike,
        human_goals: ArrayLike,
        u_ref: Optional[ArrayLike] = None,
        present: Optional[Sequence[bool]] = None,
        goal_known: Optional[Sequence[bool]] = None,
    ) -> StepResult:
        """One control period, the states at its start. `robot`: [position (m); velocity
        (m/s)], 2D values; `robot_goal`: D values (m); `humans`: (H, 2D), one row per person
        slot; `human_goals`: (H, D) (m); `u_ref`: D values (m/s^2) for the external strategy;
        `present`: one bool per slot, False for an empty slot (its rows are not read);
        `goal_known`: one bool per slot, False for a goal nobody knows. Bad input raises
        `safehri.InputError` naming it; the agent is then unchanged."""
    def reset(self) -> None:
        """Back to the state right after construction."""
    def reset_human(self, i: int) -> None:
        """Restarts slot `i`'s model from the prior (another person took the slot)."""
    def set_strategy(self, strategy: str) -> None:
        """`risk_neutral`, `risk_seeking`, `risk_averse` or `external`, from the next step."""
    def set_safety_enabled(self, on: bool) -> None:
        """Turns the safety monitor on or off from the next step on."""
    @property
    def config(self) -> dict[str, Any]:
        """The configuration in force, as nested dicts."""
    def config_toml(self) -> str:
        """The configuration in force as TOML text."""
    @property
    def dim(self) -> int:
        """Position dimension D (2 or 3)."""
    @property
    def humans(self) -> int:
        """Number of person slots (rows of `humans`)."""
    def to_bytes(self) -> bytes:
        """The whole state as versioned bytes (`Agent.from_bytes` restores it exactly)."""
    @classmethod
    def from_bytes(cls, state: bytes) -> "Agent":
        """An agent restored from `to_bytes`; `safehri.StateError` on foreign or damaged bytes."""
    def __setstate__(self, state: bytes) -> None: ...
    def __reduce__(self) -> Any: ...

class Recording:
    """A recording of real people walking (ETH/UCY rows `frame person x y`, m)."""

    @property
    def name(self) -> str:
        """The file name as given."""
    @property
    def period(self) -> float:
        """Seconds between consecutive annotated frames (frame_dt * time_scale)."""
    @property
    def frame_step(self) -> int:
        """Frame-number difference of one period."""
    @property
    def first_frame(self) -> int:
        """First frame number of the file (time 0)."""
    @property
    def periods(self) -> int:
        """Number of periods spanned."""
    @property
    def duration(self) -> float:
        """Duration in seconds."""
    @property
    def most_at_once(self) -> int:
        """The largest number of people in view at once."""
    @property
    def people(self) -> list[int]:
        """The person ids, in order of first appearance."""
    @property
    def bounds(self) -> npt.NDArray[np.float64]:
        """[[min x, min y], [max x, max y]] of all positions (m), shape (2, 2)."""
    def track(self, i: int) -> npt.NDArray[np.float64]:
        """Person index `i`'s samples, rows [k, x (m), y (m)]."""
    @property
    def samples(self) -> npt.NDArray[np.float64]:
        """Every sample, rows [t (s), person index, x (m), y (m)]."""
    def states_at(self, t: float) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]:
        """Everyone in view at `t` (s): their indices and rows [x, y, vx, vy] (m, m/s)."""

def read_recording(
    path: Union[str, "os.PathLike[str]"], frame_dt: float = 0.4, time_scale: float = 1.0
) -> Recording:
    """Reads an ETH/UCY recording; `frame_dt` is the seconds between annotated frames.
    OSError for a missing file, `safehri.RecordingError` naming the file and line otherwise."""

def default_config() -> dict[str, Any]:
    """`Config::default()` as nested dicts."""

def check_config(config: ConfigLike = None) -> dict[str, Any]:
    """The configuration `config` stands for, validated (ConfigError naming the field)."""

def run_episodes(
    config: ConfigLike = None,
    *,
    person: str = "model",
    steps: int = 100,
    seed: int = 0,
    start: int = 0,
    count: int = 1,
    goal_reach: Optional[float] = None,
    heldout_rollouts: int = 0,
    heldout_steps: int = 100,
) -> list[dict[str, Any]]:
    """Episodes `start .. start + count` of seeded runs against a simulated person; one report
    dict per episode (distances in m, counts of steps)."""

def clopper_pearson(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """The exact interval of a rate from `k` events in `n` trials."""
