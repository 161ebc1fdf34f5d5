"""The classical washout a machine takes, asked of the machine by its pose coordinates.

Each washout declares the pose it cues (``POSE_NAMES``): :mod:`motionbase.cueing.washout` heave, roll
and pitch (``h, phi, psi``, with its fitted workspace limiter), :mod:`motionbase.cueing.washout6` the six
axes (``surge .. yaw``, keeping itself inside every pose limit by :mod:`motionbase.cueing.reach`). A
machine takes the washout whose pose coordinates are its ``dof_names``: :func:`washout_for`. ``cue``,
``live``, ``omct``, ``tune`` and ``cue --compare`` all ask here, whatever the machine.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any

__all__ = ["Washout", "WASHOUTS", "washout_for"]


@dataclass(frozen=True)
class Washout:
    """A classical washout: ``what`` it is (said when a flight is cued), the module holding it and its
    entry points there: the offline ``cue_flight``, the streaming class (``step(f, omega, dt)``) and,
    when the washout fits a workspace limiter that many flights can share, the function fitting it."""

    what: str
    module: str
    offline: str
    streaming_class: str
    fitted_limiter: str | None = None

    def _mod(self):
        return importlib.import_module(self.module)

    @property
    def pose_names(self) -> tuple[str, ...]:
        """The pose coordinates it cues (its module's ``POSE_NAMES``)."""
        return tuple(self._mod().POSE_NAMES)

    def cue_flight(self, params, flight, settings=None, limiter=None, platform_gain=None):
        """The whole flight cued, then the guard (:class:`~motionbase.cueing.washout.CueResult`);
        ``limiter`` one of :meth:`limiter` (``None``: fitted here when the washout has one)."""
        fn = getattr(self._mod(), self.offline)
        if self.fitted_limiter is None:
            return fn(params, flight, settings, platform_gain=platform_gain)
        return fn(params, flight, settings, limiter=limiter, platform_gain=platform_gain)

    def streaming(self, params, settings=None) -> Any:
        """The streaming washout of ``params`` (``step(f, omega, dt) -> (x, dx, ddx)``)."""
        return getattr(self._mod(), self.streaming_class)(params, settings)

    def limiter(self, params, settings=None) -> Any:
        """The washout's workspace limiter for ``params``, fitted once for many flights (about 1 s), or
        ``None`` for a washout that keeps itself inside the workspace without one fitted beforehand."""
        if self.fitted_limiter is None:
            return None
        from .washout import CueingSettings

        return getattr(self._mod(), self.fitted_limiter)(params, CueingSettings() if settings is None
                                                         else settings)


#: the classical washouts, each cueing the pose coordinates its module declares
WASHOUTS = (
    Washout("classical washout, heave, roll and pitch, then the guard", "motionbase.cueing.washout",
            "cue_flight", "MotionCueing", "_workspace_limiter"),
    Washout("classical washout, six axes, then the guard", "motionbase.cueing.washout6", "cue_flight6",
            "MotionCueing6"),
)


def washout_for(machine) -> Washout:
    """The classical washout of ``machine`` (a :class:`~motionbase.machines.Machine`, a machine model or
    a machine's parameters): the one whose pose coordinates are the machine's ``dof_names``; a machine
    none cues raises :class:`~motionbase.cueing.washout.CueingError` naming its coordinates."""
    from ..machines import Machine, MachineModel, machine_for
    from .washout import CueingError

    if not isinstance(machine, (Machine, MachineModel)):
        machine = machine_for(machine)
    names = tuple(machine.dof_names)
    for w in WASHOUTS:
        if w.pose_names == names:
            return w
    known = "; ".join(", ".join(w.pose_names) for w in WASHOUTS)
    raise CueingError(f"no classical washout cues the {machine.name} machine's degrees of freedom "
                      f"({', '.join(names)}): the washouts cue {known} (try --algorithm mpc)")
