"""Signal names: the one place that builds and parses the names of states, inputs and outputs.

Every linear model of the project is a python-control ``StateSpace`` whose signals are
chosen **by name**, never by position, so a plant may carry extra states (aerodynamic lag
states, rigid-body states, a hub angle) and extra inputs (thrust, elevator, a motor voltage)
without breaking a controller or a simulator. Indexed families are written ``base[k]``
(k = 0, 1, ...), the form python-control itself uses for vector signals.

This module depends on nothing (it is the contract between the models, which build the
names, and the controllers, which select by them), so both sides import it.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

# -- families and single signals -----------------------------------------------------------
#: Modal (generalized) coordinates q[i] and their rates qdot[i] (states).
MODAL_POSITION = "q"
MODAL_RATE = "qdot"
#: Patch voltages V[k] (inputs).
VOLTAGE = "V"
#: Patch sensor signals s[k] (outputs): the integrated curvature/twist under patch k.
SENSOR = "s"
#: Tip force (N, along +z) and tip torque (N·m, leading edge up) (inputs).
TIP_FORCE = "F_tip"
TIP_TORQUE = "T_tip"
#: Vertical gust velocity at the reference station, m/s (input).
GUST = "w_gust"
#: Outputs: tip flap displacement (m), tip twist (rad), root bending moment and torque (N·m).
TIP_W = "tip_w"
TIP_THETA = "tip_theta"
ROOT_MOMENT = "root_M"
ROOT_TORQUE = "root_T"
#: MuJoCo joint states: qpos[<joint name>] and qvel[<joint name>].
JOINT_POSITION = "qpos"
JOINT_VELOCITY = "qvel"

# -- the aircraft (docs/aircraft.md, "Signals") -------------------------------------------
#: Position R of the body origin in a frame moving with the trimmed flight, R[0..2], m.
POSITION = "R"
#: Euler angles (rad): roll (right wing down), pitch (nose up), yaw (nose left).
ROLL, PITCH, YAW = "phi", "theta", "psi"
EULER = (ROLL, PITCH, YAW)
#: Velocity of the body origin in body axes, Vb[0..2] (m/s); angular velocity, omega[0..2].
BODY_VELOCITY = "Vb"
BODY_RATE = "omega"
#: Aircraft inputs: thrust (N, along body x) and control surfaces (rad). Elevator: trailing
#: edge down positive; aileron: right trailing edge down and left up; rudder: side force
#: to the left positive.
THRUST = "thrust"
ELEVATOR = "elevator"
AILERON = "aileron"
RUDDER = "rudder"
#: Outputs of the aircraft: tip rise, inboard shift (m) and twist (rad) of the right tip.
TIP_RISE = "tip_rise"
TIP_SHIFT = "tip_shift"

_INDEXED = re.compile(r"^(?P<base>[A-Za-z_]\w*)\[(?P<key>[^\[\]]+)\]$")


class SignalNameError(ValueError):
    """A signal family is missing, has gaps, or a name does not parse."""

    def __init__(self, field: str, value: object, allowed: str) -> None:
        self.file = "<arguments>"
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"signals '{field}' = {value!r}: {allowed}")


def indexed(base: str, key: int | str) -> str:
    """``base[key]``, e.g. ``indexed("V", 3) == "V[3]"``."""
    return f"{base}[{key}]"


def family(base: str, count: int) -> list[str]:
    """``[base[0], ..., base[count-1]]``."""
    return [indexed(base, k) for k in range(count)]


def parse(name: str) -> tuple[str, str | None]:
    """Split ``base[key]`` into ``(base, key)``; a plain name gives ``(name, None)``."""
    m = _INDEXED.match(name)
    if m is None:
        return name, None
    return m.group("base"), m.group("key")


def positions(names: Sequence[str], base: str, *, required: bool = False) -> list[int]:
    """Positions in ``names`` of ``base[0], base[1], ...`` in index order.

    Parameters
    ----------
    names : sequence of str
        Signal labels (e.g. ``plant.state_labels``).
    base : str
        Family name.
    required : bool
        Raise if the family is absent.

    Raises
    ------
    SignalNameError
        The family's indices are not exactly 0..k-1, or it is absent and ``required``.
    """
    found: dict[int, int] = {}
    for pos, label in enumerate(names):
        b, key = parse(label)
        if b == base and key is not None and key.isdigit():
            found[int(key)] = pos
    if sorted(found) != list(range(len(found))):
        raise SignalNameError(base, sorted(found), f"contiguous {base}[0]..{base}[k-1]")
    if required and not found:
        raise SignalNameError(base, list(names), f"signals {base}[0]..{base}[k-1]")
    return [found[i] for i in range(len(found))]


def select(names: Sequence[str], wanted: Sequence[str]) -> list[int]:
    """Positions of the exact names ``wanted`` in ``names`` (all must be present)."""
    index = {n: i for i, n in enumerate(names)}
    missing = [w for w in wanted if w not in index]
    if missing:
        raise SignalNameError("names", missing, f"signals present in {list(names)}")
    return [index[w] for w in wanted]
