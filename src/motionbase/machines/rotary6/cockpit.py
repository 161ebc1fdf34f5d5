"""What the rotary hexapod gives the pilot (``docs/model.md``, *The cockpit*): its frames, pose and cockpit
are the Stewart platform's, so are its cues. The room's part ``cockpit`` (the interface:
:mod:`motionbase.machines.rph3.cockpit`): ``simulated_cues`` (the specific force at the head ``f = R^T (a_H
- g)`` and the body rates ``R^T omega`` in aircraft body axes, platform ``x``, ``-y``, ``-z``) and
``head_motion``, by the Stewart platform's functions (:mod:`motionbase.machines.stewart6.cockpit`, which
read the head, gravity and the platform's motion of the parameters, nothing of the legs)."""

from __future__ import annotations

import numpy as np

from ..stewart6 import cockpit as _stewart
from .params import RotaryParameters

__all__ = ["simulated_cues", "head_motion"]


def simulated_cues(rp: RotaryParameters, x, dx, ddx) -> tuple[np.ndarray, np.ndarray]:
    """``f`` (N, 3) m/s^2 and ``(p, q, r)`` (N, 3) rad/s for poses ``x`` and rates (N, 6) (or (6,))."""
    return _stewart.simulated_cues(rp, x, dx, ddx)


def head_motion(rp: RotaryParameters, x, dx, ddx) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity and acceleration (N, 3) of the pilot's head in the base frame."""
    return _stewart.head_motion(rp, x, dx, ddx)
