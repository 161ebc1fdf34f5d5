"""What every machine declares, so that capabilities above can be generic over the machine.

A :class:`Machine` is the boundary between a mechanism and what the library does with it:
its degrees of freedom by name, its legs, its neutral and park poses, and the compiled
*evaluation kernel* the live path's guard (:mod:`motionbase.guard`) calls every tick:

``evaluate(th, lim, x, dx, ddx, J, work, out) -> int``
    at the pose ``x`` (n,) moving with ``dx, ddx``: leg lengths, leg rates and the predicted
    leg forces into ``out`` (3 m,) as ``q_1..q_m, dq_1..dq_m, f_1..f_m``, and a bit mask of
    what is violated: :data:`POSE` (a pose limit of ``lim``), :data:`SPEED` (``|dq_i|`` above
    ``lim``'s speed limit), :data:`FORCE` (a force outside ``lim``'s force range),
    :data:`SINGULAR` (no finite force). ``th`` is the machine's packed model and ``lim`` its
    packed limits (tightened by the caller's margin); ``J`` (m, n) and ``work`` are scratch.

The paper's machine (:mod:`motionbase.machines.rph3`) is the default of every parameter file; the
Stewart platform (:mod:`motionbase.machines.stewart6`, ``machine = "stewart6"``) is declared with
its compiled kernel too (:mod:`motionbase.machines.stewart6.fast`). Both are built of the same UPS
legs (:mod:`motionbase.machines.ups`). A third machine is one more folder: its parameters, IK/FK,
its kernel, and a ``machine(params, margin)`` declaring it; :func:`machine_for` picks it by type.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..params import Parameters

__all__ = ["Machine", "machine_for", "motion_limits", "POSE", "SPEED", "FORCE", "SINGULAR", "MachineError"]

#: bits of the evaluation kernel's answer
POSE, SPEED, FORCE, SINGULAR = 1, 2, 4, 8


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
    numba's on-disk cache."""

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


def machine_for(params: Parameters | Any, margin: float = 0.02) -> Machine:
    """The :class:`Machine` a parameter set describes (its park pose inside every limit
    tightened by ``margin``)."""
    from . import rph3
    from .stewart6.params import StewartParameters

    if isinstance(params, StewartParameters):
        from .stewart6 import machine

        return machine(params, margin)
    return rph3.machine(params, margin)
