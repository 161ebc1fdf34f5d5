"""The rotary hexapod's part ``cueing`` (the interface: :mod:`motionbase.machines.rph3.cueing`): what the
cue's report needs of the machine, from :mod:`.workspace` (every limit per leg) and the compiled motor
torques of :mod:`.fast`.

Its actuator coordinate is the crank angle and its force the motor torque: the legs' ``q``, ``dq``, ``f``
of :func:`margins` are ``theta`` (rad), ``dtheta`` (rad/s) and ``tau`` (N m), and :func:`leg_limits`'
``length_range``, ``force_range``, ``speed_max`` are ``cranks.angle_range`` (rad), ``cranks.torque_range``
(N m) and ``cranks.speed_max`` (rad/s) (the names of the limits and the units: its part ``actuator``)."""

from __future__ import annotations

import numpy as np

from .params import DOF_NAMES, RotaryParameters

__all__ = ["AXES", "UNRENDERED", "check_neutral", "margins", "excursions", "leg_limits"]

AXES: tuple[str, ...] = DOF_NAMES
#: six axes: every channel is given
UNRENDERED: dict[str, str] = {}

_MOTION = ("speed_max", "torque_range")


def check_neutral(rp: RotaryParameters) -> None:
    """A neutral pose outside the workspace raises ``ValueError`` naming the binding limit."""
    from .workspace import binding_limit, is_inside

    if not is_inside(rp, rp.neutral_pose):
        raise ValueError(f"the neutral pose is outside the workspace ({binding_limit(rp, rp.neutral_pose)})")


def margins(rp: RotaryParameters, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray) -> dict:
    """:func:`.workspace.motion_margins` with the motor torques of the compiled kernel (NaN at a sample
    where a leg does not assemble or the rods' wrenches are singular) and the crank angles of
    :func:`.kinematics.legs_batch` (NaN where a leg does not assemble)."""
    from . import fast
    from .kinematics import legs_batch
    from .workspace import motion_margins

    X, DX, DDX = (np.ascontiguousarray(np.atleast_2d(np.asarray(v, float))) for v in (x, dx, ddx))
    F, det = np.empty(X.shape), np.empty(X.shape[0])
    fast._forces_many(fast.build_model(rp).theta, X, DX, DDX, F, det, np.empty(fast.WORK_SIZE))
    F[~(np.abs(det) > 1e-12)] = np.nan
    M, names, dq = motion_margins(rp, X, DX, F)
    pose = sum(not n.startswith(_MOTION) for n in names)
    return {"M": M, "names": list(names), "pose": pose, "q": legs_batch(rp, X, check=False)["theta"],
            "dq": dq, "f": F}


def excursions(rp: RotaryParameters) -> dict:
    """:func:`.workspace.excursions`, keyed by :data:`AXES`."""
    from .workspace import excursions as ex

    return {a: {"excursion": list(v["excursion"]), "limited_by": list(v["limited_by"])}
            for a, v in ex(rp).items()}


def leg_limits(rp: RotaryParameters) -> dict:
    """The actuators' limits under the interface's keys: ``length_range`` the file's
    ``cranks.angle_range`` (rad), ``force_range`` its ``cranks.torque_range`` (N m), ``speed_max`` its
    ``cranks.speed_max`` (rad/s)."""

    def pair(v):
        return None if v is None else (float(v[0]), float(v[1]))

    return {"length_range": pair(rp.angle_range), "force_range": pair(rp.torque_range),
            "speed_max": None if rp.speed_max is None else float(rp.speed_max)}
