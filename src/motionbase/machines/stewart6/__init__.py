"""The 6-UPS Stewart-Gough platform (``machine = "stewart6"``, ``docs/model.md``, *The Stewart platform*).

Its parameters (:mod:`.params`), closed-form inverse kinematics of position, velocity and
acceleration, the Jacobian, forward kinematics by Newton (:mod:`.kinematics`), the leg forces with
the legs' masses by virtual power (:func:`.kinematics.leg_forces`) and the platform's Newton-Euler
equations with massless legs (:func:`.kinematics.leg_forces_massless`); every pose limit
(:mod:`.workspace`); the opened tree and closures for Pinocchio (:mod:`.urdf`) and MuJoCo
(:mod:`.mjcf`); the compiled kernel (:mod:`.fast`) and, from it, the :class:`~motionbase.machines.Machine`
that the guard and the live path drive (:func:`machine`).

Bad input is refused by name on every route (``check=False`` skips it): NaN or infinite values and
transposed batches raise :class:`~motionbase.errors.InputError`, leg forces at a pose outside
``geometry.heave_range`` or the attitude range, or singular,
:class:`~motionbase.errors.OutsideWorkspaceError` (``docs/robustness.md``).
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import InputError, OutsideWorkspaceError, SingularityError
from .kinematics import (
    FKError,
    body_motion,
    forward_kinematics,
    inverse_kinematics,
    jacobian,
    leg_forces,
    leg_forces_massless,
    omega_map,
    rotation,
)
from .params import DOF_NAMES, DOF_UNITS, StewartParameters, load_stewart
from .regressor import leg_forces_many

#: the room's name in :data:`motionbase.machines.ROOMS`, its parameters' type and their loader
NAME = "stewart6"
PARAMETERS = StewartParameters
load = load_stewart

#: ``[motion]`` defaults (docs/model.md): as the paper's machine's, per translation and per rotation
ACCELERATION_MAX = (5.0, 5.0, 5.0, 4.0, 4.0, 4.0)
JERK_MAX = (50.0, 50.0, 50.0, 40.0, 40.0, 40.0)

__all__ = ["NAME", "PARAMETERS", "load",
           "StewartParameters", "load_stewart", "DOF_NAMES", "rotation", "omega_map", "inverse_kinematics",
           "jacobian", "forward_kinematics", "FKError", "leg_forces_massless", "leg_forces",
           "leg_forces_many", "body_motion", "machine", "ACCELERATION_MAX", "JERK_MAX", "InputError",
           "OutsideWorkspaceError", "SingularityError"]


def _plan():
    from . import plan

    return plan


def machine(sp: StewartParameters, margin: float = 0.02):
    """The Stewart platform as a :class:`~motionbase.machines.Machine`; park pose: level, centred, at
    the lowest heave (1 mm steps) where every limit tightened by ``margin`` holds at rest (static leg
    forces included); ``stroke`` the file's ``legs.length_range`` (else the legs' range over the
    heave range)."""
    from ..base import Machine, MachineError, motion_limits
    from . import fast
    from .cockpit import simulated_cues

    th = fast.build_model(sp).theta
    lim = fast.build_limits(sp, margin)
    z = np.zeros(6)
    work, out, J = np.empty(fast.WORK_SIZE), np.empty(18), np.empty((6, 6))

    def bad(x) -> int:
        return int(fast.evaluate(th, lim, np.asarray(x, np.float64), z, z, J, work, out))

    neutral = sp.neutral_pose
    if bad(neutral):
        raise MachineError(f"the neutral pose (heave {neutral[2]:.4f} m) is not inside every limit with a "
                           f"{100 * margin:g} % margin")
    park = neutral.copy()
    for h in np.arange(sp.heave_range[0], neutral[2] + 5e-4, 1e-3):
        x = np.array([0.0, 0.0, h, 0.0, 0.0, 0.0])
        if not bad(x):
            park = x
            break
    q = sp.shared.length_range
    if q is None:
        Q = [inverse_kinematics(sp, [0, 0, h, 0, 0, 0])["q"] for h in sp.heave_range]
        q = (float(np.min(Q)), float(np.max(Q)))
    stroke = np.array(q, np.float64)
    for a in (neutral, park, stroke):
        a.flags.writeable = False
    if not math.isfinite(float(stroke[1] - stroke[0])):
        raise MachineError("the legs' stroke is not finite")
    m = Machine("stewart6", sp, DOF_NAMES, DOF_UNITS, 6, neutral, park, stroke, th, fast.evaluate,
                   lambda m: fast.build_limits(sp, m), work_size=fast.WORK_SIZE,
                   acceleration_max=motion_limits(sp.shared.acceleration_max, ACCELERATION_MAX),
                   jerk_max=motion_limits(sp.shared.jerk_max, JERK_MAX),
                   cues=lambda x, dx, ddx: simulated_cues(sp, x, dx, ddx),
                   leg_speed_max=math.inf if sp.shared.speed_max is None else float(sp.shared.speed_max),
                   kernel_id=1,
                   # without legs.length_range the legs' range over the heave range is the stroke the
                   # integer output formats scale over (docs/live.md): nothing missing
                   stroke_missing=None)
    object.__setattr__(m, "plant_parts", lambda share=0.95: _plan().plant_parts(sp, share, m))
    return m
