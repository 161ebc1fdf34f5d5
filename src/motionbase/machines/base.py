"""What every machine declares (:class:`Machine`), and the bits of the evaluation kernel's answer: the
ground the rooms build on (:mod:`motionbase.machines` re-exports it and picks a room by type)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Machine", "motion_limits", "gravity_cue", "POSE", "SPEED", "FORCE", "SINGULAR", "MachineError"]

#: bits of the evaluation kernel's answer
POSE, SPEED, FORCE, SINGULAR = 1, 2, 4, 8


def gravity_cue(g: float, roll: float, pitch: float) -> np.ndarray:
    """What a cockpit at rest gives the pilot (aircraft axes: specific force, then body rates): gravity's
    specific force ``R^T (0, 0, g)`` for ``R = Rz(yaw) Rx(roll) Ry(pitch)`` (yaw drops out: the third row
    of ``R`` is that of ``Rx Ry``, ``(-cos roll sin pitch, sin roll, cos roll cos pitch)``), in aircraft
    axes ``(x, -y, -z)``, and no rates. Both rooms' attitudes are of this form (``docs/model.md``)."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    return np.array([-g * cr * sp, -g * sr, -g * cr * cp, 0.0, 0.0, 0.0])


class MachineError(ValueError):
    """A machine question has no answer (e.g. no park pose inside the limits)."""


@dataclass(frozen=True, eq=False)
class Machine:
    """A machine as the capabilities see it (immutable).

    ``dof_names`` (n,) name the pose coordinates in order (their units in ``dof_units``);
    ``n_legs`` actuators; ``neutral`` and ``park`` poses (n,); ``stroke`` the actuator
    length range ``[q_min, q_max]`` (m) that integer output formats scale over;
    ``theta`` the packed model and ``evaluate`` the compiled kernel (module docstring);
    ``limits(margin)`` packs the limits tightened by ``margin`` (a share of each range);
    ``work_size`` the length of the scratch vector the kernel needs; ``acceleration_max`` and
    ``jerk_max`` (n,) the motion computer's limits per pose coordinate (the file's ``[motion]``
    table, else the room's documented defaults), which the guard keeps on every command; ``cues(x, dx,
    ddx)`` what the platform gives the pilot (``docs/model.md``, *The cockpit*): the specific force at
    the head and the body rates, (N, 3) each, in aircraft body axes; ``leg_speed_max`` the legs'
    speed limit (m/s, ``inf``: none given); ``kernel_id`` its id in :mod:`motionbase.machines.dynamics`,
    where the compiled capabilities (the guard, the closed loop) reach its kernels by id and so keep
    numba's on-disk cache; ``plant_parts(share)`` what the optimal cueing needs of it (its room's
    ``plan.py``: the certified pose region, the cues, the leg speeds and forces), so that the cueing asks
    the machine instead of telling machines apart."""

    name: str
    params: Any
    dof_names: tuple[str, ...]
    dof_units: tuple[str, ...]
    n_legs: int
    neutral: np.ndarray
    park: np.ndarray
    stroke: np.ndarray
    theta: np.ndarray
    evaluate: Any
    limits: Any
    work_size: int = 64
    acceleration_max: np.ndarray | None = None
    jerk_max: np.ndarray | None = None
    cues: Any = None
    leg_speed_max: float = float("inf")
    kernel_id: int = -1
    plant_parts: Any = None

    @property
    def n_dof(self) -> int:
        return len(self.dof_names)

    @property
    def leg_names(self) -> tuple[str, ...]:
        return tuple(str(i + 1) for i in range(self.n_legs))


def motion_limits(given: np.ndarray | None, default: tuple[float, ...]) -> np.ndarray:
    """A ``[motion]`` limit of the file, or the machine's default, as a read-only (n,) array."""
    out = np.array(default if given is None else given, np.float64)
    out.flags.writeable = False
    return out


