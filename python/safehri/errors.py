"""The exceptions of safehri, one per kind of core error (src/error.rs); the native module
raises them. Each leaves the agent usable."""


class Error(Exception):
    """Base of every safehri error."""


class ConfigError(Error, ValueError):
    """A configuration is malformed or out of range. `field` names the setting (dotted path,
    for example ``safety.d_min``) when one is at fault, else None (a syntax error)."""

    def __init__(self, message, field=None):
        super().__init__(message)
        self.field = field


class InputError(Error, ValueError):
    """A step input is not finite, out of range or of the wrong shape. `field` names it as
    the caller passed it, for example ``robot[2]`` or ``humans[0, 1]``."""

    def __init__(self, message, field=None):
        super().__init__(message)
        self.field = field


class StateError(Error, ValueError):
    """Saved-state bytes are truncated, foreign or of another version."""


class SolverError(Error, RuntimeError):
    """The QP solver failed in a way its fallback could not absorb."""


class NumericalError(Error, ArithmeticError):
    """A step would have produced a non-finite value (parameters set near their limits); the
    step was undone and the agent is as before it (docs/robustness.md)."""


class RecordingError(Error, ValueError):
    """A recording file (``safehri.read_recording``) is malformed or the options are out of
    range: the message is ``name:line: what`` (the core's reader, src/lab/recording.rs);
    `name` is the file as given, `line` the 1-based line at fault (None when no one line is,
    e.g. an empty file)."""

    def __init__(self, message, name=None, line=None):
        super().__init__(message)
        self.name = name
        self.line = line
