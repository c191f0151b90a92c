"""Project exceptions: every error names what was wrong and what is allowed."""

from __future__ import annotations


class AvcMjError(Exception):
    """Base class of every error avc-mj raises on purpose."""


class ConfigError(AvcMjError, ValueError):
    """A config file (wing or scenario) has a bad field.

    Parameters
    ----------
    file : str
        Path of the file (or ``"<memory>"`` for a dict).
    field : str
        Dotted path of the field, e.g. ``structure.ei_flap_nm2`` or ``patches.groups[0].angle_deg``.
    value : object
        The offending value (``None`` when the field is missing).
    allowed : str
        What would have been accepted.
    """

    def __init__(self, file: str, field: str, value: object, allowed: str) -> None:
        self.file = str(file)
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{self.file}: field '{field}' = {value!r}: {allowed}")


class SimulationDiverged(AvcMjError, RuntimeError):
    """A simulation blew up; names the time and the degree of freedom."""

    def __init__(self, time_s: float, dof: str, detail: str = "") -> None:
        self.time_s = float(time_s)
        self.dof = dof
        self.detail = detail
        msg = f"simulation diverged at t = {self.time_s:.6g} s in degree of freedom '{dof}'"
        if detail:
            msg += f" ({detail})"
        super().__init__(msg)


class ArgumentError(AvcMjError, ValueError):
    """A function of the library was called with a bad argument (not a file's field).

    Parameters
    ----------
    argument : str
        Name of the argument (dotted for a part of it, e.g. ``options.duration_s``).
    value : object
        The offending value.
    allowed : str
        What would have been accepted.
    """

    def __init__(self, argument: str, value: object, allowed: str) -> None:
        self.argument = argument
        self.field = argument
        self.value = value
        self.allowed = allowed
        super().__init__(f"argument '{argument}' = {_short(value)}: {allowed}")


def _short(value: object, limit: int = 200) -> str:
    """``repr(value)`` cut to ``limit`` characters (huge arrays must not flood a message)."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."
