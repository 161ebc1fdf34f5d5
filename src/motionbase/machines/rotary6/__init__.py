"""The rotary hexapod, 6-RSS (``machine = "rotary6"``, ``docs/model.md``, *The rotary hexapod*).

Six motors on the base turn cranks about horizontal axes; a rod with a ball joint at each end joins each
crank's tip to the platform. Its parameters (:mod:`.params`), the closed-form inverse kinematics of the
crank angles, their rates and accelerations, the Jacobian ``dtheta/dx``, forward kinematics by Newton on
the closure equations, the transmission angle (:mod:`.kinematics`); the motor torques by Newton-Euler
body by body (:mod:`.dynamics`); every pose limit (:mod:`.workspace`); the opened tree and closures for
Pinocchio (:mod:`.urdf`) and MuJoCo (:mod:`.mjcf`); the compiled kernel (:mod:`.fast`) and, from it, the
:class:`~motionbase.machines.Machine` that the guard and the live path drive (:func:`machine`). The
actuator coordinate of leg ``i`` is the crank angle ``theta_i`` (rad) and its force the motor torque
``tau_i`` (N m, positive raising the tip).

What the capabilities ask of it (:func:`motionbase.machines.part`) are its parts, each with the interface of
every room's module of that name: ``motion`` (the motion commands' manoeuvres, workspace test, table columns
and limit rows), ``sizing`` (the sizing table, in the actuator's units), ``compile`` (what ``motionbase
compile`` runs), ``design`` and ``sweep`` (a design as a flat vector, and the compiled evaluation of a
sweep's designs), ``regressor`` (the inertial-parameter regressor of the torques, for the identification),
``workspace``, ``cockpit``, ``urdf`` and ``mjcf``.
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import InputError, OutsideWorkspaceError, SingularityError
from .dynamics import leg_forces_many, motor_torques, rod_forces
from .kinematics import (
    AssemblyError,
    FKError,
    forward_kinematics,
    inverse_kinematics,
    jacobian,
    legs_batch,
    transmission_angles,
)
from .params import DOF_NAMES, DOF_UNITS, RotaryParameters, load_rotary

#: the room's name in :data:`motionbase.machines.ROOMS`, its parameters' type and their loader
NAME = "rotary6"
PARAMETERS = RotaryParameters
load = load_rotary

#: ``[motion]`` defaults (docs/model.md): as the Stewart platform's, per translation and per rotation
ACCELERATION_MAX = (5.0, 5.0, 5.0, 4.0, 4.0, 4.0)
JERK_MAX = (50.0, 50.0, 50.0, 40.0, 40.0, 40.0)

__all__ = ["NAME", "PARAMETERS", "load", "RotaryParameters", "load_rotary", "DOF_NAMES", "DOF_UNITS",
           "inverse_kinematics", "jacobian", "forward_kinematics", "transmission_angles", "legs_batch",
           "motor_torques", "leg_forces_many", "rod_forces", "machine", "ACCELERATION_MAX", "JERK_MAX",
           "AssemblyError", "FKError", "InputError", "OutsideWorkspaceError", "SingularityError"]


def machine(rp: RotaryParameters, margin: float = 0.02):
    """The rotary hexapod as a :class:`~motionbase.machines.Machine`; park pose: level, centred, at the
    lowest heave (1 mm steps) where every limit tightened by ``margin`` holds at rest (static torques
    included); ``stroke`` the actuator coordinate's range, ``cranks.angle_range`` (rad; else the crank
    angles' range over the heave range, level); ``leg_speed_max`` ``cranks.speed_max`` (rad/s)."""
    from ..base import Machine, MachineError, motion_limits
    from . import fast
    from .cockpit import simulated_cues

    th = fast.build_model(rp).theta
    lim = fast.build_limits(rp, margin)
    z = np.zeros(6)
    work, out, J = np.empty(fast.WORK_SIZE + 12), np.empty(18), np.empty((6, 6))

    def bad(x) -> int:
        return int(fast.evaluate(th, lim, np.asarray(x, np.float64), z, z, J, work, out))

    neutral = rp.neutral_pose
    if bad(neutral):
        raise MachineError(f"the neutral pose (heave {neutral[2]:.4f} m) is not inside every limit with a "
                           f"{100 * margin:g} % margin")
    park = neutral.copy()
    for h in np.arange(rp.heave_range[0], neutral[2] + 5e-4, 1e-3):
        x = np.array([0.0, 0.0, h, 0.0, 0.0, 0.0])
        if not bad(x):
            park = x
            break
    q = rp.angle_range
    if q is None:
        X = np.array([[0.0, 0.0, h, 0.0, 0.0, 0.0] for h in rp.heave_range])
        T = legs_batch(rp, X, check=False)["theta"]
        q = (float(np.nanmin(T)), float(np.nanmax(T)))
    stroke = np.array(q, np.float64)
    for a in (neutral, park, stroke):
        a.flags.writeable = False
    if not math.isfinite(float(stroke[1] - stroke[0])):
        raise MachineError("the cranks' stroke is not finite")
    m = Machine("rotary6", rp, DOF_NAMES, DOF_UNITS, 6, neutral, park, stroke, th, fast.evaluate,
                lambda m: fast.build_limits(rp, m), work_size=fast.WORK_SIZE + 12,
                acceleration_max=motion_limits(rp.shared.acceleration_max, ACCELERATION_MAX),
                jerk_max=motion_limits(rp.shared.jerk_max, JERK_MAX),
                cues=lambda x, dx, ddx: simulated_cues(rp, x, dx, ddx),
                leg_speed_max=math.inf if rp.speed_max is None else float(rp.speed_max),
                kernel_id=2, stroke_missing=None if rp.angle_range is not None else "cranks.angle_range")
    # what the optimal cueing needs of it: its part plan (the region certified on first use)
    object.__setattr__(m, "plant_parts", lambda share=0.95: _plan().plant_parts(rp, share, m))
    return m


def _plan():
    from . import plan

    return plan
